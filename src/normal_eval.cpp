// normal_eval: a normal map decoded as an engine does (Mikkelsen's pixel-shader rule, CONVENTIONS.md
// "Tangent-space normal maps") against the exact bump normal of an analytic height (Blinn's bump formula
// with the smooth normal, CONVENTIONS.md "Height to normal"), per texel, in double precision. The
// texel-to-triangle rule is docs/conventions.md "UV rasterization and frames", implemented here on its
// own (exact integer edge functions on 1/768-texel snapped corners) rather than shared with uv_raster.
#include "normal_eval.h"

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <numbers>
#include <thread>

#include "exr_writer.h"
#include "failure.h"
#include "image_read.h"
#include "kiln_version.h"
#include "mesh_frames.h"
#include "output_file.h"
#include "png_writer.h"
#include "file_names.h"

namespace kiln {
namespace {

namespace fs = std::filesystem;
using glm::dvec3;

// docs/conventions.md: corners snap to 1/768 texel; beyond 2^30 snapped units outside the texture the
// device's edge functions would not be exact, so the raster refuses such triangles and so do we.
constexpr std::int64_t kSubTexel = 768;
constexpr std::int64_t kFarLimit = std::int64_t(1) << 30;
constexpr int kTile = 16;  // texels per side of a binning cell

// Runs body(row) for every row in [0, rows) on `threads` threads (rows handed out in small chunks).
template <class F>
void parallel_rows(int rows, int threads, F&& body) {
  if (threads <= 0) threads = int(std::max(1u, std::thread::hardware_concurrency()));
  threads = std::max(1, std::min(threads, rows));
  std::atomic<int> next{0};
  auto worker = [&](int index) {
    for (;;) {
      const int first = next.fetch_add(8);
      if (first >= rows) return;
      for (int row = first; row < std::min(rows, first + 8); ++row) body(index, row);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker, t);
  worker(0);
  for (std::thread& t : pool) t.join();
}

int thread_count(int requested) {
  return requested > 0 ? requested : int(std::max(1u, std::thread::hardware_concurrency()));
}

double angle_deg(const dvec3& a, const dvec3& b) {
  return std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b)) * (180.0 / std::numbers::pi);
}

// One triangle as the evaluator needs it: the snapped UV corners with their edge rules, and the world
// (and object) frames of its corners.
struct EvalTriangle {
  std::int64_t x[3], y[3];
  std::int64_t area2 = 0;        // twice the signed snapped area
  bool includes_edge[3] = {};    // edge k (opposite corner k) owns the samples on it (top-left rule)
  int primitive = 0;
  std::int64_t index = 0;        // in scene order
  dvec3 normal[3], tangent[3], bitangent[3];  // world space, per corner
  double w[3] = {};
  dvec3 p_u{0.0}, p_v{0.0};      // world dP/du, dP/dv
  bool uv_singular = false;      // its (unsnapped) UV system has no inverse
};

__int128 edge_function(const EvalTriangle& t, int k, std::int64_t px, std::int64_t py) {
  const int a = (k + 1) % 3, b = (k + 2) % 3;
  const __int128 ex = t.x[b] - t.x[a], ey = t.y[b] - t.y[a];
  return ex * __int128(py - t.y[a]) - ey * __int128(px - t.x[a]);
}

struct Binned {
  std::vector<EvalTriangle> triangles;
  int tiles_x = 0, tiles_y = 0;
  std::vector<std::uint32_t> first;  // CSR: the triangles of tile c are list[first[c] .. first[c + 1])
  std::vector<std::uint32_t> list;
};

std::int64_t floor_div(std::int64_t a, std::int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

// `frames`: null when only the ownership is wanted (texel_owners).
Binned prepare(const Scene& scene, const std::vector<PrimitiveFrames>* frames, int width, int height) {
  Binned out;
  struct Range {
    int i0, i1, j0, j1;
  };
  std::vector<Range> ranges;
  const double sx = double(width) * kSubTexel, sy = double(height) * kSubTexel;
  std::int64_t triangle_index = 0;
  for (std::size_t pi = 0; pi < scene.primitives.size(); ++pi) {
    const ScenePrimitive& p = scene.primitives[pi];
    const glm::dmat3 linear(p.world);
    const glm::dmat3 normal_matrix = glm::transpose(glm::inverse(linear));
    const double mirror = glm::determinant(linear) < 0 ? -1.0 : 1.0;
    for (std::size_t c = 0; c + 2 < p.indices.size(); c += 3, ++triangle_index) {
      const std::uint32_t v[3] = {p.indices[c], p.indices[c + 1], p.indices[c + 2]};
      // The UV bounding box, on the float UVs the device sees: triangles that miss the texture are ignored.
      double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
      for (std::uint32_t k : v) {
        const double u = float(p.uvs[k].x), w = float(p.uvs[k].y);
        umin = std::min(umin, u), umax = std::max(umax, u), vmin = std::min(vmin, w), vmax = std::max(vmax, w);
      }
      if (umax < 0 || umin > 1 || vmax < 0 || vmin > 1) continue;
      EvalTriangle t;
      t.primitive = int(pi);
      t.index = triangle_index;
      for (int k = 0; k < 3; ++k) {
        const double X = double(float(p.uvs[v[k]].x)) * sx, Y = double(float(p.uvs[v[k]].y)) * sy;  // exact
        if (X < -double(kFarLimit) || X > sx + double(kFarLimit) || Y < -double(kFarLimit) ||
            Y > sy + double(kFarLimit))
          fail(ErrorCode::input, scene.file,
               "mesh " + std::to_string(p.mesh) + " primitive " + std::to_string(p.primitive) + ": triangle " +
                   std::to_string(c / 3) + " has a UV more than 1.4 million texels outside the texture");
        t.x[k] = std::llround(X);  // nearest, halves away from zero
        t.y[k] = std::llround(Y);
      }
      t.area2 = std::int64_t((t.x[1] - t.x[0]) * __int128(t.y[2] - t.y[0]) -
                             (t.x[2] - t.x[0]) * __int128(t.y[1] - t.y[0]));
      if (t.area2 == 0) continue;  // zero snapped area: covers nothing
      const std::int64_t orientation = t.area2 > 0 ? 1 : -1;
      for (int k = 0; k < 3; ++k) {
        const int a = (k + 1) % 3, b = (k + 2) % 3;
        const std::int64_t ex = orientation * (t.x[b] - t.x[a]), ey = orientation * (t.y[b] - t.y[a]);
        t.includes_edge[k] = ey < 0 || (ey == 0 && ex > 0);
      }
      // Frames, world space, as the bake hands them to the raster (src/frames_output.cpp's rules).
      for (int k = 0; k < 3 && frames; ++k) {
        const PrimitiveFrames& f = (*frames)[pi];
        const dvec3 n_object = p.normals.empty() ? dvec3(f.normals[c + k]) : p.normals[v[k]];
        dvec3 n = normal_matrix * n_object;
        const double nl = glm::length(n);
        n = nl > 0 ? n / nl : dvec3(0, 0, 1);
        dvec3 tangent = linear * dvec3(f.tangents[c + k]);
        const double tl = glm::length(tangent);
        tangent = tl > 0 ? tangent / tl : dvec3(1, 0, 0);
        t.normal[k] = n;
        t.tangent[k] = tangent;
        t.w[k] = f.tangents[c + k].w * mirror;
        t.bitangent[k] = t.w[k] * glm::cross(n, tangent);
      }
      // P_u, P_v from the 2x2 UV system on local positions (no loss far from the origin), then mapped.
      const dvec3 e1 = p.positions[v[1]] - p.positions[v[0]], e2 = p.positions[v[2]] - p.positions[v[0]];
      const double du1 = p.uvs[v[1]].x - p.uvs[v[0]].x, dv1 = p.uvs[v[1]].y - p.uvs[v[0]].y;
      const double du2 = p.uvs[v[2]].x - p.uvs[v[0]].x, dv2 = p.uvs[v[2]].y - p.uvs[v[0]].y;
      const double det = du1 * dv2 - du2 * dv1;
      if (det == 0 || !std::isfinite(det)) {
        t.uv_singular = true;
      } else {
        t.p_u = linear * ((dv2 * e1 - dv1 * e2) / det);
        t.p_v = linear * ((du1 * e2 - du2 * e1) / det);
      }
      // Texels whose centre (768 i + 384) lies inside the snapped bounding box.
      const std::int64_t xmin = std::min({t.x[0], t.x[1], t.x[2]}), xmax = std::max({t.x[0], t.x[1], t.x[2]});
      const std::int64_t ymin = std::min({t.y[0], t.y[1], t.y[2]}), ymax = std::max({t.y[0], t.y[1], t.y[2]});
      const std::int64_t i0 = std::max<std::int64_t>(0, -floor_div(-(xmin - 384), kSubTexel));
      const std::int64_t i1 = std::min<std::int64_t>(width - 1, floor_div(xmax - 384, kSubTexel));
      const std::int64_t j0 = std::max<std::int64_t>(0, -floor_div(-(ymin - 384), kSubTexel));
      const std::int64_t j1 = std::min<std::int64_t>(height - 1, floor_div(ymax - 384, kSubTexel));
      if (i0 > i1 || j0 > j1) continue;
      out.triangles.push_back(t);
      ranges.push_back({int(i0 / kTile), int(i1 / kTile), int(j0 / kTile), int(j1 / kTile)});
    }
  }
  // Bin into tiles, in triangle order (so the first covering triangle of a list is the lowest index).
  out.tiles_x = (width + kTile - 1) / kTile;
  out.tiles_y = (height + kTile - 1) / kTile;
  const std::size_t tiles = std::size_t(out.tiles_x) * std::size_t(out.tiles_y);
  std::vector<std::uint32_t> count(tiles + 1, 0);
  for (const Range& r : ranges)
    for (int ty = r.j0; ty <= r.j1; ++ty)
      for (int tx = r.i0; tx <= r.i1; ++tx) ++count[std::size_t(ty) * out.tiles_x + tx];
  out.first.assign(tiles + 1, 0);
  for (std::size_t c = 0; c < tiles; ++c) out.first[c + 1] = out.first[c] + count[c];
  out.list.resize(out.first[tiles]);
  std::vector<std::uint32_t> fill(out.first.begin(), out.first.end() - 1);
  for (std::size_t t = 0; t < ranges.size(); ++t) {
    const Range& r = ranges[t];
    for (int ty = r.j0; ty <= r.j1; ++ty)
      for (int tx = r.i0; tx <= r.i1; ++tx) out.list[fill[std::size_t(ty) * out.tiles_x + tx]++] = std::uint32_t(t);
  }
  return out;
}

// The covering triangle with the lowest index of the point (px, py) of texel (i, j), in 1/768 texel,
// and its barycentrics; -1 when none.
int owner_at(const Binned& bins, int i, int j, std::int64_t px, std::int64_t py, double b[3]) {
  const std::size_t cell = std::size_t(j / kTile) * bins.tiles_x + std::size_t(i / kTile);
  for (std::uint32_t s = bins.first[cell]; s < bins.first[cell + 1]; ++s) {
    const EvalTriangle& t = bins.triangles[bins.list[s]];
    const int sign = t.area2 > 0 ? 1 : -1;
    __int128 e[3];
    bool inside = true;
    for (int k = 0; k < 3 && inside; ++k) {
      e[k] = edge_function(t, k, px, py);
      const __int128 oriented = sign > 0 ? e[k] : -e[k];
      inside = oriented > 0 || (oriented == 0 && t.includes_edge[k]);
    }
    if (!inside) continue;
    for (int k = 0; k < 3; ++k) b[k] = double(e[k]) / double(t.area2);
    return int(bins.list[s]);
  }
  return -1;
}

// The owner of texel (i, j)'s centre.
int owner(const Binned& bins, int i, int j, double b[3]) {
  return owner_at(bins, i, j, std::int64_t(i) * kSubTexel + kSubTexel / 2, std::int64_t(j) * kSubTexel + kSubTexel / 2, b);
}

// The interpolated frame at barycentrics b: T, B (vertex or pixel bitangent) and N = sum b_k N_k, none
// normalized (docs/conventions.md, "Normal maps on a mesh").
struct Frame {
  dvec3 t, b, n;
};
Frame frame_at(const EvalTriangle& t, const double b[3], Bitangent bitangent) {
  Frame f;
  f.n = b[0] * t.normal[0] + b[1] * t.normal[1] + b[2] * t.normal[2];
  f.t = b[0] * t.tangent[0] + b[1] * t.tangent[1] + b[2] * t.tangent[2];
  if (bitangent == Bitangent::vertex) {
    f.b = b[0] * t.bitangent[0] + b[1] * t.bitangent[1] + b[2] * t.bitangent[2];
  } else {
    // The major corner's w, as the raster picks it (largest b_k, lowest k on ties).
    int major = 0;
    for (int k = 1; k < 3; ++k)
      if (b[k] > b[major]) major = k;
    f.b = t.w[major] * glm::cross(f.n, f.t);
  }
  return f;
}

// The truth at barycentrics b of t and (u, v): n' = n - (h_u R1 + h_v R2) / det, world space, not
// normalized; false where the frame or the bump is degenerate.
bool bump_truth(const EvalTriangle& t, const double b[3], const HeightSample& h, double scale, dvec3& truth) {
  const dvec3 n_sum = b[0] * t.normal[0] + b[1] * t.normal[1] + b[2] * t.normal[2];
  const double n_length = glm::length(n_sum);
  if (!(n_length > 0)) return false;
  const dvec3 n = n_sum / n_length;
  const dvec3 r1 = glm::cross(t.p_v, n), r2 = glm::cross(n, t.p_u);
  const double det = glm::dot(t.p_u, r1);
  if (!(std::fabs(det) > 0) || !std::isfinite(det)) return false;
  truth = n - (scale * h.h_u * r1 + scale * h.h_v * r2) / det;
  return true;
}

struct ThreadTally {
  std::vector<double> angles;
  double sum = 0.0, max = 0.0;
  std::uint64_t uncovered = 0, degenerate = 0;
};

}  // namespace

std::vector<TexelOwner> texel_owners(const Scene& scene, int width, int height) {
  const Binned bins = prepare(scene, nullptr, width, height);
  std::vector<TexelOwner> out(std::size_t(width) * std::size_t(height));
  parallel_rows(height, 0, [&](int, int j) {
    for (int i = 0; i < width; ++i) {
      TexelOwner& o = out[std::size_t(j) * width + i];
      const int local = owner(bins, i, j, o.b);
      o.triangle = local < 0 ? -1 : bins.triangles[std::size_t(local)].index;
    }
  });
  return out;
}

std::string_view to_string(NormalSpace v) {
  switch (v) {
    case NormalSpace::tangent: return "tangent";
    case NormalSpace::object: return "object";
    case NormalSpace::world: return "world";
  }
  return "tangent";
}

NormalEvalStats evaluate_normal_image(const Scene& scene, const std::vector<PrimitiveFrames>& frames,
                                      const NormalImage& image, const NormalEvalOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() != std::size_t(image.width) * std::size_t(image.height) * 3)
    fail(ErrorCode::input, image.name, "has an inconsistent size; width x height x 3 must match the values");
  if (frames.size() != scene.primitives.size())
    fail(ErrorCode::internal, "", "evaluate_normal_image: one PrimitiveFrames per primitive expected");
  const Binned bins = prepare(scene, &frames, image.width, image.height);
  std::vector<glm::dmat3> to_object;  // world normals into the primitive's own coordinates: L^T
  for (const ScenePrimitive& p : scene.primitives) to_object.push_back(glm::transpose(glm::dmat3(p.world)));

