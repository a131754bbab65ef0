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

bool zip_unpack(libdeflate_decompressor* d, const void* stored, std::size_t stored_size, unsigned char* scratch,
                unsigned char* out, std::size_t size) {
  if (stored_size == size) {
    std::memcpy(out, stored, size);
    return true;
  }
  std::size_t got = 0;
  if (libdeflate_zlib_decompress(d, stored, stored_size, scratch, size, &got) != LIBDEFLATE_SUCCESS || got != size)
    return false;
  for (std::size_t i = 1; i < size; ++i) scratch[i] = static_cast<unsigned char>(scratch[i - 1] + scratch[i] - 128);
  const std::size_t half = (size + 1) / 2;
  for (std::size_t i = 0; i < half; ++i) out[2 * i] = scratch[i];
  for (std::size_t i = 0; i < size / 2; ++i) out[2 * i + 1] = scratch[half + i];
  return true;
}

std::size_t zip_threads() { return std::clamp<std::size_t>(std::thread::hardware_concurrency(), 1, 16); }

}  // namespace kiln
