// solid_volume_main: the volume shader's bindings and main() (docs/conventions.md, "Solid textures":
// voxel centres, slices stacked top to bottom; dispatched as Nx x Ny x slices), with the noise (its table
// at the start of binding 1, then the colour table). Include after solid_params.glsl; the including file defines
// `vec4 kiln_pattern_value(dvec3 p)` (the built-in pattern, or the user's), before or after.
#ifndef KILN_SOLID_VOLUME_MAIN_GLSL
#define KILN_SOLID_VOLUME_MAIN_GLSL

layout(local_size_x = KILN_SOLID_VOLUME_GROUP, local_size_y = KILN_SOLID_VOLUME_GROUP, local_size_z = 1) in;

layout(set = 0, binding = 0, std430) writeonly buffer Voxels { float voxels[]; };
// The volume's own push constants, then the pattern's parameters (compute/solid_layout.h
// SolidVolumePushAll): a new --frequency, --noise-frequency, --amplitude or --phase needs no new
// pipeline unless it changes the column plan below.
layout(push_constant) uniform Push {
  SolidVolumePush v;
  SolidParams kiln_params;
};
#include "common/solid_params_push.glsl"
layout(set = 0, binding = 1, rgba32f) uniform readonly imageBuffer solid_table;
#define KILN_NOISE_TABLE solid_table
#define KILN_SOLID_TABLE(k) imageLoad(solid_table, KILN_NOISE_TABLE_TEXELS + (k))
#include "common/noise.glsl"
#include "common/solid_color.glsl"
#ifdef KILN_VOLUME_COLUMNS
#include "common/solid_pattern.glsl"
#endif

vec4 kiln_pattern_value(dvec3 p);

layout(constant_id = KILN_SOLID_SPEC_CHANNELS) const int kiln_channels = 1;
// The pattern-space point of voxel (i, j, k): origin + (i + 0.5) step_x + (j + 0.5) step_y + (k + 0.5) step_z,
// where origin = M (x0, y0, z0) and step_a = M's linear part times the voxel size along a (with the
// identity: x0 + (i + 0.5) (x1 - x0) / Nx, ...). Doubles as low/high words, ids 40..63.
layout(constant_id = 40) const uint kiln_o0 = 0u;
layout(constant_id = 41) const uint kiln_o1 = 0u;
layout(constant_id = 42) const uint kiln_o2 = 0u;
layout(constant_id = 43) const uint kiln_o3 = 0u;
layout(constant_id = 44) const uint kiln_o4 = 0u;
layout(constant_id = 45) const uint kiln_o5 = 0u;
layout(constant_id = 46) const uint kiln_x0 = 0u;
layout(constant_id = 47) const uint kiln_x1 = 0u;
layout(constant_id = 48) const uint kiln_x2 = 0u;
layout(constant_id = 49) const uint kiln_x3 = 0u;
layout(constant_id = 50) const uint kiln_x4 = 0u;
layout(constant_id = 51) const uint kiln_x5 = 0u;
layout(constant_id = 52) const uint kiln_y0 = 0u;
layout(constant_id = 53) const uint kiln_y1 = 0u;
layout(constant_id = 54) const uint kiln_y2 = 0u;
layout(constant_id = 55) const uint kiln_y3 = 0u;
layout(constant_id = 56) const uint kiln_y4 = 0u;
layout(constant_id = 57) const uint kiln_y5 = 0u;
layout(constant_id = 58) const uint kiln_z0 = 0u;
layout(constant_id = 59) const uint kiln_z1 = 0u;
layout(constant_id = 60) const uint kiln_z2 = 0u;
layout(constant_id = 61) const uint kiln_z3 = 0u;
layout(constant_id = 62) const uint kiln_z4 = 0u;
layout(constant_id = 63) const uint kiln_z5 = 0u;

dvec3 kiln_dvec3(uint a, uint b, uint c, uint d, uint e, uint f) {
  return dvec3(packDouble2x32(uvec2(a, b)), packDouble2x32(uvec2(c, d)), packDouble2x32(uvec2(e, f)));
}

dvec3 kiln_voxel_point(int i, int j, int k) {
  return kiln_dvec3(kiln_o0, kiln_o1, kiln_o2, kiln_o3, kiln_o4, kiln_o5) +
         (double(i) + 0.5LF) * kiln_dvec3(kiln_x0, kiln_x1, kiln_x2, kiln_x3, kiln_x4, kiln_x5) +
         (double(j) + 0.5LF) * kiln_dvec3(kiln_y0, kiln_y1, kiln_y2, kiln_y3, kiln_y4, kiln_y5) +
         (double(k) + 0.5LF) * kiln_dvec3(kiln_z0, kiln_z1, kiln_z2, kiln_z3, kiln_z4, kiln_z5);
}

void kiln_store_voxel(int slice, int j, int i, vec4 value) {
  int out_index = ((slice * v.ny + j) * v.nx + i) * kiln_channels;
  voxels[out_index] = value.x;
  if (kiln_channels > 1) {
    voxels[out_index + 1] = value.y;
    voxels[out_index + 2] = value.z;
  }
  if (kiln_channels > 3) voxels[out_index + 3] = value.w;
}

#ifdef KILN_VOLUME_COLUMNS
layout(constant_id = KILN_SOLID_SPEC_COLUMNS) const int kiln_columns = 0;
int g_i, g_j;  // the column's voxel indices along x and y
void kiln_column_store(int slice, float value) { kiln_store_voxel(slice, g_j, g_i, kiln_solid_output(vec4(value))); }
#endif

void main() {
  int i = int(gl_GlobalInvocationID.x), j = int(gl_GlobalInvocationID.y);
  if (i >= v.nx || j >= v.ny) return;
#ifdef KILN_VOLUME_COLUMNS
  if (kiln_columns != 0) {  // slices [first, first + KILN_SOLID_COLUMN) of the chunk
    // The z step moves neither x nor y, so every voxel of the column has kiln_voxel_point's x and y
    // (its z term adds exactly 0 to them) and z = o_z + (i + 0.5) x_z + (j + 0.5) y_z + (k + 0.5) z_z.
    int first = int(gl_GlobalInvocationID.z) * KILN_SOLID_COLUMN, end = min(first + KILN_SOLID_COLUMN, v.slices);
    dvec3 base = kiln_dvec3(kiln_o0, kiln_o1, kiln_o2, kiln_o3, kiln_o4, kiln_o5) +
                 (double(i) + 0.5LF) * kiln_dvec3(kiln_x0, kiln_x1, kiln_x2, kiln_x3, kiln_x4, kiln_x5) +
                 (double(j) + 0.5LF) * kiln_dvec3(kiln_y0, kiln_y1, kiln_y2, kiln_y3, kiln_y4, kiln_y5);
    g_i = i;
    g_j = j;
    kiln_builtin_column(base.xy, base.z, packDouble2x32(uvec2(kiln_z4, kiln_z5)), v.z0, first, end);
    return;
  }
#endif
  // One slice of the chunk per workgroup layer: no division per voxel.
  int slice = int(gl_GlobalInvocationID.z);
  kiln_store_voxel(slice, j, i, kiln_loops_checked(kiln_solid_output(kiln_pattern_value(kiln_voxel_point(i, j, v.z0 + slice)))));
}

#endif
