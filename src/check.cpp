// check: `kiln check` (src/check.h). The truth's derivatives use the 8th-order central difference
// [3 -32 168 -672 0 672 -168 32 -3] / 840 (docs/conventions.md, "Height to normal"), computed here in
// double on the CPU from the height map extended by the wrap mode, sampled bilinearly at each texel
// centre (x = u W - 0.5, y = v H - 0.5); the decode and the bump formula are src/normal_eval.cpp's.
#include "check.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <memory>

#include "failure.h"
#include "image_read.h"
#include "mesh_frames.h"
#include "output_file.h"
#include "preview.h"
#include "vk_context.h"
#include "tiling.h"  // wrap_index
#include "file_names.h"

namespace kiln {
namespace {

namespace fs = std::filesystem;

// The displaced mesh of the views is subdivided within this budget (each view is small).
constexpr std::uint64_t kCheckViewTriangles = 300'000;

// h_u, h_v per unit of u and v at every height texel, by the 8th-order central difference (16 bytes a
// texel: 270 MB for a 4096^2 height map).
struct Derivatives {
  int width = 0, height = 0;
  Wrap wrap = Wrap::repeat;
  std::vector<double> du, dv;
};

Derivatives derivatives(const HeightField& f, Wrap wrap) {
  static constexpr double c[4] = {672.0, -168.0, 32.0, -3.0};  // taps at +-1..4, antisymmetric, / 840
  Derivatives d;
  d.width = f.width, d.height = f.height, d.wrap = wrap;
  const std::size_t n = std::size_t(f.width) * std::size_t(f.height);
  d.du.resize(n), d.dv.resize(n);
  auto at = [&](int i, int j) {
    return double(f.texels[std::size_t(wrap_index(j, f.height, wrap)) * std::size_t(f.width) +
                           std::size_t(wrap_index(i, f.width, wrap))]);
  };
  for (int j = 0; j < f.height; ++j)
    for (int i = 0; i < f.width; ++i) {
      double su = 0, sv = 0;
      for (int k = 1; k <= 4; ++k) {
        su += c[k - 1] * (at(i + k, j) - at(i - k, j));
        sv += c[k - 1] * (at(i, j + k) - at(i, j - k));
      }
      const std::size_t t = std::size_t(j) * std::size_t(f.width) + std::size_t(i);
      d.du[t] = su / 840.0 * f.width;
      d.dv[t] = sv / 840.0 * f.height;
    }
  return d;
}

HeightSample sample(const Derivatives& d, double u, double v) {
  const double x = u * d.width - 0.5, y = v * d.height - 0.5;
  const double fx = std::floor(x), fy = std::floor(y), ax = x - fx, ay = y - fy;
  const int x0 = int(fx), y0 = int(fy);
  HeightSample s;
  const double w[4] = {(1 - ax) * (1 - ay), ax * (1 - ay), (1 - ax) * ay, ax * ay};
  const int xs[4] = {x0, x0 + 1, x0, x0 + 1}, ys[4] = {y0, y0, y0 + 1, y0 + 1};
  for (int k = 0; k < 4; ++k) {
    const std::size_t t = std::size_t(wrap_index(ys[k], d.height, d.wrap)) * std::size_t(d.width) +
                          std::size_t(wrap_index(xs[k], d.width, d.wrap));
    s.h_u += w[k] * d.du[t];
    s.h_v += w[k] * d.dv[t];
  }
  return s;
}

std::string attribute_text(const ImageHeader& spec, const char* name) {
  const ImageAttribute* p = spec.find(name, ImageAttribute::Kind::string);
  return p ? p->text : std::string();
}

// The angle as a picture: black at 0, through red and yellow to white at `full` degrees; texels not
// measured dark blue.
PreviewImage heatmap_image(const std::vector<float>& angles, int width, int height, double full) {
  PreviewImage image;
  image.width = width;
  image.height = height;
  image.rgba.resize(std::size_t(width) * std::size_t(height) * 4);
  for (std::size_t t = 0; t < angles.size(); ++t) {
    float* p = &image.rgba[t * 4];
    p[3] = 1.0f;
    if (angles[t] < 0) {
      p[0] = 0.0f, p[1] = 0.0f, p[2] = 0.25f;
      continue;
    }
    const double s = (angles[t] >= full ? 1.0 : double(angles[t]) / full) * 3.0;
    p[0] = float(std::clamp(s, 0.0, 1.0));
    p[1] = float(std::clamp(s - 1.0, 0.0, 1.0));
    p[2] = float(std::clamp(s - 2.0, 0.0, 1.0));
  }
  return image;
}

CheckResult run(const CheckRequest& r) {
  const auto start = std::chrono::steady_clock::now();
  if (r.mesh_path.empty()) fail(ErrorCode::usage, "", "no mesh given; pass --mesh FILE");
  if (r.normal_path.empty()) fail(ErrorCode::usage, "", "no normal map given; pass --normal-ts, --normal-os or --normal-ws FILE");
  if (r.height_path.empty()) fail(ErrorCode::usage, "", "no height map given; pass --height FILE");
  if (r.views < 0 || r.views > 16) fail(ErrorCode::usage, "", "--views must be within [0, 16]");
  if (r.view_size < 16 || r.view_size > 4096) fail(ErrorCode::usage, "", "--view-size must be within [16, 4096]");
  if (!r.report.empty() && r.report != "-") check_output_location(r.report);
  if (!r.heatmap.empty()) {
    const std::string e = lower_extension(r.heatmap);
    if (e != ".png" && e != ".exr")
      fail(ErrorCode::usage, r.heatmap.string(), "the heatmap is written as .png or .exr; choose one");
    check_output_location(r.heatmap);
  }

  CheckResult result;
  ImageHeader header;
  NormalImage normal = read_normal_image(r.normal_path, header);
  result.map = r.normal_path.string();
  result.width = normal.width;
  result.map_height = normal.height;
  result.decode = resolve_decode(header, result.map, r.normal_y, r.encoding, r.bitangent, r.space);
  result.height_scale = 0.05;
  if (r.height_scale) {
    result.height_scale = *r.height_scale;
  } else if (const ImageAttribute* p = header.find("kiln:heightScale", ImageAttribute::Kind::float32)) {
    result.height_scale = p->number;
  }
  if (r.invert_height) {
    result.invert_height = *r.invert_height;
  } else if (const ImageAttribute* p = header.find("kiln:invertHeight", ImageAttribute::Kind::int32)) {
    result.invert_height = p->integer != 0;
  }
  // A map baked with --samples N stores the mean over the texel's N points: the truth is taken alike,
  // so that antialiasing is not counted as error (docs/conventions.md, "kiln check").
  result.samples = 1;
  if (r.samples) {
    result.samples = *r.samples;
  } else if (const ImageAttribute* p = header.find("kiln:samples", ImageAttribute::Kind::int32)) {
    result.samples = p->integer;
  } else if (const ImageAttribute* f = header.find("kiln:samples", ImageAttribute::Kind::float32)) {
    result.samples = int(std::lround(f->number));  // "4.0" in a PNG's text has no integer twin
  }
  const bool samples_known = r.samples || header.find("kiln:samples", ImageAttribute::Kind::float32) ||
                             header.find("kiln:samples", ImageAttribute::Kind::int32);
  if (result.samples != 1 && result.samples != 4 && result.samples != 9 && result.samples != 16)
    fail(r.samples ? ErrorCode::usage : ErrorCode::input, r.samples ? "" : r.normal_path.string(),
         (r.samples ? "--samples " : "has kiln:samples ") + std::to_string(result.samples) + "; expected 1, 4, 9 or 16");
  Wrap wrap = r.wrap.value_or(Wrap::repeat);
  if (!r.wrap) {
    const std::string w = attribute_text(header, "kiln:wrap");
    if (w == "clamp") wrap = Wrap::clamp;
    if (w == "mirror") wrap = Wrap::mirror;
  }

  HeightField height = read_height_map(r.height_path);
  result.height = r.height_path.string();
  result.height_width = height.width;
  result.height_height = height.height;
  if (result.invert_height)
    for (float& v : height.texels) v = 1.0f - v;
  const Derivatives d = derivatives(height, wrap);

  SceneOptions scene_options;
  scene_options.uv_set = r.uv_set;
  scene_options.node = r.node;
  const Scene scene = load_scene(r.mesh_path, scene_options);
  const std::vector<PrimitiveFrames> frames = corner_frames(scene, r.recompute_tangents);
  result.triangles = scene.triangles;

  NormalEvalOptions options;
  options.height_scale = result.height_scale;
  options.invert_height = false;  // already applied to the heights
  options.decode = result.decode;
  options.threads = r.threads;
  options.samples = result.samples;
  options.height = [&](double u, double v) { return sample(d, u, v); };
  std::vector<float> angles;
  if (!r.heatmap.empty()) options.texel_angles = &angles;
  result.texels = evaluate_normal_image(scene, frames, normal, options);

  result.max_mean_deg = r.max_mean_deg;
  result.max_p99_deg = r.max_p99_deg;
  result.max_view_diff = r.max_view_diff;
  if (r.views > 0) {
    const auto views_start = std::chrono::steady_clock::now();
    const std::unique_ptr<VulkanContext> context = VulkanContext::create({r.device, r.validate});
    result.device_name = context->device_info().name;
    PreviewInput input;
    input.scene = &scene;
    input.frames = &frames;
    input.normal_map = &normal;
    input.decode = result.decode;
    input.height = &height;
    input.height_scale = result.height_scale;
    input.wrap = wrap;
    // Displaced about the mean height: a constant offset along the normal moves the silhouette and the
    // parallax, which no normal map can show, and barely changes the normals.
    double mean = 0;
    for (float h : height.texels) mean += h;
    input.height_offset = height.texels.empty() ? 0.0 : mean / double(height.texels.size());
    double sum = 0;
    PreviewView base_view;
    base_view.width = base_view.height = r.view_size;
    base_view.max_triangles = kCheckViewTriangles;
    const PreviewGeometry lit_geometry = preview_geometry(input, PreviewMode::lit, base_view);
    const PreviewGeometry truth_geometry = preview_geometry(input, PreviewMode::displaced, base_view);
    PreviewCache cache;  // the normal map uploaded once for every view (destroyed before the context)
    for (int k = 0; k < r.views; ++k) {
      PreviewView view = base_view;
      view.yaw_deg = 360.0 * k / r.views + 30.0;
      view.pitch_deg = k % 2 ? -25.0 : 25.0;
      // Both renders framed alike (the base mesh's bounding sphere), the light fixed to the eye.
      const PreviewImage lit = render_preview(*context, input, PreviewMode::lit, view, &lit_geometry, &cache);
      const PreviewImage truth = render_preview(*context, input, PreviewMode::displaced, view, &truth_geometry, &cache);
      CheckView v;
      v.yaw_deg = view.yaw_deg;
      v.pitch_deg = view.pitch_deg;
      double diff = 0;
      for (std::size_t p = 0; p < lit.rgba.size(); p += 4) {
        if (lit.rgba[p + 3] < 1.0f || truth.rgba[p + 3] < 1.0f) continue;
        for (int c = 0; c < 3; ++c) diff += std::fabs(double(lit.rgba[p + std::size_t(c)]) - truth.rgba[p + std::size_t(c)]);
        ++v.pixels;
      }
      v.mean_abs = v.pixels ? diff / (3.0 * double(v.pixels)) : 0.0;
      sum += v.mean_abs;
      result.views.push_back(v);
    }
    result.views_mean_abs = sum / r.views;
    result.views_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - views_start).count();
    result.validation_messages = context->take_validation_messages();
  }

