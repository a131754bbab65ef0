// `kiln preview` and `kiln check`: options into src/preview.h's and src/check.h's requests, results to
// exit codes (docs/cli.md).
#include "preview_cli.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "check.h"
#include "kiln/kiln.h"
#include "preview.h"
#include "validators.h"

namespace {

// docs/cli.md, "Exit codes": the library's error codes, and 7 for a check that fails its thresholds.
constexpr int kExitOk = 0, kExitInternal = 1, kExitUsage = 2, kExitInput = 3, kExitDevice = 4, kExitOutput = 5,
              kExitCheckFailed = 7;

int report_error(const kiln::Error& e) {
  std::fprintf(stderr, "error: %s\n", e.describe().c_str());
  switch (e.code) {
    case kiln::ErrorCode::usage: return kExitUsage;
    case kiln::ErrorCode::input: return kExitInput;
    case kiln::ErrorCode::device: return kExitDevice;
    case kiln::ErrorCode::output: return kExitOutput;
    default: return kExitInternal;
  }
}

bool env_flag(const char* name) {
  const char* v = std::getenv(name);
  return v && *v && std::string(v) != "0";
}

// An option taking one of an enum's names; unset unless given.
template <class E>
CLI::Option* add_enum(CLI::App* app, const std::string& flag, std::optional<E>& target, std::initializer_list<E> values,
                      const std::string& help) {
  std::map<std::string, E> by_name;
  std::vector<std::string> keys;
  for (E v : values) {
    by_name.emplace(std::string(kiln::to_string(v)), v);
    keys.emplace_back(kiln::to_string(v));
  }
  return app
      ->add_option_function<std::string>(flag, [&target, by_name](const std::string& v) { target = by_name.at(v); }, help)
      ->check(CLI::IsMember(keys, CLI::ignore_case));
}

bool parse_triple(const std::string& text, double v[3]) {
  char rest = 0;
  return std::sscanf(text.c_str(), "%lf,%lf,%lf%c", &v[0], &v[1], &v[2], &rest) == 3;
}

// The inputs and decode options preview and check share.
template <class Request>
void add_inputs(CLI::App* app, Request& r, std::string& tangents, std::optional<double>& scale, bool& invert) {
  app->add_option("--mesh", r.mesh_path, "glTF 2.0 mesh (.gltf or .glb)")->required()->group("Inputs");
  app->add_option("--uv", r.uv_set, "UV set: TEXCOORD_N")->check(CLI::Range(0, 7))->capture_default_str()->group("Inputs");
  app->add_option("--node", r.node, "Only the subtree of the node of this name")->group("Inputs");
  app->add_option("--tangents", tangents, "auto: the mesh's TANGENTs when valid, else MikkTSpace; recompute")
      ->check(CLI::IsMember({"auto", "recompute"}))
      ->capture_default_str()
      ->group("Inputs");
  app->add_option("--height-scale", scale, "World units per unit of height; default: the map's kiln:heightScale, else 0.05")
      ->check(kiln::cli::finite_number())->check(CLI::Range(-1e6, 1e6))
      ->group("Height");
  app->add_flag("--invert-height", invert, "Use 1 - h; default: the map's kiln:invertHeight")->group("Height");
  add_enum(app, "--wrap", r.wrap, {kiln::Wrap::repeat, kiln::Wrap::clamp, kiln::Wrap::mirror},
           "How the height extends beyond the map; default: the map's kiln:wrap, else repeat")
      ->group("Height");
  add_enum(app, "--normal-y", r.normal_y, {kiln::NormalY::up, kiln::NormalY::down},
           "Green up or down (stores -y); default: the map's kiln:normalY, else up")
      ->group("Decode");
  add_enum(app, "--encoding", r.encoding, {kiln::Encoding::unorm, kiln::Encoding::signed_values},
           "unorm: t = 2 rgb - 1; signed: t = rgb; default: the map's kiln:encoding, else unorm")
      ->group("Decode");
  add_enum(app, "--bitangent", r.bitangent, {kiln::Bitangent::vertex, kiln::Bitangent::pixel},
           "vertex: B_k = w cross(N_k, T_k) interpolated; pixel: w cross(N, T); default: the map's kiln:bitangent, "
           "else vertex")
      ->group("Decode");
  app->add_option("--device", r.device, "Vulkan device: index or part of its name")->group("Device");
  app->add_flag("--validate", r.validate, "Enable the Vulkan validation layer (also KILN_VALIDATE=1)")->group("Device");
}

}  // namespace