  const double scale = options.height_scale * (options.invert_height ? -1.0 : 1.0);
  const NormalDecode& decode = options.decode;
  const int threads = thread_count(options.threads);
  std::vector<ThreadTally> tallies(std::size_t(std::min(threads, image.height)));
  const int W = image.width, H = image.height;
  int samples_side = 1;
  while (samples_side * samples_side < options.samples) ++samples_side;
  if (samples_side * samples_side != options.samples || samples_side > 4)
    fail(ErrorCode::usage, "", "the truth's samples must be 1, 4, 9 or 16, not " + std::to_string(options.samples));
  if (options.texel_angles) options.texel_angles->assign(std::size_t(W) * std::size_t(H), -1.0f);

  parallel_rows(H, threads, [&](int thread, int j) {
    ThreadTally& tally = tallies[std::size_t(thread)];
    for (int i = 0; i < W; ++i) {
      double b[3];
      const int index = owner(bins, i, j, b);
      if (index < 0) {
        ++tally.uncovered;
        continue;
      }
      const EvalTriangle& t = bins.triangles[std::size_t(index)];
      const float* rgb = &image.rgb[(std::size_t(j) * W + i) * 3];
      const dvec3 stored(rgb[0], rgb[1], rgb[2]);
      if (t.uv_singular || !std::isfinite(stored.x) || !std::isfinite(stored.y) || !std::isfinite(stored.z)) {
        ++tally.degenerate;
        continue;
      }
      auto height_at = [&](double u, double v) {
        return options.height ? options.height(u, v) : evaluate_analytic(options.field, u, v);
      };
      const bool object = decode.space == NormalSpace::object;
      const bool spatial = decode.space != NormalSpace::tangent;  // object or world: stored as the vector itself
      const Frame centre = frame_at(t, b, decode.bitangent);
      // The truth, world space (object space for an object-space map): n' = normalize(n - g),
      // g = (h_u R1 + h_v R2) / det, at the centre; or the mean a supersampled bake stores, taken back
      // to world space through the centre's frame as the decode below takes the map.
      dvec3 truth;
      if (samples_side == 1) {
        if (!bump_truth(t, b, height_at((i + 0.5) / W, (j + 0.5) / H), scale, truth)) {
          ++tally.degenerate;
          continue;
        }
        if (object) truth = to_object[std::size_t(t.primitive)] * truth;
      } else {
        dvec3 sum(0.0);
        for (int q = 0; q < samples_side * samples_side; ++q) {
          const int a = q % samples_side, c = q / samples_side;
          const std::int64_t step = kSubTexel / samples_side;
          double bs[3];
          const int index_s = owner_at(bins, i, j, std::int64_t(i) * kSubTexel + step / 2 + a * step,
                                       std::int64_t(j) * kSubTexel + step / 2 + c * step, bs);
          if (index_s < 0) continue;
          const EvalTriangle& ts = bins.triangles[std::size_t(index_s)];
          dvec3 n_prime;
          if (ts.uv_singular ||
              !bump_truth(ts, bs, height_at((i + (a + 0.5) / samples_side) / W, (j + (c + 0.5) / samples_side) / H),
                          scale, n_prime))
            continue;
          dvec3 value;
          if (spatial) {
            value = object ? to_object[std::size_t(ts.primitive)] * n_prime : n_prime;
          } else {
            // t = [T B N]^-1 n' in the point's own frame; +z where the frame is singular (the bake's rule).
            const Frame f = frame_at(ts, bs, decode.bitangent);
            const glm::dmat3 m(f.t, f.b, f.n);
            const double d = glm::determinant(m);
            value = std::fabs(d) > 1e-6 * glm::length(f.t) * glm::length(f.b) * glm::length(f.n) ? glm::inverse(m) * n_prime
                                                                                                  : dvec3(0, 0, 1);
          }
          const double l = glm::length(value);
          if (l > 0 && std::isfinite(l)) sum += value / l;
        }
        if (!(glm::length(sum) > 0)) {
          ++tally.degenerate;
          continue;
        }
        truth = spatial ? sum : sum.x * centre.t + sum.y * centre.b + sum.z * centre.n;
      }

      // The engine's decode.
      dvec3 tv = decode.encoding == Encoding::unorm ? 2.0 * stored - 1.0 : stored;
      dvec3 decoded;
      if (spatial) {
        decoded = tv;
      } else {
        if (decode.normal_y == NormalY::down) tv.y = -tv.y;
        decoded = tv.x * centre.t + tv.y * centre.b + tv.z * centre.n;
      }
      const double dl = glm::length(decoded), tl = glm::length(truth);
      if (!(dl > 0) || !(tl > 0) || !std::isfinite(dl) || !std::isfinite(tl)) {
        ++tally.degenerate;
        continue;
      }
      const double a = angle_deg(decoded, truth);
      if (options.texel_angles) (*options.texel_angles)[std::size_t(j) * W + i] = float(a);
      tally.angles.push_back(a);
      tally.sum += a;
      tally.max = std::max(tally.max, a);
    }
  });

