// normal_reference: the mesh normal-map bake of docs/conventions.md ("Normal maps on a mesh") written
// again on the CPU in double precision, sharing no code with src/mesh_normal.cpp, src/height_derivatives.cpp
// or their shaders (coverage comes from tests/raster_reference.cpp), so that the two can disagree.
#pragma once

#include <optional>
#include <vector>

#include "analytic.h"
#include "gltf_scene.h"
#include "gltf_writer.h"
#include "kiln/kiln.h"

namespace kiln::normal_reference {

struct Options {
  int width = 64, height = 64, samples = 1;
  double height_scale = 0.05;
  bool invert = false;
  Filter filter = Filter::central;
  Wrap wrap = Wrap::repeat;
  NormalY normal_y = NormalY::up;
  Encoding encoding = Encoding::unorm;
  Bitangent bitangent = Bitangent::vertex;
  bool exact = false;  // analytic fields only: the exact derivatives at each sample instead of the filter
};

struct Texel {
  double mask = 0;     // covered fraction of the samples
  double ts[3] = {0, 0, 1};  // unit tangent-space normal (before encoding)
  double os[3] = {0, 0, 0};  // unit object-space normal
  double world[3] = {0, 0, 1};  // the texel's world normal (first covered sample's frame)
  double frame[9] = {};         // that sample's [T B N] (columns), as an engine decodes with it
};

// Either `field` (a height map) or `analytic` (sampled at texel centres of a width x height map).
std::vector<Texel> bake(const Scene& scene, const std::vector<PrimitiveFrames>& frames, const HeightField* field,
                        std::optional<AnalyticField> analytic, const Options& options);

// h_u, h_v of the filter at integer height texel (i, j) of the extended field, per unit of u and v.
void filter_derivatives(const HeightField* field, std::optional<AnalyticField> analytic, int width, int height, int i,
                        int j, const Options& o, double& hu, double& hv);

}  // namespace kiln::normal_reference