struct PreviewCommands {
  CLI::App* preview = nullptr;
  kiln::PreviewRequest preview_request;
  std::string preview_tangents = "auto", mode = "lit", size = "1280x720", camera, light;
  std::optional<double> preview_scale;
  bool preview_invert = false;

  CLI::App* check = nullptr;
  kiln::CheckRequest check_request;
  std::string check_tangents = "auto";
  std::optional<double> check_scale;
  bool check_invert = false;
  bool json = false;
  // --normal-os / --normal-ws of each command (--normal-ts goes into the request's normal_path).
  std::filesystem::path preview_os, preview_ws, check_os, check_ws;
};

// The map of --normal-ts, --normal-os or --normal-ws (CLI11 excludes giving two) and its space.
static void take_map(std::filesystem::path& path, kiln::NormalSpace& space, const std::filesystem::path& os,
              const std::filesystem::path& ws) {
  if (!os.empty()) path = os, space = kiln::NormalSpace::object;
  if (!ws.empty()) path = ws, space = kiln::NormalSpace::world;
}

std::shared_ptr<PreviewCommands> add_preview_commands(CLI::App& app) {
  auto c = std::make_shared<PreviewCommands>();
  c->preview = app.add_subcommand("preview", "Render a mesh with its normal map (or its displaced geometry) offscreen "
                                             "on the Vulkan device: PNG (8-bit sRGB) or EXR (linear)");
  kiln::PreviewRequest& p = c->preview_request;
  add_inputs(c->preview, p, c->preview_tangents, c->preview_scale, c->preview_invert);
  CLI::Option* p_ts = c->preview->add_option("--normal-ts", p.normal_path,
                                             "Tangent-space normal map (EXR, PNG, ...); lit, normals, parallax")
                          ->group("Inputs");
  CLI::Option* p_os = c->preview->add_option("--normal-os", c->preview_os,
                                             "Object-space normal map (0.5 n + 0.5 in the primitive's own "
                                             "coordinates, as kiln bake --normal-os writes it); lit, normals")
                          ->group("Inputs");
  CLI::Option* p_ws = c->preview->add_option("--normal-ws", c->preview_ws,
                                             "World-space normal map (node transforms applied); lit, normals")
                          ->group("Inputs");
  p_ts->excludes(p_os)->excludes(p_ws);
  p_os->excludes(p_ws);
  c->preview->add_option("--height", p.height_path, "Height map (EXR, PNG, ...); displaced, parallax")->group("Inputs");
  c->preview->add_option("--base-color", p.base_color_path,
                         "Colour texture multiplied into the diffuse term at each UV, e.g. a --solid bake: R G B "
                         "(or one grey channel); 8/16-bit files are sRGB, float files linear. Default: white")
      ->group("Inputs");
  c->preview->add_option("--mode", c->mode,
                         "lit: Blinn-Phong with the decoded map; normals: the decoded world-space normal as 0.5 n + "
                         "0.5; displaced: the mesh subdivided and displaced by height-scale x h, lit with its "
                         "geometric normals; parallax: parallax occlusion mapping of the height map, lit with the map")
      ->check(CLI::IsMember({"lit", "normals", "displaced", "parallax"}))
      ->capture_default_str();
  c->preview->add_option("-o,--output", p.output, "Output: .png (8-bit sRGB; normals: the values as stored) or .exr "
                                                  "(linear float RGBA)")
      ->required();
  c->preview->add_option("--size", c->size, "WxH pixels, each side 1..8192")->capture_default_str();
  c->preview->add_option("--camera", c->camera,
                         "yaw,pitch,distance: orbit angles in degrees about the mesh's bounding-sphere centre (yaw 0: "
                         "the eye on +z; pitch up) and distance in world units (0: fit the sphere); default 30,20,0. "
                         "Or gltf[:N]: the mesh file's Nth perspective camera (default 0)");
  c->preview->add_option("--light", c->light, "x,y,z: direction towards the light in world space; default: from the "
                                              "upper left behind the eye");
  c->preview->add_option("--subdivide", p.view.subdivision,
                         "displaced: sub-triangles per edge (0: about one per height texel, within --max-triangles)")
      ->check(CLI::Range(0, 256))
      ->capture_default_str();
  c->preview->add_option("--max-triangles", p.view.max_triangles, "displaced: the subdivided mesh's triangle budget")
      ->check(CLI::Range(std::uint64_t(1), std::uint64_t(8'000'000)))
      ->capture_default_str();

  c->check = app.add_subcommand("check", "Verdict on a normal map (--normal-ts, -os or -ws) against the displaced surface of its "
                                         "height map: per texel and in rendered views (exit 7 when it fails)");
  kiln::CheckRequest& k = c->check_request;
  add_inputs(c->check, k, c->check_tangents, c->check_scale, c->check_invert);
  CLI::Option* k_ts = c->check->add_option("--normal-ts", k.normal_path, "Tangent-space normal map (EXR, PNG, ...)")
                          ->group("Inputs");
  CLI::Option* k_os = c->check->add_option("--normal-os", c->check_os,
                                           "Object-space normal map (0.5 n + 0.5 in the primitive's own coordinates)")
                          ->group("Inputs");
  CLI::Option* k_ws = c->check->add_option("--normal-ws", c->check_ws, "World-space normal map (node transforms applied)")
                          ->group("Inputs");
  k_ts->excludes(k_os)->excludes(k_ws);
  k_os->excludes(k_ws);
  c->check->add_option("--height", k.height_path, "The height map it was baked from")->required()->group("Inputs");
  c->check->add_option("--samples", k.samples,
                       "Sample points a texel of the truth (the bake's --samples grid: its normalized mean, as a "
                       "supersampled bake stores); default: the map's kiln:samples, else 1")
      ->check(CLI::IsMember({1, 4, 9, 16}))
      ->group("Decode");
  c->check->add_option("--max-mean-deg", k.max_mean_deg, "Fail when the mean per-texel angle is above this")
      ->check(kiln::cli::finite_number())->check(CLI::Range(0.0, 180.0))
      ->capture_default_str()
      ->group("Thresholds");
  c->check->add_option("--max-p99-deg", k.max_p99_deg, "Fail when the 99th percentile angle is above this")
      ->check(kiln::cli::finite_number())->check(CLI::Range(0.0, 180.0))
      ->capture_default_str()
      ->group("Thresholds");
  c->check->add_option("--max-view-diff", k.max_view_diff,
                       "Fail when the views' mean absolute difference (linear, 0..1) is above this")
      ->check(kiln::cli::finite_number())->check(CLI::Range(0.0, 1.0))
      ->capture_default_str()
      ->group("Thresholds");
  c->check->add_option("--views", k.views, "Rendered views compared (0: none, no device used)")
      ->check(CLI::Range(0, 16))
      ->capture_default_str()
      ->group("Views");
  c->check->add_option("--view-size", k.view_size, "Pixels per side of each view")
      ->check(CLI::Range(16, 4096))
      ->capture_default_str()
      ->group("Views");
  c->check->add_option("--report", k.report, "Write the figures as JSON to this file, or - for stdout")->group("Outputs");
  c->check->add_option("--heatmap", k.heatmap, "Write the per-texel angle as a picture (.png or .exr): black 0, "
                                               "white at 2 x --max-p99-deg, dark blue not measured")
      ->group("Outputs");
  c->check->add_flag("--json", c->json, "Print the report as JSON on stdout");
  return c;
}

