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
#include "solid.spv.h"
#include "solid_volume.spv.h"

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
    case ShaderId::solid: return kiln_spirv_solid;
    case ShaderId::solid_volume: return kiln_spirv_solid_volume;
  }
  return {};
}

}  // namespace kiln
