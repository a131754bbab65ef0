// normal_outputs: `--normal-ts` / `--normal-os` on a mesh (or the unit quad through the mesh stage):
// the bake of mesh_normal, written as EXR (half or float) or 16-bit PNG by each file's extension, with
// the conventions in the header and every error figure in the report.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "gltf_scene.h"
#include "gltf_writer.h"
#include "height_derivatives.h"
#include "kiln/kiln.h"
#include "mesh_normal.h"
#include "vk_context.h"

namespace kiln {

struct NormalOutputsJob {
  const Scene* scene = nullptr;
  const std::vector<PrimitiveFrames>* frames = nullptr;
  HeightSource height;
  int width = 0, height_texels = 0;
  std::string tangents;  // kiln:tangents: "mikktspace", "file", "unit-quad"
  std::string inputs;    // kiln:inputs
  std::string input_hash;
  std::string options_hash;
  std::string height_channel;  // kiln:heightChannel: the channel read ("Y", "R", ...); "" for an analytic field
  // Called, when set, once the device work is over and before the files are written (a recipe's
  // shared device then serves the next bake while this one writes).
  std::function<void()> device_done;
  TexelVector* prepared_map = nullptr;  // MeshNormalJob::prepared_map
};

struct NormalOutcome {
  std::vector<OutputReport> outputs;
  MeshNormalStats stats;
  double bake_seconds = 0, write_seconds = 0;
  // The tangent-space map as glTF's normalTexture wants it (16-bit values, 3 per texel) when it was
  // baked with glTF's conventions (unorm, Y up, vertex bitangent); else empty.
  std::vector<std::uint16_t> gltf_normal_texels;
};

// Throws Failure.
NormalOutcome write_mesh_normal_maps(VulkanContext& context, const BakeRequest& request, const NormalOutputsJob& job);

// The stored format of an output file: PNG is 16-bit unorm, EXR as --format says.
StoredFormat stored_format(const std::filesystem::path& path, PixelFormat format);

// The stored formats of the bake's tangent-space and object-space values: each output's; without a
// tangent-space output its (unwritten) values are stored as the object-space ones are, without an
// object-space output as float.
struct StoredFormats {
  StoredFormat ts = StoredFormat::float32, os = StoredFormat::float32;
};
StoredFormats stored_formats(const BakeRequest& request);

// The options of the mesh normal bake `request` asks for (everything but the scene, the height and the
// sizes): what write_mesh_normal_maps bakes with, and what a guess of its pipeline starts from.
MeshNormalJob mesh_normal_options(const BakeRequest& request);

// Whether the bake's map is kept in 16-bit codes (MeshNormalJob::compact_map): no output stores floats.
bool compact_normal_map(const BakeRequest& request);

}  // namespace kiln