  NormalEvalStats stats;
  std::vector<double> all;
  double sum = 0.0;
  for (ThreadTally& t : tallies) {
    all.insert(all.end(), t.angles.begin(), t.angles.end());
    sum += t.sum;
    stats.error.max_deg = std::max(stats.error.max_deg, t.max);
    stats.uncovered += t.uncovered;
    stats.degenerate += t.degenerate;
  }
  stats.error.count = all.size();
  if (!all.empty()) {
    stats.error.mean_deg = sum / double(all.size());
    // p99: the smallest angle with at least 99 % of the texels at or below it.
    const std::size_t k = std::size_t(std::ceil(0.99 * double(all.size()))) - 1;
    std::nth_element(all.begin(), all.begin() + std::ptrdiff_t(k), all.end());
    stats.error.p99_deg = all[k];
  }
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return stats;
}

// ---------------------------------------------------------------------------------------------
// Files

namespace {


}  // namespace

// The map's three channels (R G B by name, else the first three), integers scaled exactly.
std::array<int, 3> rgb_channels(const ImageHeader& spec) {
  std::array<int, 3> channel = {0, 1, 2}, found = {-1, -1, -1};
  const char* names[3] = {"R", "G", "B"};
  for (int c = 0; c < int(spec.channels.size()); ++c)
    for (int k = 0; k < 3; ++k)
      if (spec.channels[std::size_t(c)] == names[k]) found[std::size_t(k)] = c;
  if (found[0] >= 0 && found[1] >= 0 && found[2] >= 0) channel = found;
  return channel;
}

