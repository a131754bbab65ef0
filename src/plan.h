// plan: the stages a request needs, each with the reason it runs or is skipped (ARCHITECTURE.md:
// nothing runs that no output needs).
#pragma once

#include <string>
#include <vector>

#include "kiln/kiln.h"

namespace kiln {

struct PlannedStage {
  std::string name;
  bool run = false;
  std::string reason;
};

std::vector<PlannedStage> plan_bake(const BakeRequest& request);

// Whether the normal map of a request goes to the unit-quad stage (height_normal.comp): no mesh, a
// height map, one of its 3x3 filters, one sample, a tangent-space EXR alone. Every other normal bake
// runs the mesh stage (uv_raster + mesh_normal), on the unit quad as a two-triangle mesh when no mesh
// is given.
bool uses_unit_quad_stage(const BakeRequest& request);

}  // namespace kiln
