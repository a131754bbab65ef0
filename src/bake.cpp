// bake: the library's entry point. Validates the whole request before any work, runs the plan's
// stages, and turns every internal failure into a returned Error.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <future>
#include <mutex>
#include <cmath>
#include <new>
#include <system_error>

#include <nlohmann/json.hpp>

#include "exr_writer.h"
#include "frames_output.h"
#include "gltf_scene.h"
#include "gltf_writer.h"
#include "mesh_frames.h"
#include "height_derivatives.h"
#include "mesh_normal.h"
#include "normal_outputs.h"
#include "analytic.h"
#include "bake_record.h"
#include "failure.h"
#include "hash.h"
#include "height_map.h"
#include "height_normal.h"
#include "image_read.h"
#include "kiln/kiln.h"
#include "kiln_version.h"
#include "output_file.h"
#include "png_writer.h"
#include "plan.h"
#include "solid.h"
#include "solid_layout.h"
#include "vk_context.h"
#include "file_names.h"
#include "stopwatch.h"

namespace kiln {

// One device for many bakes (kiln.h): a bake holds `turn` from its first device use to its end, so that
// bakes on other threads read and decode their inputs meanwhile. The context is created by the first
// bake that needs it: a recipe whose bakes are all up to date starts no Vulkan.
class SharedDevice {
 public:
  VulkanContextOptions options;
  std::unique_ptr<VulkanContext> context;
  std::mutex turn;
  double setup_seconds = 0.0;
  VulkanContext& get() {  // with `turn` held
    if (!context) {
      const auto t = std::chrono::steady_clock::now();
      context = VulkanContext::create(options);
      setup_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
    }
    return *context;
  }
};

namespace {

namespace fs = std::filesystem;
// Same file, whether or not the output exists yet.
bool same_file(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec)) return fs::equivalent(a, b, ec);
  return fs::weakly_canonical(fs::absolute(a, ec), ec) == fs::weakly_canonical(fs::absolute(b, ec), ec);
}

bool normal_maps_asked(const BakeRequest& r) {
  return !r.normal_ts_path.empty() || !r.normal_os_path.empty() || !r.normal_ws_path.empty();
}

// A file the bake writes, and how its option is named in a message.
struct WrittenFile {
  fs::path path;
  std::string what;
};

std::vector<WrittenFile> written_files(const BakeRequest& r) {
  std::vector<WrittenFile> files;
  const std::pair<const fs::path*, const char*> all[] = {
      {&r.normal_ts_path, "--normal-ts"}, {&r.normal_os_path, "--normal-os"}, {&r.normal_ws_path, "--normal-ws"},
      {&r.frames_path, "--frames"},
      {&r.solid_path, "--solid"},         {&r.volume_path, "--volume"},       {&r.mesh_out_path, "--mesh-out"},
      {&r.depfile_path, "--depfile"},     {&r.report_path, "--report"}};
  for (const auto& [path, what] : all)
    if (!path->empty() && *path != "-") files.push_back({*path, what});
  // A .gltf's baked normal texture is a sibling PNG (docs/meshes.md): when the tangent-space map has
  // glTF's conventions.
  if (lower_extension(r.mesh_out_path) == ".gltf" && !r.normal_ts_path.empty() && r.encoding == Encoding::unorm &&
      r.normal_y == NormalY::up && r.bitangent == Bitangent::vertex)
    files.push_back({normal_texture_path(r.mesh_out_path, {}), "--mesh-out normal texture"});
  return files;
}

// No file the bake writes is one it reads or another it writes: either would be lost.
void check_files_are_distinct(const BakeRequest& r) {
  const std::vector<WrittenFile> written = written_files(r);
  std::vector<WrittenFile> read;
  if (!r.mesh_path.empty()) read.push_back({r.mesh_path, "mesh"});
  if (!r.height_path.empty()) read.push_back({r.height_path, "height map"});
  if (!r.solid.pattern.empty() && lower_extension(r.solid.pattern) == ".glsl") read.push_back({r.solid.pattern, "pattern"});
  if (!r.solid.colors.empty() && builtin_color_table(r.solid.colors).empty())
    read.push_back({r.solid.colors, "colour table"});
  for (std::size_t k = 0; k < written.size(); ++k) {
    for (const WrittenFile& in : read)
      if (same_file(in.path, written[k].path))
        fail(ErrorCode::usage, written[k].path.string(),
             "is also the " + in.what + " input (" + written[k].what + "); choose another output name");
    for (std::size_t before = 0; before < k; ++before)
      if (same_file(written[before].path, written[k].path))
        fail(ErrorCode::usage, written[k].path.string(),
             "is both the " + written[before].what + " and the " + written[k].what + " output; choose another name");
  }
}

// Normal maps and frames are data, and their reports say what the file loses: its rounding, measured
// exactly. A lossy codec would lose degrees that no figure measured (b44 on a normal map: up to 6 degrees
// against 0.04 for the half rounding), so those outputs refuse it. Solid textures (colour) may use one.
void check_lossless_data(const BakeRequest& r) {
  const bool lossy_half = r.compression == Compression::b44 || r.compression == Compression::b44a ||
                          r.compression == Compression::dwaa || r.compression == Compression::dwab;
  const bool lossy_float = lossy_half || r.compression == Compression::pxr24;  // pxr24 keeps 24 of 32 bits
  const bool float_maps = r.format == PixelFormat::float32;
  for (const auto& [path, what] : {std::pair{&r.normal_ts_path, "normal map"}, std::pair{&r.normal_os_path, "normal map"},
                                   std::pair{&r.normal_ws_path, "normal map"}, std::pair{&r.frames_path, "frames file"}}) {
    if (path->empty() || lower_extension(*path) != ".exr") continue;
    const bool is_float = float_maps || path == &r.frames_path;  // frames are always float
    if (is_float ? lossy_float : lossy_half)
      fail(ErrorCode::usage, path->string(),
           std::string("--compression ") + std::string(to_string(r.compression)) + " is lossy, and a " + what +
               " is data whose loss kiln measures; use zip (the default), zips, piz, rle or none" +
               (is_float ? "" : " (or pxr24, lossless for half)"));
  }
}

