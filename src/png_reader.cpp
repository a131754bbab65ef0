// png_reader: PNG images as data through libpng 1.6: 1-16 bits, grey, grey + alpha, RGB, RGBA and palette,
// expanded as OpenImageIO 2.4's PNG reader expands them (palette to RGB, low bit depths to 8 bits, a tRNS
// chunk to an alpha channel), so that the values and channels are what OpenImageIO gave kiln. No gamma or
// colour chunk is applied (the texels are data). libpng's messages become kiln errors; nothing is printed.
#include <png.h>
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <vector>

#include "failure.h"
#include "height_map.h"  // kMaxSideLimit
#include "image_read.h"

namespace kiln {
namespace {

namespace fs = std::filesystem;

// One libpng read stream. libpng reports errors by longjmp (C cannot unwind C++ frames), so every call
// into it goes through guarded(), the one place that calls setjmp, with no C++ object created inside.
struct PngReadStream {
  std::FILE* file = nullptr;
  png_structp png = nullptr;
  png_infop info = nullptr;
  char error[256] = {};
  char warnings[512] = {};  // the first warnings, "; "-separated: libpng explains a bad IHDR with them

  PngReadStream() = default;
  PngReadStream(const PngReadStream&) = delete;
  PngReadStream& operator=(const PngReadStream&) = delete;
  ~PngReadStream() {
    if (png) png_destroy_read_struct(&png, info ? &info : nullptr, nullptr);
    if (file) std::fclose(file);
  }

