// shaders: the SPIR-V of compute/*.comp, compiled at build time and embedded in the binary.
#pragma once

#include <cstdint>
#include <span>

namespace kiln {

enum class ShaderId { height_normal_half, height_normal_float, uv_raster, uv_raster_frames, uv_raster_owners, uv_raster_jfa, mesh_normal,
                      solid, solid_volume };

std::span<const std::uint32_t> shader_code(ShaderId id);

}  // namespace kiln
