// version: the versions `kiln --version` prints.
#include <OpenEXR/OpenEXRConfig.h>
#include <glslang/build_info.h>
#include <vulkan/vulkan.h>

#include "image_read.h"
#include "kiln/kiln.h"
#include "kiln_version.h"
#include "vk_context.h"

namespace kiln {

VersionInfo version_info() {
  VersionInfo v;
  v.kiln = KILN_VERSION_STRING;
  std::uint32_t loader = VK_API_VERSION_1_0;
  if (vkEnumerateInstanceVersion(&loader) != VK_SUCCESS) loader = VK_API_VERSION_1_0;
  v.vulkan_loader = vulkan_version_string(loader);
  v.vulkan_headers = vulkan_version_string(VK_HEADER_VERSION_COMPLETE);
  // Loads the OpenImageIO module: --version reports the library other formats would be read with.
  const OiioModule& oiio = oiio_module();
  v.openimageio = oiio.loaded ? oiio.version + " (module " + oiio.path + ")" : "not available (" + oiio.problem + ")";
  v.openexr = OPENEXR_VERSION_STRING;
  v.glslang = std::to_string(GLSLANG_VERSION_MAJOR) + "." + std::to_string(GLSLANG_VERSION_MINOR) + "." +
              std::to_string(GLSLANG_VERSION_PATCH);
  auto devices = list_devices(false);
  if (devices)
    for (const DeviceInfo& d : *devices)
      v.drivers.push_back(d.name + ": " + d.driver_name + " " + d.driver_info + " (Vulkan " + d.api_version + ")");
  return v;
}

}  // namespace kiln
