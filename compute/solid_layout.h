// Layout of the solid-texture shaders (compute/solid.comp, compute/solid_volume.comp, user patterns;
// src/solid.cpp), shared by C++ and GLSL (STYLE.md 3). docs/conventions.md, "Solid textures".
#ifndef KILN_SOLID_LAYOUT_H
#define KILN_SOLID_LAYOUT_H

// Pattern ids (KILN_SOLID_SPEC_PATTERN). USER: the pattern is the user's `pattern(vec3 p)`.
#define KILN_PATTERN_NOISE 0
#define KILN_PATTERN_TURBULENCE 1
#define KILN_PATTERN_MARBLE 2
#define KILN_PATTERN_WOOD 3
#define KILN_PATTERN_STRIPES 4
#define KILN_PATTERN_RINGS 5
#define KILN_PATTERN_RAMP 6
#define KILN_PATTERN_USER 7

// The bits of the NaN a user pattern's value becomes when its loops ran into lavapipe's limit (65,535
// turns in all an invocation: kiln_loops_checked in compute/common/solid_color.glsl); the host names it
// (src/solid.cpp).
#define KILN_LOOP_LIMIT_NAN_BITS 0x7FC1100Du

// Specialization constants (id 0 is the raster's samples per axis in the atlas pass). Doubles are two
// uint constants, the low and the high word of the IEEE bits, so that nothing is rounded to float.
#define KILN_SOLID_SPEC_PATTERN 10
#define KILN_SOLID_SPEC_OCTAVES 11      // 1..16
#define KILN_SOLID_SPEC_ABS 12          // 1: turbulence sums |noise|
#define KILN_SOLID_SPEC_COLORS 13       // entries of the colour table, 0: none (the raw value)
#define KILN_SOLID_SPEC_SIGNED 14       // 1: the value is in [-1, 1]: the table reads 0.5 (v + 1)
#define KILN_SOLID_SPEC_RGBA 15         // 1: the pattern gives RGBA itself (a user vec4 pattern)
#define KILN_SOLID_SPEC_CHANNELS 16     // floats of the value stored per voxel or texel (1, 3 or 4)
#define KILN_SOLID_SPEC_COLUMNS 17      // volume: 1: an invocation evaluates KILN_SOLID_COLUMN voxels along z
#define KILN_SOLID_SPEC_BLOCK_OCTAVES 18 // volume columns: bit I - 1: octave I moves less than one cell over
                                        //   KILN_SOLID_COLUMN_BLOCK points (common/solid_pattern.glsl)
#define KILN_SOLID_SPEC_WINDOW_OCTAVES 19 // volume columns: bit I - 1: octave I moves at most one cell a point
                                         //   (and is no block octave): its gradients loaded once a block
// (The pattern's parameters f, g, A and phi are push constants: SolidParams below.)
#define KILN_SOLID_SPEC_ORIGIN 40       // volume: M (x0, y0, z0) (40..45; common/solid_volume_main.glsl)
#define KILN_SOLID_SPEC_STEP 46         // volume: the steps along i, j, k (46..51, 52..57, 58..63)
#define KILN_SOLID_SPEC_UNROLL_OCTAVES 32  // 1: turbulence's octave loop unrolled (src/solid.h
                                           //   solid_unrolls_octaves: octaves x samples <= the limit)
#define KILN_SOLID_UNROLL_LIMIT 24
#define KILN_SOLID_SPEC_PHASE_ZERO 33  // 1: --phase is 0,0,0 (its pushed values unread)

// The pattern's table input (atlas: the extra input, binding KILN_SHADING_BINDING_EXTRA; volume:
// binding 1), rgba32f texels: Perlin's permutation precomposed (common/noise.glsl: 512 pair texels, their
// second channels the window words, then 256 x 256 quad texels, integers packed into their first
// channels), then the colour table: up to KILN_SOLID_MAX_COLORS entries, each two texels
// (position, 0, 0, 0), (r, g, b, a).
#define KILN_NOISE_PAIRS 0
#define KILN_NOISE_QUADS 512
#define KILN_NOISE_TABLE_TEXELS (512 + 65536)
#define KILN_SOLID_MAX_COLORS 64
#define KILN_SOLID_TABLE_TEXELS 2

