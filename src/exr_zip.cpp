// exr_zip: OpenEXR's zip chunk encoding and its inverse (src/exr_zip.h).
#include "exr_zip.h"

#include <libdeflate.h>

#include <algorithm>
#include <cstring>

namespace kiln {

void zip_predict(const unsigned char* in, std::size_t n, unsigned char* out) {
  // The even bytes, then the odd ones, each the difference to the byte before it in that order + 128
  // (mod 256), written straight from `in` so that the loops vectorize: byte i of the reordered block
  // is in[2 i] for i < half and in[2 (i - half) + 1] after.
  if (n == 0) return;
  const std::size_t half = (n + 1) / 2, odd = n / 2;
  out[0] = in[0];
  for (std::size_t i = 1; i < half; ++i) out[i] = static_cast<unsigned char>(in[2 * i] - in[2 * i - 2] + 128);
  if (odd == 0) return;
  out[half] = static_cast<unsigned char>(in[1] - in[2 * (half - 1)] + 128);
  for (std::size_t i = 1; i < odd; ++i) out[half + i] = static_cast<unsigned char>(in[2 * i + 1] - in[2 * i - 1] + 128);
}

namespace {

// The inverse of zip_predict: `scratch` (the reordered differences, `size` bytes, overwritten) to `out`.
void unpredict(unsigned char* scratch, unsigned char* out, std::size_t size) {
  for (std::size_t i = 1; i < size; ++i) scratch[i] = static_cast<unsigned char>(scratch[i - 1] + scratch[i] - 128);
  const std::size_t half = (size + 1) / 2;
  for (std::size_t i = 0; i < half; ++i) out[2 * i] = scratch[i];
  for (std::size_t i = 0; i < size / 2; ++i) out[2 * i + 1] = scratch[half + i];
}

}  // namespace

bool zip_unpack(libdeflate_decompressor* d, const void* stored, std::size_t stored_size, unsigned char* scratch,
                unsigned char* out, std::size_t size) {
  if (stored_size == size) {
    std::memcpy(out, stored, size);
    return true;
  }
  std::size_t got = 0;
  if (libdeflate_zlib_decompress(d, stored, stored_size, scratch, size, &got) != LIBDEFLATE_SUCCESS || got != size)
    return false;
  unpredict(scratch, out, size);
  return true;
}

bool rle_unpack(const void* stored, std::size_t stored_size, unsigned char* scratch, unsigned char* out,
                std::size_t size) {
  if (stored_size == size) {
    std::memcpy(out, stored, size);
    return true;
  }
  // OpenEXR's run-length code: a signed byte n, then -n bytes as they are (n < 0) or one byte n + 1
  // times (n >= 0). Exactly `size` bytes, or the chunk is corrupt.
  const auto* in = static_cast<const unsigned char*>(stored);
  const unsigned char* end = in + stored_size;
  std::size_t got = 0;
  while (in < end) {
    const int n = static_cast<signed char>(*in++);
    if (n < 0) {
      const std::size_t count = std::size_t(-n);
      if (count > std::size_t(end - in) || count > size - got) return false;
      std::memcpy(scratch + got, in, count);
      in += count;
      got += count;
    } else {
      const std::size_t count = std::size_t(n) + 1;
      if (in == end || count > size - got) return false;
      std::memset(scratch + got, *in++, count);
      got += count;
    }
  }
  if (got != size) return false;
  unpredict(scratch, out, size);
  return true;
}

std::size_t zip_threads() { return std::clamp<std::size_t>(std::thread::hardware_concurrency(), 1, 16); }

}  // namespace kiln
