// kiln: a texture baker on Vulkan compute. The library's whole public interface.
//
// A caller fills a BakeRequest (every field has a documented default), calls bake(), and gets a
// BakeResult or a typed Error. The library never reads argv, prints or exits (STYLE.md 1); the
// `kiln` CLI, the tests and the benchmarks all go through these entry points.
// Conventions (texel centres, the bump formula, encodings, EXR channels): docs/conventions.md.
#pragma once

#include <array>
#include <cstdint>
#include <expected>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace kiln {

// ---------------------------------------------------------------------------------------------
// Errors

// What kind of thing went wrong; the CLI maps each to its own exit code (docs/cli.md).
enum class ErrorCode {
  usage,      // the request itself is inconsistent (bad option value, output that is also an input)
  input,      // an input file is missing, unreadable, malformed, too large or holds NaN/Inf
  device,     // no usable Vulkan device, or a Vulkan call failed
  output,     // an output could not be written (missing folder, no permission, disk full)
  cancelled,  // the progress callback asked to stop
  internal,   // a bug in kiln
};

struct Error {
  ErrorCode code = ErrorCode::internal;
  std::string file;     // the file the problem is about; empty when none
  std::string message;  // what is wrong, then "; " and what to do, e.g. "texel (3, 4) is NaN; ..."

  // "FILE: message", or the message alone when no file is involved.
  std::string describe() const;
};

std::string_view to_string(ErrorCode code);

// ---------------------------------------------------------------------------------------------
// Options (the words of docs/conventions.md)

enum class Filter { central, sobel, scharr, prewitt, central4, central6 };
enum class Wrap { repeat, clamp, mirror };
enum class NormalY { up, down };                // down: DirectX convention, stores -t.y
enum class Encoding { unorm, signed_values };   // unorm: rgb = 0.5 t + 0.5; signed: rgb = t
enum class Bitangent { vertex, pixel };         // vertex: B_k = w_k N_k x T_k interpolated (glTF, MikkTSpace)
enum class HeightChannel { first, r, g, b, a, luma };
enum class PixelFormat { half, float32 };
enum class Compression { none, rle, zips, zip, piz, pxr24, b44, b44a, dwaa, dwab };

std::string_view to_string(Filter v);
std::string_view to_string(Wrap v);
std::string_view to_string(NormalY v);
std::string_view to_string(Encoding v);
std::string_view to_string(Bitangent v);
std::string_view to_string(HeightChannel v);
std::string_view to_string(PixelFormat v);
std::string_view to_string(Compression v);

// A height field already in memory (tests, benchmarks, future bindings): row 0 is the top row,
// texel (i, j) at texels[j * width + i], heights as stored (no scaling).
struct HeightField {
  int width = 0;
  int height = 0;
  std::vector<float> texels;
  std::string name = "memory";  // shown in messages and reports in place of a file name
};

// Solid (procedural) textures (docs/conventions.md, "Solid textures"): a pattern evaluated at each
// texel's surface point (--solid) or at voxel centres (--volume).
enum class SolidSpace { world, object };  // object: the primitive's own coordinates (node transforms not applied)
std::string_view to_string(SolidSpace v);

struct SolidOptions {
  std::string pattern = "noise";   // noise, turbulence, marble, wood, stripes, rings, ramp; or FILE.glsl
  double frequency = 1.0;          // f; finite, |f| <= 1e6
  double noise_frequency = 1.0;    // g (--noise-frequency); marble's and wood's noise; finite, |g| <= 1e6
  std::array<double, 3> phase = {0.0, 0.0, 0.0};  // phi, added after scaling; finite
  double amplitude = 1.0;          // A; finite, |A| <= 1e6
  int octaves = 6;                 // turbulence octaves, 1..16
  bool absolute = false;           // turbulence sums |noise| (--abs)
  std::string colors;              // "": the raw value (channel Y); marble, wood, grey; or a table FILE
  SolidSpace space = SolidSpace::world;  // atlas only; volumes are in world units
  // Row-major 4x4 applied to the point before the pattern: p' = M (p, 1) (--transform). Identity default.
  std::array<double, 16> transform = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
};

