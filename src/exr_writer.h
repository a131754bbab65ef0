// exr_writer: streams scanline bands into an OpenEXR file (OpenEXR's core library for uncompressed,
// zip and zips files, the zip chunks compressed here by libdeflate on every core; OpenEXR's OutputFile
// and its thread pool for the other compressions), through an OutputFile so the result appears only
// when complete.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "kiln/kiln.h"

namespace kiln {

// One header attribute: `text` for string, `number` for float32, `integer` for int32, and `values` for the
// rest: float64 one, v3i and v3d three (v3i's exact integers), m44d sixteen in Imath's order (row-major,
// row vectors: the translation is the last row).
struct ExrAttribute {
  enum class Kind { string, float32, int32, float64, v3i, v3d, m44d } kind = Kind::string;
  std::string name;
  std::string text;
  float number = 0.0f;
  int integer = 0;
  std::vector<double> values;
};

struct ExrLayout {
  int width = 0;
  int height = 0;
  std::vector<std::string> channels;  // e.g. {"R", "G", "B"}
  PixelFormat format = PixelFormat::half;
  Compression compression = Compression::zip;
  int zip_level = kDefaultZipLevel;  // deflate level for zip and zips, 1..9 (libdeflate's)
  std::vector<ExrAttribute> attributes;  // kiln:* header attributes (docs/conventions.md)
  // zip and zips: about this many bytes of whole chunks are compressed at once (at least one chunk).
  std::size_t zip_batch_bytes = std::size_t(4) << 20;
};

class ExrWriter {
 public:
  // Throws Failure(ErrorCode::output).
  ExrWriter(const std::filesystem::path& destination, const ExrLayout& layout);
  ~ExrWriter();  // without finish(): the output is discarded

  // Writes rows [y0, y0 + rows). The texels are interleaved: channel c of texel (i, y) is at
  // data + (y - y0) * row_stride + i * texel_stride + c * channel_bytes, where channel_bytes is 2
  // (half) or 4 (float). Rows must arrive in increasing order.
  void write_rows(int y0, int rows, const void* data, std::size_t texel_stride, std::size_t row_stride);
  // The same from float texels (channel c at + c * 4): for a float file, no copy here (OpenEXR copies in
  // its threads); a half file's rows are converted here first (OpenEXR's output does not convert),
  // rounding to nearest even, exact for values that are halves already.
  void write_float_rows(int y0, int rows, const float* data, std::size_t texel_stride, std::size_t row_stride);

  // Closes the file and makes it visible; returns its size in bytes.
  std::uint64_t finish();
  // As finish(), calling `before_placing` with a path that reads the complete file before it is placed
  // (a throw from it discards the file).
  std::uint64_t finish(const std::function<void(const std::filesystem::path&)>& before_placing);

 private:
  struct State;
  bool stores_half() const;
  void write_slices(int y0, int rows, const void* data, bool half, std::size_t texel_stride, std::size_t row_stride);
  void start_core(const std::filesystem::path& destination, const std::string& record);
  void write_core_rows(int y0, int rows, const char* data, std::size_t channel_bytes, std::size_t texel_stride,
                       std::size_t row_stride);
  void flush_zip_batch();
  void write_chunk(int y, const void* data, std::size_t size);
  std::unique_ptr<State> state_;
};

// Sets OpenEXR's global thread count to the machine's (compression is single-threaded otherwise).
void configure_exr_threads();

std::string_view exr_compression_name(Compression c);

}  // namespace kiln
