// mesh_normal: scene -> per-triangle surface attributes -> uv_raster coverage -> the mesh normal shading
// pass, whose extra input is the band's window of height derivatives.
#include "mesh_normal.h"

#include <Imath/half.h>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>

#include "analytic_fields.h"
#include "failure.h"
#include "frames_output.h"
#include "half_bits.h"
#include "layouts.h"
#include "mesh_normal_layout.h"

namespace kiln {
namespace {

using Attributes = std::array<float, 4 * KILN_MN_ATTRIBUTE_TEXELS>;

void put(Attributes& a, int texel, const glm::dvec3& v, double w = 0.0) {
  a[std::size_t(4 * texel)] = float(v.x);
  a[std::size_t(4 * texel + 1)] = float(v.y);
  a[std::size_t(4 * texel + 2)] = float(v.z);
  a[std::size_t(4 * texel + 3)] = float(w);
}

// Per triangle, in the order of world_triangles(): the corners' world normals and tangents, P_u and
// P_v, and the world-to-object map for normals. P_u and P_v come from the primitive's own positions
// (differences of nearby points lose nothing far from the origin) and are then mapped by the node's
// linear part, in double.
std::vector<Attributes> surface_attributes(const Scene& scene, std::span<const RasterTriangle> triangles,
                                           bool world, std::uint64_t& degenerate) {
  std::vector<Attributes> out;
  out.reserve(triangles.size());
  std::size_t t = 0;
  for (const ScenePrimitive& p : scene.primitives) {
    const glm::dmat3 linear(p.world);
    // normals: n_object ~ A^T n_world; world space (--normal-ws): the identity
    const glm::dmat3 to_object = world ? glm::dmat3(1.0) : glm::transpose(linear);
    for (std::size_t c = 0; c < p.indices.size(); c += 3, ++t) {
      const RasterTriangle& r = triangles[t];
      Attributes a{};
      for (int k = 0; k < 3; ++k) {
        put(a, KILN_MN_ATTR_TANGENT + k, glm::dvec3(r.tangent[k][0], r.tangent[k][1], r.tangent[k][2]),
            r.tangent[k][3]);
      }
      const glm::dvec3 p0 = p.positions[p.indices[c]], p1 = p.positions[p.indices[c + 1]],
                       p2 = p.positions[p.indices[c + 2]];
      const glm::dvec2 t0 = p.uvs[p.indices[c]], t1 = p.uvs[p.indices[c + 1]], t2 = p.uvs[p.indices[c + 2]];
      const glm::dvec3 e1 = p1 - p0, e2 = p2 - p0;
      const glm::dvec2 d1 = t1 - t0, d2 = t2 - t0;
      const double det = d1.x * d2.y - d2.x * d1.y;
      glm::dvec3 pu(0.0), pv(0.0);
      if (det != 0.0 && std::isfinite(det)) {
        // [e1 e2] = [P_u P_v] [d1 d2]
        pu = linear * ((e1 * d2.y - e2 * d1.y) / det);
        pv = linear * ((e2 * d1.x - e1 * d2.x) / det);
      }
      if (det == 0.0 || glm::length(glm::cross(e1, e2)) == 0.0) ++degenerate;
      for (int k = 0; k < 3; ++k)
        put(a, KILN_MN_ATTR_NORMAL_PU + k, glm::dvec3(r.normal[k][0], r.normal[k][1], r.normal[k][2]), pu[k]);
      put(a, KILN_MN_ATTR_PV, pv);
      for (int k = 0; k < 3; ++k) put(a, KILN_MN_ATTR_OBJECT + k, glm::dvec3(to_object[0][k], to_object[1][k], to_object[2][k]));
      out.push_back(a);
    }
  }
  return out;
}

std::uint32_t format_id(StoredFormat f) {
  switch (f) {
    case StoredFormat::float32: return KILN_MN_FORMAT_FLOAT;
    case StoredFormat::half: return KILN_MN_FORMAT_HALF;
    case StoredFormat::unorm16: return KILN_MN_FORMAT_UNORM16;
  }
  return KILN_MN_FORMAT_HALF;
}

std::uint32_t analytic_id(const HeightSource& h) {
  if (!h.analytic) return KILN_ANALYTIC_NONE;
  switch (*h.analytic) {
    case AnalyticField::sines: return KILN_ANALYTIC_SINES;
    case AnalyticField::sines_hf: return KILN_ANALYTIC_SINES_HF;
    case AnalyticField::bumps: return KILN_ANALYTIC_BUMPS;
    case AnalyticField::ramp: return KILN_ANALYTIC_RAMP;
  }
  return KILN_ANALYTIC_NONE;
}

// Angle statistics in O(1) memory: the exact mean and max, and p99 as the smallest value with at least
// 99 % of the texels at or below it, from a histogram of the angles rounded to half precision (the
// unit-quad stage's rule; half keeps 11 significant bits, so p99 is exact to 0.05 %).
class AngleHistogram {
 public:
  // Values are taken in batches (the half conversion of a batch is one call).
  void add(float degrees) {
    pending_[pending_count_++] = degrees;
    if (pending_count_ == pending_.size()) flush();
  }
  void flush() {
    std::array<std::uint16_t, kBatch> bits;
    for (std::size_t i = 0; i < pending_count_; ++i) {
      const float d = pending_[i];
      ++count_;
      sum_ += d;
      max_ = std::max(max_, d);
      pending_[i] = std::min(d, 65504.0f);
    }
    half_bits(pending_.data(), 1, 1, pending_count_, bits.data());
    for (std::size_t i = 0; i < pending_count_; ++i) ++bins_[bits[i] & 0x7fff];
    pending_count_ = 0;
  }
  AngleStats stats() {
    flush();
    AngleStats s;
    s.count = count_;
    if (count_ == 0) return s;
    s.mean_deg = sum_ / double(count_);
    s.max_deg = max_;
    const std::uint64_t needed = (99 * count_ + 99) / 100;  // ceil(0.99 count)
    std::uint64_t seen = 0;
    for (std::size_t bits = 0; bits < bins_.size(); ++bits) {
      seen += bins_[bits];
      if (seen >= needed) {
        Imath::half h;
        h.setBits(std::uint16_t(bits));
        s.p99_deg = std::min<double>(float(h), max_);
        break;
      }
    }
    return s;
  }