  // The reason for the last failure: the warnings that preceded it, then the error.
  std::string reason() const {
    std::string r = warnings;
    if (*error) r += (r.empty() ? "" : "; ") + std::string(error);
    return r.empty() ? "unknown reason" : r;
  }
};

void on_png_error(png_structp png, png_const_charp message) {
  auto* s = static_cast<PngReadStream*>(png_get_error_ptr(png));
  std::snprintf(s->error, sizeof s->error, "%s", message);
  png_longjmp(png, 1);
}

void on_png_warning(png_structp png, png_const_charp message) {
  auto* s = static_cast<PngReadStream*>(png_get_error_ptr(png));
  const std::size_t used = std::strlen(s->warnings);
  if (used + 8 < sizeof s->warnings)
    std::snprintf(s->warnings + used, sizeof s->warnings - used, "%s%s", used ? "; " : "", message);
}

void on_png_read(png_structp png, png_bytep data, png_size_t size) {
  auto* s = static_cast<PngReadStream*>(png_get_io_ptr(png));
  if (std::fread(data, 1, size, s->file) != size)
    png_error(png, std::ferror(s->file) ? "read error" : "unexpected end of file");
}

// Opens `name` for `s` and starts libpng on it; fails (ErrorCode::input) naming the file.
void open_stream(PngReadStream& s, const std::string& name) {
  s.file = std::fopen(name.c_str(), "rb");
  if (!s.file) fail(ErrorCode::input, name, "cannot be opened (" + std::string(std::strerror(errno)) + ")");
  s.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &s, on_png_error, on_png_warning);
  if (!s.png) fail(ErrorCode::input, name, "cannot be read: libpng could not start (out of memory?)");
  // libpng keeps up to 1000 text and unknown chunks of up to 8 MB each (decompressed zTXt and iTXt
  // among them: a 312 KB file held 640 MB, and kiln copies the texts as attributes): 64 chunks of
  // 1 MB at most here, far more than kiln's own headers (a few KB). A larger or further chunk is
  // skipped with a warning (libpng's benign errors on read).
  png_set_chunk_cache_max(s.png, 64);
  png_set_chunk_malloc_max(s.png, 1u << 20);
}

// Reads the signature and the chunks before the image data; inside a guarded call (libpng's longjmp).
void read_png_info(PngReadStream& s) {
  s.info = png_create_info_struct(s.png);
  if (!s.info) png_error(s.png, "out of memory");
  png_set_read_fn(s.png, &s, on_png_read);
  png_read_info(s.png, s.info);
}

template <class F>
bool guarded(PngReadStream& s, F&& call) {
  if (setjmp(png_jmpbuf(s.png))) return false;
  call();
  return true;
}

// PNG text has no numbers: kiln writes its numeric attributes (kiln:heightScale, kiln:samples, ...) as
// text, as OpenImageIO does. The last attribute, when a kiln: one that reads whole as a number, gets a
// float twin and, when the number is an integer, an int one: find() gives them as it gives an EXR's.
void add_numeric_twins(std::vector<ImageAttribute>& attributes) {
  const ImageAttribute a = attributes.back();
  if (a.kind != ImageAttribute::Kind::string || !a.name.starts_with("kiln:") || a.text.empty()) return;
  const char* first = a.text.data();
  const char* last = first + a.text.size();
  double number = 0.0;
  if (const auto [end, error] = std::from_chars(first, last, number); error != std::errc() || end != last) return;
  ImageAttribute twin = a;
  twin.kind = ImageAttribute::Kind::float32;
  twin.number = float(number);
  attributes.push_back(twin);
  int integer = 0;
  if (const auto [end, error] = std::from_chars(first, last, integer); error == std::errc() && end == last) {
    twin.kind = ImageAttribute::Kind::int32;
    twin.integer = integer;
    attributes.push_back(twin);
  }
}

class PngImageReader final : public ImageReader {
 public:
  PngImageReader(const fs::path& path, std::string_view role) : name_(path.string()), role_(role) {
    PngReadStream& s = stream_;
    open_stream(s, name_);
    png_uint_32 width = 0, height = 0;
    int depth = 0, color = 0, interlace = 0;
    png_textp text = nullptr;
    int texts = 0;
    int palette_entries = 0;
    const bool ok = guarded(s, [&] {
      read_png_info(s);
      png_get_IHDR(s.png, s.info, &width, &height, &depth, &color, &interlace, nullptr, nullptr);
      texts = png_get_text(s.png, s.info, &text, nullptr);
      // OpenImageIO 2.4's expansions (its png_pvt::read_info), so the channels match what it gave.
      if (color == PNG_COLOR_TYPE_PALETTE) {
        png_colorp palette = nullptr;
        if (png_get_PLTE(s.png, s.info, &palette, &palette_entries) != PNG_INFO_PLTE) palette_entries = 0;
        png_set_palette_to_rgb(s.png);
      }
      if (color == PNG_COLOR_TYPE_GRAY && depth < 8) png_set_expand_gray_1_2_4_to_8(s.png);
      if (png_get_valid(s.png, s.info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(s.png);
      passes_ = png_set_interlace_handling(s.png);
      png_read_update_info(s.png, s.info);
    });
    if (!ok)
      fail(ErrorCode::input, name_, "is not an image kiln can read (" + s.reason() + "); give an EXR, PNG, TIFF or similar");
    if (color == PNG_COLOR_TYPE_PALETTE) palette_entries_ = std::max(1, palette_entries);
    channels_ = png_get_channels(s.png, s.info);
    depth_ = png_get_bit_depth(s.png, s.info);
    row_bytes_ = png_get_rowbytes(s.png, s.info);
    if ((depth_ != 8 && depth_ != 16) || channels_ < 1 || channels_ > 4)
      fail(ErrorCode::input, name_, "is a PNG kiln cannot expand (" + std::to_string(channels_) + " channels of " +
                                        std::to_string(depth_) + " bits)");

    // Deflate expands its input at most 1032 times (a length-258 match coded in 2 bits): a file too small
    // to hold its pixels even so is refused here, before a caller allocates for the size it declares
    // (a 614-byte file claiming 16384^2 16-bit pixels would cost 1 GB before its rows ran out). A side
    // beyond kMaxSideLimit, which every caller refuses by its size (--max-size), is left to that message.
    // The stream inflates to the file's own rows (before libpng's expansions): a filter byte and
    // ceil(width x channels x depth / 8) bytes each.
    const int file_channels = color == PNG_COLOR_TYPE_GRAY_ALPHA ? 2
                              : color == PNG_COLOR_TYPE_RGB      ? 3
                              : color == PNG_COLOR_TYPE_RGB_ALPHA ? 4
                                                                  : 1;
    const double raw_bytes = double(height) * (1.0 + std::ceil(double(width) * file_channels * depth / 8.0));
    struct stat file_stat {};
    const bool sized = width <= png_uint_32(kMaxSideLimit) && height <= png_uint_32(kMaxSideLimit);
    if (sized && fstat(fileno(s.file), &file_stat) == 0 && double(file_stat.st_size) * 1032.0 < raw_bytes)
      fail(ErrorCode::input, name_,
           "is truncated: its " + std::to_string(file_stat.st_size) + " bytes cannot hold " + std::to_string(width) +
               "x" + std::to_string(height) + " pixels of " + std::to_string(file_channels * depth) +
               " bits (deflate expands at most 1032 times)");
    header_.format = "png";
    header_.width = int(width);
    header_.height = int(height);
    static const std::vector<std::string> names[4] = {{"Y"}, {"Y", "A"}, {"R", "G", "B"}, {"R", "G", "B", "A"}};
    header_.channels = names[channels_ - 1];
    header_.pixel_type = depth_ == 16 ? "uint16" : "uint8";
    for (int k = 0; k < texts; ++k) {
      ImageAttribute a;
      a.name = text[k].key ? text[k].key : "";
      // OpenImageIO's names for three of PNG's keywords (PNG §11.3.4.2).
      if (a.name == "Description") a.name = "ImageDescription";
      else if (a.name == "Author") a.name = "Artist";
      else if (a.name == "Title") a.name = "DocumentName";
      a.text = text[k].text ? std::string(text[k].text, text[k].text_length ? text[k].text_length : text[k].itxt_length) : "";
      header_.attributes.push_back(std::move(a));
      add_numeric_twins(header_.attributes);
    }
  }

  void read_rows(int y0, int rows, int first, int last, float* out) override {
    if (y0 < next_row_ || rows <= 0 || y0 + rows > header_.height || first < 0 || last > channels_ || first >= last)
      fail(ErrorCode::internal, name_, "PNG rows or channels out of order or range");
    PngReadStream& s = stream_;
    // Once, at the first rows: after the callers' size checks (--max-size), before any value is used.
    if (palette_entries_ > 0 && !palette_checked_) {
      check_palette_indices(palette_entries_);
      palette_checked_ = true;
    }
    if (passes_ > 1 && image_.empty()) {
      // Interlaced: the passes fill the whole image, so it is decoded at once (after the size checks).
      image_.resize(row_bytes_ * std::size_t(header_.height));
      rows_.resize(std::size_t(header_.height));
      for (std::size_t j = 0; j < rows_.size(); ++j) rows_[j] = image_.data() + j * row_bytes_;
      if (!guarded(s, [&] { png_read_image(s.png, rows_.data()); })) corrupt();
    }
    if (row_.empty()) row_.resize(row_bytes_);
    const std::size_t n = std::size_t(last - first);
    for (int j = (passes_ > 1 ? y0 : next_row_); j < y0 + rows; ++j) {
      const unsigned char* src = row_.data();
      if (passes_ > 1) {
        src = rows_[std::size_t(j)];
      } else if (!guarded(s, [&] { png_read_row(s.png, row_.data(), nullptr); })) {
        corrupt();
      }
      if (j < y0) continue;  // rows skipped to reach y0
      float* dst = out + std::size_t(j - y0) * std::size_t(header_.width) * n;
      for (int i = 0; i < header_.width; ++i)
        for (int c = first; c < last; ++c) {
          const std::size_t at = std::size_t(i) * std::size_t(channels_) + std::size_t(c);
          // docs/conventions.md "Height maps": the quotient in float, correctly rounded.
          *dst++ = depth_ == 16 ? float((unsigned(src[2 * at]) << 8) | src[2 * at + 1]) / 65535.0f
                                : float(src[at]) / 255.0f;
        }
    }
    next_row_ = y0 + rows;
  }

 private:
  // libpng expands an index past the palette's end to black, silently (and keeps no tally of them while
  // it expands): a palette image's indices are read once more, unexpanded, and the largest checked.
  void check_palette_indices(int entries) {
    PngReadStream p;
    open_stream(p, name_);
    // No C++ object changes inside a guarded call but the bytes of `row` (libpng's longjmp): the row is
    // sized between the two calls, and `largest` is read only when no longjmp happened.
    int passes = 1;
    const bool header_ok = guarded(p, [&] {
      read_png_info(p);
      png_set_packing(p.png);  // 1, 2 and 4-bit indices one to a byte
      passes = png_set_interlace_handling(p.png);
      png_read_update_info(p.png, p.info);
    });
    if (!header_ok) fail(ErrorCode::input, name_, "is truncated or corrupt (" + p.reason() + "); re-export the " + role_);
    std::vector<unsigned char> row(png_get_rowbytes(p.png, p.info));
    const png_uint_32 width = std::min<png_uint_32>(png_get_image_width(p.png, p.info), png_uint_32(row.size()));
    const png_uint_32 height = png_get_image_height(p.png, p.info);
    unsigned char* const bytes = row.data();
    int largest = 0;
    const bool ok = guarded(p, [&] {
      for (int pass = 0; pass < passes; ++pass)
        for (png_uint_32 j = 0; j < height; ++j) {
          png_read_row(p.png, bytes, nullptr);
          for (png_uint_32 i = 0; i < width; ++i) largest = std::max(largest, int(bytes[i]));
        }
    });
    if (!ok) fail(ErrorCode::input, name_, "is truncated or corrupt (" + p.reason() + "); re-export the " + role_);
    if (largest >= entries)
      fail(ErrorCode::input, name_,
           "uses palette index " + std::to_string(largest) + ", past the " + std::to_string(entries) +
               " entries of its palette; re-export the " + role_);
  }

  [[noreturn]] void corrupt() {
    fail(ErrorCode::input, name_, "is truncated or corrupt (" + stream_.reason() + "); re-export the " + role_);
  }

  std::string name_;
  std::string role_;
  PngReadStream stream_;
  int passes_ = 1;
  int palette_entries_ = 0;  // a palette image's PLTE entries (0: no palette)
  bool palette_checked_ = false;
  int channels_ = 0;
  int depth_ = 0;
  std::size_t row_bytes_ = 0;
  int next_row_ = 0;
  std::vector<unsigned char> row_;
  std::vector<unsigned char> image_;   // interlaced files only
  std::vector<png_bytep> rows_;
};

}  // namespace

std::unique_ptr<ImageReader> open_png_image(const fs::path& path, std::string_view role) {
  return std::make_unique<PngImageReader>(path, role);
}

}  // namespace kiln