  char text[160];
  const AngleStats& e = result.texels.error;
  if (e.count == 0) result.failures.push_back("no texel of the map is covered by the mesh");
  if (e.mean_deg > r.max_mean_deg) {
    std::snprintf(text, sizeof text, "mean %.3f deg > %.3f (--max-mean-deg)", e.mean_deg, r.max_mean_deg);
    result.failures.push_back(text);
  }
  if (e.p99_deg > r.max_p99_deg) {
    std::snprintf(text, sizeof text, "p99 %.3f deg > %.3f (--max-p99-deg)", e.p99_deg, r.max_p99_deg);
    result.failures.push_back(text);
  }
  // A map baked on the unit quad, or for a mesh of another name, fails against this mesh for that reason.
  if (const std::string inputs = attribute_text(header, "kiln:inputs"); !result.failures.empty() && !inputs.empty()) {
    const std::string mesh_name = r.mesh_path.filename().string();
    if (inputs.find("mesh=") == std::string::npos)
      result.failures.push_back("the map was baked on the unit quad (its kiln:inputs names no mesh), not on " + mesh_name);
    else if (inputs.rfind("mesh=" + mesh_name + " ", 0) != 0)
      result.failures.push_back("the map was baked for another mesh (kiln:inputs \"" + inputs + "\"), not " + mesh_name);
  }
  // A low-order filter on rough heights differs from the truth's stencil by more than the thresholds:
  // say so, since the map is then what its bake asked for (its report's discretization figure).
  const std::string filter = attribute_text(header, "kiln:filter");
  if (!result.failures.empty() && !filter.empty() && filter != "central6")
    result.failures.push_back("the map was baked with --filter " + filter +
                              ", which differs from the truth's 8th-order stencil by its discretization (the bake's "
                              "report estimates it); --filter central6 follows the stencil closest");
  if (!result.failures.empty() && !samples_known)
    result.failures.push_back("the map records no kiln:samples, so the truth took one sample a texel; if it was "
                              "baked with --samples N, pass --samples N");
  if (r.views > 0 && result.views_mean_abs > r.max_view_diff) {
    std::snprintf(text, sizeof text, "views %.4f > %.4f (--max-view-diff)", result.views_mean_abs, r.max_view_diff);
    result.failures.push_back(text);
  }
  result.pass = result.failures.empty();

