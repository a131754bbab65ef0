// exr_writer: banded OpenEXR output with multi-threaded compression into an atomic OutputFile.
#include "exr_writer.h"
#include "bake_record.h"

#include <ImfChannelList.h>
#include <ImfFloatAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfIO.h>
#include <ImfIntAttribute.h>
#include <ImfOutputFile.h>
#include <ImfStringAttribute.h>
#include <ImfThreading.h>

#include <algorithm>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "failure.h"
#include "half_bits.h"
#include "output_file.h"

namespace kiln {
namespace {

Imf::Compression to_imf(Compression c) {
  switch (c) {
    case Compression::none: return Imf::NO_COMPRESSION;
    case Compression::rle: return Imf::RLE_COMPRESSION;
    case Compression::zips: return Imf::ZIPS_COMPRESSION;
    case Compression::zip: return Imf::ZIP_COMPRESSION;
    case Compression::piz: return Imf::PIZ_COMPRESSION;
    case Compression::pxr24: return Imf::PXR24_COMPRESSION;
    case Compression::b44: return Imf::B44_COMPRESSION;
    case Compression::b44a: return Imf::B44A_COMPRESSION;
    case Compression::dwaa: return Imf::DWAA_COMPRESSION;
    case Compression::dwab: return Imf::DWAB_COMPRESSION;
  }
  return Imf::ZIP_COMPRESSION;
}

// OpenEXR's output stream over an OutputFile: positioned writes, so OpenEXR may seek back to patch
// its line offset table.
class OutputFileStream : public Imf::OStream {
 public:
  explicit OutputFileStream(OutputFile& file) : Imf::OStream(file.destination().c_str()), file_(file) {}
  void write(const char c[], int n) override {
    try {
      file_.write_at(position_, c, static_cast<std::size_t>(n));
    } catch (const Failure& f) {
      // Imf::OutputFile's destructor swallows exceptions; remember the first for finish().
      if (!failure) failure = f.error();
      throw;
    }
    position_ += static_cast<std::uint64_t>(n);
  }
  std::uint64_t tellp() override { return position_; }
  void seekp(std::uint64_t pos) override { position_ = pos; }

  std::optional<Error> failure;

 private:
  OutputFile& file_;
  std::uint64_t position_ = 0;
};

}  // namespace

std::string_view exr_compression_name(Compression c) { return to_string(c); }

void configure_exr_threads() {
  static std::once_flag once;
  std::call_once(once, [] {
    unsigned n = std::thread::hardware_concurrency();
    Imf::setGlobalThreadCount(static_cast<int>(n == 0 ? 2 : n));
  });
}

struct ExrWriter::State {
  ExrLayout layout;
  OutputFile file;
  OutputFileStream stream;
  std::unique_ptr<Imf::OutputFile> exr;
  int next_row = 0;

