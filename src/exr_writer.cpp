// exr_writer: banded OpenEXR output into an atomic OutputFile. Uncompressed, zip and zips files go
// through OpenEXR's core library, fed each chunk as the file stores it: its scanlines packed here
// (OpenEXR's generic frame-buffer copy took most of the time of an uncompressed write), and for zip and
// zips compressed here with libdeflate on every core (zlib, which OpenEXR 3.1 uses, took 0.65 CPU-s of
// a 4096² half normal map's bake): docs/benchmarks.md, "Uncompressed writes, fewer drivers, blocks of
// voxels" and "Compact atlas texels, the check off the critical path, zip chunks by libdeflate". The
// other compressions go through OpenEXR's OutputFile (its thread pool compresses).
#include "exr_writer.h"
#include "bake_record.h"

#include <ImfChannelList.h>
#include <ImfDoubleAttribute.h>
#include <ImfFloatAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfIO.h>
#include <ImfIntAttribute.h>
#include <ImfMatrixAttribute.h>
#include <ImfOutputFile.h>
#include <ImfStringAttribute.h>
#include <ImfThreading.h>
#include <ImfVecAttribute.h>
#include <libdeflate.h>
#include <openexr.h>

#include <algorithm>
#include <cstring>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "failure.h"
#include "half_bits.h"
#include "exr_zip.h"
#include "output_file.h"

namespace kiln {
namespace {

// Value i of a numeric attribute (ExrAttribute::values); too few values is kiln's bug.
double attribute_value(const ExrAttribute& a, std::size_t i) {
  if (i >= a.values.size()) fail(ErrorCode::internal, "", "the attribute " + a.name + " has too few values");
  return a.values[i];
}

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

// Where OpenEXR's core library writes an uncompressed file, and what it reports: its user data. No
// exception may cross the C library, so failures are kept for the caller. The library writes a line's
// y and size and its values apart, at increasing offsets: writes that continue the previous one are
// gathered into blocks (a 256^3 volume has 65536 lines of 1 KiB).
struct CoreSink {
  static constexpr std::size_t kBlock = std::size_t(1) << 20;
  OutputFile* file = nullptr;
  std::vector<char> pending;  // bytes for [pending_at, pending_at + size)
  std::uint64_t pending_at = 0;
  std::optional<Error> failure;  // the file's (disk full, ...)
  std::string message;           // the library's last error message

