// image_read: images read as data (docs/conventions.md "Height maps"): OpenEXR (OpenEXR library) and PNG
// (libpng) natively, chosen by the file's signature; every other format through kiln's OpenImageIO
// module (libkiln_oiio.so), loaded on first use, so that a process that reads no such file never pays
// for OpenImageIO's 260 shared libraries. Used by height_map.cpp, normal_eval.cpp and bench.cpp.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace kiln {

struct ImageAttribute {
  enum class Kind { string, float32, int32 } kind = Kind::string;
  std::string name;
  std::string text;
  float number = 0.0f;
  int integer = 0;
};

struct ImageHeader {
  std::string format;         // "openexr", "png", or OpenImageIO's name for the format ("tiff", ...)
  int width = 0, height = 0;  // of the data window (EXR) / the image; first subimage, top MIP level
  int depth = 1;              // > 1 only for volume images (OpenImageIO)
  // Channel names in OpenImageIO's order: an EXR's sorted as OpenImageIO 2.4 sorts them (R G B A,
  // then Y, ..., layer by layer; X Y Z kept together), PNG's Y / Y A / R G B / R G B A.
  std::vector<std::string> channels;
  std::string pixel_type;     // as OpenImageIO names it: "uint8", "uint16", "half", "float", "uint", ...
  bool tiled = false;
  // EXR header attributes of type string, float and int; PNG tEXt / iTXt / zTXt chunks as strings
  // (Description, Author and Title renamed ImageDescription, Artist and DocumentName, as OpenImageIO
  // does); OpenImageIO's string, float and int attributes for other formats.
  std::vector<ImageAttribute> attributes;

  // The attribute called `name` if it has that kind, else null (OpenImageIO's find_attribute).
  const ImageAttribute* find(std::string_view name, ImageAttribute::Kind kind) const;
};

class ImageReader {
 public:
  virtual ~ImageReader() = default;
  const ImageHeader& header() const { return header_; }

  // Rows [y0, y0 + rows) of channels [first, last) into `out`, as float, interleaved (last - first
  // values per texel), row 0 at the top. uint8 and uint16 images become v / 255 and v / 65535 divided
  // in float (the correctly rounded quotient); other integers go through OpenImageIO's conversion;
  // half and float are taken as stored. Rows must be read in increasing order.
  // Throws Failure(ErrorCode::input): "is truncated or corrupt (...); re-export the <role>".
  virtual void read_rows(int y0, int rows, int first, int last, float* out) = 0;

 protected:
  ImageHeader header_;
};

// Opens `path` and reads its header; decodes no pixel. `role` ("height map", "normal map") goes into
// the advice of messages. Throws Failure(ErrorCode::input): the file is not an image kiln can read, or
// it needs the OpenImageIO module and that is missing.
std::unique_ptr<ImageReader> open_image(const std::filesystem::path& path, std::string_view role);

// The readers open_image chooses from, for tests: each throws as open_image does.
std::unique_ptr<ImageReader> open_exr_image(const std::filesystem::path& path, std::string_view role);
std::unique_ptr<ImageReader> open_png_image(const std::filesystem::path& path, std::string_view role);
std::unique_ptr<ImageReader> open_oiio_image(const std::filesystem::path& path, std::string_view role);

// The OpenImageIO module, loaded by this call if it was not yet. Searched for as KILN_OIIO_PLUGIN
// (a file, or a folder holding libkiln_oiio.so) when that is set, else beside the running executable
// (/proc/self/exe), then in the folder above it (test executables live in build/*/tests/).
struct OiioModule {
  bool loaded = false;
  std::string path;      // the file loaded, or the places looked in
  std::string version;   // OpenImageIO's, when loaded
  std::string problem;   // why it is not loaded
};
const OiioModule& oiio_module();

inline constexpr const char* kOiioModuleName = "libkiln_oiio.so";

}  // namespace kiln