// The default deflate level of zip and zips EXR compression (libdeflate's level 1 writes files about the
// size of OpenEXR's own default, zlib level 4, in half the time of its level 4: docs/cli.md).
inline constexpr int kDefaultZipLevel = 1;

struct BakeRequest {
  // Inputs. A height map (exactly one of height_path / height_field) for normal maps; a mesh for
  // tangents (--mesh-out).
  std::filesystem::path mesh_path;           // glTF 2.0 asset (.gltf or .glb); empty: the unit quad
  int uv_set = 0;                            // TEXCOORD_n of the mesh (--uv), 0..7
  std::string node;                          // "": the default scene; else only this node's subtree
  bool recompute_tangents = false;           // ignore valid TANGENTs of the file (--tangents recompute)
  std::filesystem::path height_path;         // height map: EXR, PNG (native), TIFF, ... (OpenImageIO module)
  std::optional<HeightField> height_field;   // in-memory alternative to height_path
  std::string analytic_height;               // or a built-in analytic field (--height analytic:NAME):
                                             //   "sines", "sines-hf", "bumps", "ramp" (docs/conventions.md)
  HeightChannel height_channel = HeightChannel::first;  // which channel holds the height
  bool invert_height = false;                // use 1 - h
  int max_size = 16384;                      // largest accepted input side in texels, checked before decoding

  // Outputs.
  std::filesystem::path normal_ts_path;      // tangent-space normal map (.exr or .png); empty: not wanted
  std::filesystem::path normal_os_path;      // object-space normal map (.exr or .png); needs a mesh or the quad
  std::filesystem::path normal_ws_path;      // world-space normal map (.exr or .png): node transforms applied
  std::filesystem::path mesh_out_path;       // the mesh with TANGENT added (.gltf or .glb); needs mesh_path
  std::filesystem::path frames_path;         // per-texel P N T mask of the mesh's atlas (.exr, float)
  std::filesystem::path solid_path;          // the solid pattern on the mesh's atlas (.exr); needs mesh_path
  std::filesystem::path volume_path;         // the solid pattern at voxel centres (.exr, slices stacked)
  std::array<int, 3> volume_resolution = {64, 64, 64};   // Nx, Ny, Nz voxels, each 1..16384
  std::array<double, 6> volume_bounds = {0, 0, 0, 1, 1, 1};  // x0, y0, z0, x1, y1, z1 (x1 != x0, ...)
  SolidOptions solid;
  int samples = 1;                           // sub-texel points per texel: 1, 4, 9 or 16
  int padding = 16;                          // texels filled around islands; -1: all; 0: none
  int output_width = 0;                      // 0: the height map's size (frames: else 1024); another size resamples
  int output_height = 0;                     //   the derivatives bilinearly at each texel centre
  PixelFormat format = PixelFormat::half;
  Compression compression = Compression::zip;
  int zip_level = kDefaultZipLevel;  // deflate level of zip and zips EXR compression: 1 fastest .. 9 smallest

  // The bake.
  float height_scale = 0.05f;   // world units per unit of h (the unit quad is 1 wide); range (-1e6, 1e6)
  Filter filter = Filter::central;
  Wrap wrap = Wrap::repeat;
  NormalY normal_y = NormalY::up;
  Encoding encoding = Encoding::unorm;
  Bitangent bitangent = Bitangent::vertex;

  // The device.
  std::string device;           // "": best device (discrete, integrated, virtual, CPU); else index or name
  bool validate = false;        // enable VK_LAYER_KHRONOS_validation and record its messages

  // Work split. 0: chosen from the device limits. Tests set small values to exercise tiling.
  int max_tile_width = 0;       // output texels per tile row
  std::int64_t max_band_texels = 0;  // output texels per band of rows handed to the writer (clamped to
                                     // the device's texel buffer limit)