  State(const std::filesystem::path& destination, const ExrLayout& l)
      : layout(l), file(destination), stream(file) {}
};

ExrWriter::ExrWriter(const std::filesystem::path& destination, const ExrLayout& layout) {
  configure_exr_threads();
  state_ = std::make_unique<State>(destination, layout);
  Imf::Header header(layout.width, layout.height);
  header.compression() = to_imf(layout.compression);
  header.zipCompressionLevel() = std::clamp(layout.zip_level, 1, 9);
  header.lineOrder() = Imf::INCREASING_Y;
  const Imf::PixelType type = layout.format == PixelFormat::half ? Imf::HALF : Imf::FLOAT;
  for (const std::string& c : layout.channels) header.channels().insert(c, Imf::Channel(type));
  if (const std::string record = bake_record_for(destination); !record.empty())
    header.insert(kRecordAttribute, Imf::StringAttribute(record));
  for (const ExrAttribute& a : layout.attributes) {
    switch (a.kind) {
      case ExrAttribute::Kind::string: header.insert(a.name, Imf::StringAttribute(a.text)); break;
      case ExrAttribute::Kind::float32: header.insert(a.name, Imf::FloatAttribute(a.number)); break;
      case ExrAttribute::Kind::int32: header.insert(a.name, Imf::IntAttribute(a.integer)); break;
    }
  }
  try {
    state_->exr = std::make_unique<Imf::OutputFile>(state_->stream, header, Imf::globalThreadCount());
  } catch (const Failure&) {
    throw;
  } catch (const std::exception& e) {
    fail(ErrorCode::output, destination.string(), std::string("cannot start the EXR file: ") + e.what());
  }
}

ExrWriter::~ExrWriter() = default;

void ExrWriter::write_rows(int y0, int rows, const void* data, std::size_t texel_stride, std::size_t row_stride) {
  write_slices(y0, rows, data, stores_half(), texel_stride, row_stride);
}

void ExrWriter::write_float_rows(int y0, int rows, const float* data, std::size_t texel_stride, std::size_t row_stride) {
  if (!stores_half()) {
    write_slices(y0, rows, data, false, texel_stride, row_stride);
    return;
  }
  const std::size_t channels = state_->layout.channels.size(), width = std::size_t(state_->layout.width);
  constexpr int kRows = 64;
  std::vector<std::uint16_t> halves(std::size_t(std::min(rows, kRows)) * width * channels);
  for (int y = 0; y < rows; y += kRows) {
    const int n = std::min(kRows, rows - y);
    std::uint16_t* out = halves.data();
    for (int r = 0; r < n; ++r, out += width * channels) {
      const char* row = reinterpret_cast<const char*>(data) + std::size_t(y + r) * row_stride;
      half_bits(reinterpret_cast<const float*>(row), texel_stride / sizeof(float), channels, width, out);
    }
    write_slices(y0 + y, n, halves.data(), true, channels * 2, width * channels * 2);
  }
}

bool ExrWriter::stores_half() const { return state_->layout.format == PixelFormat::half; }

void ExrWriter::write_slices(int y0, int rows, const void* data, bool half, std::size_t texel_stride,
                             std::size_t row_stride) {
  State& s = *state_;
  if (y0 != s.next_row || rows <= 0 || y0 + rows > s.layout.height)
    fail(ErrorCode::internal, s.file.destination().string(), "EXR rows written out of order");
  const std::size_t channel_bytes = half ? 2 : 4;
  // OpenEXR addresses a slice as base + x * xStride + y * yStride with absolute y: offset the base.
  const char* origin = static_cast<const char*>(data) - std::ptrdiff_t(y0) * std::ptrdiff_t(row_stride);
  Imf::FrameBuffer frame;
  for (std::size_t c = 0; c < s.layout.channels.size(); ++c)
    frame.insert(s.layout.channels[c],
                 Imf::Slice(half ? Imf::HALF : Imf::FLOAT, const_cast<char*>(origin + c * channel_bytes),
                            texel_stride, row_stride));
  try {
    s.exr->setFrameBuffer(frame);
    s.exr->writePixels(rows);
  } catch (const Failure&) {
    throw;
  } catch (const std::exception& e) {
    fail(ErrorCode::output, s.file.destination().string(), std::string("writing the EXR failed: ") + e.what());
  }
  s.next_row += rows;
}

std::uint64_t ExrWriter::finish() {
  State& s = *state_;
  if (s.next_row != s.layout.height)
    fail(ErrorCode::internal, s.file.destination().string(), "EXR finished before all rows were written");
  try {
    s.exr.reset();  // writes the line offset table
    if (s.stream.failure) throw Failure(*s.stream.failure);
  } catch (const Failure&) {
    throw;
  } catch (const std::exception& e) {
    fail(ErrorCode::output, s.file.destination().string(), std::string("finishing the EXR failed: ") + e.what());
  }
  s.file.commit();
  return s.file.size();
}

}  // namespace kiln
