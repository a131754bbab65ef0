// plan: which stages a bake runs, and why.
#include "plan.h"

namespace kiln {

std::vector<PlannedStage> plan_bake(const BakeRequest& request) {
  const bool normals = !request.normal_ts_path.empty();
  const bool mesh = !request.mesh_path.empty();
  const bool mesh_out = !request.mesh_out_path.empty();
  const bool frames = !request.frames_path.empty();
  std::vector<PlannedStage> stages;
  stages.push_back({"mesh", mesh,
                    mesh ? "--mesh given" : "no mesh given: the bake is on the unit quad (docs/conventions.md)"});
  stages.push_back({"tangents", mesh,
                    mesh ? "per-corner frames for the mesh's outputs"
                         : "the unit quad's frame is constant: T = +x, B = +y, N = +z"});
  stages.push_back({"write_mesh", mesh_out, mesh_out ? "--mesh-out asked for" : "no --mesh-out"});
  stages.push_back({"read_height", normals,
                    normals ? "the tangent-space normal map is computed from it" : "no output needs a height map"});
  stages.push_back({"uv_raster", frames,
                    frames ? "--frames asked for"
                           : mesh ? "no output needs texel frames" : "the unit quad covers every texel with one surface"});
  stages.push_back({"device", normals || frames,
                    normals ? "height_normal runs on the device; set up and compiled while the height map is read"
                            : frames ? "uv_raster runs on the device" : "no output needs the device"});
  stages.push_back({"height_normal", normals,
                    normals ? "--normal-ts asked for, filter " + std::string(to_string(request.filter))
                            : "no normal map asked for"});
  stages.push_back({"write_exr", normals, normals ? "streamed band by band while the device computes" : "no EXR output"});
  return stages;
}

}  // namespace kiln