 private:
  std::uint64_t count_ = 0;
  double sum_ = 0;
  float max_ = 0;
  std::vector<std::uint64_t> bins_ = std::vector<std::uint64_t>(1 << 15, 0);
  static constexpr std::size_t kBatch = 256;
  std::array<float, kBatch> pending_;
  std::size_t pending_count_ = 0;
};

// The shading pass's specialization constants for `job` (the pipeline's key with the samples).
std::vector<SpecializationConstant> mesh_normal_constants(const MeshNormalJob& job) {
  const HeightSource& height = job.height;
  const int W = job.width, H = job.height_texels;
  const int S = int(std::lround(std::sqrt(double(job.samples))));
  return {
      {KILN_MN_SPEC_ANALYTIC, analytic_id(height)},
      {KILN_MN_SPEC_BITANGENT, job.bitangent == Bitangent::pixel ? 1u : 0u},
      {KILN_MN_SPEC_ENCODING, job.encoding == Encoding::unorm ? std::uint32_t(KILN_ENCODING_UNORM)
                                                              : std::uint32_t(KILN_ENCODING_SIGNED)},
      {KILN_MN_SPEC_Y_DOWN, job.normal_y == NormalY::down ? 1u : 0u},
      {KILN_MN_SPEC_TS_FORMAT, format_id(job.ts_format)},
      {KILN_MN_SPEC_OS_FORMAT, format_id(job.os_format)},
      {KILN_MN_SPEC_WANT_OS, job.want_os ? 1u : 0u},
      {KILN_MN_SPEC_HEIGHT_WIDTH, std::uint32_t(height.width)},
      {KILN_MN_SPEC_HEIGHT_HEIGHT, std::uint32_t(height.height)},
      // Sample coordinates are (2 (i S + a) + 1) / (2 S W): to height texels, times the map's width.
      {KILN_MN_SPEC_TO_HEIGHT_X, std::bit_cast<std::uint32_t>(float(double(height.width) / (2.0 * S * W)))},
      {KILN_MN_SPEC_TO_HEIGHT_Y, std::bit_cast<std::uint32_t>(float(double(height.height) / (2.0 * S * H)))},
      {KILN_MN_SPEC_ANALYTIC_SCALE, std::bit_cast<std::uint32_t>(float(height.scale))},
      {KILN_MN_SPEC_ALIGNED,
       job.aligned_window && height.width == W && height.height == H && (S == 1 || S == 2 || S == 4) ? 1u : 0u},
  };
}

}  // namespace

void prepare_mesh_normal_pipeline(VulkanContext& context, const MeshNormalJob& job, bool all_small) {
  ShadingPass pass;
  pass.shader = ShaderId::mesh_normal;
  pass.constants = mesh_normal_constants(job);
  shading_pipeline(context, pass, job.samples, true, all_small);
}

Scene unit_quad_scene() {
  Scene scene;
  scene.file = "unit quad";
  ScenePrimitive p;
  p.node_name = "unit quad";
  // P = (u, 1 - v, 0), N = +z, T = +x (docs/conventions.md, "The unit quad").
  p.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  for (const glm::dvec2& uv : p.uvs) p.positions.push_back({uv.x, 1.0 - uv.y, 0.0});
  p.normals.assign(4, glm::dvec3(0, 0, 1));
  p.tangents.assign(4, glm::dvec4(1, 0, 0, 1));
  p.indices = {0, 3, 1, 1, 3, 2};
  p.mode = "triangles";
  scene.primitives.push_back(std::move(p));
  scene.triangles = 2;
  return scene;
}

MeshNormalMap bake_mesh_normals(VulkanContext& context, const MeshNormalJob& job) {
  MeshNormalMap result;
  const std::vector<RasterTriangle> triangles = world_triangles(*job.scene, *job.frames);
  const std::vector<Attributes> attributes = surface_attributes(*job.scene, triangles, job.os_world, result.stats.degenerate_triangles);
  const HeightSource& height = job.height;
  const int W = job.width, H = job.height_texels;

  ShadingPass pass;
  pass.shader = ShaderId::mesh_normal;
  pass.constants = mesh_normal_constants(job);
  pass.output_floats = job.want_os ? KILN_MN_OUTPUT_FLOATS : KILN_MN_OUTPUT_FLOATS_TS;
  pass.attribute_texels = KILN_MN_ATTRIBUTE_TEXELS;
  pass.inverse_area_float = KILN_MN_ATTR_INVERSE_AREA_FLOAT;
  pass.fill_attributes = [&attributes](std::size_t triangle, float (*texels)[4]) {
    std::memcpy(texels, attributes[triangle].data(), sizeof(Attributes));
  };
  pass.extra_texels = [&](int y0, int y1) { return derivative_window(height, W, H, y0, y1).texels(); };
  pass.fill_extra = [&](int y0, int y1, float* texels) {
    fill_derivatives(height, derivative_window(height, W, H, y0, y1), texels);
  };
  pass.mask_channel = KILN_MN_MASK_CHANNEL;
  pass.map_floats = job.want_os ? KILN_MN_MAP_FLOATS_OS : KILN_MN_MAP_FLOATS_TS;
  // Background (docs/conventions.md): +z encoded and stored as the shader stores it, 0 in object space.
  {
    const bool unorm = job.encoding == Encoding::unorm;
    const float half_way = job.ts_format == StoredFormat::unorm16 ? 32768.0f : 0.5f;  // roundEven(0.5 * 65535)
    const float one = job.ts_format == StoredFormat::unorm16 ? 65535.0f : 1.0f;
    pass.background.assign(std::size_t(pass.map_floats), 0.0f);
    pass.background[0] = pass.background[1] = unorm ? half_way : 0.0f;
    if (!unorm && job.normal_y == NormalY::down) pass.background[1] = -0.0f;  // the shader's -y of +0
    pass.background[2] = one;
  }
  if (job.compact_map) {
    if (job.ts_format == StoredFormat::float32 || (job.want_os && job.os_format == StoredFormat::float32))
      fail(ErrorCode::usage, "", "a compact normal map holds half or unorm16 values only");
    const MapCode ts = job.ts_format == StoredFormat::unorm16 ? MapCode::integer : MapCode::half;
    const MapCode os = job.os_format == StoredFormat::unorm16 ? MapCode::integer : MapCode::half;
    // The mask + 2 * flags as a half: exact at 1, 4 and 16 samples (multiples of 1/16 below 8), rounded
    // at 9; only its sign is read from the map (coverage, padding's seeds), and no file stores it.
    pass.map_codes = {ts, ts, ts, MapCode::half};
    if (job.want_os) pass.map_codes.insert(pass.map_codes.end(), {os, os, os});
  }
  // The figures, over covered texels, as the bands arrive.
  AngleHistogram ts_loss, os_loss, discretization, ts_truth, os_truth;
  MeshNormalStats& stats = result.stats;
  const int floats = pass.output_floats;
  const int at_ts_loss = job.want_os ? KILN_MN_OUT_TS_LOSS : KILN_MN_OUT_TS_LOSS_TS;
  const int at_discretization = job.want_os ? KILN_MN_OUT_DISCRETIZATION : KILN_MN_OUT_DISCRETIZATION_TS;
  const int at_ts_truth = job.want_os ? KILN_MN_OUT_TS_TRUTH : KILN_MN_OUT_TS_TRUTH_TS;
  pass.on_texels = [&](const TexelSpan& span) {
    const float* t = span.texels;
    for (int i = 0; i < span.count; ++i, t += floats) {
      const float m = t[KILN_MN_MASK_CHANNEL];
      if (!(m > 0.0f)) continue;
      const int flags = int(m / 2.0f);
      ++stats.covered_texels;
      if (flags & KILN_MN_FLAG_SINGULAR_BUMP) ++stats.singular_bump_texels;
      if (flags & KILN_MN_FLAG_SINGULAR_FRAME) ++stats.singular_frame_texels;
      ts_loss.add(t[at_ts_loss]);
      if (t[at_discretization] >= 0.0f) discretization.add(t[at_discretization]);
      if (t[at_ts_truth] >= 0.0f) ts_truth.add(t[at_ts_truth]);
      if (job.want_os) {
        os_loss.add(t[KILN_MN_OUT_OS_LOSS]);
        if (t[KILN_MN_OUT_OS_TRUTH] >= 0.0f) os_truth.add(t[KILN_MN_OUT_OS_TRUTH]);
      }
    }
  };

  FrameOptions options;
  options.width = W;
  options.height = H;
  options.samples = job.samples;
  options.padding = job.padding;
  options.max_band_texels = job.max_band_texels;
  options.prepared_map = job.prepared_map;
  options.fuse_coverage = job.fuse_coverage;
  options.bad_triangle = [&](std::size_t index, const std::string& what) { fail_on_triangle(*job.scene, index, what); };
  std::vector<FrameMap> maps = rasterize_and_shade(context, triangles, options, {&pass, 1});
  result.map = std::move(maps.front());
  stats.raster = result.map.stats;
  stats.ts_loss = ts_loss.stats();
  stats.os_loss = os_loss.stats();
  stats.discretization = discretization.stats();
  if (height.analytic) {
    stats.ts_truth = ts_truth.stats();
    if (job.want_os) stats.os_truth = os_truth.stats();
  }
  return result;
}

TexelVector prepare_normal_map(int width, int height, bool want_os, bool compact) {
  const int floats = map_texel_floats(want_os ? KILN_MN_MAP_FLOATS_OS : KILN_MN_MAP_FLOATS_TS, compact);
  return touched_texels(std::size_t(width) * std::size_t(height) * std::size_t(floats));
}

void extract_rgb(const FrameMap& map, int first, StoredFormat format, int y0, int rows, std::vector<std::uint8_t>& out) {
  const std::size_t count = std::size_t(map.width) * std::size_t(rows);
  const std::size_t stride = std::size_t(map.floats_per_texel);
  if (map.codes) {  // the codes are what the file stores: half bits, or the unorm16 integers
    out.resize(count * 3 * sizeof(std::uint16_t));
    auto* o = reinterpret_cast<std::uint16_t*>(out.data());
    const char* texel = reinterpret_cast<const char*>(map.texels.data() + std::size_t(y0) * std::size_t(map.width) * stride);
    for (std::size_t i = 0; i < count; ++i, texel += stride * sizeof(float), o += 3)
      std::memcpy(o, texel + 2 * std::size_t(first), 3 * sizeof(std::uint16_t));
    return;
  }
  const float* in = map.texels.data() + std::size_t(y0) * std::size_t(map.width) * stride + std::size_t(first);
  switch (format) {
    case StoredFormat::half: {
      out.resize(count * 3 * sizeof(std::uint16_t));
      auto* o = reinterpret_cast<std::uint16_t*>(out.data());
      half_bits(in, stride, 3, count, o);  // exact: the device rounded already
      break;
    }
    case StoredFormat::float32: {
      out.resize(count * 3 * sizeof(float));
      auto* o = reinterpret_cast<float*>(out.data());
      for (std::size_t i = 0; i < count; ++i, in += stride)
        for (int c = 0; c < 3; ++c) *o++ = in[c];
      break;
    }
    case StoredFormat::unorm16: {
      out.resize(count * 3 * sizeof(std::uint16_t));
      auto* o = reinterpret_cast<std::uint16_t*>(out.data());
      for (std::size_t i = 0; i < count; ++i, in += stride)
        for (int c = 0; c < 3; ++c) *o++ = std::uint16_t(std::clamp(in[c], 0.0f, 65535.0f));
      break;
    }
  }
}

}  // namespace kiln