bool is_image_output(const fs::path& p) {
  const std::string e = lower_extension(p);
  return e == ".exr" || e == ".png";
}

void validate_size_and_samples(const BakeRequest& r) {
  if (r.samples != 1 && r.samples != 4 && r.samples != 9 && r.samples != 16)
    fail(ErrorCode::usage, "", "--samples must be 1, 4, 9 or 16");
  if (r.padding < -1 || r.padding > 4096) fail(ErrorCode::usage, "", "--padding must be all or 0..4096");
  const bool size_given = r.output_width != 0 || r.output_height != 0;
  if (size_given && (r.output_width < 1 || r.output_height < 1 || r.output_width > kMaxSideLimit ||
                     r.output_height > kMaxSideLimit))
    fail(ErrorCode::usage, "",
         "--size " + std::to_string(r.output_width) + "x" + std::to_string(r.output_height) +
             ": each side must be within [1, " + std::to_string(kMaxSideLimit) + "]");
}

void validate_request(const BakeRequest& r) {
  if (r.zip_level < 1 || r.zip_level > 9)
    fail(ErrorCode::usage, "", "--zip-level must be within [1, 9], not " + std::to_string(r.zip_level));
  const bool ts = !r.normal_ts_path.empty(), os = !r.normal_os_path.empty() || !r.normal_ws_path.empty();
  const bool normals = ts || os;
  const bool mesh_out = !r.mesh_out_path.empty();
  const bool frames = !r.frames_path.empty();
  const bool solid = !r.solid_path.empty() || !r.volume_path.empty();
  if (!normals && !mesh_out && !frames && !solid)
    fail(ErrorCode::usage, "",
         "nothing to bake; ask for an output such as --normal-ts OUT.exr, --frames OUT.exr, --mesh-out OUT.glb, "
         "--solid OUT.exr or --volume OUT.exr");
  validate_solid_request(r);
  check_files_are_distinct(r);
  check_lossless_data(r);
  if (frames) {
    if (r.mesh_path.empty()) fail(ErrorCode::usage, r.frames_path.string(), "needs a mesh; pass --mesh FILE");
    if (lower_extension(r.frames_path) != ".exr")
      fail(ErrorCode::usage, r.frames_path.string(), "frames are written as OpenEXR; give a name ending in .exr");
  }
  validate_size_and_samples(r);
  if (mesh_out && r.mesh_path.empty())
    fail(ErrorCode::usage, r.mesh_out_path.string(), "needs a mesh to write; pass --mesh FILE");
  if (r.uv_set < 0 || r.uv_set > 7) fail(ErrorCode::usage, "", "--uv must be within [0, 7]");
  if (mesh_out) {
    const std::string e = lower_extension(r.mesh_out_path);
    if (e != ".gltf" && e != ".glb")
      fail(ErrorCode::usage, r.mesh_out_path.string(), "meshes are written as glTF; give a name ending in .gltf or .glb");
  }
  if (!normals) return;
  const int sources = int(!r.height_path.empty()) + int(r.height_field.has_value()) + int(!r.analytic_height.empty());
  if (sources == 0) fail(ErrorCode::usage, "", "no height map given; pass --height FILE (or --height analytic:NAME)");
  if (sources > 1) fail(ErrorCode::usage, "", "more than one height source was given; pass one");
  if (!r.analytic_height.empty() && !parse_analytic_field(r.analytic_height)) {
    std::string names;
    for (AnalyticField f : analytic_fields()) names += (names.empty() ? "" : ", ") + std::string(analytic_field_name(f));
    fail(ErrorCode::usage, "", "unknown analytic height '" + r.analytic_height + "'; the built-in fields are " + names);
  }
  for (const fs::path* out : {&r.normal_ts_path, &r.normal_os_path, &r.normal_ws_path}) {
    if (out->empty()) continue;
    if (!is_image_output(*out))
      fail(ErrorCode::usage, out->string(), "normal maps are written as OpenEXR or 16-bit PNG; give a name ending in .exr or .png");
  }
  if (ts && lower_extension(r.normal_ts_path) == ".png" && r.encoding == Encoding::signed_values)
    fail(ErrorCode::usage, r.normal_ts_path.string(),
         "PNG stores only values in [0, 1]; use --encoding unorm, or an .exr output for signed values");
  if (!std::isfinite(r.height_scale) || std::fabs(r.height_scale) > 1e6f)
    fail(ErrorCode::usage, "", "--height-scale must be finite and within [-1e6, 1e6]");
  if (r.max_size < 1 || r.max_size > kMaxSideLimit)
    fail(ErrorCode::usage, "", "--max-size must be within [1, " + std::to_string(kMaxSideLimit) + "]");
}

nlohmann::json options_json(const BakeRequest& r, int out_w, int out_h, std::string_view tangents) {
  return {
      {"height_scale", r.height_scale},
      {"filter", to_string(r.filter)},
      {"wrap", to_string(r.wrap)},
      {"normal_y", to_string(r.normal_y)},
      {"encoding", to_string(r.encoding)},
      {"invert_height", r.invert_height},
      {"height_channel", to_string(r.height_channel)},
      {"size", {out_w, out_h}},
      {"format", to_string(r.format)},
      {"compression", to_string(r.compression)},
      {"zip_level", r.zip_level},
      {"max_size", r.max_size},
      {"samples", r.samples},
      {"padding", r.padding},
      {"bitangent", to_string(r.bitangent)},
      {"uv_set", r.uv_set},
      {"tangents", tangents},
      {"outputs",
       {{"normal_ts", !r.normal_ts_path.empty()},
        {"normal_os", !r.normal_os_path.empty()},
        {"normal_ws", !r.normal_ws_path.empty()}}},
  };
}

