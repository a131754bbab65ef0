// image_read: the choice of reader by signature, and the OpenImageIO module loaded on demand.
#include "image_read.h"

#include <dlfcn.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <fstream>

#include "failure.h"
#include "oiio_module_abi.h"
#include "file_names.h"

namespace kiln {
namespace {

namespace fs = std::filesystem;


// The module's candidates: KILN_OIIO_PLUGIN alone when set, else beside the executable, then above it.
std::vector<fs::path> module_candidates() {
  if (const char* env = std::getenv("KILN_OIIO_PLUGIN"); env && *env) {
    std::error_code ec;
    const fs::path p(env);
    return {fs::is_directory(p, ec) ? p / kOiioModuleName : p};
  }
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  return {exe.parent_path() / kOiioModuleName, exe.parent_path().parent_path() / kOiioModuleName};
}

struct LoadedModule {
  OiioModule info;
  const KilnOiioApi* api = nullptr;
};

LoadedModule load_module() {
  LoadedModule m;
  std::string looked;
  for (const fs::path& candidate : module_candidates()) {
    looked += (looked.empty() ? "" : ", ") + candidate.string();
    std::error_code ec;
    if (!fs::exists(candidate, ec)) continue;
    // RTLD_LOCAL: OpenImageIO's symbols stay out of kiln's namespace; the handle is never closed.
    // RTLD_LAZY: functions are bound at their first call, not all at the load: OpenImageIO's dependency
    // tree has ~180k relocations, and binding every function up front took ~0.35 s of a 0.7 s
    // `kiln --version` (0.3 s with lazy binding). The module is built with kiln against the same
    // packages, and its interface version is checked below, so a missing function is not expected.
    void* handle = ::dlopen(candidate.c_str(), RTLD_LAZY | RTLD_LOCAL);
    if (!handle) {
      const char* why = ::dlerror();
      m.info.path = candidate.string();
      m.info.problem = candidate.string() + " does not load (" + (why ? why : "unknown reason") + ")";
      return m;
    }
    auto entry = reinterpret_cast<KilnOiioEntry>(::dlsym(handle, KILN_OIIO_ENTRY));
    const KilnOiioApi* api = entry ? entry() : nullptr;
    m.info.path = candidate.string();
    if (!api || api->abi != KILN_OIIO_ABI) {
      m.info.problem = candidate.string() + " is not this kiln's OpenImageIO module (interface version " +
                       (api ? std::to_string(api->abi) : std::string("missing")) + ", kiln needs " +
                       std::to_string(KILN_OIIO_ABI) + ")";
      return m;
    }
    m.api = api;
    m.info.loaded = true;
    m.info.version = api->openimageio_version ? api->openimageio_version : "unknown";
    return m;
  }
  m.info.path = looked;
  m.info.problem = "no " + std::string(kOiioModuleName) + " at " + (looked.empty() ? "any known place" : looked);
  return m;
}

const LoadedModule& loaded_module() {
  static const LoadedModule m = load_module();  // thread-safe, once per process
  return m;
}

class OiioImageReader final : public ImageReader {
 public:
  OiioImageReader(const KilnOiioApi* api, KilnOiioImage* image, std::string name, std::string_view role)
      : api_(api), image_(image), name_(std::move(name)), role_(role) {
    const KilnOiioHeader& h = *api_->header(image_);
    header_.format = h.format_name ? h.format_name : "";
    header_.width = h.width;
    header_.height = h.height;
    header_.depth = h.depth;
    for (int c = 0; c < h.channels; ++c) header_.channels.emplace_back(h.channel_names[c]);
    header_.pixel_type = h.pixel_type ? h.pixel_type : "";
    for (int k = 0; k < h.attribute_count; ++k) {
      const KilnOiioAttribute& a = h.attributes[k];
      ImageAttribute out;
      out.name = a.name;
      out.kind = a.kind == KILN_OIIO_FLOAT ? ImageAttribute::Kind::float32
                 : a.kind == KILN_OIIO_INT ? ImageAttribute::Kind::int32
                                           : ImageAttribute::Kind::string;
      out.text = a.text ? a.text : "";
      out.number = a.number;
      out.integer = a.integer;
      header_.attributes.push_back(std::move(out));
    }
  }
  ~OiioImageReader() override { api_->close(image_); }
  OiioImageReader(const OiioImageReader&) = delete;
  OiioImageReader& operator=(const OiioImageReader&) = delete;

  void read_rows(int y0, int rows, int first, int last, float* out) override {
    char error[1024] = {};
    if (!api_->read_rows(image_, y0, rows, first, last, out, error, sizeof error))
      fail(ErrorCode::input, name_,
           "is truncated or corrupt (" + std::string(*error ? error : "unknown reason") + "); re-export the " + role_);
  }

 private:
  const KilnOiioApi* api_;
  KilnOiioImage* image_;
  std::string name_;
  std::string role_;
};

enum class Signature { png, exr, other };

Signature signature_of(const fs::path& path) {
  unsigned char b[8] = {};
  std::ifstream in(path, std::ios::binary);
  in.read(reinterpret_cast<char*>(b), sizeof b);
  const std::streamsize n = in.gcount();
  static const unsigned char png[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};  // PNG §5.2
  if (n == 8 && std::equal(b, b + 8, png)) return Signature::png;
  if (n >= 4 && b[0] == 0x76 && b[1] == 0x2f && b[2] == 0x31 && b[3] == 0x01) return Signature::exr;  // OpenEXR magic
  return Signature::other;
}

}  // namespace

const ImageAttribute* ImageHeader::find(std::string_view name, ImageAttribute::Kind kind) const {
  for (const ImageAttribute& a : attributes)
    if (a.name == name && a.kind == kind) return &a;
  return nullptr;
}

const OiioModule& oiio_module() { return loaded_module().info; }

std::unique_ptr<ImageReader> open_oiio_image(const fs::path& path, std::string_view role) {
  const std::string name = path.string();
  const LoadedModule& m = loaded_module();
  if (!m.api) {
    const std::string extension = lower_extension(path);
    fail(ErrorCode::input, name,
         "reading " + (extension.empty() ? std::string("this format") : extension) + " needs kiln's OpenImageIO module (" +
             kOiioModuleName + ") next to the kiln executable: " + m.info.problem +
             "; install it, set KILN_OIIO_PLUGIN, or give an EXR or PNG");
  }
  char error[1024] = {};
  KilnOiioImage* image = m.api->open(name.c_str(), error, sizeof error);
  if (!image)
    fail(ErrorCode::input, name,
         "is not an image kiln can read (" + std::string(*error ? error : "unknown reason") +
             "); give an EXR, PNG, TIFF or similar");
  return std::make_unique<OiioImageReader>(m.api, image, name, role);
}

std::unique_ptr<ImageReader> open_image(const fs::path& path, std::string_view role) {
  switch (signature_of(path)) {
    case Signature::png: return open_png_image(path, role);
    case Signature::exr: return open_exr_image(path, role);
    case Signature::other: break;
  }
  // Neither signature: OpenImageIO may know the format whatever the name says (as it did before kiln
  // read EXR and PNG itself). Without the module, a file named .png or .exr gets the native verdict.
  if (!loaded_module().api) {
    const std::string extension = lower_extension(path);
    if (extension == ".png") return open_png_image(path, role);
    if (extension == ".exr") return open_exr_image(path, role);
  }
  return open_oiio_image(path, role);
}

}  // namespace kiln
