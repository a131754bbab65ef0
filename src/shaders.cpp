// shaders: embedded SPIR-V (cmake/KilnShaders.cmake writes the headers).
#include "shaders.h"

#include <cstdint>

#include "height_normal_float.spv.h"
#include "height_normal_half.spv.h"
#include "uv_raster.spv.h"
#include "uv_raster_frames.spv.h"
#include "mesh_normal.spv.h"
#include "uv_raster_owners.spv.h"
#include "uv_raster_jfa.spv.h"
#include "solid_0.spv.h"
#include "solid_volume_0.spv.h"
#include "solid_1.spv.h"
#include "solid_volume_1.spv.h"
#include "solid_2.spv.h"
#include "solid_volume_2.spv.h"
#include "solid_3.spv.h"
#include "solid_volume_3.spv.h"
#include "solid_4.spv.h"
#include "solid_volume_4.spv.h"
#include "solid_5.spv.h"
#include "solid_volume_5.spv.h"
#include "solid_6.spv.h"
#include "solid_volume_6.spv.h"

namespace kiln {

std::span<const std::uint32_t> shader_code(ShaderId id) {
  switch (id) {
    case ShaderId::height_normal_half: return kiln_spirv_height_normal_half;
    case ShaderId::height_normal_float: return kiln_spirv_height_normal_float;
    case ShaderId::uv_raster: return kiln_spirv_uv_raster;
    case ShaderId::uv_raster_frames: return kiln_spirv_uv_raster_frames;
    case ShaderId::mesh_normal: return kiln_spirv_mesh_normal;
    case ShaderId::uv_raster_owners: return kiln_spirv_uv_raster_owners;
    case ShaderId::uv_raster_jfa: return kiln_spirv_uv_raster_jfa;
  }
  return {};
}

std::span<const std::uint32_t> solid_shader_code(bool volume, int pattern) {
  switch (pattern) {
    case 0: return volume ? std::span<const std::uint32_t>(kiln_spirv_solid_volume_0) : kiln_spirv_solid_0;
    case 1: return volume ? std::span<const std::uint32_t>(kiln_spirv_solid_volume_1) : kiln_spirv_solid_1;
    case 2: return volume ? std::span<const std::uint32_t>(kiln_spirv_solid_volume_2) : kiln_spirv_solid_2;
    case 3: return volume ? std::span<const std::uint32_t>(kiln_spirv_solid_volume_3) : kiln_spirv_solid_3;
    case 4: return volume ? std::span<const std::uint32_t>(kiln_spirv_solid_volume_4) : kiln_spirv_solid_4;
    case 5: return volume ? std::span<const std::uint32_t>(kiln_spirv_solid_volume_5) : kiln_spirv_solid_5;
    case 6: return volume ? std::span<const std::uint32_t>(kiln_spirv_solid_volume_6) : kiln_spirv_solid_6;
  }
  return {};
}

}  // namespace kiln