// What shaped a solid texture (--solid, --volume), for the report's options.
nlohmann::json solid_options_json(const BakeRequest& r, const ResolvedSolid& solid) {
  const SolidOptions& o = solid.options;
  nlohmann::json j = {
      {"pattern", solid.pattern_name},
      {"frequency", o.frequency},
      {"noise_frequency", o.noise_frequency},
      {"phase", o.phase},
      {"amplitude", o.amplitude},
      {"octaves", o.octaves},
      {"abs", o.absolute},
      {"colors", solid.colors_name.empty() ? "none" : solid.colors_name},
      {"transform", o.transform},
      {"format", to_string(r.format)},
      {"compression", to_string(r.compression)},
      {"zip_level", r.zip_level},
  };
  if (!r.solid_path.empty())
    j["atlas"] = {{"space", to_string(o.space)},
                  {"size", {r.output_width ? r.output_width : 1024, r.output_height ? r.output_height : 1024}},
                  {"samples", r.samples},
                  {"padding", r.padding},
                  {"uv_set", r.uv_set}};
  if (!r.volume_path.empty())
    j["volume"] = {{"resolution", r.volume_resolution}, {"bounds", r.volume_bounds}};
  return j;
}

ExrAttribute text(std::string name, std::string value) {
  return {ExrAttribute::Kind::string, std::move(name), std::move(value), 0.0f, 0};
}
ExrAttribute number(std::string name, float value) {
  return {ExrAttribute::Kind::float32, std::move(name), {}, value, 0};
}
ExrAttribute integer(std::string name, int value) {
  return {ExrAttribute::Kind::int32, std::move(name), {}, 0.0f, value};
}

// The sizes of a mesh normal bake, known before its inputs are read: the height map's (from its header,
// which load_height reads again: it is small) and the output's (--size, else the height map's). Zero
// where unknown (a file that cannot be opened: load_height reports it).
struct EarlySizes {
  int height_width = 0, height_height = 0, width = 0, height = 0;
};
EarlySizes early_sizes(const BakeRequest& request) {
  EarlySizes s;
  if (!request.analytic_height.empty()) {
    s.width = s.height_width = request.output_width ? request.output_width : 1024;
    s.height = s.height_height = request.output_height ? request.output_height : 1024;
    return s;
  }
  if (request.height_field) {
    s.height_width = request.height_field->width;
    s.height_height = request.height_field->height;
  } else {
    std::error_code ec;
    if (fs::is_regular_file(request.height_path, ec)) {  // not a FIFO: opening it would block
      try {
        const ImageHeader header = open_image(request.height_path, "height map")->header();
        s.height_width = header.width;
        s.height_height = header.height;
      } catch (const std::exception&) {
      }
    }
  }
  s.width = request.output_width ? request.output_width : s.height_width;
  s.height = request.output_height ? request.output_height : s.height_height;
  return s;
}

// The mesh, handed from the thread that reads it to the one that prepares the pipelines (whose
// KILN_SPEC_ALL_SMALL depends on its UVs): null when no mesh is read. Given at most once; `give` again is a
// no-op, so that the reader can give null on any way out and the preparing thread never waits forever.
class SceneHandoff {
 public:
  void give(const Scene* scene) {
    if (given_) return;
    given_ = true;
    promise_.set_value(scene);
  }
  std::shared_future<const Scene*> future() const { return future_; }

 private:
  std::promise<const Scene*> promise_;
  std::shared_future<const Scene*> future_ = promise_.get_future().share();
  bool given_ = false;
};

// Every triangle of the scene small at a width x height raster of the bakes' tiles (uv_triangles_small,
// primitive by primitive).
bool scene_uvs_small(const Scene& scene, int width, int height) {
  return std::all_of(scene.primitives.begin(), scene.primitives.end(), [&](const ScenePrimitive& p) {
    return uv_triangles_small(p.uvs, p.indices, width, height, FrameOptions{}.max_tile);
  });
}

// The size of --frames and --solid (their default 1024 when --size is not given).
int raster_width(const BakeRequest& r) { return r.output_width ? r.output_width : 1024; }
int raster_height(const BakeRequest& r) { return r.output_height ? r.output_height : 1024; }

// What a device thread compiles while the inputs are read: the pipelines this bake will most likely use
// (a guess from the request, early_sizes and the mesh's UVs once `scene` is given; a bake that turns out
// otherwise compiles its own later).
void prepare_pipelines(VulkanContext& context, const BakeRequest& request, const EarlySizes& sizes, bool mesh_normals,
                       const ResolvedSolid* solid, const std::shared_future<const Scene*>& scene) {
  // KILN_SPEC_ALL_SMALL as the rasterizer will decide it; mesh normals with no mesh bake the unit quad.
  auto all_small = [&](int width, int height) {
    if (const Scene* s = scene.get()) return scene_uvs_small(*s, width, height);
    return scene_uvs_small(unit_quad_scene(), width, height);
  };
  const bool atlas_asked = solid && !request.solid_path.empty(), frames_asked = !request.frames_path.empty();
  // --solid and --frames share the raster size: one scan of the UVs for both.
  const bool raster_small = (atlas_asked || frames_asked) && all_small(raster_width(request), raster_height(request));
  if (atlas_asked) {  // the atlas pass, as bake_solid_atlas makes it
    shading_pipeline(context, solid_atlas_shading(*solid, request.samples), request.samples, true, raster_small);
  }
  if (frames_asked) {
    ShadingPass frames;
    frames.shader = ShaderId::uv_raster_frames;
    shading_pipeline(context, frames, request.samples, true, raster_small);
  }
  if (mesh_normals && sizes.width > 0 && sizes.height > 0) {
    MeshNormalJob guess = mesh_normal_options(request);  // as write_mesh_normal_maps bakes, with the sizes
    if (!request.analytic_height.empty()) guess.height.analytic = parse_analytic_field(request.analytic_height);
    guess.height.width = sizes.height_width;
    guess.height.height = sizes.height_height;
    guess.height.scale = request.invert_height ? -double(request.height_scale) : double(request.height_scale);
    guess.width = sizes.width;
    guess.height_texels = sizes.height;
    prepare_mesh_normal_pipeline(context, guess, all_small(sizes.width, sizes.height));
  }
}