namespace {

int run_preview(PreviewCommands& c) {
  kiln::PreviewRequest& r = c.preview_request;
  take_map(r.normal_path, r.space, c.preview_os, c.preview_ws);
  r.recompute_tangents = c.preview_tangents == "recompute";
  r.mode = c.mode == "normals" ? kiln::PreviewMode::normals
           : c.mode == "displaced" ? kiln::PreviewMode::displaced
           : c.mode == "parallax"  ? kiln::PreviewMode::parallax
                                   : kiln::PreviewMode::lit;
  if (c.preview_scale) r.height_scale = c.preview_scale;
  if (c.preview_invert) r.invert_height = true;
  char x = 0, rest = 0;
  if (std::sscanf(c.size.c_str(), "%d%c%d%c", &r.view.width, &x, &r.view.height, &rest) != 3 || (x != 'x' && x != 'X')) {
    std::fprintf(stderr, "error: --size %s: expected WxH, e.g. --size 1280x720\n", c.size.c_str());
    return kExitUsage;
  }
  double v[3];
  if (c.camera == "gltf" || c.camera.rfind("gltf:", 0) == 0) {
    int n = 0;
    char trailing = 0;
    if (c.camera.size() > 4 && (std::sscanf(c.camera.c_str() + 5, "%d%c", &n, &trailing) != 1 || n < 0)) {
      std::fprintf(stderr, "error: --camera %s: expected gltf or gltf:N with N >= 0, e.g. gltf:0\n", c.camera.c_str());
      return kExitUsage;
    }
    r.gltf_camera = n;
  } else if (!c.camera.empty()) {
    if (!parse_triple(c.camera, v) || !(v[2] >= 0) || !std::isfinite(v[0]) || !std::isfinite(v[2]) ||
        !(std::fabs(v[1]) <= 89.0)) {
      std::fprintf(stderr,
                   "error: --camera %s: expected yaw,pitch,distance with pitch within [-89, 89] and distance >= 0, "
                   "e.g. 30,20,0\n",
                   c.camera.c_str());
      return kExitUsage;
    }
    r.view.yaw_deg = v[0];
    r.view.pitch_deg = v[1];
    if (v[2] > 0) r.view.distance = v[2];
  }
  if (!c.light.empty()) {
    if (!parse_triple(c.light, v) || v[0] * v[0] + v[1] * v[1] + v[2] * v[2] == 0) {
      std::fprintf(stderr, "error: --light %s: expected a non-zero direction x,y,z, e.g. 0.3,0.5,1\n", c.light.c_str());
      return kExitUsage;
    }
    r.view.light = glm::dvec3(v[0], v[1], v[2]);
  }
  r.validate = r.validate || env_flag("KILN_VALIDATE");
  auto result = kiln::run_preview(r);
  if (!result) return report_error(result.error());
  for (const std::string& m : result->validation_messages) std::fprintf(stderr, "warning: validation: %s\n", m.c_str());
  const kiln::PreviewImage& image = result->image;
  std::printf("%s: %dx%d %s, %llu triangles (mesh %llu%s) on %s: render %.1f ms (device), setup %.1f ms, total %.3f s\n",
              result->output.c_str(), image.width, image.height, c.mode.c_str(),
              static_cast<unsigned long long>(image.triangles), static_cast<unsigned long long>(result->mesh_triangles),
              r.mode == kiln::PreviewMode::displaced ? (", subdivided " + std::to_string(image.subdivision)).c_str() : "",
              result->device_name.c_str(), image.device_seconds * 1e3, image.setup_seconds * 1e3, result->seconds);
  if (r.validate && !result->validation_messages.empty()) return kExitDevice;
  return kExitOk;
}

int run_check(PreviewCommands& c) {
  kiln::CheckRequest& r = c.check_request;
  take_map(r.normal_path, r.space, c.check_os, c.check_ws);
  r.recompute_tangents = c.check_tangents == "recompute";
  if (c.check_scale) r.height_scale = c.check_scale;
  if (c.check_invert) r.invert_height = true;
  r.validate = r.validate || env_flag("KILN_VALIDATE");
  auto result = kiln::run_check(r);
  if (!result) return report_error(result.error());
  for (const std::string& m : result->validation_messages) std::fprintf(stderr, "warning: validation: %s\n", m.c_str());
  const kiln::CheckResult& e = *result;
  if (c.json || r.report == "-") {
    std::printf("%s", kiln::check_json(e).c_str());
  } else {
    const kiln::AngleStats& a = e.texels.error;
    std::printf("%s: %dx%d on %llu triangles, height %s x %g%s; decode normal-y %s, encoding %s, bitangent %s\n",
                e.map.c_str(), e.width, e.map_height, static_cast<unsigned long long>(e.triangles), e.height.c_str(),
                e.height_scale, e.invert_height ? " (inverted)" : "", std::string(kiln::to_string(e.decode.normal_y)).c_str(),
                std::string(kiln::to_string(e.decode.encoding)).c_str(),
                std::string(kiln::to_string(e.decode.bitangent)).c_str());
    std::printf("texels: mean %.4f deg, p99 %.4f deg, max %.4f deg over %llu texels (limits %g, %g; truth of %d "
                "sample%s a texel) in %.2f s\n",
                a.mean_deg, a.p99_deg, a.max_deg, static_cast<unsigned long long>(a.count), e.max_mean_deg,
                e.max_p99_deg, e.samples, e.samples == 1 ? "" : "s", e.texels.seconds);
    if (!e.views.empty()) {
      std::printf("views:");
      for (const kiln::CheckView& v : e.views) std::printf(" %.4f", v.mean_abs);
      std::printf(" (mean %.4f, limit %g) in %.2f s\n", e.views_mean_abs, e.max_view_diff, e.views_seconds);
    }
    std::printf("%s in %.2f s\n", e.pass ? "pass" : "FAIL", e.seconds);
    for (const std::string& f : e.failures) std::printf("  %s\n", f.c_str());
  }
  if (r.validate && !e.validation_messages.empty()) return kExitDevice;
  return e.pass ? kExitOk : kExitCheckFailed;
}

}  // namespace

int run_preview_commands(PreviewCommands& c) {
  if (*c.preview) return run_preview(c);
  if (*c.check) return run_check(c);
  return -1;
}
