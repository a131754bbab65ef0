// shaders: the SPIR-V of compute/*.comp, compiled at build time and embedded in the binary.
#pragma once

#include <cstdint>
#include <span>

namespace kiln {

enum class ShaderId { height_normal_half, height_normal_float, uv_raster, uv_raster_frames, uv_raster_owners, uv_raster_jfa, mesh_normal };

std::span<const std::uint32_t> shader_code(ShaderId id);

// The solid-texture pass of built-in pattern `pattern` (KILN_PATTERN_NOISE .. KILN_PATTERN_RAMP of
// compute/solid_layout.h), of a mesh's atlas or of a volume: one module a pattern, holding that pattern's
// code alone (lavapipe translates a module at every pipeline creation). Empty for any other number.
std::span<const std::uint32_t> solid_shader_code(bool volume, int pattern);

}  // namespace kiln