  if (!r.heatmap.empty()) write_preview_image(r.heatmap, heatmap_image(angles, normal.width, normal.height, 2 * r.max_p99_deg), false);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!r.report.empty() && r.report != "-") {
    const std::string json = check_json(result);
    OutputFile file(r.report);
    file.write_at(0, json.data(), json.size());
    file.commit();
  }
  return result;
}

}  // namespace

std::expected<CheckResult, Error> run_check(const CheckRequest& request) {
  return guarded([&] { return run(request); }, "check a smaller map or free memory");
}

std::string check_json(const CheckResult& r) {
  const AngleStats& e = r.texels.error;
  nlohmann::json views = nlohmann::json::array();
  for (const CheckView& v : r.views)
    views.push_back({{"yaw_deg", v.yaw_deg}, {"pitch_deg", v.pitch_deg}, {"mean_abs", v.mean_abs}, {"pixels", v.pixels}});
  nlohmann::json j = {
      {"map", r.map},
      {"size", {r.width, r.map_height}},
      {"height", r.height},
      {"height_size", {r.height_width, r.height_height}},
      {"triangles", r.triangles},
      {"height_scale", r.height_scale},
      {"invert_height", r.invert_height},
      {"normal_y", to_string(r.decode.normal_y)},
      {"encoding", to_string(r.decode.encoding)},
      {"bitangent", to_string(r.decode.bitangent)},
      {"samples", r.samples},
      {"texels",
       {{"count", e.count},
        {"mean_deg", e.mean_deg},
        {"p99_deg", e.p99_deg},
        {"max_deg", e.max_deg},
        {"uncovered", r.texels.uncovered},
        {"degenerate", r.texels.degenerate},
        {"seconds", r.texels.seconds}}},
      {"views", views},
      {"views_mean_abs", r.views.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.views_mean_abs)},  // null: no view
      {"views_seconds", r.views_seconds},
      {"thresholds", {{"max_mean_deg", r.max_mean_deg}, {"max_p99_deg", r.max_p99_deg}, {"max_view_diff", r.max_view_diff}}},
      {"pass", r.pass},
      {"failures", r.failures},
      {"device", r.device_name},
      {"seconds", r.seconds},
      {"validation_messages", r.validation_messages},
  };
  return j.dump(2) + "\n";
}

}  // namespace kiln