NormalImage read_normal_image(const fs::path& path, ImageHeader& header_out) {
  const std::string name = path.string();
  std::error_code ec;
  if (!fs::exists(path, ec)) fail(ErrorCode::input, name, "does not exist; check the path");
  if (!fs::is_regular_file(path, ec)) fail(ErrorCode::input, name, "is not a regular file");
  const std::unique_ptr<ImageReader> in = open_image(path, "normal map");
  const ImageHeader& spec = in->header();
  header_out = spec;
  const int nchannels = int(spec.channels.size());
  // A kiln file of another kind (a solid texture, frames) is named as what it is.
  if (const ImageAttribute* map = spec.find("kiln:map", ImageAttribute::Kind::string); map && map->text != "normal")
    fail(ErrorCode::input, name, "is a kiln " + map->text + " file (kiln:map), not a normal map");
  if (spec.width <= 0 || spec.height <= 0 || spec.depth > 1)
    fail(ErrorCode::input, name, "has zero size; give a normal map of at least 1x1 texels");
  if (spec.width > 32768 || spec.height > 32768)
    fail(ErrorCode::input, name, "is larger than 32768 texels on a side");
  if (nchannels < 3)
    fail(ErrorCode::input, name,
         "has " + std::to_string(nchannels) + " channel(s); a normal map needs three (R G B)");
  const std::array<int, 3> rgb = rgb_channels(spec);
  const int* channel = rgb.data();

  const int first = *std::min_element(channel, channel + 3), last = *std::max_element(channel, channel + 3) + 1;
  const std::size_t n = std::size_t(last - first);
  const std::size_t texels = std::size_t(spec.width) * std::size_t(spec.height);
  NormalImage image;
  image.width = spec.width;
  image.height = spec.height;
  image.name = name;
  image.rgb.resize(texels * 3);
  // Decoded in bands of a few MiB, the three channels picked out of each.
  const int band = std::max(1, int((std::size_t(8) << 20) / (sizeof(float) * n * std::size_t(spec.width))));
  std::vector<float> buffer(std::size_t(std::min(band, spec.height)) * std::size_t(spec.width) * n);
  for (int y = 0; y < spec.height; y += band) {
    const int rows = std::min(band, spec.height - y);
    in->read_rows(y, rows, first, last, buffer.data());
    const std::size_t t0 = std::size_t(y) * std::size_t(spec.width);
    for (std::size_t t = 0; t < std::size_t(rows) * std::size_t(spec.width); ++t)
      for (int k = 0; k < 3; ++k) image.rgb[(t0 + t) * 3 + std::size_t(k)] = buffer[t * n + std::size_t(channel[k] - first)];
  }
  return image;
}