BakeResult run_bake(const BakeRequest& request, const ProgressFn& progress, SharedDevice* shared) {
  // The shared device's turn: taken by the first stage that needs the device, given back (release_device)
  // as soon as that stage's device work is over (before its file is written, but for a --solid atlas
  // whose rows are written as they become final: src/solid.cpp streams_rows), taken again by a later
  // stage that needs the device. Released at the end in any case, after every device object is gone.
  std::unique_lock<std::mutex> turn;
  const Clock::time_point start = Clock::now();
  validate_request(request);
  // Every file the bake will write can be written, before any work (the report too, which the caller
  // writes after the outputs are in place: a report that cannot be written must not leave them behind).
  for (const WrittenFile& w : written_files(request)) check_output_location(w.path);
  // Solid textures: the pattern (a user pattern compiled, its errors against the user's file and
  // line) and the colour table resolved before any work.
  std::optional<ResolvedSolid> solid;

  BakeResult result;
  result.kiln_version = KILN_VERSION_STRING;
  result.command_line = request.command_line;
  if (request.incremental) {  // docs/pipeline.md: the records of the existing outputs decide
    UpToDate u = check_up_to_date(request);
    result.incremental_reason = u.reason;
    if (u.up_to_date) {
      touch_outputs(request);
      for (const fs::path& f : u.files) result.files_read.push_back(f.string());
      if (!request.depfile_path.empty()) write_depfile(request.depfile_path, output_paths(request), u.files);
      result.up_to_date = true;
      result.seconds = seconds_since(start);
      return result;
    }
  }
  ScopedBakeRecord record(request);  // every file read from here on is noted and hashed
  // Every output (and the depfile) stays an unnamed file until the end, when all are put in place
  // together: a bake that fails or is cancelled after one of its outputs leaves the older files as they were.
  ScopedCommit outputs;
  if (!request.solid_path.empty() || !request.volume_path.empty()) {
    std::vector<SolidTarget> targets;
    if (!request.solid_path.empty()) targets.push_back(SolidTarget::atlas);
    if (!request.volume_path.empty()) targets.push_back(SolidTarget::volume);
    solid = resolve_solid(request.solid, targets);
  }
  std::vector<PlannedStage> plan = plan_bake(request);
  auto stage = [&](std::string_view name) -> StageReport& {
    for (StageReport& s : result.stages)
      if (s.name == name) return s;
    throw Failure(Error{ErrorCode::internal, "", "unknown stage " + std::string(name)});
  };
  for (const PlannedStage& p : plan) result.stages.push_back({p.name, p.run, p.reason, 0.0, -1.0});
  auto report_progress = [&](std::string_view name, double fraction) {
    if (progress && !progress(name, fraction)) fail(ErrorCode::cancelled, "", "cancelled");
  };

  // The mesh: read, then tangent frames (the file's own when valid); written back after the bakes, so
  // that --mesh-out can carry the normal map.
  std::optional<Scene> scene;
  std::vector<PrimitiveFrames> frames;
  std::unique_ptr<VulkanContext> context;
  VulkanContext* active = nullptr;  // `context`, or the shared device's
  // The device is created on another core while the mesh and the height map are read (lavapipe's
  // start-up loads and relocates LLVM: tens of ms). Its errors surface where a stage first needs it, so
  // an input error still comes first. (The unit-quad stage sets up its own device the same way.)
  // The pipelines it will most likely need are compiled there too (prepare_pipelines).
  const bool normals_asked = normal_maps_asked(request);
  const bool mesh_normals = normals_asked && !uses_unit_quad_stage(request);
  const EarlySizes sizes = mesh_normals ? early_sizes(request) : EarlySizes{};
  SceneHandoff handoff;
  std::future<std::unique_ptr<VulkanContext>> early_device;
  const bool needs_device =
      std::any_of(plan.begin(), plan.end(), [](const PlannedStage& p) { return p.name == "device" && p.run; });
  if (!shared && needs_device && !(normals_asked && uses_unit_quad_stage(request)))
    early_device = std::async(std::launch::async, [&request, sizes, mesh_normals, solid = solid ? &*solid : nullptr,
                                                   scene_given = handoff.future()] {
      std::unique_ptr<VulkanContext> created = VulkanContext::create({request.device, request.validate});
      try {
        prepare_pipelines(*created, request, sizes, mesh_normals, solid, scene_given);
      } catch (const std::exception&) {  // only a guess: the stage that needs the pipeline reports it
      }
      return created;
    });
  // Declared after early_device, so destroyed first: on any way out the preparing thread gets its answer
  // before early_device's destructor waits for that thread.
  struct GiveOnExit {
    SceneHandoff& handoff;
    ~GiveOnExit() { handoff.give(nullptr); }
  } give_on_exit{handoff};
  auto device = [&]() -> VulkanContext& {
    if (shared && active && !turn.owns_lock()) turn = std::unique_lock<std::mutex>(shared->turn);
    if (!active) {
      Clock::time_point t = Clock::now();
      report_progress("device", 0.0);
      if (shared) {
        turn = std::unique_lock<std::mutex>(shared->turn);
        active = &shared->get();
        stage("device").reason = "shared by every bake of this process (created once)";
      } else {
        if (early_device.valid()) {
          context = early_device.get();
          stage("device").reason += "; created on another core while the inputs were read (seconds: the wait for it)";
        } else {
          context = VulkanContext::create({request.device, request.validate});
        }
        active = context.get();
      }
      stage("device").seconds = seconds_since(t);
      result.device = active->device_info();
      result.devices_considered = active->devices_considered();
    }
    return *active;
  };
  // The messages validation gave while this bake held the device are collected before it gives the
  // device back (another bake's would follow them otherwise).
  const std::function<void()> release_device = [&] {
    if (!turn.owns_lock()) return;
    for (std::string& m : active->take_validation_messages()) result.validation_messages.push_back(std::move(m));
    turn.unlock();
  };
  // A mesh given with nothing but a --volume is not read: no output would use it (plan.cpp says so).
  const bool mesh_used = normal_maps_asked(request) || !request.mesh_out_path.empty() || !request.frames_path.empty() ||
                         !request.solid_path.empty();
  if (!request.mesh_path.empty() && mesh_used) {
    Clock::time_point t = Clock::now();
    report_progress("mesh", 0.0);
    SceneOptions scene_options;
    scene_options.uv_set = request.uv_set;
    scene_options.node = request.node;
    scene_options.check_all_attributes = !request.mesh_out_path.empty();  // the writer copies them
    scene = load_scene(request.mesh_path, scene_options);
    handoff.give(&*scene);
    stage("mesh").seconds = seconds_since(t);
    InputReport in;
    in.role = "mesh";
    in.path = request.mesh_path.string();
    in.hash = input_file_hash(request.mesh_path);
    result.inputs.push_back(in);
    t = Clock::now();
    report_progress("tangents", 0.0);
    const bool needs_frames =
        normal_maps_asked(request) || !request.mesh_out_path.empty() || !request.frames_path.empty();
    if (needs_frames) frames = corner_frames(*scene, request.recompute_tangents);
    MeshReport mesh;
    mesh.primitives = scene->primitives.size();
    mesh.triangles = scene->triangles;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      (frames[i].generated ? mesh.primitives_generated : mesh.primitives_with_valid_tangents)++;
      if (scene->primitives[i].normals.empty()) ++mesh.primitives_flat;
    }
    StageReport& tangents = stage("tangents");
    tangents.seconds = seconds_since(t);
    tangents.ran = mesh.primitives_generated > 0;
    tangents.reason = !needs_frames ? "no output needs tangent frames (a solid texture needs positions only)"
                      : mesh.primitives_generated == 0
                          ? "every primitive has valid TANGENTs (--tangents recompute to regenerate)"
                          : "MikkTSpace for " + std::to_string(mesh.primitives_generated) + " of " +
                                std::to_string(mesh.primitives) + " primitives" +
                                (mesh.primitives_with_valid_tangents ? "; the others have valid TANGENTs" : "");
    result.mesh = mesh;
    if (!request.frames_path.empty()) {
      const int w = request.output_width ? request.output_width : 1024;
      const int h = request.output_height ? request.output_height : 1024;
      VulkanContext& vk = device();
      t = Clock::now();
      report_progress("uv_raster", 0.0);
      FramesOutcome frames_out = write_frames(vk, *scene, frames, request, w, h, result.inputs.front().hash, release_device);
      StageReport& raster = stage("uv_raster");
      raster.seconds = seconds_since(t);
      raster.device_seconds = frames_out.stats.device_seconds;
      raster.reason = "--frames asked for: " + std::to_string(frames_out.stats.tiles_dispatched) + " of " +
                      std::to_string(frames_out.stats.tiles_total) + " tiles touched by a triangle were dispatched";
      result.tiles = frames_out.stats.tiles_dispatched;
      result.outputs.push_back(frames_out.output);
    }
    if (!request.solid_path.empty()) {  // --solid: the pattern on the mesh's atlas (src/solid.cpp)
      // The map's first touch on this core while the device may still be starting on the other.
      // So are the triangles and their tile lists (and a triangle that cannot be rasterized is found before
      // the wait).
      TexelVector map = prepare_solid_map(request, *solid);
      SolidAtlasInputs inputs = prepare_solid_atlas(solid_atlas_job(request, *solid, *scene));
      VulkanContext& vk = device();
      report_progress("solid", 0.0);
      SolidOutcome out =
          write_solid_atlas(vk, request, *solid, *scene, result.inputs.front().hash, release_device, &map, &inputs);
      StageReport& st = stage("solid");
      st.seconds = out.bake_seconds + out.write_seconds;
      st.device_seconds = out.device_seconds;
      st.reason += "; " + out.detail;
      result.outputs.push_back(out.output);
    }
  }
  handoff.give(scene ? &*scene : nullptr);  // before any other stage waits for the device thread
  if (!request.volume_path.empty()) {  // --volume: the pattern at voxel centres, no mesh (src/solid.cpp)
    VulkanContext& vk = device();
    report_progress("volume", 0.0);
    SolidOutcome out = write_solid_volume(vk, request, *solid);
    StageReport& st = stage("volume");
    st.seconds = out.bake_seconds + out.write_seconds;
    st.device_seconds = out.device_seconds;
    st.reason += "; " + out.detail;
    result.outputs.push_back(out.output);
  }

  // Normal maps through the mesh stage: on the mesh, or on the unit quad as a two-triangle mesh.
  const bool normals = normal_maps_asked(request);
  std::vector<std::uint16_t> gltf_normal_texels;
  int gltf_normal_width = 0, gltf_normal_height = 0;
  if (normals && !uses_unit_quad_stage(request)) {
    const bool on_quad = !scene.has_value();
    if (on_quad) {
      scene = unit_quad_scene();
      frames = corner_frames(*scene, false);
    }
    NormalOutputsJob job;
    job.scene = &*scene;
    job.frames = &frames;
    Clock::time_point t = Clock::now();
    report_progress("read_height", 0.0);
    // The normal map's memory is allocated and first touched on another core while this one reads the
    // height map (its size: --size, else the height map's header, read here twice: it is small).
    std::future<TexelVector> prepared;
    {
      const int w = sizes.width, h = sizes.height;
      const bool want_os = mesh_normal_options(request).want_os, compact = compact_normal_map(request);
      if (w > 0 && h > 0 && w <= request.max_size && h <= request.max_size)
        prepared = std::async(std::launch::async,
                              [w, h, want_os, compact] { return prepare_normal_map(w, h, want_os, compact); });
    }
    std::optional<LoadedHeight> loaded;
    InputReport height_in;
    if (!request.analytic_height.empty()) {
      job.height.analytic = parse_analytic_field(request.analytic_height);
      job.width = request.output_width ? request.output_width : 1024;
      job.height_texels = request.output_height ? request.output_height : 1024;
      job.height.width = job.width;
      job.height.height = job.height_texels;
      height_in.role = "height";
      height_in.path = "analytic:" + request.analytic_height;
      height_in.hash = hash_bytes(height_in.path.data(), height_in.path.size());
      height_in.width = job.width;
      height_in.height = job.height_texels;
      height_in.channels = 1;
      height_in.pixel_type = "analytic";
    } else {
      loaded = load_height(request);
      height_in = loaded->report;
      job.height.field = &loaded->field;
      job.height.width = loaded->field.width;
      job.height.height = loaded->field.height;
      job.width = request.output_width ? request.output_width : loaded->field.width;
      job.height_texels = request.output_height ? request.output_height : loaded->field.height;
    }
    stage("read_height").seconds = seconds_since(t);
    result.inputs.push_back(height_in);
    job.height.filter = request.filter;
    job.height.wrap = request.wrap;
    job.height.scale = request.invert_height ? -double(request.height_scale) : double(request.height_scale);
    bool generated = false;
    for (const PrimitiveFrames& f : frames) generated = generated || f.generated;
    job.tangents = on_quad ? "unit-quad" : generated ? "mikktspace" : "file";
    const std::string height_name =
        !request.analytic_height.empty() ? height_in.path
        : request.height_field           ? request.height_field->name
                                         : request.height_path.filename().string();
    job.inputs = (on_quad ? std::string() : "mesh=" + request.mesh_path.filename().string() + " " +
                                                result.inputs.front().hash + "; ") +
                 "height=" + height_name + " " + height_in.hash;
    job.input_hash = height_in.hash;
    job.height_channel = height_in.channel_used;
    const nlohmann::json options = options_json(request, job.width, job.height_texels, job.tangents);
    result.options_json = options.dump();
    job.options_hash = hash_bytes(result.options_json.data(), result.options_json.size());

    VulkanContext& vk = device();
    job.device_done = release_device;
    TexelVector prepared_map;
    if (prepared.valid()) {
      prepared_map = prepared.get();
      job.prepared_map = &prepared_map;  // used when its size is the bake's
    }
    report_progress("mesh_normal", 0.0);
    NormalOutcome outcome = write_mesh_normal_maps(vk, request, job);
    StageReport& bake_stage = stage("mesh_normal");
    bake_stage.seconds = outcome.bake_seconds;
    bake_stage.device_seconds = outcome.stats.raster.device_seconds;
    if (outcome.stats.raster.coverage_seconds >= 0) {
      char split[160];
      if (outcome.stats.raster.fused_coverage)
        std::snprintf(split, sizeof split, "; device: coverage and shading (one pass) %.3f s; %d of %d tiles",
                      outcome.stats.raster.shading_seconds, outcome.stats.raster.tiles_dispatched,
                      outcome.stats.raster.tiles_total);
      else
        std::snprintf(split, sizeof split, "; device: coverage %.3f s, shading %.3f s; %d of %d tiles",
                      outcome.stats.raster.coverage_seconds, outcome.stats.raster.shading_seconds,
                      outcome.stats.raster.tiles_dispatched, outcome.stats.raster.tiles_total);
      bake_stage.reason += split;
    }
    stage("write_normals").seconds = outcome.write_seconds;
    if (result.mesh) result.mesh->degenerate_triangles = outcome.stats.degenerate_triangles;
    result.tiles = outcome.stats.raster.tiles_dispatched;
    for (OutputReport& o : outcome.outputs) result.outputs.push_back(std::move(o));
    gltf_normal_texels = std::move(outcome.gltf_normal_texels);
    gltf_normal_width = job.width;
    gltf_normal_height = job.height_texels;
    if (on_quad) scene.reset();
  }

  if (!request.mesh_out_path.empty()) {
    Clock::time_point t = Clock::now();
    std::optional<NormalTexture> texture;
    StageReport& write_mesh = stage("write_mesh");
    if (!gltf_normal_texels.empty()) {
      // glTF's normalTexture (tangent space, +Y up, unorm, vertex bitangent): the baked map as a PNG.
      PngLayout png;
      png.width = gltf_normal_width;
      png.height = gltf_normal_height;
      png.channels = 3;
      png.attributes = {{"kiln:version", KILN_VERSION_STRING}, {"kiln:map", "normal"}, {"kiln:space", "tangent"}};
      texture.emplace();
      texture->png = encode_png16(png, gltf_normal_texels.data(), 6, std::size_t(gltf_normal_width) * 6);
      texture->tex_coord = request.uv_set;
      write_mesh.reason = "--mesh-out asked for; the tangent-space map is recorded as the normalTexture";
    } else if (!request.normal_ts_path.empty()) {
      write_mesh.reason =
          "--mesh-out asked for; no normalTexture: glTF decodes tangent-space maps as unorm, +Y up, vertex "
          "bitangent, and this bake used other options";
    }
    const std::uint64_t bytes =
        write_mesh_with_tangents(*scene, frames, request.mesh_out_path, texture ? &*texture : nullptr);
    write_mesh.seconds = seconds_since(t);
    OutputReport out;
    out.role = "mesh";
    out.path = request.mesh_out_path.string();
    out.bytes = bytes;
    result.outputs.push_back(out);
  }
  if (active && (!shared || turn.owns_lock()))
    for (std::string& m : active->take_validation_messages()) result.validation_messages.push_back(std::move(m));

  if (normals && uses_unit_quad_stage(request)) {
    // The device is set up, and the bake's pipeline compiled, on another thread while the height map is
    // read (lavapipe compiles at first dispatch: 25-130 ms). The variant is a guess until the height
    // map's size is known: without --size it is always right.
    HeightNormalVariant guess;
    guess.filter = request.filter;
    guess.encoding = request.encoding;
    guess.normal_y = request.normal_y;
    guess.format = request.format;
    guess.resample = request.output_width != 0 || request.output_height != 0;
    struct DeviceSetup {
      std::unique_ptr<VulkanContext> context;
      std::unique_ptr<HeightNormalPipeline> pipeline;  // destroyed before the context
      double seconds = 0.0;
    };
    std::future<DeviceSetup> device_setup;
    if (!shared)
      device_setup = std::async(std::launch::async, [&request, guess] {
        Clock::time_point begin = Clock::now();
        DeviceSetup setup;
        setup.context = VulkanContext::create({request.device, request.validate});
        setup.pipeline = std::make_unique<HeightNormalPipeline>(*setup.context, guess);
        setup.pipeline->warm_up();
        setup.seconds = seconds_since(begin);
        return setup;
      });

    // Inputs.
    Clock::time_point t = Clock::now();
    report_progress("read_height", 0.0);
    LoadedHeight height = load_height(request);
    stage("read_height").seconds = seconds_since(t);
    result.inputs.push_back(height.report);
    const int out_w = request.output_width ? request.output_width : height.field.width;
    const int out_h = request.output_height ? request.output_height : height.field.height;
    const nlohmann::json options = options_json(request, out_w, out_h, "unit-quad");
    result.options_json = options.dump();

    // Device.
    report_progress("device", 0.0);
    DeviceSetup setup;
    if (shared) {  // the pipeline was compiled by the first bake that needed it (VulkanContext keeps it)
      Clock::time_point begin = Clock::now();
      if (!turn.owns_lock()) turn = std::unique_lock<std::mutex>(shared->turn);  // a --volume may hold it
      setup.pipeline = std::make_unique<HeightNormalPipeline>(shared->get(), guess);
      setup.pipeline->warm_up();
      setup.seconds = seconds_since(begin);
      stage("device").reason = "shared by every bake of this process (created once)";
    } else {
      setup = device_setup.get();
    }
    VulkanContext& quad_context = shared ? *shared->context : *setup.context;
    stage("device").seconds = setup.seconds;
    result.device = quad_context.device_info();
    result.devices_considered = quad_context.devices_considered();

    // Output header: everything a reader needs to use the file (docs/conventions.md, "EXR files").
    // Names only, never absolute paths, so files are the same on every machine.
    ExrLayout layout;
    layout.width = out_w;
    layout.height = out_h;
    layout.channels = {"R", "G", "B"};
    layout.format = request.format;
    layout.compression = request.compression;
    layout.zip_level = request.zip_level;
    const std::string input_name = request.height_field ? request.height_field->name
                                                        : request.height_path.filename().string();
    layout.attributes = {
        text("kiln:version", KILN_VERSION_STRING),
        text("kiln:map", "normal"),
        text("kiln:space", "tangent"),
        text("kiln:tangents", "unit-quad"),
        text("kiln:bitangent", "vertex"),
        text("kiln:normalY", std::string(to_string(request.normal_y))),
        text("kiln:encoding", std::string(to_string(request.encoding))),
        text("kiln:filter", std::string(to_string(request.filter))),
        text("kiln:wrap", std::string(to_string(request.wrap))),
        number("kiln:heightScale", request.height_scale),
        integer("kiln:invertHeight", request.invert_height ? 1 : 0),
        text("kiln:heightChannel", height.report.channel_used),
        integer("kiln:samples", 1),
        text("kiln:inputHash", height.report.hash),
        text("kiln:inputs", "height=" + input_name + " " + height.report.hash),
        text("kiln:optionsHash", hash_bytes(result.options_json.data(), result.options_json.size())),
    };

    // The bake, streamed into the writer.
    ExrWriter writer(request.normal_ts_path, layout);
    HeightNormalJob job;
    job.height = &height.field;
    job.output_width = out_w;
    job.output_height = out_h;
    job.height_scale = request.invert_height ? -request.height_scale : request.height_scale;
    job.filter = request.filter;
    job.wrap = request.wrap;
    job.normal_y = request.normal_y;
    job.encoding = request.encoding;
    job.format = request.format;
    job.max_tile_width = request.max_tile_width;
    job.max_band_texels = request.max_band_texels;
    BandSink sink = [&](int y0, int rows, const void* texels, std::size_t texel_stride, std::size_t row_stride) {
      writer.write_rows(y0, rows, texels, texel_stride, row_stride);
    };
    HeightNormalStats stats = bake_height_normals(quad_context, job, sink, progress, setup.pipeline.get());
    Clock::time_point finish_start = Clock::now();
    const std::uint64_t bytes = writer.finish();
    StageReport& normal_stage = stage("height_normal");
    normal_stage.seconds = stats.host_seconds - stats.writer_seconds;
    normal_stage.device_seconds = stats.device_seconds;
    StageReport& write_stage = stage("write_exr");
    write_stage.seconds = stats.writer_seconds + seconds_since(finish_start);
    result.tiles = stats.tiles;
    result.bands = stats.bands;

    OutputReport out;
    out.role = "normal-ts";
    out.path = request.normal_ts_path.string();
    out.width = out_w;
    out.height = out_h;
    out.channels = "RGB";
    out.pixel_type = std::string(to_string(request.format));
    out.compression = std::string(to_string(request.compression));
    out.bytes = bytes;
    out.file_loss = stats.file_loss;
    {
      // The discretization estimate on a lattice of every 4th height texel (docs/conventions.md).
      HeightSource source;
      source.field = &height.field;
      source.width = height.field.width;
      source.height = height.field.height;
      source.filter = request.filter;
      source.wrap = request.wrap;
      source.scale = request.invert_height ? -double(request.height_scale) : double(request.height_scale);
      out.discretization = unit_quad_discretization(source, 4);
    }
    result.outputs.push_back(out);

    for (std::string& m : quad_context.take_validation_messages()) result.validation_messages.push_back(std::move(m));
    if (!shared) {
      result.pipelines_created += quad_context.pipelines_created();
      result.pipeline_seconds += quad_context.pipeline_seconds();
    }
  }
  if (context) {  // this bake's own device (a shared one's pipelines are the recipe's to report)
    result.pipelines_created += context->pipelines_created();
    result.pipeline_seconds += context->pipeline_seconds();
  }
  if (solid) {  // the solid texture's options, beside any normal map's
    nlohmann::json options =
        result.options_json.empty() ? nlohmann::json::object() : nlohmann::json::parse(result.options_json);
    options["solid"] = solid_options_json(request, *solid);
    result.options_json = options.dump();
  }
  for (OutputReport& o : result.outputs) o.record = record.written_record(o.path);
  for (const fs::path& f : record.files()) result.files_read.push_back(f.string());
  if (!request.depfile_path.empty()) write_depfile(request.depfile_path, output_paths(request), record.files());
  report_progress("commit", 0.0);  // the last moment to cancel: nothing is replaced yet
  outputs.commit();
  result.seconds = seconds_since(start);
  if (progress) progress("done", 1.0);  // every output is in place: too late to cancel (exit 130 means none was)
  return result;
}

