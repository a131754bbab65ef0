// png_writer: 16-bit PNG (PNG 3rd edition, libpng 1.6) into an atomic OutputFile or into memory.
#include "png_writer.h"
#include "bake_record.h"

#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <functional>
#include <optional>

#include "failure.h"
#include "output_file.h"

namespace kiln {
namespace {

// libpng compresses into IDAT chunks of this size. A fixed constant, so the bytes never depend on the
// machine; 1 MiB keeps chunk overhead and write calls negligible.
constexpr std::size_t idat_bytes = std::size_t(1) << 20;
// Output is gathered into writes of this size before it reaches the file.
constexpr std::size_t file_write_bytes = std::size_t(4) << 20;

int filter_flags(PngFilter f) {
  switch (f) {
    case PngFilter::none: return PNG_FILTER_NONE;
    case PngFilter::sub: return PNG_FILTER_SUB;
    case PngFilter::up: return PNG_FILTER_UP;
    case PngFilter::average: return PNG_FILTER_AVG;
    case PngFilter::paeth: return PNG_FILTER_PAETH;
    case PngFilter::adaptive: return PNG_ALL_FILTERS;
  }
  return PNG_FILTER_SUB;
}

int color_type(int channels) {
  switch (channels) {
    case 1: return PNG_COLOR_TYPE_GRAY;
    case 2: return PNG_COLOR_TYPE_GRAY_ALPHA;
    case 4: return PNG_COLOR_TYPE_RGB_ALPHA;
    default: return PNG_COLOR_TYPE_RGB;
  }
}

bool is_ascii(const std::string& s) {
  for (unsigned char c : s)
    if (c >= 0x80) return false;
  return true;
}

// Everything libpng would refuse, refused up front with kiln's words (PNG §11.2.2 IHDR, §11.3.4 tEXt).
void check_layout(const PngLayout& l, const std::string& name) {
  // 1'000'000 is libpng's default user limit on either dimension (PNG_USER_WIDTH_MAX).
  if (l.width < 1 || l.height < 1 || l.width > 1'000'000 || l.height > 1'000'000)
    fail(ErrorCode::internal, name,
         "PNG size " + std::to_string(l.width) + "x" + std::to_string(l.height) + " is outside 1..1000000");
  if (l.channels < 1 || l.channels > 4)
    fail(ErrorCode::internal, name,
         "a 16-bit PNG holds 1 (grey), 2 (grey, alpha), 3 (RGB) or 4 (RGBA) channels, not " + std::to_string(l.channels));
  if (l.compression_level < 0 || l.compression_level > 9)
    fail(ErrorCode::internal, name, "PNG compression level " + std::to_string(l.compression_level) + " is outside 0..9");
  for (const auto& [key, value] : l.attributes) {
    bool ok = !key.empty() && key.size() <= 79 && key.front() != ' ' && key.back() != ' ' &&
              key.find("  ") == std::string::npos;
    for (unsigned char c : key) ok = ok && c >= 0x20 && c < 0x7f;
    if (!ok) fail(ErrorCode::internal, name, "\"" + key + "\" cannot be a PNG text keyword (1-79 printable ASCII)");
    if (value.find('\0') != std::string::npos)
      fail(ErrorCode::internal, name, "PNG text \"" + key + "\" holds a NUL character");
  }
}

// One libpng write stream. libpng reports errors by longjmp (it is C and cannot unwind C++ frames), so
// every call into it goes through guarded(), the one place that calls setjmp; the callbacks record
// what failed, with no C++ object alive, before libpng jumps.
struct PngStream {
  std::string name;  // for messages
  PngLayout layout;
  std::function<void(const unsigned char*, std::size_t)> sink;  // may throw Failure
  png_structp png = nullptr;
  png_infop info = nullptr;
  std::optional<Error> sink_failure;
  char message[256] = {};
  std::vector<unsigned char> row;  // one row, big-endian as PNG stores 16-bit samples (§7.1)
  int next_row = 0;

