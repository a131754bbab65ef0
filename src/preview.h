// preview: an offscreen Vulkan raster preview of a mesh with its normal map (`kiln preview`): a graphics
// pipeline (shaders/preview.vert, shaders/preview.frag) with colour and depth attachments, no window
// system and no swapchain, read back to the host. `lit` shades the normal map decoded as an engine does
// (docs/conventions.md, "Tangent-space normal maps"), `normals` shows the decoded world-space normal,
// `displaced` renders the true geometry: the mesh subdivided on the CPU and displaced along its smooth
// normal by height-scale x h, lit with its geometric (face) normals; `parallax` is parallax occlusion
// mapping of the height map (the relief carved below the surface), lit with the normal map.
#pragma once

#include <glm/vec3.hpp>

#include <cstdint>
#include <expected>
#include <filesystem>
#include <optional>
#include <string>
#include <memory>
#include <vector>

#include "gltf_scene.h"
#include "gltf_writer.h"
#include "image_read.h"
#include "kiln/kiln.h"
#include "normal_eval.h"
#include "vk_context.h"

namespace kiln {

enum class PreviewMode { lit, normals, displaced, parallax };

std::string_view to_string(PreviewMode m);

// What is rendered: the mesh (world space by its nodes), its corner frames, and the maps the mode needs.
struct PreviewInput {
  const Scene* scene = nullptr;
  const std::vector<PrimitiveFrames>* frames = nullptr;  // corner_frames(scene, ...)
  const NormalImage* normal_map = nullptr;               // lit, normals
  NormalDecode decode;                                   // tangent space only
  const HeightField* height = nullptr;                   // displaced, parallax
  const NormalImage* base_color = nullptr;               // linear RGB (NormalImage's layout); null: white
  double height_scale = 0.05;                            // world units per unit of h (negative: inverted)
  double height_offset = 0.0;                            // displaced: by height_scale * (h - height_offset)
  Wrap wrap = Wrap::repeat;                              // how the height extends beyond the map
};

struct PreviewView {
  int width = 1280, height = 720;  // pixels, 1..8192
  // Orbit camera around the centre of the mesh's bounding sphere: yaw about +y (0: the eye on +z),
  // pitch up from the xz plane, in degrees; distance in world units (unset: the sphere fills the view).
  double yaw_deg = 30.0, pitch_deg = 20.0;
  std::optional<double> distance;
  double fov_y_deg = 40.0;
  // A camera of the file (--camera gltf[:N]): its eye, direction, up and vertical field of view replace
  // the orbit and fov_y_deg; its near plane is kept, and its far plane (or, when infinite, one fitted to
  // the mesh) too.
  std::optional<SceneCamera> camera;
  // Unit direction towards the light in world space; unset: from the upper left behind the eye,
  // normalize(-0.3 right + 0.5 up + 0.8 back) of the camera's frame.
  std::optional<glm::dvec3> light;
  // Blinn-Phong (docs/conventions.md, "Raster preview"): albedo (ambient + max(n.l, 0)) + specular
  // max(n.h, 0)^shininess (0 where n.l <= 0), grey, linear.
  double albedo = 0.6, ambient = 0.1, specular = 0.2, shininess = 32.0;
  // displaced: sub-triangles per triangle edge (0: about one per height texel, within max_triangles).
  int subdivision = 0;
  std::uint64_t max_triangles = 1'000'000;
  // parallax: height layers the ray steps through head-on (twice as many at grazing angles).
  int parallax_steps = 32;
};

// What is drawn, computed on the CPU: per corner of every triangle the world position, normal, tangent
// (w), vertex bitangent and UV; and the sphere the camera frames.
struct PreviewVertex {
  float v[15];
};
struct PreviewGeometry {
  std::vector<PreviewVertex> vertices;
  int subdivision = 1;               // displaced: sub-triangles per edge
  glm::dvec3 centre{0.0};            // the base mesh's bounding sphere (both modes frame the same)
  double radius = 1.0;
  double depth_radius = 1.0;         // the sphere the depth range must hold (displaced: grown by |s| max |h|)
};
PreviewGeometry preview_geometry(const PreviewInput& input, PreviewMode mode, const PreviewView& view);

// Linear RGBA, row 0 at the top; alpha 1 where the mesh covers the pixel, 0 on the background.
struct PreviewImage {
  int width = 0, height = 0;
  std::vector<float> rgba;
  std::uint64_t triangles = 0;  // drawn (after subdivision)
  int subdivision = 1;
  double device_seconds = -1;   // the render pass, from timestamps (< 0: the device has none)
  double setup_seconds = 0;     // CPU: vertices, subdivision
};

// The device images of the maps, and the vertex buffers of the geometries, that several renders of one
// input share (kiln check's views): each is uploaded once, on the first render that needs it. Destroy it before the VulkanContext it was used with.
class PreviewCache {
 public:
  PreviewCache();
  ~PreviewCache();
  PreviewCache(const PreviewCache&) = delete;
  PreviewCache& operator=(const PreviewCache&) = delete;
  struct Maps;  // src/preview.cpp
  struct Mesh;  //   (a geometry's vertex buffer, when the render was given one)
  std::vector<std::unique_ptr<Maps>> maps;
  std::vector<std::unique_ptr<Mesh>> meshes;
};

// Renders one view. Throws Failure (input: a mode without its map; device).
// `geometry`: preview_geometry(input, mode, view) computed beforehand (several views of one mesh), or null.
// `cache`: where the uploaded maps are kept between renders of the same input (its maps unchanged), or null.
PreviewImage render_preview(VulkanContext& context, const PreviewInput& input, PreviewMode mode,
                            const PreviewView& view, const PreviewGeometry* geometry = nullptr,
                            PreviewCache* cache = nullptr);

// Writes `image` atomically: .png as 8-bit RGBA, sRGB-encoded (`srgb`; else the values as they are,
// e.g. for normals as colour), or .exr as linear float RGBA. Throws Failure(ErrorCode::output / usage).
void write_preview_image(const std::filesystem::path& path, const PreviewImage& image, bool srgb);

// ---------------------------------------------------------------------------------------------
// Files (`kiln preview`)

struct PreviewRequest {
  std::filesystem::path mesh_path;
  int uv_set = 0;
  std::string node;
  bool recompute_tangents = false;
  std::filesystem::path normal_path;           // lit, normals
  NormalSpace space = NormalSpace::tangent;    // the map's (--normal-ts, --normal-os, --normal-ws)
  std::filesystem::path height_path;           // displaced
  std::filesystem::path base_color_path;       // --base-color: a colour texture (8/16-bit PNG: sRGB; EXR: linear)
  std::optional<double> height_scale;          // unset: the normal map's kiln:heightScale, else 0.05
  std::optional<bool> invert_height;           // unset: the normal map's kiln:invertHeight, else off
  std::optional<NormalY> normal_y;             // unset: the map's kiln:normalY, else up
  std::optional<Encoding> encoding;            // unset: the map's kiln:encoding, else unorm
  std::optional<Bitangent> bitangent;          // unset: the map's kiln:bitangent, else vertex
  std::optional<Wrap> wrap;                    // unset: the map's kiln:wrap, else repeat
  PreviewMode mode = PreviewMode::lit;
  PreviewView view;
  std::optional<int> gltf_camera;              // --camera gltf[:N]: the mesh file's Nth perspective camera
  std::filesystem::path output;                // .png or .exr
  std::string device;
  bool validate = false;
};

struct PreviewResult {
  std::string output;
  PreviewImage image;  // rgba cleared after writing
  std::uint64_t mesh_triangles = 0;
  NormalDecode decode;
  double height_scale = 0;
  std::string device_name;
  double seconds = 0;  // wall time of the whole request
  std::vector<std::string> validation_messages;
};

std::expected<PreviewResult, Error> run_preview(const PreviewRequest& request);

// Shared with `kiln check` (src/check.cpp): the decode of a normal map's header (each setting: the
// option, else the kiln:* attribute, else the default), and the first channel of a height map. `space`
// is the option's (--normal-ts, -os, -ws); a file whose kiln:space says another is refused. An object-
// or world-space map is 0.5 n + 0.5 (or n) as it stands: --normal-y and the bitangent do not apply.
NormalDecode resolve_decode(const ImageHeader& header, const std::string& map_name, std::optional<NormalY> normal_y,
                            std::optional<Encoding> encoding, std::optional<Bitangent> bitangent, NormalSpace space = NormalSpace::tangent);
HeightField read_height_map(const std::filesystem::path& path);

}  // namespace kiln