template <class F>
auto guarded_here(F&& body) {
  return guarded(std::forward<F>(body), "bake a smaller image or free memory");
}

}  // namespace

std::string Error::describe() const {
  // One printable line: a control character from a file name, a URI or a library's message (a NUL cut
  // the line short on a terminal) is written as \xNN.
  const std::string line = file.empty() ? message : file + ": " + message;
  std::string out;
  out.reserve(line.size());
  for (const char c : line) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f) {
      static const char hex[] = "0123456789abcdef";
      out += {'\\', 'x', hex[u >> 4], hex[u & 15]};
    } else {
      out += c;
    }
  }
  return out;
}

std::expected<BakeResult, Error> bake(const BakeRequest& request, const ProgressFn& progress) {
  return guarded_here([&] { return run_bake(request, progress, nullptr); });
}

std::expected<BakeResult, Error> bake(const BakeRequest& request, SharedDevice& device, const ProgressFn& progress) {
  return guarded_here([&] { return run_bake(request, progress, &device); });
}

std::string device_name(const SharedDevice& device) { return device.context ? device.context->device_info().name : ""; }
std::size_t pipelines_compiled(const SharedDevice& device) {
  return device.context ? device.context->pipelines_created() : 0;
}
double pipeline_seconds(const SharedDevice& device) {
  return device.context ? device.context->pipeline_seconds() : 0.0;
}
double shared_device_seconds(const SharedDevice& device) { return device.setup_seconds; }