  // Free text recorded in the report (the CLI passes its command line).
  std::string command_line;

  // Build pipelines (docs/pipeline.md). incremental: when every output exists and its kiln:record
  // matches (kiln's version, these options, the hash of every file the bake read), nothing is baked,
  // the outputs' modification times are set to now and the result says up_to_date.
  bool incremental = false;
  std::filesystem::path depfile_path;  // a Make-style depfile of every file the bake read; empty: none
  // The JSON report the caller writes after the bake (the CLI's --report; "-" or empty: none here): the
  // bake checks it up front as an output, against the inputs and the other outputs.
  std::filesystem::path report_path;
};

// ---------------------------------------------------------------------------------------------
// Results

struct DeviceInfo {
  int index = 0;
  std::string name;
  std::string type;              // "discrete", "integrated", "virtual", "cpu", "other"
  std::string driver_name;
  std::string driver_info;
  std::string api_version;       // "1.3.230"
  std::uint32_t vendor_id = 0;
  std::uint32_t device_id = 0;
  std::uint32_t max_workgroup_invocations = 0;
  std::uint32_t max_workgroup_size[3] = {0, 0, 0};
  std::uint32_t max_workgroup_count[3] = {0, 0, 0};
  std::uint32_t subgroup_size = 0;
  std::uint64_t max_storage_buffer_range = 0;
  std::uint32_t max_image_dimension_2d = 0;
  std::uint32_t max_texel_buffer_elements = 0;
  std::uint32_t max_push_constants_size = 0;
  bool shader_float64 = false;   // solid textures need it (the lattice split in double)
  bool usable = false;
  std::string rejected_because;  // why kiln cannot use it; empty when usable
};

struct StageReport {
  std::string name;
  bool ran = false;
  std::string reason;            // why it ran or why it was skipped
  double seconds = 0.0;          // wall time on the host (device time where stated)
  double device_seconds = -1.0;  // time measured with device timestamps; < 0 when not measured
};

// Angles between two normals, in degrees.
struct AngleStats {
  double mean_deg = 0.0;
  double p99_deg = 0.0;
  double max_deg = 0.0;
  std::uint64_t count = 0;       // texels measured
};

struct InputReport {
  std::string role;              // "height"
  std::string path;              // as given
  std::string hash;              // "xxh3-128:<32 hex digits>" of the file bytes (or of the texels)
  int width = 0;
  int height = 0;
  int channels = 0;
  std::string pixel_type;        // "uint8", "uint16", "half", "float", ...
  std::string channel_used;
};

struct OutputReport {
  std::string role;              // "normal-ts"
  std::string path;
  int width = 0;
  int height = 0;
  std::string channels;          // "RGB"
  std::string pixel_type;        // "half" or "float"
  std::string compression;
  std::uint64_t bytes = 0;
  // What the written file loses: the angle between the normal kiln computed (float32) and the normal
  // an engine decodes from the stored values (docs/conventions.md, "Error figures").
  AngleStats file_loss;
  // Normal maps baked by the mesh stage (docs/conventions.md, "Error figures"): the filter's
  // discretization estimate (its difference to the 8th-order reference stencil), the error against
  // the analytic truth (analytic heights only), and texels where a sample kept the smooth normal.
  std::optional<AngleStats> discretization;
  std::optional<AngleStats> analytic_error;
  std::uint64_t covered_texels = 0;
  std::uint64_t singular_texels = 0;
  // Solid textures: the device's values against kiln's double-precision CPU evaluation of the same
  // pattern on a lattice of texels or voxels (absolute error per channel, before the file's rounding);
  // absent for user patterns.
  struct ValueError {
    double max_abs = 0.0, mean_abs = 0.0;  // the device's values
    std::uint64_t count = 0;  // values compared
    // The same values as the file stores them (rounded to half; through a lossy codec, read back from
    // the finished file), and how: "float", "half", or e.g. "half, dwaa (read back)".
    double file_max_abs = 0.0, file_mean_abs = 0.0;
    std::string stored = "float";
  };
  std::optional<ValueError> solid_error;
  std::string pattern;  // solid textures: the pattern's name
  std::string record;   // the kiln:record in the file's header (docs/pipeline.md); JSON text
};