namespace {

std::string attribute_text(const ImageHeader& spec, const char* name) {
  const ImageAttribute* p = spec.find(name, ImageAttribute::Kind::string);
  return p ? p->text : std::string();
}

// The analytic field named by the file: kiln:height, or "height=analytic:NAME" in kiln:inputs.
std::string height_from_header(const ImageHeader& spec) {
  std::string h = attribute_text(spec, "kiln:height");
  if (!h.empty()) return h;
  const std::string inputs = attribute_text(spec, "kiln:inputs");
  const std::size_t at = inputs.find("height=analytic:");
  if (at == std::string::npos || (at > 0 && inputs[at - 1] != ' ')) return "";
  const std::size_t begin = at + 7, end = inputs.find(' ', begin);
  return inputs.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
}

NormalEvalResult run_evaluation(const NormalEvalRequest& r) {
  if (r.mesh_path.empty()) fail(ErrorCode::usage, "", "no mesh given; pass --mesh FILE");
  if (r.map_path.empty()) fail(ErrorCode::usage, "", "no normal map given; pass --normal-ts FILE or --normal-os FILE");
  if (r.uv_set < 0 || r.uv_set > 7) fail(ErrorCode::usage, "", "--uv must be within [0, 7]");
  if (r.height_scale && (!std::isfinite(*r.height_scale) || std::fabs(*r.height_scale) > 1e6))
    fail(ErrorCode::usage, "", "--height-scale must be finite and within [-1e6, 1e6]");
  const std::string map_name = r.map_path.string();

  // The map first (its header may name the field), then the mesh.
  ImageHeader spec;
  NormalImage image = read_normal_image(r.map_path, spec);
  if (r.expected_width > 0 && (image.width != r.expected_width || image.height != r.expected_height))
    fail(ErrorCode::input, map_name,
         "is " + std::to_string(image.width) + "x" + std::to_string(image.height) + ", not the " +
             std::to_string(r.expected_width) + "x" + std::to_string(r.expected_height) + " given with --size");
  const std::string kiln_map = attribute_text(spec, "kiln:map");
  if (!kiln_map.empty() && kiln_map != "normal")
    fail(ErrorCode::input, map_name, "is a kiln " + kiln_map + " file (kiln:map), not a normal map");

  NormalEvalResult result;
  result.map = map_name;
  result.width = image.width;
  result.height = image.height;

  // Each setting: the option, else the file's kiln:* attribute, else the default.
  auto pick = [&](const char* attribute, auto option, auto fallback, auto parse, std::string& from) {
    if (option) {
      from = "option";
      return *option;
    }
    const std::string text = attribute_text(spec, attribute);
    if (text.empty()) {
      from = "default";
      return fallback;
    }
    from = "file";
    auto parsed = parse(text);
    if (!parsed) fail(ErrorCode::input, map_name, std::string("has an unknown ") + attribute + " \"" + text + "\"");
    return *parsed;
  };
  NormalDecode& d = result.decode;
  d.space = pick("kiln:space", r.space, NormalSpace::tangent, [](const std::string& s) -> std::optional<NormalSpace> {
    if (s == "tangent") return NormalSpace::tangent;
    if (s == "object") return NormalSpace::object;
    if (s == "world") return NormalSpace::world;
    return std::nullopt;
  }, result.space_from);
  d.normal_y = pick("kiln:normalY", r.normal_y, NormalY::up, [](const std::string& s) -> std::optional<NormalY> {
    if (s == "up") return NormalY::up;
    if (s == "down") return NormalY::down;
    return std::nullopt;
  }, result.normal_y_from);
  d.encoding = pick("kiln:encoding", r.encoding, Encoding::unorm, [](const std::string& s) -> std::optional<Encoding> {
    if (s == "unorm") return Encoding::unorm;
    if (s == "signed") return Encoding::signed_values;
    return std::nullopt;
  }, result.encoding_from);
  d.bitangent = pick("kiln:bitangent", r.bitangent, Bitangent::vertex, [](const std::string& s) -> std::optional<Bitangent> {
    if (s == "vertex") return Bitangent::vertex;
    if (s == "pixel") return Bitangent::pixel;
    return std::nullopt;
  }, result.bitangent_from);

  if (r.height_scale) {
    result.height_scale = *r.height_scale;
    result.height_scale_from = "option";
  } else if (const ImageAttribute* p = spec.find("kiln:heightScale", ImageAttribute::Kind::float32)) {
    result.height_scale = p->number;
    result.height_scale_from = "file";
  } else {
    result.height_scale = 0.05;
    result.height_scale_from = "default";
  }
  if (r.invert_height) {
    result.invert_height = *r.invert_height;
  } else if (const ImageAttribute* p = spec.find("kiln:invertHeight", ImageAttribute::Kind::int32)) {
    result.invert_height = p->integer != 0;
  }

  const std::string height = r.height.empty() ? height_from_header(spec) : r.height;
  if (height.empty())
    fail(ErrorCode::usage, map_name, "does not say which height it was baked from; pass --height analytic:NAME");
  if (height.rfind("analytic:", 0) != 0)
    fail(ErrorCode::usage, height,
         "kiln eval compares against analytic heights only for now; pass --height analytic:NAME (sines, sines-hf, "
         "bumps, ramp)");
  const std::optional<AnalyticField> field = parse_analytic_field(std::string_view(height).substr(9));
  if (!field)
    fail(ErrorCode::usage, height, "is not an analytic height; the names are sines, sines-hf, bumps and ramp");
  result.field = height;

  SceneOptions scene_options;
  scene_options.uv_set = r.uv_set;
  scene_options.node = r.node;
  const Scene scene = load_scene(r.mesh_path, scene_options);
  const std::vector<PrimitiveFrames> frames = corner_frames(scene, r.recompute_tangents);
  result.triangles = scene.triangles;

  NormalEvalOptions options;
  options.field = *field;
  options.height_scale = result.height_scale;
  options.invert_height = result.invert_height;
  options.decode = d;
  options.threads = r.threads;
  result.stats = evaluate_normal_image(scene, frames, image, options);
  return result;
}

std::uint64_t write_analytic(const AnalyticImageRequest& r) {
  const std::string name = r.output.string();
  if (r.width < 1 || r.height < 1 || r.width > 32768 || r.height > 32768)
    fail(ErrorCode::usage, "",
         "--size " + std::to_string(r.width) + "x" + std::to_string(r.height) + ": each side must be within [1, 32768]");
  const std::string extension = lower_extension(r.output);
  if (extension != ".exr" && extension != ".png")
    fail(ErrorCode::usage, name, "analytic heights are written as .exr (float) or .png (16-bit); choose one");
  check_output_location(r.output);
  const std::string field_name = "analytic:" + std::string(analytic_field_name(r.field));
  auto sample = [&](int i, int j) {
    return evaluate_analytic(r.field, (i + 0.5) / r.width, (j + 0.5) / r.height).h;
  };

  if (extension == ".exr") {
    configure_exr_threads();
    ExrLayout layout;
    layout.width = r.width;
    layout.height = r.height;
    layout.channels = {"Y"};
    layout.format = PixelFormat::float32;
    layout.compression = r.compression;
    layout.attributes = {
        {ExrAttribute::Kind::string, "kiln:version", KILN_VERSION_STRING, 0, 0},
        {ExrAttribute::Kind::string, "kiln:map", "height", 0, 0},
        {ExrAttribute::Kind::string, "kiln:height", field_name, 0, 0},
    };
    ExrWriter writer(r.output, layout);
    const int band = std::max(1, std::min(r.height, int((std::size_t(16) << 20) / (std::size_t(r.width) * 4))));
    std::vector<float> rows(std::size_t(band) * std::size_t(r.width));
    for (int y0 = 0; y0 < r.height; y0 += band) {
      const int count = std::min(band, r.height - y0);
      parallel_rows(count, 0, [&](int, int row) {
        for (int i = 0; i < r.width; ++i) rows[std::size_t(row) * r.width + i] = float(sample(i, y0 + row));
      });
      writer.write_rows(y0, count, rows.data(), sizeof(float), sizeof(float) * std::size_t(r.width));
    }
    return writer.finish();
  }

  std::vector<std::uint16_t> pixels(std::size_t(r.width) * std::size_t(r.height));
  parallel_rows(r.height, 0, [&](int, int j) {
    for (int i = 0; i < r.width; ++i) {
      const double q = std::round(std::clamp(sample(i, j), 0.0, 1.0) * 65535.0);
      pixels[std::size_t(j) * r.width + i] = std::uint16_t(q);
    }
  });
  PngLayout layout;
  layout.width = r.width;
  layout.height = r.height;
  layout.channels = 1;
  layout.compression_level = 3;
  layout.attributes = {{"kiln:version", KILN_VERSION_STRING}, {"kiln:map", "height"}, {"kiln:height", field_name}};
  PngWriter writer(r.output, layout);
  writer.write_rows(0, r.height, pixels.data(), sizeof(std::uint16_t), sizeof(std::uint16_t) * std::size_t(r.width));
  return writer.finish();
}

template <class F>
auto guarded_here(F&& body) {
  return guarded(std::forward<F>(body), "evaluate a smaller map or free memory");
}

}  // namespace