std::expected<std::shared_ptr<SharedDevice>, Error> open_shared_device(const std::string& device, bool validate) {
  return guarded_here([&] {
    auto shared = std::make_shared<SharedDevice>();
    shared->options = {device, validate};
    return shared;
  });
}

std::expected<std::vector<DeviceInfo>, Error> list_devices(bool validate) {
  return guarded_here([&] { return enumerate_devices(validate); });
}

std::expected<void, Error> write_file_atomically(const std::filesystem::path& path, std::string_view text) {
  auto written = guarded_here([&] {
    OutputFile file(path);
    file.write_at(0, text.data(), text.size());
    file.commit();
    return 0;
  });
  if (!written) return std::unexpected(written.error());
  return {};
}

std::string_view to_string(ErrorCode v) {
  switch (v) {
    case ErrorCode::usage: return "usage";
    case ErrorCode::input: return "input";
    case ErrorCode::device: return "device";
    case ErrorCode::output: return "output";
    case ErrorCode::cancelled: return "cancelled";
    case ErrorCode::internal: return "internal";
  }
  return "internal";
}
std::string_view to_string(Filter v) {
  switch (v) {
    case Filter::central: return "central";
    case Filter::sobel: return "sobel";
    case Filter::scharr: return "scharr";
    case Filter::prewitt: return "prewitt";
    case Filter::central4: return "central4";
    case Filter::central6: return "central6";
  }
  return "central";
}
std::string_view to_string(Wrap v) {
  switch (v) {
    case Wrap::repeat: return "repeat";
    case Wrap::clamp: return "clamp";
    case Wrap::mirror: return "mirror";
  }
  return "repeat";
}
std::string_view to_string(NormalY v) { return v == NormalY::up ? "up" : "down"; }
std::string_view to_string(Encoding v) { return v == Encoding::unorm ? "unorm" : "signed"; }
std::string_view to_string(Bitangent v) { return v == Bitangent::vertex ? "vertex" : "pixel"; }
std::string_view to_string(HeightChannel v) {
  switch (v) {
    case HeightChannel::first: return "first";
    case HeightChannel::r: return "R";
    case HeightChannel::g: return "G";
    case HeightChannel::b: return "B";
    case HeightChannel::a: return "A";
    case HeightChannel::luma: return "luma";
  }
  return "first";
}
std::string_view to_string(PixelFormat v) { return v == PixelFormat::half ? "half" : "float"; }
std::string_view to_string(Compression v) {
  switch (v) {
    case Compression::none: return "none";
    case Compression::rle: return "rle";
    case Compression::zips: return "zips";
    case Compression::zip: return "zip";
    case Compression::piz: return "piz";
    case Compression::pxr24: return "pxr24";
    case Compression::b44: return "b44";
    case Compression::b44a: return "b44a";
    case Compression::dwaa: return "dwaa";
    case Compression::dwab: return "dwab";
  }
  return "zip";
}

}  // namespace kiln