struct MeshReport {
  std::uint64_t primitives = 0;
  std::uint64_t triangles = 0;
  std::uint64_t primitives_with_valid_tangents = 0;  // used as they are
  std::uint64_t primitives_generated = 0;            // MikkTSpace ran
  std::uint64_t primitives_flat = 0;                 // no NORMAL: flat normals written
  std::uint64_t degenerate_triangles = 0;            // zero area or zero UV area: keep the smooth normal
};

struct BakeResult {
  std::string kiln_version;
  DeviceInfo device;
  std::vector<DeviceInfo> devices_considered;
  std::vector<InputReport> inputs;
  std::vector<OutputReport> outputs;
  std::vector<StageReport> stages;
  std::optional<MeshReport> mesh;
  std::vector<std::string> validation_messages;  // empty unless validation found problems
  int tiles = 0;
  int bands = 0;
  // The driver pipelines this bake's own device created and the host seconds the driver took to
  // create them (VulkanContext::pipeline_seconds); both 0 for a bake on a shared device (a recipe's).
  std::size_t pipelines_created = 0;
  double pipeline_seconds = 0.0;
  double seconds = 0.0;          // whole bake, host wall time
  std::string options_json;      // the options that shaped the result, as a JSON object
  std::string command_line;
  // Build pipelines (docs/pipeline.md).
  bool up_to_date = false;              // incremental and nothing to do: no output was written
  std::string incremental_reason;       // why it was baked or skipped ("" unless incremental)
  std::vector<std::string> files_read;  // every input file, as opened (the depfile's prerequisites)
};

// ---------------------------------------------------------------------------------------------
// Entry points

// Called with the stage name and its progress in [0, 1]; return false to cancel the bake. May be
// called from the thread that called bake() only.
using ProgressFn = std::function<bool(std::string_view stage, double fraction)>;

// Runs the bake the request describes. Everything is validated before any work; on error nothing is
// written (outputs go to a hidden temporary file that is linked in only when complete).
std::expected<BakeResult, Error> bake(const BakeRequest& request, const ProgressFn& progress = {});

// One Vulkan device for many bakes (`kiln bake --recipe`): created by the first bake that needs it, each
// pipeline compiled once and kept. Bakes on several threads may share it; their device work takes turns.
class SharedDevice;
std::expected<std::shared_ptr<SharedDevice>, Error> open_shared_device(const std::string& device, bool validate);
// As bake(), on the shared device (request.device and request.validate are then not used).
std::expected<BakeResult, Error> bake(const BakeRequest& request, SharedDevice& device, const ProgressFn& progress = {});

// For a program's start, before it starts any thread (it may set an environment variable): on a
// machine with no DRM render node (/dev/dri/renderD*), tells the Vulkan loader not to load Mesa's
// hardware drivers, which find their devices through one and so find none there (loading them cost
// ~10 ms of every run on the CPU-only machines: docs/benchmarks.md, "Uncompressed EXR writes, fewer
// drivers"). Does nothing where the user chose drivers through the loader's variables
// (VK_ICD_FILENAMES, VK_DRIVER_FILES, VK_ADD_DRIVER_FILES, VK_LOADER_DRIVERS_SELECT or _DISABLE).
// Returns whether it did. The kiln command calls it.
bool skip_vulkan_drivers_without_devices();

// Every Vulkan physical device, whether kiln can use it and why not.
std::expected<std::vector<DeviceInfo>, Error> list_devices(bool validate = false);

