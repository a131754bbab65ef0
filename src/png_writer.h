// png_writer: 16-bit PNG output (grey, grey + alpha, RGB, RGBA) (libpng), streamed row by row through an OutputFile so the
// file appears only when complete; and the same encoding into memory, for images embedded in a .glb.
// The values are written as given (kiln quantizes on the device, round(v · 65535)), so error figures
// measured on the device describe the file exactly. No colour chunk is written (the texels are data,
// not sRGB colour), and no time chunk: the same texels and attributes give the same bytes.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace kiln {

// PNG row filters (PNG §9.2); `adaptive` lets libpng choose per row among all five.
enum class PngFilter { none, sub, up, average, paeth, adaptive };

struct PngLayout {
  int width = 0;
  int height = 0;
  int channels = 3;  // 1 (grey), 2 (grey, alpha), 3 (RGB) or 4 (RGBA); alpha straight, as PNG defines it
  // kiln:* key/value strings (docs/conventions.md), written as text chunks before the image data:
  // tEXt when the value is ASCII, else iTXt (UTF-8). Keys: 1-79 printable ASCII characters.
  std::vector<std::pair<std::string, std::string>> attributes;
  int compression_level = 1;             // zlib 0..9; 1 measured best for time (docs/benchmarks.md)
  PngFilter filter = PngFilter::sub;     // likewise
};

class PngWriter {
 public:
  // Checks the layout and the destination before anything is written. Throws Failure(ErrorCode::output)
  // (or ErrorCode::internal for a layout kiln should never make).
  PngWriter(const std::filesystem::path& destination, const PngLayout& layout);
  ~PngWriter();  // without finish(): the output is discarded
  PngWriter(const PngWriter&) = delete;
  PngWriter& operator=(const PngWriter&) = delete;

  // Writes rows [y0, y0 + rows); rows must arrive in increasing order. Channel c of texel (i, y) is the
  // std::uint16_t at byte offset (y - y0) * row_stride + i * texel_stride + 2 * c from `data` (strides
  // in bytes, as ExrWriter's; texel_stride >= 2 * channels, e.g. 8 to take RGB out of RGBA texels).
  void write_rows(int y0, int rows, const std::uint16_t* data, std::size_t texel_stride, std::size_t row_stride);

  // Completes the file and makes it visible under its name; returns its size in bytes.
  std::uint64_t finish();

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// The same PNG bytes PngWriter writes for `layout` and the whole image at `data` (strides as in
// write_rows), in memory. Throws Failure(ErrorCode::internal) for a bad layout.
std::vector<std::uint8_t> encode_png16(const PngLayout& layout, const std::uint16_t* data, std::size_t texel_stride,
                                       std::size_t row_stride);

std::string_view to_string(PngFilter f);

}  // namespace kiln