  void flush() {
    if (!pending.empty()) file->write_at(pending_at, pending.data(), pending.size());
    pending_at += pending.size();
    pending.clear();
  }
  void write(std::uint64_t offset, const char* data, std::size_t size) {
    if (offset != pending_at + pending.size() || pending.size() + size > kBlock) {
      flush();
      pending_at = offset;
    }
    if (size >= kBlock) {
      file->write_at(offset, data, size);
      pending_at = offset + size;
      return;
    }
    if (pending.capacity() < kBlock) pending.reserve(kBlock);
    pending.insert(pending.end(), data, data + size);
  }
};

int64_t core_write(exr_const_context_t, void* user, const void* buffer, uint64_t size, uint64_t offset,
                   exr_stream_error_func_ptr_t) {
  auto& sink = *static_cast<CoreSink*>(user);
  try {
    sink.write(offset, static_cast<const char*>(buffer), static_cast<std::size_t>(size));
    return static_cast<int64_t>(size);
  } catch (const Failure& f) {
    if (!sink.failure) sink.failure = f.error();
    return -1;
  }
}

void core_error(exr_const_context_t context, exr_result_t, const char* message) {
  void* user = nullptr;
  if (exr_get_user_data(context, &user) == EXR_ERR_SUCCESS && user)
    static_cast<CoreSink*>(user)->message = message ? message : "";
}

}  // namespace

std::string_view exr_compression_name(Compression c) { return to_string(c); }

void configure_exr_threads() {
  static std::once_flag once;
  std::call_once(once, [] {
    unsigned n = std::thread::hardware_concurrency();
    Imf::setGlobalThreadCount(static_cast<int>(n == 0 ? 2 : n));
  });
}

namespace {

// One scanline as the file stores it: the file's channels in turn (`channels`, the layout's index of
// each), each its `width` values of `channel_bytes`, from a row of interleaved texels.
void pack_line(const char* row, const std::vector<std::size_t>& channels, std::size_t channel_bytes,
               std::size_t texel_stride, std::size_t width, char* out) {
  for (std::size_t c : channels) {
    const char* in = row + c * channel_bytes;
    if (channel_bytes == 4) {
      for (std::size_t x = 0; x < width; ++x) std::memcpy(out + 4 * x, in + x * texel_stride, 4);
    } else {
      for (std::size_t x = 0; x < width; ++x) std::memcpy(out + 2 * x, in + x * texel_stride, 2);
    }
    out += channel_bytes * width;
  }
}

// One thread's share of a batch of zip chunks: its compressor and scratch.
struct ZipWorker {
  libdeflate_compressor* compressor = nullptr;
  std::vector<unsigned char> predicted;
  ZipWorker() = default;
  ZipWorker(const ZipWorker&) = delete;
  ZipWorker& operator=(const ZipWorker&) = delete;
  ~ZipWorker() {
    if (compressor) libdeflate_free_compressor(compressor);
  }
};

// A zip chunk: where its bytes are in the batch, and what the file stores for it.
struct ZipChunk {
  std::size_t offset = 0, size = 0;
  std::vector<unsigned char> buffer;  // room for the zlib stream (kept across batches: grown, never cleared)
  std::size_t stored = 0;             // the stream's bytes in `buffer`, or 0: store the raw bytes
};

}  // namespace

struct ExrWriter::State {
  ExrLayout layout;
  OutputFile file;
  OutputFileStream stream;
  std::unique_ptr<Imf::OutputFile> exr;  // compressed files
  // Uncompressed files: the core library's context and what it reports, the layout's channel of each
  // of the file's channels (the file lists them sorted by name), one scanline as the file stores it
  // (each channel's values in turn).
  exr_context_t core = nullptr;
  CoreSink sink;
  std::vector<std::size_t> file_channels;
  std::vector<char> line;
  int next_row = 0;
  // Zip and zips: scanlines gathered into a batch of whole chunks (16 lines a zip chunk, 1 a zips
  // one), compressed on every core (each chunk alone: the bytes do not depend on the thread count) and
  // written in order.
  bool zip = false;
  int chunk_lines = 1;
  std::vector<unsigned char> batch;  // batch_capacity lines as the file stores them
  int batch_y0 = 0, batch_lines = 0, batch_capacity = 0;
  // A batch line not packed yet: its row in the caller's texels (valid during that write call only,
  // which packs what it leaves behind), packed by the worker that compresses its chunk.
  std::vector<const char*> line_source;
  std::size_t source_channel_bytes = 0, source_texel_stride = 0;
  std::vector<ZipChunk> chunks;
  std::vector<std::unique_ptr<ZipWorker>> workers;

