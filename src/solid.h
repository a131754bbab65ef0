// solid: solid (procedural) textures (docs/conventions.md, "Solid textures"): Perlin's improved noise
// (Perlin 2002), turbulence, marble, wood, stripes, rings, ramp and user GLSL patterns, evaluated on the
// device at voxel centres of a volume (solid_volume.comp) or at the surface points of a mesh's atlas (a
// uv_raster shading pass, solid.comp), with the lattice split in double so that the pattern survives
// far from the origin. A CPU evaluation in double of the same definitions gives the report's figure.
#pragma once

#include <glm/vec3.hpp>

#include <array>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "gltf_scene.h"
#include "kiln/kiln.h"
#include "solid_layout.h"
#include "uv_raster.h"
#include "vk_context.h"

namespace kiln {

// One entry of a colour table: a position in [0, 1] and a linear RGBA colour.
struct ColorEntry {
  double position = 0.0;
  std::array<double, 4> rgba = {0, 0, 0, 1};
};

// A user pattern (`--pattern FILE.glsl`) checked and compiled for the targets a bake needs.
struct UserPattern {
  std::string name;                   // the file as given: messages name it
  bool rgba = false;                  // vec4 pattern(vec3 p); else float pattern(vec3 p)
  std::vector<std::uint32_t> atlas;   // SPIR-V of the atlas shading pass (empty: not asked)
  std::vector<std::uint32_t> volume;  // SPIR-V of the volume shader (empty: not asked)
};

// The request's solid options, validated and resolved: pattern id, colour table, stored channels.
struct ResolvedSolid {
  SolidOptions options;
  int pattern_id = 0;              // KILN_PATTERN_* (compute/solid_layout.h)
  std::string pattern_name;        // "marble", or the user file's name
  std::string colors_name;         // "" none, "marble", ..., or the table file's name
  std::vector<ColorEntry> colors;  // empty: the raw value is stored
  bool table_alpha = false;        // the table file gives alpha: RGBA is stored
  bool signed_value = false;       // the value is in [-1, 1] (noise, turbulence without --abs, marble)
  UserPattern user;                // pattern_id == KILN_PATTERN_USER
  int channels = 1;                // stored per texel: 1 (Y), 3 (RGB) or 4 (RGBA)
};

enum class SolidTarget { atlas, volume };

// Validates the options (ErrorCode::usage), reads a colour-table file and a user pattern file
// (ErrorCode::input, with the user's file and line for GLSL errors) and compiles the user pattern for
// `targets`. Throws Failure.
ResolvedSolid resolve_solid(const SolidOptions& options, std::span<const SolidTarget> targets);

// The built-in colour tables: "marble", "wood", "grey"; empty for another name.
std::vector<ColorEntry> builtin_color_table(const std::string& name);
// Parses a colour-table file's text (docs/conventions.md, "Colour tables"). Throws Failure(input).
std::vector<ColorEntry> parse_color_table(const std::string& text, const std::string& file, bool& has_alpha);

// Whether the shader unrolls turbulence's octave loop for `octaves` octaves at `samples` points a texel
// (a volume's voxel: 1): when octaves x samples <= KILN_SOLID_UNROLL_LIMIT. Unrolled, an octave's table
// loads start while the one before computes (the 2048² 6-octave atlas ~x0.89 of the device time, a
// 4-sample marble atlas ~x0.74), but every sample of the unrolled sample loop holds all the octaves, and
// the driver's first compile of the pipeline grows with their product (lavapipe: 6 octaves at 16 samples
// 7.5 s instead of 0.4 s): docs/benchmarks.md, "Octaves unrolled".
bool solid_unrolls_octaves(int octaves, int samples);

// The specialization constants of a resolved pattern (compute/solid_layout.h): what the pattern is and
// the shape of its work, its octave loop unrolled or not (solid_unrolls_octaves), not its parameters.
std::vector<SpecializationConstant> solid_constants(const ResolvedSolid& solid, bool unroll_octaves);
// The pattern's parameters (f, g, A, phi and the phase's lattice split) as the atlas pass and the volume
// push them (compute/solid_layout.h gpu::SolidParams), and the specialization constant that says whether
// the phase is zero (then the shader folds it away) for `constants`.
gpu::SolidParams solid_params(const ResolvedSolid& solid, std::vector<SpecializationConstant>& constants);
// The atlas shading pass's shader, specialization constants and push words (gpu::SolidParams), for
// `samples` points a texel; unroll_octaves -1: as solid_unrolls_octaves says, else 0 or 1. The bake and
// the pipeline prepared while the inputs are read both take it from here, so they are the same pipeline.
ShadingPass solid_atlas_shading(const ResolvedSolid& solid, int samples, int unroll_octaves = -1);

// kiln's own CPU evaluation in double of what the device stores at point p (after the transform): the
// raw value in [0] (no table) or the table's RGBA. Not defined for user patterns.
std::array<double, 4> solid_value_cpu(const ResolvedSolid& solid, const glm::dvec3& p);
// Perlin's improved noise in double (his reference implementation).
double perlin_noise_cpu(double x, double y, double z);

// Folds |device - cpu| into an error figure.
struct ValueErrorAccumulator {
  double max_abs = 0.0, sum_abs = 0.0;
  std::uint64_t count = 0;
  void add(double device, double cpu);
  OutputReport::ValueError figure() const;
};

// One checked texel (voxel) of a solid output: its index in the file's pixels (row-major), the device's
// values at the checked point, kiln's CPU evaluation there, and the values the file is written from (a
// supersampled atlas texel's mean; a voxel's are `device`).
struct SolidCheck {
  std::uint64_t texel = 0;
  std::array<float, 4> device{};
  std::array<double, 4> cpu{};
  std::array<float, 4> written{};
};

// Whether `compression` may change a value of `format` (the file's values are then read back).
bool lossy_compression(Compression compression, PixelFormat format);

// The error figure of `checks` (their first `channels` values): the device's values and, as the file
// stores them, the device's values plus what the file changes of the values it is written from (their
// rounding to `format`, or with `written`, the finished file of a lossy `compression`, the values read
// back from it minus them). Throws Failure.
OutputReport::ValueError solid_error_figure(std::vector<SolidCheck> checks, std::size_t channels, PixelFormat format,
                                            Compression compression, const std::filesystem::path* written);

// ---------------------------------------------------------------------------------------------
// Volumes

struct SolidVolumeJob {
  const ResolvedSolid* solid = nullptr;
  std::array<int, 3> resolution = {64, 64, 64};
  std::array<double, 6> bounds = {0, 0, 0, 1, 1, 1};
  std::int64_t max_chunk_bytes = 0;  // 0: min(16 MiB, the device's storage buffer range)
  int check_voxels = 4096;           // about this many voxels are checked against the CPU evaluation
  bool columns = true;               // false: voxel by voxel even where columns apply (tests compare them)
};

struct SolidVolumeStats {
  double device_seconds = -1;  // sum of the dispatches' timestamps; -1 unsupported
  int chunks = 0;
  bool columns = false;  // columns of KILN_SOLID_COLUMN voxels along z shared their lattice lookups
  std::uint32_t block_octaves = 0;  // of the columns, bit I - 1: octave I blended once a block of points
  std::uint32_t window_octaves = 0;  // bit I - 1: octave I's gradients loaded once a block (blended a point)
  OutputReport::ValueError error;   // the device's values at `checks` (as floats)
  std::vector<SolidCheck> checks;   // the checked voxels (texel: the voxel's index, the file's pixel)
};

// Calls `sink(z0, slices, voxels)` for consecutive chunks of whole slices in increasing z; `voxels` holds
// channels floats per voxel, slice by slice, rows of Nx (the file's layout). Throws Failure.
using VolumeSink = std::function<void(int z0, int slices, const float* voxels)>;
SolidVolumeStats bake_solid_volume(VulkanContext& context, const SolidVolumeJob& job, const VolumeSink& sink);

// The centre of voxel index i of N over [a, b]: a + (i + 0.5) (b - a) / N.
inline double voxel_centre(double a, double b, int n, int i) { return a + (double(i) + 0.5) * ((b - a) / double(n)); }

// ---------------------------------------------------------------------------------------------
// Atlas of a mesh

struct SolidAtlasInputs;

struct SolidAtlasJob {
  const Scene* scene = nullptr;
  const ResolvedSolid* solid = nullptr;
  int width = 1024, height = 1024;
  int samples = 1;
  int padding = 16;
  std::int64_t max_band_texels = 0;
  bool check = true;  // texels on the KILN_SOLID_CHECK_EVERY lattice are checked against the CPU
  int unroll_octaves = -1;  // -1: solid_unrolls_octaves(octaves, samples); 0 or 1 forces it (tests)
  TexelVector* prepared_map = nullptr;  // FrameOptions::prepared_map (prepare_solid_map)
  SolidAtlasInputs* inputs = nullptr;   // prepare_solid_atlas's for this job (consumed); made here when unset
  // FrameOptions::band_sink (padding 0..kMaxStreamedPadding): the rows, 1 + channels floats a texel, go there
  // as they become final; the map stays empty.
  std::function<void(int y0, int rows, const float* texels)> band_sink;
};

// The host's half of an atlas bake, which needs no device: each triangle's UVs and pattern-space
// corners (KILN_SOLID_ATTRIBUTE_TEXELS texels, compute/solid_layout.h), and the raster's tile lists, so
// that a caller can make them on a core that would otherwise wait for the device to start.
struct SolidAtlasInputs {
  std::vector<RasterTriangle> triangles;
  std::vector<std::array<std::array<float, 4>, KILN_SOLID_ATTRIBUTE_TEXELS>> attributes;
  RasterBinsPtr bins;
};
// Throws Failure (a triangle that cannot be rasterized, named in the mesh's file).
SolidAtlasInputs prepare_solid_atlas(const SolidAtlasJob& job);

// The most check points an atlas keeps (SolidAtlasResult::checks): larger atlases check a sparser lattice.
inline constexpr std::size_t kMaxSolidChecks = std::size_t(1) << 18;

// A texel of the check lattice as the device wrote it: its first covered sample's point and value.
struct SolidCheckPoint {
  glm::dvec3 point;
  std::array<float, 4> value;    // at `point`
  std::array<float, 4> written;  // the texel's (the mean over its covered samples), as the map holds it
  int x = 0, y = 0;              // the texel
  std::array<double, 4> cpu{};   // solid_value_cpu at `point`, worked out as the band came in
};

struct SolidAtlasResult {
  FrameMap map;  // 1 + channels floats a texel: the mask, then the output's channels (compute/solid_layout.h)
  // The covered texels of the KILN_SOLID_CHECK_EVERY lattice, or of every k-th of its rows and columns
  // where it has more than kMaxSolidChecks texels (none for user patterns or without job.check), for
  // solid_atlas_error: collected with kiln's CPU evaluation as each band comes in, on the host while the
  // device computes the next band (nothing is left of it after the last band: it was 20 ms of a 2048^2
  // turbulence atlas there).
  std::vector<SolidCheckPoint> checks;
  bool checked = false;  // the pattern has a CPU reference and job.check was set
};

// Throws Failure.
SolidAtlasResult bake_solid_atlas(VulkanContext& context, const SolidAtlasJob& job);

// The texels between checked ones along each axis of a width x height atlas: KILN_SOLID_CHECK_EVERY
// times the smallest k that keeps the checked lattice to kMaxSolidChecks texels (a 2048^2 atlas checks
// every 7th, 85k; 16384^2 every 35th, 220k, not 5.5M: 219 MB and ~1 s of CPU).
int solid_check_stride(int width, int height);

// The device's values at `atlas.checks` against kiln's CPU evaluation in double; absent when the atlas
// was not checked (a user pattern).
std::optional<OutputReport::ValueError> solid_atlas_error(const ResolvedSolid& solid, const SolidAtlasResult& atlas);
// `atlas.checks` with kiln's CPU evaluation, each at its texel of a `width`-wide file, with the map's
// values there (the mean over the texel's samples) as the values written.
std::vector<SolidCheck> solid_atlas_checks(const SolidAtlasResult& atlas, int width);

// ---------------------------------------------------------------------------------------------
// The bake's outputs (--volume, --solid): validated in validate_solid_request, written here.

// The most voxels of one --volume (1024^3): usage errors above it (validate_solid_request).
inline constexpr std::uint64_t kMaxVolumeVoxels = std::uint64_t(1) << 30;

void validate_solid_request(const BakeRequest& request);

struct SolidOutcome {
  OutputReport output;
  double bake_seconds = 0.0, write_seconds = 0.0, device_seconds = -1.0;
  std::string detail;  // for the stage's reason
};

SolidOutcome write_solid_volume(VulkanContext& context, const BakeRequest& request, const ResolvedSolid& solid);
// `device_done`, when set, is called once the device work is over: before the file is written, or, for
// an atlas without padding (its rows written as the bands finish), before the file is finished;
// `prepared_map`, when set, is prepare_solid_map's memory for the atlas's map.
// `inputs`, when set, is prepare_solid_atlas(solid_atlas_job(request, solid, scene))'s.
SolidOutcome write_solid_atlas(VulkanContext& context, const BakeRequest& request, const ResolvedSolid& solid,
                               const Scene& scene, const std::string& mesh_hash,
                               const std::function<void()>& device_done = {}, TexelVector* prepared_map = nullptr,
                               SolidAtlasInputs* inputs = nullptr);
// The atlas job of a request (write_solid_atlas's).
SolidAtlasJob solid_atlas_job(const BakeRequest& request, const ResolvedSolid& solid, const Scene& scene);

// Zeroed, touched memory for the map of the request's atlas (FrameOptions::prepared_map), or with a
// padding the raster streams (up to kMaxStreamedPadding) for its ring of rows (none without padding,
// which keeps no rows): its page faults taken while the device starts on another thread, not during the
// bands.
TexelVector prepare_solid_map(const BakeRequest& request, const ResolvedSolid& solid);

// A user pattern compiled with glslang for `target`, once proven to read nothing but its argument
// (src/solid_user.cpp): the module, and whether pattern() returns vec4 (else float). Throws
// Failure(ErrorCode::input) with "FILE:LINE: message" or "FILE: message". Check the text first
// (check_user_pattern): its messages are the clearer.
struct UserPatternCode {
  std::vector<std::uint32_t> spirv;
  bool rgba = false;
};
UserPatternCode compile_user_pattern(const std::string& name, const std::string& source, SolidTarget target);
// Why `source` may not be used as a pattern, as "FILE:LINE: message"; empty when it may.
std::string check_user_pattern(const std::string& name, const std::string& source);

}  // namespace kiln
