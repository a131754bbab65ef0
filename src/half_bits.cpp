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
  static const bool yes = __builtin_cpu_supports("f16c") && __builtin_cpu_supports("avx");
  return yes;
}

__attribute__((target("f16c"))) std::uint16_t half_bits_f16c(float x) {
  return std::uint16_t(_cvtss_sh(x, _MM_FROUND_TO_NEAREST_INT));
}

// The same rounding as the scalar instruction, eight or four values an instruction where the layout
// allows: dense values, or texels of four channels at any stride (a compact map's band copy).
__attribute__((target("avx,f16c"))) void half_bits_f16c(const float* in, std::size_t stride, std::size_t channels,
                                                        std::size_t count, std::uint16_t* out) {
  if (stride == channels) {
    const std::size_t n = count * channels;
    std::size_t i = 0;
    for (; i + 8 <= n; i += 8)
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out + i),
                       _mm256_cvtps_ph(_mm256_loadu_ps(in + i), _MM_FROUND_TO_NEAREST_INT));
    for (; i < n; ++i) out[i] = std::uint16_t(_cvtss_sh(in[i], _MM_FROUND_TO_NEAREST_INT));
    return;
  }
  if (channels == 4) {
    for (std::size_t i = 0; i < count; ++i, in += stride, out += 4)
      _mm_storel_epi64(reinterpret_cast<__m128i*>(out), _mm_cvtps_ph(_mm_loadu_ps(in), _MM_FROUND_TO_NEAREST_INT));
    return;
  }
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