// The report of a bake as JSON (docs/report.md describes the fields).
std::string report_json(const BakeResult& result);
// Every device of list_devices() as JSON (`kiln devices --json`).
std::string devices_json(const std::vector<DeviceInfo>& devices);
// The report of a failed bake: {"status": "error", "error": {"kind", "file", "message"}}.
std::string error_report_json(const Error& error, const std::string& command_line);

// Writes `text` to `path` so that it appears only when complete (the report file of the CLI).
std::expected<void, Error> write_file_atomically(const std::filesystem::path& path, std::string_view text);

struct VersionInfo {
  std::string kiln;
  std::string vulkan_loader;   // vkEnumerateInstanceVersion
  std::string vulkan_headers;  // the headers kiln was built with
  std::string openimageio;     // the OpenImageIO module's library and path, or why it is not available
  std::string openexr;
  std::string glslang;         // the glslang that compiled kiln's shaders
  std::vector<std::string> drivers;  // "device name: driver name driver info", one per device
};
VersionInfo version_info();

// ---------------------------------------------------------------------------------------------
// Meshes (`kiln inspect`): what kiln reads from a glTF asset, validated as untrusted input.

struct MeshOptions {
  int uv_set = 0;       // TEXCOORD_n (--uv), 0..7
  std::string node;     // "": the default scene; else only the subtree of the node of this name
};

struct PrimitiveInfo {
  int mesh = 0, primitive = 0, node = 0;
  std::string node_name;
  std::string mode;                // "triangles", "triangle strip", "triangle fan"
  std::uint64_t vertices = 0, triangles = 0;
  bool has_normals = false;        // without NORMAL the normals are flat
  bool has_tangents = false;       // TANGENT present (and used: NORMAL present)
};

struct MeshInfo {
  std::string file;
  std::vector<PrimitiveInfo> primitives;
  std::uint64_t triangles = 0;
  std::vector<std::string> notes;  // what was skipped and why
};

std::expected<MeshInfo, Error> inspect_mesh(const std::filesystem::path& file, const MeshOptions& options = {});
std::string mesh_info_json(const MeshInfo& info);

// ---------------------------------------------------------------------------------------------
// Benchmarks (`kiln bench`): run time against error, printed side by side.

struct BenchOptions {
  bool quick = false;                 // a smaller suite that runs in well under a minute
  bool full = false;                  // adds the 16384² bake
  bool blender = true;                // Blender rows on the Pareto planes when `blender` is on PATH
  std::filesystem::path compare;      // a former bench.json: mark what got slower or less accurate
  std::string only;                   // comma-separated words: run only the sections whose names hold one
  std::filesystem::path work_dir;     // scratch folder for inputs and outputs (created)
  std::filesystem::path kiln_exe;     // the kiln executable, timed as whole processes
  std::string device;
  bool validate = false;
};

struct BenchRow {
  std::string name;        // what was measured
  std::string config;      // its configuration (filter, size, ...)
  double seconds = 0.0;    // -1: not run
  double mtexel_per_s = 0.0;
  double peak_rss_mib = 0.0;
  AngleStats error;        // against analytic truth where the input is analytic
  std::string note;
  std::string tool = "kiln";        // who baked it: "kiln", or "blender" on a Pareto plane
  std::string plane;                 // the time-vs-error plane (case) it is a point of; empty: none
  double cpu_seconds = -1.0;         // user + system CPU of a whole process (-1: not measured)
  double compute_seconds = -1.0;     // the device stage's own time within it (-1: not measured)
  int runs = 1;                      // how many timed runs `seconds` is the best of
  double spread = 0.0;               // (slowest - fastest) / fastest over those runs
};

struct BenchResult {
  std::vector<BenchRow> rows;
  std::string machine;     // device and CPU description
  std::vector<std::string> summary;  // verdicts (Pareto dominance, --compare) and notes, a line each
  int regressions = 0;               // with --compare: configurations slower or less accurate
};

std::expected<BenchResult, Error> run_bench(const BenchOptions& options,
                                            const std::function<void(const BenchRow&)>& on_row = {});

}  // namespace kiln