// The atlas pass's output: 1 + channels floats a texel (KILN_SOLID_SPEC_CHANNELS: 1, 3 or 4), exactly
// the texel of the map and of the file: 0 the mask (covered fraction), then the mean over covered samples
// of the output's channels (a scalar pattern without a table: its value). After the band's texels (the
// pass's tail, at float band_rows * width * (1 + channels) rounded up to a multiple of 4: src/uv_raster.h
// shading_tail_start), a check record of KILN_SOLID_CHECK_FLOATS for each texel whose x and y are
// multiples of KILN_SOLID_CHECK_EVERY (the lattice the host checks against its double-precision
// reference), record (y / E - ceil(band_y0 / E)) * ceil(width / E) + x / E for E = KILN_SOLID_CHECK_EVERY,
// three vec4s:
//   0-2 and 4-6: the first covered sample's point (the pattern's coordinates) as float hi + lo parts,
//   3 1 when the texel has a covered sample (else 0, and the rest unset), 7-10 that sample's output
//   channels (only the first `channels` written), 11 unused.
// Every texel of a dispatched tile writes its value (and, on the lattice, its record); the host reads
// only those.
#define KILN_SOLID_CHECK_EVERY 7
#define KILN_SOLID_CHECK_FLOATS 12
#define KILN_SOLID_MASK_CHANNEL 0
#define KILN_SOLID_VALUE_CHANNEL 1

// Triangle attributes of the atlas pass (rgba32f texels): the pattern-space point of corner 0 as float
// hi and lo parts (hi + lo = the double value to 2^-48 relative), then the edges from corner 0 to
// corners 1 and 2 (pattern space, float: small numbers lose nothing that matters); |1 / 2A| of the
// snapped UV triangle in the first texel's w (ShadingPass::inverse_area_float).
#define KILN_SOLID_ATTR_ANCHOR_HI 0
#define KILN_SOLID_ATTR_ANCHOR_LO 1
#define KILN_SOLID_ATTR_EDGE1 2
#define KILN_SOLID_ATTR_EDGE2 3
#define KILN_SOLID_ATTRIBUTE_TEXELS 4
#define KILN_SOLID_ATTR_INVERSE_AREA_FLOAT 3

// The volume shader: workgroups of 8 x 8 voxels of one slice of the chunk, dispatched as
// Nx x Ny x slices; output float[] of `channels` per voxel in the file's order. With
// KILN_SOLID_SPEC_COLUMNS (turbulence and marble, when the volume's z step moves neither x nor y), each
// invocation evaluates a column of up to KILN_SOLID_COLUMN voxels along z instead (Nx x Ny x
// ceil(slices / 64)): they share each octave's lattice column (common/solid_pattern.glsl,
// kiln_builtin_column), and an octave that moves less than one cell over KILN_SOLID_COLUMN_BLOCK voxels
// (KILN_SOLID_SPEC_BLOCK_OCTAVES) blends its cell's layers once per block of that many voxels; one that
// moves at most a cell a voxel (KILN_SOLID_SPEC_WINDOW_OCTAVES) loads the gradients of the
// KILN_SOLID_WINDOW_LAYERS layers a block can reach once per block.
#define KILN_SOLID_VOLUME_GROUP 8
#define KILN_SOLID_COLUMN 64
#define KILN_SOLID_COLUMN_BLOCK 3
#define KILN_SOLID_WINDOW_LAYERS (KILN_SOLID_COLUMN_BLOCK + 2)

#ifdef __cplusplus
namespace kiln::gpu {
struct SolidVolumePush {
  std::int32_t nx, ny, nz;
  std::int32_t z0;      // first slice of this dispatch
  std::int32_t slices;  // slices in this dispatch
  std::int32_t pad[3];
};
static_assert(sizeof(SolidVolumePush) == 32, "push constant layout must match GLSL std430");

// The pattern's parameters, pushed after the pass's own push constants (the atlas: after UvRasterPush,
// ShadingPass::push_words; the volume: after SolidVolumePush): not specialization constants, so that a
// new --frequency, --noise-frequency, --amplitude or --phase uses the pipeline already in the driver's
// cache (docs/benchmarks.md, "Parameters pushed"). The phase's lattice split (floor modulo 256 and
// fraction, as common/noise.glsl kiln_lattice does it) is the host's, once, not every sample's.
struct SolidParams {
  double frequency, noise_frequency, amplitude;
  double phase[3];
  std::int32_t phase_cell[3];
  float phase_fraction[3];
};
static_assert(sizeof(SolidParams) == 72, "push constant layout must match GLSL std430");
// The volume's push constants: its own, then the pattern's (104 bytes, within the 128 every device has).
struct SolidVolumePushAll {
  SolidVolumePush volume;
  SolidParams params;
};
static_assert(sizeof(SolidVolumePushAll) == 104, "push constant layout must match GLSL std430");
}  // namespace kiln::gpu
#else
struct SolidVolumePush {
  int nx, ny, nz;
  int z0;
  int slices;
  int pad0, pad1, pad2;
};
struct SolidParams {
  double frequency, noise_frequency, amplitude;
  double phase_x, phase_y, phase_z;
  int phase_cell_x, phase_cell_y, phase_cell_z;
  float phase_fraction_x, phase_fraction_y, phase_fraction_z;
};
#endif

#endif