  State(const std::filesystem::path& destination, const ExrLayout& l)
      : layout(l), file(destination), stream(file) {
    sink.file = &file;
  }
  ~State() {
    if (core) exr_finish(&core);  // an unfinished file: its temporary is discarded with `file`
  }
  State(const State&) = delete;
  State& operator=(const State&) = delete;
};

namespace {

// "what failed: the library's message" for a core-library call's result.
std::string core_text(const CoreSink& sink, exr_result_t result, const char* what) {
  return std::string(what) + ": " + (sink.message.empty() ? exr_get_default_error_message(result) : sink.message);
}

}  // namespace

// An uncompressed file through the core library: the same header as the OutputFile path's (the
// required attributes, increasing y, the channels, the bake record, the layout's attributes).
void ExrWriter::start_core(const std::filesystem::path& destination, const std::string& record) {
  State& s = *state_;
  s.zip = s.layout.compression == Compression::zip || s.layout.compression == Compression::zips;
  s.chunk_lines = s.layout.compression == Compression::zip ? 16 : 1;
  const exr_compression_t compression = s.layout.compression == Compression::zip    ? EXR_COMPRESSION_ZIP
                                        : s.layout.compression == Compression::zips ? EXR_COMPRESSION_ZIPS
                                                                                     : EXR_COMPRESSION_NONE;
  const ExrLayout& layout = s.layout;
  exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
  init.user_data = &s.sink;
  init.write_fn = core_write;
  init.error_handler_fn = core_error;
  const std::string name = destination.string();
  auto check = [&](exr_result_t r, const char* what) {
    if (r == EXR_ERR_SUCCESS) return;
    if (s.sink.failure) throw Failure(*s.sink.failure);
    fail(ErrorCode::output, name, core_text(s.sink, r, what));
  };
  check(exr_start_write(&s.core, name.c_str(), EXR_WRITE_FILE_DIRECTLY, &init), "cannot start the EXR file");
  int part = 0;
  check(exr_add_part(s.core, "", EXR_STORAGE_SCANLINE, &part), "cannot start the EXR file");
  check(exr_initialize_required_attr_simple(s.core, part, layout.width, layout.height, compression),
        "cannot start the EXR file");
  const exr_pixel_type_t type = layout.format == PixelFormat::half ? EXR_PIXEL_HALF : EXR_PIXEL_FLOAT;
  s.file_channels.resize(layout.channels.size());
  for (std::size_t c = 0; c < s.file_channels.size(); ++c) s.file_channels[c] = c;
  std::sort(s.file_channels.begin(), s.file_channels.end(),
            [&](std::size_t a, std::size_t b) { return layout.channels[a] < layout.channels[b]; });
  for (std::size_t c : s.file_channels)
    if (exr_add_channel(s.core, part, layout.channels[c].c_str(), type, EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1) !=
        EXR_ERR_SUCCESS)
      fail(ErrorCode::output, name, "cannot add the EXR channel " + layout.channels[c]);
  if (!record.empty())
    check(exr_attr_set_string(s.core, part, kRecordAttribute, record.c_str()), "cannot add the bake record");
  for (const ExrAttribute& a : layout.attributes) {
    exr_result_t r = EXR_ERR_SUCCESS;
    switch (a.kind) {
      case ExrAttribute::Kind::string: r = exr_attr_set_string(s.core, part, a.name.c_str(), a.text.c_str()); break;
      case ExrAttribute::Kind::float32: r = exr_attr_set_float(s.core, part, a.name.c_str(), a.number); break;
      case ExrAttribute::Kind::int32: r = exr_attr_set_int(s.core, part, a.name.c_str(), a.integer); break;
      case ExrAttribute::Kind::float64: r = exr_attr_set_double(s.core, part, a.name.c_str(), attribute_value(a, 0)); break;
      case ExrAttribute::Kind::v3i: {
        const exr_attr_v3i_t v{{{int(attribute_value(a, 0)), int(attribute_value(a, 1)), int(attribute_value(a, 2))}}};
        r = exr_attr_set_v3i(s.core, part, a.name.c_str(), &v);
        break;
      }
      case ExrAttribute::Kind::v3d: {
        const exr_attr_v3d_t v{{{attribute_value(a, 0), attribute_value(a, 1), attribute_value(a, 2)}}};
        r = exr_attr_set_v3d(s.core, part, a.name.c_str(), &v);
        break;
      }
      case ExrAttribute::Kind::m44d: {
        exr_attr_m44d_t m{};
        for (int i = 0; i < 16; ++i) m.m[i] = attribute_value(a, i);
        r = exr_attr_set_m44d(s.core, part, a.name.c_str(), &m);
        break;
      }
    }
    check(r, ("cannot add the attribute " + a.name).c_str());
  }
  check(exr_write_header(s.core), "cannot write the EXR header");
  s.line.resize(std::size_t(layout.width) * layout.channels.size() * (type == EXR_PIXEL_HALF ? 2 : 4));
  if (!s.zip) return;
  // Batches of about zip_batch_bytes of whole chunks, no more than the image.
  const std::size_t chunk_bytes = s.line.size() * std::size_t(s.chunk_lines);
  const std::size_t image_chunks = std::size_t((layout.height + s.chunk_lines - 1) / s.chunk_lines);
  s.batch_capacity =
      s.chunk_lines * int(std::clamp<std::size_t>(layout.zip_batch_bytes / chunk_bytes, 1, image_chunks));
  s.batch.resize(std::size_t(s.batch_capacity) * s.line.size());
  s.line_source.assign(std::size_t(s.batch_capacity), nullptr);
  for (std::size_t t = 0; t < zip_threads(); ++t) {
    auto worker = std::make_unique<ZipWorker>();
    worker->compressor = libdeflate_alloc_compressor(std::clamp(layout.zip_level, 1, 9));
    if (!worker->compressor) fail(ErrorCode::output, name, "cannot allocate a zip compressor");
    s.workers.push_back(std::move(worker));
  }
}

// The batch's chunks compressed (on every worker) and written in order.
void ExrWriter::flush_zip_batch() {
  State& s = *state_;
  if (s.batch_lines == 0) return;
  const std::size_t line = s.line.size();
  const std::size_t count = std::size_t((s.batch_lines + s.chunk_lines - 1) / s.chunk_lines);
  s.chunks.resize(count);
  std::size_t largest = 0;
  for (std::size_t i = 0; i < count; ++i) {  // every allocation here: the workers only compute
    ZipChunk& c = s.chunks[i];
    c.offset = i * std::size_t(s.chunk_lines) * line;
    c.size = std::size_t(std::min(s.chunk_lines, s.batch_lines - int(i) * s.chunk_lines)) * line;
    const std::size_t bound = libdeflate_zlib_compress_bound(s.workers.front()->compressor, c.size);
    if (c.buffer.size() < bound) c.buffer.resize(bound);
    largest = std::max(largest, c.size);
  }
  const std::size_t threads = std::min(s.workers.size(), count);
  for (std::size_t t = 0; t < threads; ++t) s.workers[t]->predicted.resize(largest);
  auto compress = [&s, count, threads, line](std::size_t t) {
    ZipWorker& w = *s.workers[t];
    const std::size_t width = std::size_t(s.layout.width);
    for (std::size_t i = t; i < count; i += threads) {
      ZipChunk& c = s.chunks[i];
      for (std::size_t l = c.offset / line; l < (c.offset + c.size) / line; ++l)
        if (s.line_source[l])
          pack_line(s.line_source[l], s.file_channels, s.source_channel_bytes, s.source_texel_stride, width,
                    reinterpret_cast<char*>(s.batch.data()) + l * line);
      zip_predict(s.batch.data() + c.offset, c.size, w.predicted.data());
      const std::size_t n =
          libdeflate_zlib_compress(w.compressor, w.predicted.data(), c.size, c.buffer.data(), c.buffer.size());
      c.stored = n > 0 && n < c.size ? n : 0;
    }
  };
  run_on_threads(threads, compress);
  for (std::size_t i = 0; i < count; ++i) {
    const ZipChunk& c = s.chunks[i];
    const bool raw = c.stored == 0;
    write_chunk(s.batch_y0 + int(i) * s.chunk_lines, raw ? s.batch.data() + c.offset : c.buffer.data(),
                raw ? c.size : c.stored);
  }
  std::fill(s.line_source.begin(), s.line_source.end(), nullptr);
  s.batch_y0 += s.batch_lines;
  s.batch_lines = 0;
}

void ExrWriter::write_chunk(int y, const void* data, std::size_t size) {
  State& s = *state_;
  const exr_result_t result = exr_write_scanline_chunk(s.core, 0, y, data, size);
  if (result != EXR_ERR_SUCCESS) {
    if (s.sink.failure) throw Failure(*s.sink.failure);
    fail(ErrorCode::output, s.file.destination().string(), core_text(s.sink, result, "writing the EXR failed"));
  }
}

ExrWriter::ExrWriter(const std::filesystem::path& destination, const ExrLayout& layout) {
  configure_exr_threads();
  state_ = std::make_unique<State>(destination, layout);
  const std::string record = bake_record_for(destination);
  if (layout.compression == Compression::none || layout.compression == Compression::zip ||
      layout.compression == Compression::zips) {
    start_core(destination, record);
    return;
  }
  Imf::Header header(layout.width, layout.height);
  header.compression() = to_imf(layout.compression);
  header.zipCompressionLevel() = std::clamp(layout.zip_level, 1, 9);
  header.lineOrder() = Imf::INCREASING_Y;
  const Imf::PixelType type = layout.format == PixelFormat::half ? Imf::HALF : Imf::FLOAT;
  for (const std::string& c : layout.channels) header.channels().insert(c, Imf::Channel(type));
  if (!record.empty()) header.insert(kRecordAttribute, Imf::StringAttribute(record));
  for (const ExrAttribute& a : layout.attributes) {
    switch (a.kind) {
      case ExrAttribute::Kind::string: header.insert(a.name, Imf::StringAttribute(a.text)); break;
      case ExrAttribute::Kind::float32: header.insert(a.name, Imf::FloatAttribute(a.number)); break;
      case ExrAttribute::Kind::int32: header.insert(a.name, Imf::IntAttribute(a.integer)); break;
      case ExrAttribute::Kind::float64: header.insert(a.name, Imf::DoubleAttribute(attribute_value(a, 0))); break;
      case ExrAttribute::Kind::v3i:
        header.insert(a.name, Imf::V3iAttribute(Imath::V3i(int(attribute_value(a, 0)), int(attribute_value(a, 1)),
                                                           int(attribute_value(a, 2)))));
        break;
      case ExrAttribute::Kind::v3d:
        header.insert(a.name, Imf::V3dAttribute(Imath::V3d(attribute_value(a, 0), attribute_value(a, 1), attribute_value(a, 2))));
        break;
      case ExrAttribute::Kind::m44d: {
        Imath::M44d m;
        for (int i = 0; i < 16; ++i) m[i / 4][i % 4] = attribute_value(a, i);
        header.insert(a.name, Imf::M44dAttribute(m));
        break;
      }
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
  if (s.core) {
    write_core_rows(y0, rows, static_cast<const char*>(data), channel_bytes, texel_stride, row_stride);
    s.next_row += rows;
    return;
  }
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

// Each row packed as an uncompressed scanline stores it (the file's channels in turn, each its `width`
// values) and handed to the core library as its chunk (one scanline a chunk without compression).
void ExrWriter::write_core_rows(int y0, int rows, const char* data, std::size_t channel_bytes, std::size_t texel_stride,
                                std::size_t row_stride) {
  State& s = *state_;
  const std::size_t width = std::size_t(s.layout.width);
  if (channel_bytes * width * s.file_channels.size() != s.line.size())
    fail(ErrorCode::internal, s.file.destination().string(), "EXR rows of another pixel type than the file's");
  if (!s.zip) {
    for (int r = 0; r < rows; ++r) {
      pack_line(data + std::size_t(r) * row_stride, s.file_channels, channel_bytes, texel_stride, width, s.line.data());
      write_chunk(y0 + r, s.line.data(), s.line.size());
    }
    return;
  }
  // Zip: the rows are packed by the workers, a batch at a time, while they are the caller's; a batch
  // that this call leaves unfinished (not full, the image not at its end) is packed here.
  s.source_channel_bytes = channel_bytes;
  s.source_texel_stride = texel_stride;
  for (int r = 0; r < rows; ++r) {
    s.line_source[std::size_t(s.batch_lines)] = data + std::size_t(r) * row_stride;
    if (++s.batch_lines == s.batch_capacity || y0 + r + 1 == s.layout.height) flush_zip_batch();
  }
  for (int l = 0; l < s.batch_lines; ++l) {
    const char*& source = s.line_source[std::size_t(l)];
    if (!source) continue;
    pack_line(source, s.file_channels, channel_bytes, texel_stride, width,
              reinterpret_cast<char*>(s.batch.data()) + std::size_t(l) * s.line.size());
    source = nullptr;
  }
}

std::uint64_t ExrWriter::finish() { return finish({}); }

std::uint64_t ExrWriter::finish(const std::function<void(const std::filesystem::path&)>& before_placing) {
  State& s = *state_;
  if (s.next_row != s.layout.height)
    fail(ErrorCode::internal, s.file.destination().string(), "EXR finished before all rows were written");
  if (s.core) {
    if (s.zip) flush_zip_batch();
    const exr_result_t r = exr_finish(&s.core);  // writes the line offset table
    s.core = nullptr;
    if (!s.sink.failure) s.sink.flush();
    if (s.sink.failure) throw Failure(*s.sink.failure);
    if (r != EXR_ERR_SUCCESS)
      fail(ErrorCode::output, s.file.destination().string(), core_text(s.sink, r, "finishing the EXR failed"));
    if (before_placing) before_placing(s.file.readable_path());
    s.file.commit();
    return s.file.size();
  }
  try {
    s.exr.reset();  // writes the line offset table
    if (s.stream.failure) throw Failure(*s.stream.failure);
  } catch (const Failure&) {
    throw;
  } catch (const std::exception& e) {
    fail(ErrorCode::output, s.file.destination().string(), std::string("finishing the EXR failed: ") + e.what());
  }
  if (before_placing) before_placing(s.file.readable_path());
  s.file.commit();
  return s.file.size();
}

}  // namespace kiln
