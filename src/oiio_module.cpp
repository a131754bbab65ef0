// oiio_module: kiln's OpenImageIO module (libkiln_oiio.so), every format kiln has no native reader for
// (TIFF, JPEG, HDR, ...) read as data: subimage 0, MIP level 0, never premultiplied. kiln dlopen()s it on
// first use (src/image_read.cpp) through the C interface of oiio_module_abi.h; it links no kiln code.
#include <OpenImageIO/imageio.h>

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "oiio_module_abi.h"

namespace {

// OpenImageIO's error text, one line: its lines joined with "; ", repeats dropped.
std::string one_line(const std::string& text) {
  std::vector<std::string> lines;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    while (!line.empty() && line.back() == ' ') line.pop_back();
    if (!line.empty() && std::find(lines.begin(), lines.end(), line) == lines.end()) lines.push_back(line);
    start = end + 1;
  }
  std::string joined;
  for (const std::string& l : lines) joined += (joined.empty() ? "" : "; ") + l;
  return joined.empty() ? "unknown reason" : joined;
}

void put_error(const std::string& text, char* error, std::size_t size) {
  if (error && size) std::snprintf(error, size, "%s", one_line(text).c_str());
}

// Codec libraries under OpenImageIO (libpng, libtiff) may print their own lines to stderr before
// OpenImageIO reports the same text as an error: stderr is silenced while a file is opened or decoded,
// so kiln's one-line message is all the user sees. Reads run before any other kiln thread writes.
class QuietStderr {
 public:
  QuietStderr() {
    std::fflush(stderr);
    saved_ = ::dup(STDERR_FILENO);
    int null = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
    if (saved_ >= 0 && null >= 0) ::dup2(null, STDERR_FILENO);
    if (null >= 0) ::close(null);
  }
  ~QuietStderr() {
    if (saved_ < 0) return;
    std::fflush(stderr);
    ::dup2(saved_, STDERR_FILENO);
    ::close(saved_);
  }
  QuietStderr(const QuietStderr&) = delete;
  QuietStderr& operator=(const QuietStderr&) = delete;

 private:
  int saved_ = -1;
};

}  // namespace

struct KilnOiioImage {
  std::unique_ptr<OIIO::ImageInput> in;
  OIIO::ImageSpec spec;
  OIIO::TypeDesc read_type = OIIO::TypeDesc::FLOAT;  // uint8 / uint16 when every channel is one
  std::vector<std::string> names;
  std::vector<const char*> name_pointers;
  std::string format_name, pixel_type;
  std::vector<std::string> texts;  // attribute names and string values, owned
  std::vector<KilnOiioAttribute> attributes;
  KilnOiioHeader header{};
  std::vector<char> whole;  // tiled files: the whole image, read once, all channels
};

namespace {

KilnOiioImage* open_image(const char* path, char* error, std::size_t error_size) {
  try {
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);  // data: never premultiply by alpha
    QuietStderr quiet;
    auto in = OIIO::ImageInput::open(path, &config);
    if (!in) {
      put_error(OIIO::geterror(), error, error_size);
      return nullptr;
    }
    auto image = std::make_unique<KilnOiioImage>();
    image->spec = in->spec();
    image->in = std::move(in);
    const OIIO::ImageSpec& spec = image->spec;
    if (spec.channelformats.empty() && (spec.format == OIIO::TypeDesc::UINT8 || spec.format == OIIO::TypeDesc::UINT16))
      image->read_type = spec.format;
    for (int c = 0; c < spec.nchannels; ++c)
      image->names.push_back(c < int(spec.channelnames.size()) ? spec.channelnames[c] : std::to_string(c));
    for (const std::string& n : image->names) image->name_pointers.push_back(n.c_str());
    image->format_name = image->in->format_name();
    image->pixel_type = spec.format.c_str();
    // Names and strings first (the vector must not grow once pointers into it are taken).
    std::vector<std::pair<const OIIO::ParamValue*, int>> kept;
    for (const OIIO::ParamValue& p : spec.extra_attribs) {
      const OIIO::TypeDesc t = p.type();
      if (t == OIIO::TypeDesc::STRING) kept.emplace_back(&p, KILN_OIIO_STRING);
      else if (t == OIIO::TypeDesc::FLOAT) kept.emplace_back(&p, KILN_OIIO_FLOAT);
      else if (t == OIIO::TypeDesc::INT) kept.emplace_back(&p, KILN_OIIO_INT);
    }
    image->texts.reserve(kept.size() * 2);
    for (const auto& [p, kind] : kept) {
      image->texts.push_back(p->name().string());
      image->texts.push_back(kind == KILN_OIIO_STRING ? std::string(p->get_string()) : std::string());
    }
    for (std::size_t k = 0; k < kept.size(); ++k) {
      const auto& [p, kind] = kept[k];
      KilnOiioAttribute a{};
      a.name = image->texts[2 * k].c_str();
      a.kind = kind;
      a.text = image->texts[2 * k + 1].c_str();
      if (kind == KILN_OIIO_FLOAT) a.number = p->get_float();
      if (kind == KILN_OIIO_INT) a.integer = p->get_int();
      image->attributes.push_back(a);
    }
    KilnOiioHeader& h = image->header;
    h.width = spec.width;
    h.height = spec.height;
    h.depth = spec.depth;
    h.channels = spec.nchannels;
    h.channel_names = image->name_pointers.data();
    h.format_name = image->format_name.c_str();
    h.pixel_type = image->pixel_type.c_str();
    h.attribute_count = int(image->attributes.size());
    h.attributes = image->attributes.data();
    return image.release();
  } catch (const std::exception& e) {
    put_error(e.what(), error, error_size);
    return nullptr;
  }
}

