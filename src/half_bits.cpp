#include "half_bits.h"

#include <Imath/half.h>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define KILN_HAVE_F16C_PATH 1
#endif

namespace kiln {
namespace {

#ifdef KILN_HAVE_F16C_PATH
bool has_f16c() {
  static const bool yes = __builtin_cpu_supports("f16c");
  return yes;
}

__attribute__((target("f16c"))) std::uint16_t half_bits_f16c(float x) {
  return std::uint16_t(_cvtss_sh(x, _MM_FROUND_TO_NEAREST_INT));
}

__attribute__((target("f16c"))) void half_bits_f16c(const float* in, std::size_t stride, std::size_t channels,
                                                    std::size_t count, std::uint16_t* out) {
  for (std::size_t i = 0; i < count; ++i, in += stride)
    for (std::size_t c = 0; c < channels; ++c) *out++ = std::uint16_t(_cvtss_sh(in[c], _MM_FROUND_TO_NEAREST_INT));
}
#endif

}  // namespace

std::uint16_t half_bits(float x) {
#ifdef KILN_HAVE_F16C_PATH
  if (has_f16c()) return half_bits_f16c(x);
#endif
  return Imath::half(x).bits();
}

void half_bits(const float* in, std::size_t stride, std::size_t channels, std::size_t count, std::uint16_t* out) {
#ifdef KILN_HAVE_F16C_PATH
  if (has_f16c()) {
    half_bits_f16c(in, stride, channels, count, out);
    return;
  }
#endif
  for (std::size_t i = 0; i < count; ++i, in += stride)
    for (std::size_t c = 0; c < channels; ++c) *out++ = Imath::half(in[c]).bits();
}

}  // namespace kiln
