// oiio_module_abi: the C interface between kiln_core and kiln's OpenImageIO module (libkiln_oiio.so,
// src/oiio_module.cpp), which image_read.cpp dlopen()s the first time it reads a format it has no
// native reader for. Plain C types only: the module is loaded at run time, so no C++ object, allocator
// or exception crosses between the two.
#pragma once

#include <cstddef>
#include <cstdint>

extern "C" {

// Bumped on any change below; kiln refuses a module of another version.
#define KILN_OIIO_ABI 1u
// The module's one exported symbol: `const KilnOiioApi* kiln_oiio_api(void)`.
#define KILN_OIIO_ENTRY "kiln_oiio_api"

enum KilnOiioAttributeKind { KILN_OIIO_STRING = 0, KILN_OIIO_FLOAT = 1, KILN_OIIO_INT = 2 };

struct KilnOiioAttribute {
  const char* name;
  int kind;  // KilnOiioAttributeKind
  const char* text;
  float number;
  int integer;
};

struct KilnOiioHeader {
  int width, height, depth;  // of subimage 0, MIP level 0
  int channels;
  const char* const* channel_names;  // `channels` names, in OpenImageIO's order
  const char* format_name;           // OpenImageIO's name for the format, e.g. "tiff"
  const char* pixel_type;            // OpenImageIO's name for the type of the pixels, e.g. "uint8"
  int attribute_count;
  const KilnOiioAttribute* attributes;  // string, float and int attributes only
};

struct KilnOiioImage;

struct KilnOiioApi {
  std::uint32_t abi;                 // KILN_OIIO_ABI
  const char* openimageio_version;   // the library's, as loaded
  // Opens `path` as data (never premultiplied). On failure returns null and writes a one-line reason.
  KilnOiioImage* (*open)(const char* path, char* error, std::size_t error_size);
  // Valid until close().
  const KilnOiioHeader* (*header)(KilnOiioImage* image);
  // Rows [y0, y0 + rows) of channels [first, last) as float, interleaved, into `out`: uint8 and uint16
  // files (every channel of that type) as v / 255.0f and v / 65535.0f, others by OpenImageIO's
  // conversion to float. Returns 0 and writes a one-line reason on failure.
  int (*read_rows)(KilnOiioImage* image, int y0, int rows, int first, int last, float* out, char* error,
                   std::size_t error_size);
  void (*close)(KilnOiioImage* image);
};

typedef const KilnOiioApi* (*KilnOiioEntry)(void);

}  // extern "C"