  PngStream() = default;
  PngStream(const PngStream&) = delete;
  PngStream& operator=(const PngStream&) = delete;
  ~PngStream() {
    if (png) png_destroy_write_struct(&png, info ? &info : nullptr);
  }
};

bool deliver(PngStream& s, const unsigned char* data, std::size_t size) noexcept {
  try {
    s.sink(data, size);
    return true;
  } catch (const Failure& f) {
    s.sink_failure = f.error();
  } catch (const std::exception& e) {
    s.sink_failure = Error{ErrorCode::output, s.name, std::string("writing the PNG failed: ") + e.what()};
  }
  return false;
}

void on_png_error(png_structp png, png_const_charp message) {
  auto* s = static_cast<PngStream*>(png_get_error_ptr(png));
  std::snprintf(s->message, sizeof s->message, "%s", message);
  png_longjmp(png, 1);
}
void on_png_warning(png_structp, png_const_charp) {}
void on_png_write(png_structp png, png_bytep data, png_size_t size) {
  auto* s = static_cast<PngStream*>(png_get_io_ptr(png));
  if (!deliver(*s, data, size)) png_error(png, "the output could not be written");
}
void on_png_flush(png_structp) {}

template <class F>
bool guarded(PngStream& s, F&& call) {
  if (setjmp(png_jmpbuf(s.png))) return false;
  call();
  return true;
}

void check(PngStream& s, bool ok, const char* what) {
  if (ok) return;
  if (s.sink_failure) throw Failure(*s.sink_failure);
  fail(ErrorCode::output, s.name, std::string(what) + " (libpng: " + s.message + ")");
}

// Writes the signature, IHDR and the text chunks.
void start(PngStream& s) {
  const PngLayout& l = s.layout;
  s.row.resize(std::size_t(l.width) * std::size_t(l.channels) * 2);
  s.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &s, on_png_error, on_png_warning);
  if (!s.png) fail(ErrorCode::output, s.name, "libpng could not start (out of memory?)");
  std::vector<png_text> texts(l.attributes.size());
  for (std::size_t k = 0; k < texts.size(); ++k) {
    const auto& [key, value] = l.attributes[k];
    png_text& t = texts[k];
    std::memset(&t, 0, sizeof t);
    t.compression = is_ascii(value) ? PNG_TEXT_COMPRESSION_NONE : PNG_ITXT_COMPRESSION_NONE;
    t.key = const_cast<png_charp>(key.c_str());
    t.text = const_cast<png_charp>(value.c_str());
    t.text_length = value.size();
    t.lang = const_cast<png_charp>("");
    t.lang_key = const_cast<png_charp>("");
  }
  check(s, guarded(s, [&] {
          s.info = png_create_info_struct(s.png);
          if (!s.info) png_error(s.png, "out of memory");
          png_set_write_fn(s.png, &s, on_png_write, on_png_flush);
          png_set_IHDR(s.png, s.info, png_uint_32(l.width), png_uint_32(l.height), 16,
                       color_type(l.channels), PNG_INTERLACE_NONE,
                       PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
          png_set_compression_level(s.png, l.compression_level);
          png_set_filter(s.png, PNG_FILTER_TYPE_BASE, filter_flags(l.filter));
          png_set_compression_buffer_size(s.png, idat_bytes);
          if (!texts.empty()) png_set_text(s.png, s.info, texts.data(), int(texts.size()));
          png_write_info(s.png, s.info);
        }),
        "cannot start the PNG file");
}

void write_stream_rows(PngStream& s, int y0, int rows, const std::uint16_t* data, std::size_t texel_stride,
                std::size_t row_stride) {
  const PngLayout& l = s.layout;
  if (y0 != s.next_row || rows <= 0 || y0 + rows > l.height)
    fail(ErrorCode::internal, s.name, "PNG rows written out of order");
  if (texel_stride < std::size_t(l.channels) * 2)
    fail(ErrorCode::internal, s.name, "PNG texel stride smaller than a texel");
  const auto* base = reinterpret_cast<const unsigned char*>(data);
  const std::size_t channels = std::size_t(l.channels);
  for (int r = 0; r < rows; ++r) {
    const unsigned char* src = base + std::size_t(r) * row_stride;
    unsigned char* dst = s.row.data();
    for (int i = 0; i < l.width; ++i, src += texel_stride)
      for (std::size_t c = 0; c < channels; ++c) {
        std::uint16_t v;
        std::memcpy(&v, src + 2 * c, 2);  // strides need not keep std::uint16_t alignment
        *dst++ = static_cast<unsigned char>(v >> 8);
        *dst++ = static_cast<unsigned char>(v & 0xff);
      }
    check(s, guarded(s, [&] { png_write_row(s.png, s.row.data()); }), "writing the PNG failed");
  }
  s.next_row += rows;
}

void end(PngStream& s) {
  if (s.next_row != s.layout.height)
    fail(ErrorCode::internal, s.name, "PNG finished before all rows were written");
  check(s, guarded(s, [&] { png_write_end(s.png, nullptr); }), "finishing the PNG failed");
}

}  // namespace

std::string_view to_string(PngFilter f) {
  switch (f) {
    case PngFilter::none: return "none";
    case PngFilter::sub: return "sub";
    case PngFilter::up: return "up";
    case PngFilter::average: return "average";
    case PngFilter::paeth: return "paeth";
    case PngFilter::adaptive: return "adaptive";
  }
  return "sub";
}

struct PngWriter::State {
  OutputFile file;
  PngStream stream;
  std::vector<unsigned char> pending;  // bytes not yet written to the file
  std::uint64_t position = 0;

  State(const std::filesystem::path& destination, const PngLayout& layout) : file(destination) {
    stream.name = destination.string();
    stream.layout = layout;
    stream.sink = [this](const unsigned char* data, std::size_t size) {
      pending.insert(pending.end(), data, data + size);
      if (pending.size() >= file_write_bytes) flush();
    };
    pending.reserve(file_write_bytes + idat_bytes + 64);
  }
  void flush() {
    file.write_at(position, pending.data(), pending.size());
    position += pending.size();
    pending.clear();
  }
};

PngWriter::PngWriter(const std::filesystem::path& destination, const PngLayout& layout) {
  check_layout(layout, destination.string());
  PngLayout recorded = layout;
  if (std::string record = bake_record_for(destination); !record.empty())
    recorded.attributes.emplace_back(kRecordAttribute, std::move(record));
  state_ = std::make_unique<State>(destination, recorded);
  start(state_->stream);
}

PngWriter::~PngWriter() = default;

void PngWriter::write_rows(int y0, int rows, const std::uint16_t* data, std::size_t texel_stride,
                           std::size_t row_stride) {
  write_stream_rows(state_->stream, y0, rows, data, texel_stride, row_stride);
}

std::uint64_t PngWriter::finish() {
  State& s = *state_;
  end(s.stream);
  s.flush();
  s.file.commit();
  return s.file.size();
}

std::vector<std::uint8_t> encode_png16(const PngLayout& layout, const std::uint16_t* data, std::size_t texel_stride,
                                       std::size_t row_stride) {
  check_layout(layout, "");
  std::vector<std::uint8_t> bytes;
  PngStream s;
  s.layout = layout;
  s.sink = [&bytes](const unsigned char* p, std::size_t size) { bytes.insert(bytes.end(), p, p + size); };
  start(s);
  write_stream_rows(s, 0, layout.height, data, texel_stride, row_stride);
  end(s);
  return bytes;
}

}  // namespace kiln
