// frames_output: `--frames OUT.exr`: the scene's triangles in world space, rasterized in UV space on the
// device (uv_raster), written as a float EXR of P N T mask per texel (docs/conventions.md).
#pragma once

#include <functional>
#include <vector>

#include "gltf_scene.h"
#include "gltf_writer.h"
#include "kiln/kiln.h"
#include "uv_raster.h"
#include "vk_context.h"

namespace kiln {

// World-space atlas triangles: positions by the node transform, normals by its inverse transpose,
// tangents by the transform with w flipped where the transform mirrors (det < 0), so that
// w * cross(N, T) still points to image up.
std::vector<RasterTriangle> world_triangles(const Scene& scene, const std::vector<PrimitiveFrames>& frames);

struct FramesOutcome {
  OutputReport output;
  FrameStats stats;
};

// `device_done`, when set, is called once the device work is over and before the file is written (a
// recipe's shared device then serves the next bake while this one writes).
FramesOutcome write_frames(VulkanContext& context, const Scene& scene, const std::vector<PrimitiveFrames>& frames,
                           const BakeRequest& request, int width, int height, const std::string& mesh_hash,
                           const std::function<void()>& device_done = {});

}  // namespace kiln