const KilnOiioHeader* image_header(KilnOiioImage* image) { return &image->header; }

// `count` values of `type` at `src` (every `stride`-th of them) into floats.
void to_float(const char* src, OIIO::TypeDesc type, std::size_t count, std::size_t stride, float* dst) {
  for (std::size_t k = 0; k < count; ++k, src += stride * type.size()) {
    if (type == OIIO::TypeDesc::UINT8) {
      dst[k] = float(static_cast<unsigned char>(*src)) / 255.0f;
    } else if (type == OIIO::TypeDesc::UINT16) {
      std::uint16_t v;
      std::memcpy(&v, src, 2);
      dst[k] = float(v) / 65535.0f;
    } else {
      std::memcpy(&dst[k], src, 4);
    }
  }
}

int read_rows(KilnOiioImage* image, int y0, int rows, int first, int last, float* out, char* error,
              std::size_t error_size) {
  try {
    const OIIO::ImageSpec& spec = image->spec;
    const OIIO::TypeDesc type = image->read_type;
    const std::size_t width = std::size_t(spec.width), n = std::size_t(last - first);
    QuietStderr quiet;
    if (spec.tile_width == 0) {
      std::vector<char> buffer(std::size_t(rows) * width * n * type.size());
      if (!image->in->read_scanlines(0, 0, spec.y + y0, spec.y + y0 + rows, 0, first, last, type, buffer.data())) {
        put_error(image->in->geterror(), error, error_size);
        return 0;
      }
      to_float(buffer.data(), type, std::size_t(rows) * width * n, 1, out);
      return 1;
    }
    // Tiled: the whole image once (OpenImageIO reads tiled files by tiles), then rows from it.
    const std::size_t all = std::size_t(spec.nchannels);
    if (image->whole.empty()) {
      image->whole.resize(width * std::size_t(spec.height) * all * type.size());
      if (!image->in->read_image(0, 0, 0, spec.nchannels, type, image->whole.data())) {
        image->whole.clear();
        put_error(image->in->geterror(), error, error_size);
        return 0;
      }
    }
    for (int j = 0; j < rows; ++j)
      for (std::size_t i = 0; i < width; ++i)
        for (std::size_t c = 0; c < n; ++c) {
          const std::size_t at = ((std::size_t(y0 + j) * width + i) * all + std::size_t(first) + c) * type.size();
          to_float(image->whole.data() + at, type, 1, 1, out + (std::size_t(j) * width + i) * n + c);
        }
    return 1;
  } catch (const std::exception& e) {
    put_error(e.what(), error, error_size);
    return 0;
  }
}

void close_image(KilnOiioImage* image) {
  if (image && image->in) image->in->close();
  delete image;
}

}  // namespace

extern "C" __attribute__((visibility("default"))) const KilnOiioApi* kiln_oiio_api() {
  static const std::string version = [] {
    std::string v;  // the library's own, which may be newer than the headers the module was built with
    return OIIO::getattribute("version", v) && !v.empty() ? v : std::string(OIIO_VERSION_STRING);
  }();
  static const KilnOiioApi api = {KILN_OIIO_ABI, version.c_str(), open_image, image_header, read_rows, close_image};
  return &api;
}
