// frames_output: world-space triangles -> device UV raster -> frames EXR.
#include "frames_output.h"

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>

#include <filesystem>

#include "exr_writer.h"
#include "failure.h"
#include "kiln_version.h"

namespace kiln {

std::vector<RasterTriangle> world_triangles(const Scene& scene, const std::vector<PrimitiveFrames>& frames) {
  std::vector<RasterTriangle> out;
  out.reserve(scene.triangles);
  for (std::size_t i = 0; i < scene.primitives.size(); ++i) {
    const ScenePrimitive& p = scene.primitives[i];
    const PrimitiveFrames& f = frames[i];
    const glm::dmat3 linear(p.world);
    const glm::dmat3 normal_matrix = glm::transpose(glm::inverse(linear));
    const double mirror = glm::determinant(linear) < 0 ? -1.0 : 1.0;
    for (std::size_t c = 0; c < p.indices.size(); c += 3) {
      RasterTriangle t{};
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = p.indices[c + k];
        const glm::dvec3 position = glm::dvec3(p.world * glm::dvec4(p.positions[v], 1.0));
        const glm::dvec3 n_object = p.normals.empty() ? glm::dvec3(f.normals[c + k]) : p.normals[v];
        glm::dvec3 n = normal_matrix * n_object;
        const double nl = glm::length(n);
        n = nl > 0 ? n / nl : glm::dvec3(0, 0, 1);
        glm::dvec3 tangent = linear * glm::dvec3(f.tangents[c + k]);
        const double tl = glm::length(tangent);
        tangent = tl > 0 ? tangent / tl : glm::dvec3(1, 0, 0);
        t.uv[k][0] = float(p.uvs[v].x);
        t.uv[k][1] = float(p.uvs[v].y);
        for (int a = 0; a < 3; ++a) {
          t.position[k][a] = float(position[a]);
          t.normal[k][a] = float(n[a]);
          t.tangent[k][a] = float(tangent[a]);
        }
        t.tangent[k][3] = float(f.tangents[c + k].w * mirror);
      }
      out.push_back(t);
    }
  }
  return out;
}

FramesOutcome write_frames(VulkanContext& context, const Scene& scene, const std::vector<PrimitiveFrames>& frames,
                           const BakeRequest& request, int width, int height, const std::string& mesh_hash,
                           const std::function<void()>& device_done) {
  const std::vector<RasterTriangle> triangles = world_triangles(scene, frames);
  FrameOptions options;
  options.width = width;
  options.height = height;
  options.samples = request.samples;
  options.padding = request.padding;
  options.bad_triangle = [&](std::size_t index, const std::string& what) { fail_on_triangle(scene, index, what); };
  const FrameMap map = bake_frames(context, triangles, options);
  if (device_done) device_done();

  ExrLayout layout;
  layout.width = width;
  layout.height = height;
  layout.channels = {"P.x", "P.y", "P.z", "N.x", "N.y", "N.z", "T.x", "T.y", "T.z", "T.w", "mask"};
  layout.format = PixelFormat::float32;  // positions and frames are float (docs/conventions.md)
  layout.compression = request.compression;
  layout.zip_level = request.zip_level;
  bool generated = false;
  for (const PrimitiveFrames& f : frames) generated = generated || f.generated;
  layout.attributes = {
      {ExrAttribute::Kind::string, "kiln:version", KILN_VERSION_STRING, 0, 0},
      {ExrAttribute::Kind::string, "kiln:map", "frames", 0, 0},
      {ExrAttribute::Kind::string, "kiln:space", "world", 0, 0},
      {ExrAttribute::Kind::string, "kiln:tangents", generated ? "mikktspace" : "file", 0, 0},
      {ExrAttribute::Kind::int32, "kiln:samples", "", 0, request.samples},
      {ExrAttribute::Kind::int32, "kiln:padding", "", 0, request.padding},
      {ExrAttribute::Kind::int32, "kiln:uvSet", "", 0, request.uv_set},
      {ExrAttribute::Kind::string, "kiln:inputs", "mesh=" + request.mesh_path.filename().string() + " " + mesh_hash,
       0, 0},
      {ExrAttribute::Kind::string, "kiln:inputHash", mesh_hash, 0, 0},
  };
  ExrWriter writer(request.frames_path, layout);
  const std::size_t texel_stride = kFrameFloats * sizeof(float);
  writer.write_rows(0, height, map.texels.data(), texel_stride, texel_stride * std::size_t(width));
  FramesOutcome outcome;
  outcome.output.role = "frames";
  outcome.output.path = request.frames_path.string();
  outcome.output.width = width;
  outcome.output.height = height;
  outcome.output.channels = "P.xyz N.xyz T.xyzw mask";
  outcome.output.pixel_type = "float";
  outcome.output.compression = std::string(to_string(request.compression));
  outcome.output.bytes = writer.finish();
  outcome.stats = map.stats;
  return outcome;
}

}  // namespace kiln