std::expected<NormalEvalResult, Error> evaluate_normal_map(const NormalEvalRequest& request) {
  return guarded_here([&] { return run_evaluation(request); });
}

std::expected<std::uint64_t, Error> write_analytic_image(const AnalyticImageRequest& request) {
  return guarded_here([&] { return write_analytic(request); });
}

std::string normal_eval_json(const NormalEvalResult& r) {
  const NormalEvalStats& s = r.stats;
  nlohmann::json j = {
      {"map", r.map},
      {"size", {r.width, r.height}},
      {"triangles", r.triangles},
      {"height", r.field},
      {"height_scale", r.height_scale},
      {"height_scale_from", r.height_scale_from},
      {"invert_height", r.invert_height},
      {"space", to_string(r.decode.space)},
      {"normal_y", to_string(r.decode.normal_y)},
      {"encoding", to_string(r.decode.encoding)},
      {"bitangent", to_string(r.decode.bitangent)},
      {"from", {{"space", r.space_from}, {"normal_y", r.normal_y_from}, {"encoding", r.encoding_from},
                {"bitangent", r.bitangent_from}}},
      {"count", s.error.count},
      {"mean_deg", s.error.mean_deg},
      {"p99_deg", s.error.p99_deg},
      {"max_deg", s.error.max_deg},
      {"uncovered", s.uncovered},
      {"degenerate", s.degenerate},
      {"seconds", s.seconds},
  };
  return j.dump(2) + "\n";
}

}  // namespace kiln
