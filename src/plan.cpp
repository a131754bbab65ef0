// plan: which stages a bake runs, and why.
#include "plan.h"
#include "file_names.h"

#include <cctype>

namespace kiln {

bool uses_unit_quad_stage(const BakeRequest& r) {
  const std::string e = lower_extension(r.normal_ts_path);
  return r.mesh_path.empty() && r.analytic_height.empty() && r.normal_os_path.empty() && r.normal_ws_path.empty() &&
         r.samples == 1 && e == ".exr" && r.filter != Filter::central4 && r.filter != Filter::central6;
}

std::vector<PlannedStage> plan_bake(const BakeRequest& request) {
  const bool normals =
      !request.normal_ts_path.empty() || !request.normal_os_path.empty() || !request.normal_ws_path.empty();
  const bool mesh = !request.mesh_path.empty();
  const bool mesh_out = !request.mesh_out_path.empty();
  const bool frames = !request.frames_path.empty();
  const bool quad_stage = normals && uses_unit_quad_stage(request);
  const bool mesh_stage = normals && !quad_stage;
  const bool analytic = !request.analytic_height.empty();
  std::vector<PlannedStage> stages;
  const bool solid = !request.solid_path.empty(), volume = !request.volume_path.empty();
  const bool only_volume = volume && !normals && !mesh_out && !frames && !solid;
  stages.push_back({"mesh", mesh && !only_volume,
                    only_volume ? std::string("a volume needs no mesh: the pattern is evaluated at voxel centres") +
                                      (mesh ? " (--mesh is not read)" : "")
                    : mesh      ? "--mesh given"
                                : "no mesh given: the bake is on the unit quad (docs/conventions.md)"});
  stages.push_back({"tangents", mesh && !only_volume,
                    only_volume ? "no output needs tangent frames"
                    : mesh      ? "per-corner frames for the mesh's outputs"
                         : "the unit quad's frame is constant: T = +x, B = +y, N = +z"});
  stages.push_back({"read_height", normals && !analytic,
                    !normals   ? "no output needs a height map"
                    : analytic ? "analytic height " + request.analytic_height + ": sampled on the fly"
                               : "the normal maps are computed from it"});
  stages.push_back({"uv_raster", frames,
                    frames ? "--frames asked for"
                    : mesh_stage ? "the mesh normal stage rasterizes the atlas itself"
                    : mesh       ? "no output needs texel frames"
                                 : "the unit quad covers every texel with one surface"});
  stages.push_back({"device", normals || frames || solid || volume,
                    quad_stage ? "height_normal runs on the device; set up and compiled while the height map is read"
                    : mesh_stage ? "uv_raster and mesh_normal run on the device"
                    : frames     ? "uv_raster runs on the device"
                    : solid || volume ? "solid patterns run on the device"
                                 : "no output needs the device"});
  stages.push_back({"height_normal", quad_stage,
                    quad_stage   ? "--normal-ts on the unit quad, filter " + std::string(to_string(request.filter))
                    : mesh_stage ? "the mesh stage bakes the normal maps"
                                 : "no normal map asked for"});
  stages.push_back({"write_exr", quad_stage, quad_stage ? "streamed band by band while the device computes" : "no unit-quad EXR"});
  std::string why_mesh;
  if (mesh_stage) {
    why_mesh = mesh ? "normal maps on the mesh" : "on the unit quad as a mesh: ";
    if (!mesh) {
      std::vector<std::string> reasons;
      if (analytic) reasons.push_back("analytic height");
      if (!request.normal_os_path.empty()) reasons.push_back("--normal-os");
      if (!request.normal_ws_path.empty()) reasons.push_back("--normal-ws");
      if (request.samples != 1) reasons.push_back("--samples " + std::to_string(request.samples));
      if (request.filter == Filter::central4 || request.filter == Filter::central6)
        reasons.push_back("filter " + std::string(to_string(request.filter)));
      if (reasons.empty()) reasons.push_back("PNG output");
      for (std::size_t i = 0; i < reasons.size(); ++i) why_mesh += (i ? ", " : "") + reasons[i];
    }
  }
  stages.push_back({"mesh_normal", mesh_stage, mesh_stage ? why_mesh : "no normal map for the mesh stage"});
  stages.push_back({"write_normals", mesh_stage, mesh_stage ? "EXR or PNG by extension" : "no mesh-stage normal map"});
  stages.push_back({"write_mesh", mesh_out, mesh_out ? "--mesh-out asked for" : "no --mesh-out"});
  // Solid textures (src/solid.cpp).
  stages.push_back({"solid", solid,
                    solid ? "--solid: pattern " + request.solid.pattern +
                                " at each texel's surface point (uv_raster coverage, then the solid shading pass)"
                          : "no --solid"});
  stages.push_back({"volume", volume,
                    volume ? "--volume: pattern " + request.solid.pattern + " at voxel centres, no mesh stage"
                           : "no --volume"});
  return stages;
}

}  // namespace kiln
