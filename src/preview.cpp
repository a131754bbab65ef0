// preview: the offscreen raster preview (src/preview.h). One render pass, colour R32G32B32A32_SFLOAT and
// depth D32_SFLOAT attachments, the colour copied to a host buffer; the normal map a sampled float image
// with a repeat sampler (glTF's default). The displaced mesh is built on the CPU in double precision.
#include "preview.h"

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>
#include <glm/matrix.hpp>
#include <png.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <numbers>

#include "exr_writer.h"
#include "failure.h"
#include "mesh_frames.h"
#include "output_file.h"
#include "preview_layout.h"
#include "preview_frag.spv.h"
#include "preview_vert.spv.h"
#include "tiling.h"  // wrap_index
#include "file_names.h"

namespace kiln {
namespace {

namespace fs = std::filesystem;
using glm::dvec3;

constexpr VkFormat kColorFormat = VK_FORMAT_R32G32B32A32_SFLOAT;
constexpr VkFormat kDepthFormat = VK_FORMAT_D32_SFLOAT;
constexpr VkFormat kMapFormat = VK_FORMAT_R32G32B32A32_SFLOAT;

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// ---------------------------------------------------------------------------------------------
// Vertices

using Vertex = PreviewVertex;
static_assert(sizeof(Vertex) == KILN_PREVIEW_VERTEX_FLOATS * sizeof(float));

void put(Vertex& out, const dvec3& p, const dvec3& n, const dvec3& t, double w, const dvec3& b, double u, double v) {
  const double values[KILN_PREVIEW_VERTEX_FLOATS] = {p.x, p.y, p.z, n.x, n.y, n.z, t.x, t.y, t.z, w, b.x, b.y, b.z, u, v};
  for (int k = 0; k < KILN_PREVIEW_VERTEX_FLOATS; ++k) out.v[k] = float(values[k]);
}

// One triangle's corners in world space, as normal_eval.cpp maps them (normals by the inverse transpose,
// tangents by the linear part, w flipped by a mirroring transform).
struct WorldCorner {
  dvec3 p, n, t, b;
  double w = 1, u = 0, v = 0;
  std::size_t primitive = 0;  // of the scene
};

template <class F>
void for_each_triangle(const Scene& scene, const std::vector<PrimitiveFrames>& frames, F&& body) {
  for (std::size_t pi = 0; pi < scene.primitives.size(); ++pi) {
    const ScenePrimitive& p = scene.primitives[pi];
    const PrimitiveFrames& f = frames[pi];
    const glm::dmat3 linear(p.world);
    const glm::dmat3 normal_matrix = glm::transpose(glm::inverse(linear));
    const double mirror = glm::determinant(linear) < 0 ? -1.0 : 1.0;
    for (std::size_t c = 0; c + 2 < p.indices.size(); c += 3) {
      WorldCorner corner[3];
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t i = p.indices[c + std::size_t(k)];
        WorldCorner& q = corner[k];
        q.p = dvec3(p.world * glm::dvec4(p.positions[i], 1.0));
        const dvec3 n_object = p.normals.empty() ? dvec3(f.normals[c + std::size_t(k)]) : p.normals[i];
        dvec3 n = normal_matrix * n_object;
        n = glm::length(n) > 0 ? glm::normalize(n) : dvec3(0, 0, 1);
        dvec3 t = linear * dvec3(f.tangents[c + std::size_t(k)]);
        t = glm::length(t) > 0 ? glm::normalize(t) : dvec3(1, 0, 0);
        q.n = n;
        q.t = t;
        q.w = f.tangents[c + std::size_t(k)].w * mirror;
        q.b = q.w * glm::cross(n, t);
        q.u = p.uvs[i].x;
        q.v = p.uvs[i].y;
        q.primitive = pi;
      }
      body(corner);
    }
  }
}

// The height field extended by the wrap mode (docs/conventions.md, "Texture space"), sampled bilinearly
// at (u, v): x = u W - 0.5, y = v H - 0.5.
double sample_height(const HeightField& h, Wrap wrap, double u, double v) {
  const double x = u * h.width - 0.5, y = v * h.height - 0.5;
  const double fx = std::floor(x), fy = std::floor(y);
  const double ax = x - fx, ay = y - fy;
  const int x0 = int(fx), y0 = int(fy);
  auto at = [&](int i, int j) {
    return double(h.texels[std::size_t(wrap_index(j, h.height, wrap)) * std::size_t(h.width) +
                           std::size_t(wrap_index(i, h.width, wrap))]);
  };
  return (1 - ay) * ((1 - ax) * at(x0, y0) + ax * at(x0 + 1, y0)) + ay * ((1 - ax) * at(x0, y0 + 1) + ax * at(x0 + 1, y0 + 1));
}

// The mesh as drawn with a normal map of `space`. The fragment shader decodes n = normalize(t.x T + t.y B +
// t.z N) with the vertex bitangent B: a tangent-space map in the corners' frames; an object-space one in
// the primitive's normal matrix's columns (n = normalize(M^-T n_object), as for the mesh's own normals);
// a world-space one in the world's axes.
std::vector<Vertex> base_vertices(const Scene& scene, const std::vector<PrimitiveFrames>& frames, NormalSpace space) {
  std::vector<Vertex> out;
  out.reserve(std::size_t(scene.triangles) * 3);
  std::vector<glm::dmat3> axes;  // per primitive: the normal matrix (object space) or the identity
  for (const ScenePrimitive& p : scene.primitives)
    axes.push_back(space == NormalSpace::object ? glm::transpose(glm::inverse(glm::dmat3(p.world))) : glm::dmat3(1.0));
  for_each_triangle(scene, frames, [&](const WorldCorner* c) {
    const glm::dmat3& a = axes[c[0].primitive];
    for (int k = 0; k < 3; ++k) {
      Vertex v;
      if (space == NormalSpace::tangent)
        put(v, c[k].p, c[k].n, c[k].t, c[k].w, c[k].b, c[k].u, c[k].v);
      else
        put(v, c[k].p, a[2], a[0], 1.0, a[1], c[k].u, c[k].v);
      out.push_back(v);
    }
  });
  return out;
}

// v turned by the rotation that takes unit vector `from` to unit vector `to` (Rodrigues, about from x to).
dvec3 rotate_between(const dvec3& from, const dvec3& to, const dvec3& v) {
  const double c = glm::dot(from, to);
  const dvec3 a = glm::cross(from, to);
  if (c <= -0.999999) return -v;  // opposite: no unique axis; the smooth normal faces away from its plane
  return c * v + glm::cross(a, v) + a * (glm::dot(a, v) / (1.0 + c));
}

// The displaced mesh: each triangle cut into n^2 sub-triangles (a barycentric grid), every grid point
// moved along the interpolated smooth normal by scale * h(u, v). Each sub-triangle is lit with its own
// (face) normal, turned at each corner by the rotation that takes the base triangle's plane normal to
// the smooth normal there: the tilt the displacement gives, on the smooth surface the normal map (and
// the bump formula) is relative to, so the base mesh's own facets do not show.
std::vector<Vertex> displaced_vertices(const Scene& scene, const std::vector<PrimitiveFrames>& frames,
                                       const HeightField& height, double scale, double offset, Wrap wrap, int subdivision,
                                       std::uint64_t max_triangles, int& level_out) {
  int level = subdivision;
  if (level <= 0) {
    // About one sub-triangle edge per height texel along the longest UV edge, at most 64.
    double longest = 0;
    for_each_triangle(scene, frames, [&](const WorldCorner* c) {
      for (int k = 0; k < 3; ++k) {
        const WorldCorner &a = c[k], &b = c[(k + 1) % 3];
        longest = std::max(longest, std::hypot((a.u - b.u) * height.width, (a.v - b.v) * height.height));
      }
    });
    level = std::clamp(int(std::ceil(longest)), 1, 64);
    const double budget = double(max_triangles) / double(std::max<std::uint64_t>(1, scene.triangles));
    level = std::max(1, std::min(level, int(std::floor(std::sqrt(budget)))));
  }
  level_out = level;
  std::vector<Vertex> out;
  out.reserve(std::size_t(scene.triangles) * std::size_t(level) * std::size_t(level) * 3);
  const int n = level;
  std::vector<dvec3> grid_p, grid_n;
  std::vector<double> grid_u, grid_v;
  for_each_triangle(scene, frames, [&](const WorldCorner* c) {
    // Grid point (a, b): barycentrics ((n - a - b) / n, a / n, b / n).
    grid_p.clear(), grid_n.clear(), grid_u.clear(), grid_v.clear();
    for (int a = 0; a <= n; ++a)
      for (int b = 0; a + b <= n; ++b) {
        const double b1 = double(a) / n, b2 = double(b) / n, b0 = 1.0 - b1 - b2;
        const dvec3 nn = b0 * c[0].n + b1 * c[1].n + b2 * c[2].n;
        const dvec3 smooth = glm::length(nn) > 0 ? glm::normalize(nn) : c[0].n;
        const double u = b0 * c[0].u + b1 * c[1].u + b2 * c[2].u, v = b0 * c[0].v + b1 * c[1].v + b2 * c[2].v;
        const dvec3 p = b0 * c[0].p + b1 * c[1].p + b2 * c[2].p;
        grid_p.push_back(p + scale * (sample_height(height, wrap, u, v) - offset) * smooth);
        grid_n.push_back(smooth);
        grid_u.push_back(u);
        grid_v.push_back(v);
      }
    // The base triangle's plane normal, on the side of its smooth normals.
    dvec3 base = glm::cross(c[1].p - c[0].p, c[2].p - c[0].p);
    if (glm::dot(base, c[0].n + c[1].n + c[2].n) < 0) base = -base;
    base = glm::length(base) > 0 ? glm::normalize(base) : glm::normalize(c[0].n);
    auto index = [&](int a, int b) { return std::size_t(a * (n + 1) - a * (a - 1) / 2 + b); };
    auto emit = [&](std::size_t i0, std::size_t i1, std::size_t i2) {
      const std::size_t idx[3] = {i0, i1, i2};
      dvec3 face = glm::cross(grid_p[i1] - grid_p[i0], grid_p[i2] - grid_p[i0]);
      const dvec3 side = grid_n[i0] + grid_n[i1] + grid_n[i2];
      if (glm::dot(face, side) < 0) face = -face;
      face = glm::length(face) > 0 ? glm::normalize(face) : glm::normalize(side);
      for (std::size_t k : idx) {
        Vertex v;
        put(v, grid_p[k], rotate_between(base, grid_n[k], face), c[0].t, c[0].w, c[0].b, grid_u[k], grid_v[k]);
        out.push_back(v);
      }
    };
    for (int a = 0; a < n; ++a)
      for (int b = 0; a + b < n; ++b) {
        emit(index(a, b), index(a + 1, b), index(a, b + 1));
        if (a + b + 1 < n) emit(index(a + 1, b), index(a + 1, b + 1), index(a, b + 1));
      }
  });
  return out;
}

// ---------------------------------------------------------------------------------------------
// Vulkan objects, destroyed in reverse order of creation

struct Image {
  VkDevice device = VK_NULL_HANDLE;
  VkImage image = VK_NULL_HANDLE;
  VkImageView view = VK_NULL_HANDLE;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  Image() = default;
  Image(const Image&) = delete;
  Image& operator=(const Image&) = delete;
  ~Image() {
    if (view) vkDestroyImageView(device, view, nullptr);
    if (image) vkDestroyImage(device, image, nullptr);
    if (memory) vkFreeMemory(device, memory, nullptr);
  }
};

void create_image(VulkanContext& context, Image& out, int width, int height, VkFormat format, VkImageUsageFlags usage,
                  VkImageAspectFlags aspect) {
  out.device = context.device();
  VkImageCreateInfo create{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
  create.imageType = VK_IMAGE_TYPE_2D;
  create.format = format;
  create.extent = {std::uint32_t(width), std::uint32_t(height), 1};
  create.mipLevels = 1;
  create.arrayLayers = 1;
  create.samples = VK_SAMPLE_COUNT_1_BIT;
  create.tiling = VK_IMAGE_TILING_OPTIMAL;
  create.usage = usage;
  create.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  create.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
  VulkanContext::check(vkCreateImage(out.device, &create, nullptr, &out.image), "vkCreateImage (preview)");
  VkMemoryRequirements req{};
  vkGetImageMemoryRequirements(out.device, out.image, &req);
  VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  alloc.allocationSize = req.size;
  alloc.memoryTypeIndex =
      context.find_memory_type(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
  VulkanContext::check(vkAllocateMemory(out.device, &alloc, nullptr, &out.memory), "vkAllocateMemory (image)");
  VulkanContext::check(vkBindImageMemory(out.device, out.image, out.memory, 0), "vkBindImageMemory");
  VkImageViewCreateInfo view{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
  view.image = out.image;
  view.viewType = VK_IMAGE_VIEW_TYPE_2D;
  view.format = format;
  view.subresourceRange = {aspect, 0, 1, 0, 1};
  VulkanContext::check(vkCreateImageView(out.device, &view, nullptr, &out.view), "vkCreateImageView");
}

void image_barrier(VkCommandBuffer cb, VkImage image, VkImageAspectFlags aspect, VkImageLayout from, VkImageLayout to,
                   VkPipelineStageFlags src_stage, VkAccessFlags src_access, VkPipelineStageFlags dst_stage,
                   VkAccessFlags dst_access) {
  VkImageMemoryBarrier b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
  b.srcAccessMask = src_access;
  b.dstAccessMask = dst_access;
  b.oldLayout = from;
  b.newLayout = to;
  b.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  b.image = image;
  b.subresourceRange = {aspect, 0, 1, 0, 1};
  vkCmdPipelineBarrier(cb, src_stage, dst_stage, 0, 0, nullptr, 0, nullptr, 1, &b);
}

// Every other handle of one render, destroyed together.
struct Objects {
  VkDevice device = VK_NULL_HANDLE;
  VkRenderPass render_pass = VK_NULL_HANDLE;
  VkFramebuffer framebuffer = VK_NULL_HANDLE;
  VkShaderModule vert = VK_NULL_HANDLE, frag = VK_NULL_HANDLE;
  VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
  VkPipelineLayout layout = VK_NULL_HANDLE;
  VkPipeline pipeline = VK_NULL_HANDLE;
  VkDescriptorPool pool = VK_NULL_HANDLE;
  VkSampler sampler = VK_NULL_HANDLE;
  Objects() = default;
  Objects(const Objects&) = delete;
  Objects& operator=(const Objects&) = delete;
  ~Objects() {
    if (sampler) vkDestroySampler(device, sampler, nullptr);
    if (pool) vkDestroyDescriptorPool(device, pool, nullptr);
    if (pipeline) vkDestroyPipeline(device, pipeline, nullptr);
    if (layout) vkDestroyPipelineLayout(device, layout, nullptr);
    if (set_layout) vkDestroyDescriptorSetLayout(device, set_layout, nullptr);
    if (frag) vkDestroyShaderModule(device, frag, nullptr);
    if (vert) vkDestroyShaderModule(device, vert, nullptr);
    if (framebuffer) vkDestroyFramebuffer(device, framebuffer, nullptr);
    if (render_pass) vkDestroyRenderPass(device, render_pass, nullptr);
  }
};

VkShaderModule shader_module(VkDevice device, std::span<const std::uint32_t> code) {
  VkShaderModuleCreateInfo create{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  create.codeSize = code.size_bytes();
  create.pCode = code.data();
  VkShaderModule m = VK_NULL_HANDLE;
  VulkanContext::check(vkCreateShaderModule(device, &create, nullptr, &m), "vkCreateShaderModule (preview)");
  return m;
}

void create_render_pass(Objects& o) {
  VkAttachmentDescription attachments[2] = {};
  attachments[0].format = kColorFormat;
  attachments[0].samples = VK_SAMPLE_COUNT_1_BIT;
  attachments[0].loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
  attachments[0].storeOp = VK_ATTACHMENT_STORE_OP_STORE;
  attachments[0].stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
  attachments[0].stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
  attachments[0].initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
  attachments[0].finalLayout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
  attachments[1] = attachments[0];
  attachments[1].format = kDepthFormat;
  attachments[1].storeOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
  attachments[1].finalLayout = VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL;
  const VkAttachmentReference color{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
  const VkAttachmentReference depth{1, VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
  VkSubpassDescription subpass{};
  subpass.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
  subpass.colorAttachmentCount = 1;
  subpass.pColorAttachments = &color;
  subpass.pDepthStencilAttachment = &depth;
  // The colour written by the subpass is read by the copy to the host buffer.
  VkSubpassDependency dependencies[2] = {};
  dependencies[0].srcSubpass = VK_SUBPASS_EXTERNAL;
  dependencies[0].dstSubpass = 0;
  dependencies[0].srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT | VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT;
  dependencies[0].dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT | VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT;
  dependencies[0].dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT;
  dependencies[1].srcSubpass = 0;
  dependencies[1].dstSubpass = VK_SUBPASS_EXTERNAL;
  dependencies[1].srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
  dependencies[1].dstStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT;
  dependencies[1].srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
  dependencies[1].dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT;
  VkRenderPassCreateInfo create{VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO};
  create.attachmentCount = 2;
  create.pAttachments = attachments;
  create.subpassCount = 1;
  create.pSubpasses = &subpass;
  create.dependencyCount = 2;
  create.pDependencies = dependencies;
  VulkanContext::check(vkCreateRenderPass(o.device, &create, nullptr, &o.render_pass), "vkCreateRenderPass");
}

void create_pipeline(Objects& o, int width, int height) {
  o.vert = shader_module(o.device, kiln_spirv_preview_vert);
  o.frag = shader_module(o.device, kiln_spirv_preview_frag);
  // Binding 0: the normal map; 1: the height map (parallax); 2: the base colour.
  const VkDescriptorSetLayoutBinding bindings[3] = {
      {0, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1, VK_SHADER_STAGE_FRAGMENT_BIT, nullptr},
      {1, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1, VK_SHADER_STAGE_FRAGMENT_BIT, nullptr},
      {2, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1, VK_SHADER_STAGE_FRAGMENT_BIT, nullptr}};
  VkDescriptorSetLayoutCreateInfo set{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  set.bindingCount = 3;
  set.pBindings = bindings;
  VulkanContext::check(vkCreateDescriptorSetLayout(o.device, &set, nullptr, &o.set_layout), "vkCreateDescriptorSetLayout");
  const VkPushConstantRange push{VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof(gpu::PreviewPush)};
  VkPipelineLayoutCreateInfo layout{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  layout.setLayoutCount = 1;
  layout.pSetLayouts = &o.set_layout;
  layout.pushConstantRangeCount = 1;
  layout.pPushConstantRanges = &push;
  VulkanContext::check(vkCreatePipelineLayout(o.device, &layout, nullptr, &o.layout), "vkCreatePipelineLayout");

  VkPipelineShaderStageCreateInfo stages[2] = {{VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO},
                                               {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO}};
  stages[0].stage = VK_SHADER_STAGE_VERTEX_BIT;
  stages[0].module = o.vert;
  stages[0].pName = "main";
  stages[1].stage = VK_SHADER_STAGE_FRAGMENT_BIT;
  stages[1].module = o.frag;
  stages[1].pName = "main";
  const VkVertexInputBindingDescription vertex_binding{0, sizeof(Vertex), VK_VERTEX_INPUT_RATE_VERTEX};
  const VkVertexInputAttributeDescription attributes[5] = {
      {0, 0, VK_FORMAT_R32G32B32_SFLOAT, 0},
      {1, 0, VK_FORMAT_R32G32B32_SFLOAT, 3 * sizeof(float)},
      {2, 0, VK_FORMAT_R32G32B32A32_SFLOAT, 6 * sizeof(float)},
      {3, 0, VK_FORMAT_R32G32B32_SFLOAT, 10 * sizeof(float)},
      {4, 0, VK_FORMAT_R32G32_SFLOAT, 13 * sizeof(float)},
  };
  VkPipelineVertexInputStateCreateInfo vertex{VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
  vertex.vertexBindingDescriptionCount = 1;
  vertex.pVertexBindingDescriptions = &vertex_binding;
  vertex.vertexAttributeDescriptionCount = 5;
  vertex.pVertexAttributeDescriptions = attributes;
  VkPipelineInputAssemblyStateCreateInfo assembly{VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO};
  assembly.topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST;
  const VkViewport viewport{0, 0, float(width), float(height), 0, 1};
  const VkRect2D scissor{{0, 0}, {std::uint32_t(width), std::uint32_t(height)}};
  VkPipelineViewportStateCreateInfo viewport_state{VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO};
  viewport_state.viewportCount = 1;
  viewport_state.pViewports = &viewport;
  viewport_state.scissorCount = 1;
  viewport_state.pScissors = &scissor;
  VkPipelineRasterizationStateCreateInfo raster{VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO};
  raster.polygonMode = VK_POLYGON_MODE_FILL;
  raster.cullMode = VK_CULL_MODE_NONE;  // glTF meshes need not be closed; the depth test sorts them
  raster.frontFace = VK_FRONT_FACE_COUNTER_CLOCKWISE;
  raster.lineWidth = 1.0f;
  VkPipelineMultisampleStateCreateInfo multisample{VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO};
  multisample.rasterizationSamples = VK_SAMPLE_COUNT_1_BIT;
  VkPipelineDepthStencilStateCreateInfo depth{VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO};
  depth.depthTestEnable = VK_TRUE;
  depth.depthWriteEnable = VK_TRUE;
  depth.depthCompareOp = VK_COMPARE_OP_LESS;
  VkPipelineColorBlendAttachmentState blend{};
  blend.colorWriteMask =
      VK_COLOR_COMPONENT_R_BIT | VK_COLOR_COMPONENT_G_BIT | VK_COLOR_COMPONENT_B_BIT | VK_COLOR_COMPONENT_A_BIT;
  VkPipelineColorBlendStateCreateInfo color{VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO};
  color.attachmentCount = 1;
  color.pAttachments = &blend;
  VkGraphicsPipelineCreateInfo create{VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO};
  create.stageCount = 2;
  create.pStages = stages;
  create.pVertexInputState = &vertex;
  create.pInputAssemblyState = &assembly;
  create.pViewportState = &viewport_state;
  create.pRasterizationState = &raster;
  create.pMultisampleState = &multisample;
  create.pDepthStencilState = &depth;
  create.pColorBlendState = &color;
  create.layout = o.layout;
  create.renderPass = o.render_pass;
  create.subpass = 0;
  VulkanContext::check(vkCreateGraphicsPipelines(o.device, VK_NULL_HANDLE, 1, &create, nullptr, &o.pipeline),
                       "vkCreateGraphicsPipelines (preview)");
}

// ---------------------------------------------------------------------------------------------
// Camera

struct Camera {
  glm::dmat4 view_proj{1.0};
  dvec3 eye{0.0}, light{0.0};
};

Camera make_camera(const PreviewGeometry& g, const PreviewView& view) {
  const dvec3 centre = g.centre;
  const double radius = g.radius;
  const double aspect = double(view.width) / double(view.height);
  const double fov_y = view.fov_y_deg * std::numbers::pi / 180.0;
  const double fov_x = 2 * std::atan(std::tan(fov_y / 2) * aspect);
  const double distance = view.distance ? *view.distance : 1.05 * radius / std::sin(std::min(fov_x, fov_y) / 2);
  if (view.camera) {  // a camera of the file
    const SceneCamera& k = *view.camera;
    Camera c;
    c.eye = k.eye;
    const glm::dmat4 look = glm::lookAtRH(k.eye, k.eye + k.forward, k.up);
    const double far_plane = k.zfar > 0.0 ? k.zfar : std::max(2.0 * k.znear, glm::length(centre - k.eye) + 1.5 * g.depth_radius);
    glm::dmat4 proj = glm::perspectiveRH_ZO(k.yfov, aspect, k.znear, far_plane);
    proj[1][1] = -proj[1][1];
    c.view_proj = proj * look;
    const dvec3 back = -k.forward, right = glm::normalize(glm::cross(k.up, back)), up = glm::cross(back, right);
    c.light = view.light ? (glm::length(*view.light) > 0 ? glm::normalize(*view.light) : back)
                         : glm::normalize(-0.3 * right + 0.5 * up + 0.8 * back);
    return c;
  }
  const double yaw = view.yaw_deg * std::numbers::pi / 180.0;
  const double pitch = std::clamp(view.pitch_deg, -89.0, 89.0) * std::numbers::pi / 180.0;
  const dvec3 back(std::cos(pitch) * std::sin(yaw), std::sin(pitch), std::cos(pitch) * std::cos(yaw));
  Camera c;
  c.eye = centre + distance * back;
  const glm::dmat4 look = glm::lookAtRH(c.eye, centre, dvec3(0, 1, 0));
  const double near_plane = std::max(distance - 1.5 * g.depth_radius, 1e-3 * distance);
  const double far_plane = distance + 1.5 * g.depth_radius;
  glm::dmat4 proj = glm::perspectiveRH_ZO(fov_y, aspect, near_plane, far_plane);
  proj[1][1] = -proj[1][1];  // Vulkan's clip space has y down
  c.view_proj = proj * look;
  if (view.light) {
    c.light = glm::length(*view.light) > 0 ? glm::normalize(*view.light) : back;
  } else {
    const dvec3 right = glm::normalize(glm::cross(dvec3(0, 1, 0), back));
    const dvec3 up = glm::cross(back, right);
    c.light = glm::normalize(-0.3 * right + 0.5 * up + 0.8 * back);
  }
  return c;
}

}  // namespace

std::string_view to_string(PreviewMode m) {
  switch (m) {
    case PreviewMode::lit: return "lit";
    case PreviewMode::normals: return "normals";
    case PreviewMode::displaced: return "displaced";
    case PreviewMode::parallax: return "parallax";
  }
  return "";
}

PreviewGeometry preview_geometry(const PreviewInput& input, PreviewMode mode, const PreviewView& view) {
  if (!input.scene || !input.frames || input.frames->size() != input.scene->primitives.size())
    fail(ErrorCode::internal, "", "preview_geometry: a scene with one PrimitiveFrames per primitive expected");
  PreviewGeometry g;
  // The base mesh's bounding sphere: the centre of its box, the farthest corner from it.
  dvec3 lo(1e300), hi(-1e300);
  for_each_triangle(*input.scene, *input.frames, [&](const WorldCorner* c) {
    for (int k = 0; k < 3; ++k) lo = glm::min(lo, c[k].p), hi = glm::max(hi, c[k].p);
  });
  g.centre = input.scene->triangles ? 0.5 * (lo + hi) : dvec3(0.0);
  g.radius = 0;
  for_each_triangle(*input.scene, *input.frames, [&](const WorldCorner* c) {
    for (int k = 0; k < 3; ++k) g.radius = std::max(g.radius, glm::length(c[k].p - g.centre));
  });
  if (!(g.radius > 0)) g.radius = 1;
  g.depth_radius = g.radius;
  if (mode == PreviewMode::displaced) {
    if (!input.height) fail(ErrorCode::usage, "", "--mode displaced needs a height map; pass --height FILE");
    double h_max = 0;
    for (float h : input.height->texels) h_max = std::max(h_max, std::fabs(double(h) - input.height_offset));
    g.depth_radius += std::fabs(input.height_scale) * h_max;
    g.vertices = displaced_vertices(*input.scene, *input.frames, *input.height, input.height_scale,
                                    input.height_offset, input.wrap, view.subdivision, view.max_triangles, g.subdivision);
  } else {
    if (mode == PreviewMode::parallax && input.decode.space != NormalSpace::tangent)
      fail(ErrorCode::usage, "", "--mode parallax marches the height in tangent space; pass a tangent-space map (--normal-ts)");
    g.vertices = base_vertices(*input.scene, *input.frames, input.decode.space);
  }
  return g;
}

// The normal map's and the height map's images of one kind of render, kept by a PreviewCache.
struct PreviewCache::Maps {
  VkDevice device = VK_NULL_HANDLE;
  const void* normal_map = nullptr;  // the input's maps they were made from
  const void* height = nullptr;
  const void* base_color = nullptr;
  bool displaced = false, parallax = false;
  VkImage image[3] = {VK_NULL_HANDLE, VK_NULL_HANDLE, VK_NULL_HANDLE};
  VkImageView view[3] = {VK_NULL_HANDLE, VK_NULL_HANDLE, VK_NULL_HANDLE};
  VkDeviceMemory memory[3] = {VK_NULL_HANDLE, VK_NULL_HANDLE, VK_NULL_HANDLE};
  ~Maps() {
    for (int k = 0; k < 3; ++k) {
      if (view[k]) vkDestroyImageView(device, view[k], nullptr);
      if (image[k]) vkDestroyImage(device, image[k], nullptr);
      if (memory[k]) vkFreeMemory(device, memory[k], nullptr);
    }
  }
};
struct PreviewCache::Mesh {
  const PreviewGeometry* geometry = nullptr;
  Buffer vertices;
};
PreviewCache::PreviewCache() = default;
PreviewCache::~PreviewCache() = default;

PreviewImage render_preview(VulkanContext& context, const PreviewInput& input, PreviewMode mode,
                            const PreviewView& view, const PreviewGeometry* geometry, PreviewCache* cache) {
  const auto start = std::chrono::steady_clock::now();
  if (!input.scene || !input.frames || input.frames->size() != input.scene->primitives.size())
    fail(ErrorCode::internal, "", "render_preview: a scene with one PrimitiveFrames per primitive expected");
  if (view.width < 1 || view.height < 1 || view.width > 8192 || view.height > 8192)
    fail(ErrorCode::usage, "",
         "--size " + std::to_string(view.width) + "x" + std::to_string(view.height) +
             ": each side must be within [1, 8192]");
  const bool displaced = mode == PreviewMode::displaced;
  if (displaced && !input.height) fail(ErrorCode::usage, "", "--mode displaced needs a height map; pass --height FILE");
  if (!displaced && !input.normal_map)
    fail(ErrorCode::usage, "", "--mode lit, normals and parallax need a normal map; pass --normal-ts (or --normal-os, --normal-ws) FILE");
  const bool parallax = mode == PreviewMode::parallax;
  if (parallax && !input.height) fail(ErrorCode::usage, "", "--mode parallax needs a height map; pass --height FILE");

  PreviewImage out;
  out.width = view.width;
  out.height = view.height;
  PreviewGeometry own;
  if (!geometry) {
    own = preview_geometry(input, mode, view);
    geometry = &own;
  }
  const std::vector<Vertex>& vertices = geometry->vertices;
  // One allocation holds the vertices: stay well inside maxMemoryAllocationSize (2 GiB on lavapipe).
  if (vertices.size() * sizeof(Vertex) > (std::size_t(3) << 29))
    fail(ErrorCode::input, input.scene->file,
         std::to_string(vertices.size() / 3) + " triangles are more than the preview draws (about 8.9 million); "
         "pass --max-triangles or a smaller --node");
  out.subdivision = geometry->subdivision;
  out.triangles = vertices.size() / 3;
  const Camera camera = make_camera(*geometry, view);
  out.setup_seconds = seconds_since(start);

  VkDevice device = context.device();
  Objects o;
  o.device = device;
  Image color, depth, map, height_map, colour_map;
  create_image(context, color, view.width, view.height, kColorFormat,
               VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT, VK_IMAGE_ASPECT_COLOR_BIT);
  create_image(context, depth, view.width, view.height, kDepthFormat, VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT,
               VK_IMAGE_ASPECT_DEPTH_BIT);
  PreviewCache::Maps* cached = nullptr;
  if (cache)
    for (const std::unique_ptr<PreviewCache::Maps>& m : cache->maps)
      if (m->normal_map == input.normal_map && m->height == input.height && m->base_color == input.base_color &&
          m->displaced == displaced && m->parallax == parallax)
        cached = m.get();
  Buffer staging, height_staging, colour_staging;
  int map_w = 1, map_h = 1, height_w = 1, height_h = 1, colour_w = 1, colour_h = 1;
  if (!cached) {
    // The normal map as RGBA float (a 1x1 flat texel when the mode reads none, so the set is always valid).
    map_w = displaced ? 1 : input.normal_map->width;
    map_h = displaced ? 1 : input.normal_map->height;
    create_image(context, map, map_w, map_h, kMapFormat, VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT,
                 VK_IMAGE_ASPECT_COLOR_BIT);
    staging = context.create_buffer(VkDeviceSize(map_w) * VkDeviceSize(map_h) * 16, VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
                                    true, false);
    {
      float* dst = static_cast<float*>(staging.mapped);
      const std::size_t texels = std::size_t(map_w) * std::size_t(map_h);
      for (std::size_t t = 0; t < texels; ++t) {
        for (int k = 0; k < 3; ++k) dst[t * 4 + std::size_t(k)] = displaced ? (k == 2 ? 1.0f : 0.5f) : input.normal_map->rgb[t * 3 + std::size_t(k)];
        dst[t * 4 + 3] = 1.0f;
      }
      context.flush(staging);
    }
    // The height map (parallax) in the red channel; 1x1 otherwise.
    height_w = parallax ? input.height->width : 1;
    height_h = parallax ? input.height->height : 1;
    create_image(context, height_map, height_w, height_h, kMapFormat,
                 VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT, VK_IMAGE_ASPECT_COLOR_BIT);
    height_staging = context.create_buffer(VkDeviceSize(height_w) * VkDeviceSize(height_h) * 16,
                                           VK_BUFFER_USAGE_TRANSFER_SRC_BIT, true, false);
    {
      float* dst = static_cast<float*>(height_staging.mapped);
      const std::size_t texels = std::size_t(height_w) * std::size_t(height_h);
      for (std::size_t t = 0; t < texels; ++t) {
        dst[t * 4] = parallax ? input.height->texels[t] - float(input.height_offset) : 0.0f;
        dst[t * 4 + 1] = dst[t * 4 + 2] = 0.0f;
        dst[t * 4 + 3] = 1.0f;
      }
      context.flush(height_staging);
    }
    // The base colour, linear RGB; one white texel without one.
    colour_w = input.base_color ? input.base_color->width : 1;
    colour_h = input.base_color ? input.base_color->height : 1;
    create_image(context, colour_map, colour_w, colour_h, kMapFormat,
                 VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT, VK_IMAGE_ASPECT_COLOR_BIT);
    colour_staging = context.create_buffer(VkDeviceSize(colour_w) * VkDeviceSize(colour_h) * 16,
                                           VK_BUFFER_USAGE_TRANSFER_SRC_BIT, true, false);
    {
      float* dst = static_cast<float*>(colour_staging.mapped);
      const std::size_t texels = std::size_t(colour_w) * std::size_t(colour_h);
      for (std::size_t t = 0; t < texels; ++t) {
        for (int k = 0; k < 3; ++k)
          dst[t * 4 + std::size_t(k)] = input.base_color ? input.base_color->rgb[t * 3 + std::size_t(k)] : 1.0f;
        dst[t * 4 + 3] = 1.0f;
      }
      context.flush(colour_staging);
    }
  }
  const VkImageView map_view = cached ? cached->view[0] : map.view;
  const VkImageView height_view = cached ? cached->view[1] : height_map.view;
  const VkImageView colour_view = cached ? cached->view[2] : colour_map.view;
  // The vertices: the cache's buffer of this geometry when it has one, else uploaded now (and kept there
  // when the caller passed its geometry and a cache).
  PreviewCache::Mesh* mesh = nullptr;
  if (cache && geometry != &own)
    for (const std::unique_ptr<PreviewCache::Mesh>& m : cache->meshes)
      if (m->geometry == geometry) mesh = m.get();
  Buffer own_vertices;
  if (!mesh) {
    own_vertices = context.create_buffer(std::max<VkDeviceSize>(16, vertices.size() * sizeof(Vertex)),
                                         VK_BUFFER_USAGE_VERTEX_BUFFER_BIT, true, false);
    if (!vertices.empty()) std::memcpy(own_vertices.mapped, vertices.data(), vertices.size() * sizeof(Vertex));
    context.flush(own_vertices);
    if (cache && geometry != &own) {
      auto m = std::make_unique<PreviewCache::Mesh>();
      m->geometry = geometry;
      m->vertices = std::move(own_vertices);
      mesh = m.get();
      cache->meshes.push_back(std::move(m));
    }
  }
  const Buffer& vertex_buffer = mesh ? mesh->vertices : own_vertices;
  const VkDeviceSize readback_bytes = VkDeviceSize(view.width) * VkDeviceSize(view.height) * 16;
  Buffer readback = context.create_buffer(readback_bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true, true);

  create_render_pass(o);
  const VkImageView attachments[2] = {color.view, depth.view};
  VkFramebufferCreateInfo fb{VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO};
  fb.renderPass = o.render_pass;
  fb.attachmentCount = 2;
  fb.pAttachments = attachments;
  fb.width = std::uint32_t(view.width);
  fb.height = std::uint32_t(view.height);
  fb.layers = 1;
  VulkanContext::check(vkCreateFramebuffer(device, &fb, nullptr, &o.framebuffer), "vkCreateFramebuffer");
  create_pipeline(o, view.width, view.height);

  // Bilinear where the device filters float images (lavapipe does), else nearest.
  VkFormatProperties props{};
  vkGetPhysicalDeviceFormatProperties(context.physical_device(), kMapFormat, &props);
  const bool linear = props.optimalTilingFeatures & VK_FORMAT_FEATURE_SAMPLED_IMAGE_FILTER_LINEAR_BIT;
  VkSamplerCreateInfo sampler{VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO};
  sampler.magFilter = sampler.minFilter = linear ? VK_FILTER_LINEAR : VK_FILTER_NEAREST;
  sampler.mipmapMode = VK_SAMPLER_MIPMAP_MODE_NEAREST;
  sampler.addressModeU = sampler.addressModeV = sampler.addressModeW = VK_SAMPLER_ADDRESS_MODE_REPEAT;
  sampler.maxLod = 0.0f;
  VulkanContext::check(vkCreateSampler(device, &sampler, nullptr, &o.sampler), "vkCreateSampler");
  const VkDescriptorPoolSize pool_size{VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 3};
  VkDescriptorPoolCreateInfo pool{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  pool.maxSets = 1;
  pool.poolSizeCount = 1;
  pool.pPoolSizes = &pool_size;
  VulkanContext::check(vkCreateDescriptorPool(device, &pool, nullptr, &o.pool), "vkCreateDescriptorPool (preview)");
  VkDescriptorSetAllocateInfo alloc{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  alloc.descriptorPool = o.pool;
  alloc.descriptorSetCount = 1;
  alloc.pSetLayouts = &o.set_layout;
  VkDescriptorSet set = VK_NULL_HANDLE;
  VulkanContext::check(vkAllocateDescriptorSets(device, &alloc, &set), "vkAllocateDescriptorSets (preview)");
  const VkDescriptorImageInfo image_info[3] = {{o.sampler, map_view, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL},
                                               {o.sampler, height_view, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL},
                                               {o.sampler, colour_view, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL}};
  VkWriteDescriptorSet writes[3] = {{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET}, {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET},
                                    {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET}};
  for (std::uint32_t b = 0; b < 3; ++b) {
    writes[b].dstSet = set;
    writes[b].dstBinding = b;
    writes[b].descriptorCount = 1;
    writes[b].descriptorType = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
    writes[b].pImageInfo = &image_info[b];
  }
  vkUpdateDescriptorSets(device, 3, writes, 0, nullptr);

  gpu::PreviewPush push{};
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) push.view_proj[c * 4 + r] = float(camera.view_proj[c][r]);
  push.camera[0] = float(camera.eye.x), push.camera[1] = float(camera.eye.y), push.camera[2] = float(camera.eye.z);
  push.light[0] = float(camera.light.x), push.light[1] = float(camera.light.y), push.light[2] = float(camera.light.z);
  push.material[0] = float(view.albedo), push.material[1] = float(view.ambient);
  push.material[2] = float(view.specular), push.material[3] = float(view.shininess);
  push.flags[0] = displaced                      ? KILN_PREVIEW_GEOMETRIC
                  : mode == PreviewMode::normals ? KILN_PREVIEW_NORMALS
                  : parallax                     ? KILN_PREVIEW_PARALLAX
                                                 : KILN_PREVIEW_LIT;
  push.camera[3] = float(input.height_scale);
  push.light[3] = float(view.parallax_steps);
  push.flags[1] = input.decode.encoding == Encoding::unorm ? 0 : 1;
  push.flags[2] = input.decode.normal_y == NormalY::down ? 1 : 0;
  push.flags[3] = input.decode.bitangent == Bitangent::vertex ? 0 : 1;

  VkQueryPool timestamps = context.create_timestamp_pool(2);
  VkCommandBuffer cb = context.allocate_command_buffer();
  begin_commands(cb);
  if (timestamps) {
    vkCmdResetQueryPool(cb, timestamps, 0, 2);
    vkCmdWriteTimestamp(cb, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, timestamps, 0);
  }
  auto upload = [&](const Buffer& from, const Image& to, int w, int h) {
    image_barrier(cb, to.image, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                  VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, 0, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT);
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = {std::uint32_t(w), std::uint32_t(h), 1};
    vkCmdCopyBufferToImage(cb, from.handle, to.image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
    image_barrier(cb, to.image, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                  VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                  VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT);
  };
  if (!cached) {
    upload(staging, map, map_w, map_h);
    upload(height_staging, height_map, height_w, height_h);
    upload(colour_staging, colour_map, colour_w, colour_h);
  }
  VkClearValue clears[2] = {};
  clears[0].color = {{0.0f, 0.0f, 0.0f, 0.0f}};
  clears[1].depthStencil = {1.0f, 0};
  VkRenderPassBeginInfo begin{VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO};
  begin.renderPass = o.render_pass;
  begin.framebuffer = o.framebuffer;
  begin.renderArea = {{0, 0}, {std::uint32_t(view.width), std::uint32_t(view.height)}};
  begin.clearValueCount = 2;
  begin.pClearValues = clears;
  vkCmdBeginRenderPass(cb, &begin, VK_SUBPASS_CONTENTS_INLINE);
  vkCmdBindPipeline(cb, VK_PIPELINE_BIND_POINT_GRAPHICS, o.pipeline);
  vkCmdBindDescriptorSets(cb, VK_PIPELINE_BIND_POINT_GRAPHICS, o.layout, 0, 1, &set, 0, nullptr);
  vkCmdPushConstants(cb, o.layout, VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof(push), &push);
  const VkDeviceSize offset = 0;
  vkCmdBindVertexBuffers(cb, 0, 1, &vertex_buffer.handle, &offset);
  if (!vertices.empty()) vkCmdDraw(cb, std::uint32_t(vertices.size()), 1, 0, 0);
  vkCmdEndRenderPass(cb);
  VkBufferImageCopy back{};
  back.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  back.imageExtent = {std::uint32_t(view.width), std::uint32_t(view.height), 1};
  vkCmdCopyImageToBuffer(cb, color.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback.handle, 1, &back);
  record_memory_barrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_HOST_BIT,
                        VK_ACCESS_HOST_READ_BIT);
  if (timestamps) vkCmdWriteTimestamp(cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, timestamps, 1);
  VulkanContext::check(vkEndCommandBuffer(cb), "vkEndCommandBuffer");
  VkFence fence = context.create_fence(false);
  context.submit(cb, fence);
  context.wait(fence);
  context.destroy_fence(fence);
  context.free(cb);
  if (cache && !cached) {  // the uploaded images pass to the cache (in shader-read layout from now on)
    auto m = std::make_unique<PreviewCache::Maps>();
    m->device = device;
    m->normal_map = input.normal_map;
    m->height = input.height;
    m->base_color = input.base_color;
    m->displaced = displaced;
    m->parallax = parallax;
    Image* images[3] = {&map, &height_map, &colour_map};
    for (int k = 0; k < 3; ++k) {
      std::swap(m->image[k], images[k]->image);
      std::swap(m->view[k], images[k]->view);
      std::swap(m->memory[k], images[k]->memory);
    }
    cache->maps.push_back(std::move(m));
  }
  if (timestamps) out.device_seconds = context.timestamp_seconds(timestamps, 0, 1);
  context.invalidate(readback);
  out.rgba.resize(std::size_t(view.width) * std::size_t(view.height) * 4);
  std::memcpy(out.rgba.data(), readback.mapped, out.rgba.size() * sizeof(float));
  return out;
}

// ---------------------------------------------------------------------------------------------
// Output

namespace {

double srgb_encode(double linear) {
  linear = std::clamp(linear, 0.0, 1.0);
  return linear <= 0.0031308 ? 12.92 * linear : 1.055 * std::pow(linear, 1.0 / 2.4) - 0.055;
}

void write_png8(const fs::path& path, const PreviewImage& image, bool srgb) {
  std::vector<std::uint8_t> pixels(std::size_t(image.width) * std::size_t(image.height) * 4);
  // sRGB of a linear value, tabulated at 1/4096 steps would round differently near the steps; compute each.
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    const double v = image.rgba[i];
    const bool alpha = i % 4 == 3;
    const double e = alpha || !srgb ? std::clamp(v, 0.0, 1.0) : srgb_encode(v);
    pixels[i] = std::uint8_t(std::lround(e * 255.0));
  }
  std::vector<std::uint8_t> bytes;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_write_struct(&png, &info);
    fail(ErrorCode::output, path.string(), "libpng could not start; free memory and retry");
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    fail(ErrorCode::output, path.string(), "libpng failed to encode the image");
  }
  png_set_write_fn(
      png, &bytes,
      [](png_structp p, png_bytep data, png_size_t length) {
        auto* v = static_cast<std::vector<std::uint8_t>*>(png_get_io_ptr(p));
        v->insert(v->end(), data, data + length);
      },
      nullptr);
  png_set_IHDR(png, info, png_uint_32(image.width), png_uint_32(image.height), 8, PNG_COLOR_TYPE_RGB_ALPHA,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  if (srgb) png_set_sRGB(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
  png_set_compression_level(png, 1);
  png_set_filter(png, 0, PNG_FILTER_SUB);
  png_write_info(png, info);
  for (int y = 0; y < image.height; ++y) png_write_row(png, pixels.data() + std::size_t(y) * std::size_t(image.width) * 4);
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  OutputFile file(path);
  file.write_at(0, bytes.data(), bytes.size());
  file.commit();
}


}  // namespace

void write_preview_image(const fs::path& path, const PreviewImage& image, bool srgb) {
  const std::string extension = lower_extension(path);
  if (extension == ".png") return write_png8(path, image, srgb);
  if (extension != ".exr")
    fail(ErrorCode::usage, path.string(), "previews are written as .png (8-bit sRGB) or .exr (linear float); choose one");
  configure_exr_threads();
  ExrLayout layout;
  layout.width = image.width;
  layout.height = image.height;
  layout.channels = {"R", "G", "B", "A"};
  layout.format = PixelFormat::float32;
  layout.compression = Compression::zip;
  ExrWriter writer(path, layout);
  writer.write_rows(0, image.height, image.rgba.data(), 4 * sizeof(float), std::size_t(image.width) * 4 * sizeof(float));
  writer.finish();
}

// ---------------------------------------------------------------------------------------------
// Files

namespace {

std::string attribute_text(const ImageHeader& spec, const char* name) {
  const ImageAttribute* p = spec.find(name, ImageAttribute::Kind::string);
  return p ? p->text : std::string();
}

}  // namespace

NormalDecode resolve_decode(const ImageHeader& header, const std::string& map_name, std::optional<NormalY> normal_y,
                            std::optional<Encoding> encoding, std::optional<Bitangent> bitangent, NormalSpace space) {
  NormalDecode d;
  d.space = space;
  static const char* const kOption[] = {"--normal-ts", "--normal-os", "--normal-ws"};
  static const char* const kName[] = {"tangent", "object", "world"};
  const std::string stored = attribute_text(header, "kiln:space");
  if (!stored.empty() && stored != kName[int(space)]) {
    const auto known = std::find(std::begin(kName), std::end(kName), stored);
    auto a = [](const std::string& word) { return (word.starts_with("o") ? "an " : "a ") + word; };
    fail(ErrorCode::input, map_name,
         "is " + a(stored) + "-space map (kiln:space), not " + a(kName[int(space)]) + "-space one" +
             (known != std::end(kName) ? "; pass it as " + std::string(kOption[known - std::begin(kName)]) : ""));
  }
  auto bad = [&](const char* name, const std::string& text) {
    fail(ErrorCode::input, map_name, std::string("has an unknown ") + name + " \"" + text + "\"");
  };
  if (normal_y) {
    d.normal_y = *normal_y;
  } else if (const std::string t = attribute_text(header, "kiln:normalY"); !t.empty()) {
    if (t != "up" && t != "down") bad("kiln:normalY", t);
    d.normal_y = t == "down" ? NormalY::down : NormalY::up;
  }
  if (encoding) {
    d.encoding = *encoding;
  } else if (const std::string t = attribute_text(header, "kiln:encoding"); !t.empty()) {
    if (t != "unorm" && t != "signed") bad("kiln:encoding", t);
    d.encoding = t == "signed" ? Encoding::signed_values : Encoding::unorm;
  }
  if (bitangent) {
    d.bitangent = *bitangent;
  } else if (const std::string t = attribute_text(header, "kiln:bitangent"); !t.empty()) {
    if (t != "vertex" && t != "pixel") bad("kiln:bitangent", t);
    d.bitangent = t == "pixel" ? Bitangent::pixel : Bitangent::vertex;
  }
  if (space != NormalSpace::tangent) {  // the vector as it stands: no frame, no flipped green
    d.normal_y = NormalY::up;
    d.bitangent = Bitangent::vertex;
  }
  return d;
}

HeightField read_height_map(const fs::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  if (!fs::exists(path, ec)) fail(ErrorCode::input, name, "does not exist; check the path");
  const std::unique_ptr<ImageReader> in = open_image(path, "height map");
  const ImageHeader& spec = in->header();
  if (spec.width <= 0 || spec.height <= 0 || spec.channels.empty() || spec.depth > 1)
    fail(ErrorCode::input, name, "is empty; give a height map of at least 1x1 texels");
  if (spec.width > 32768 || spec.height > 32768) fail(ErrorCode::input, name, "is larger than 32768 texels on a side");
  HeightField h;
  h.width = spec.width;
  h.height = spec.height;
  h.name = name;
  h.texels.resize(std::size_t(h.width) * std::size_t(h.height));
  in->read_rows(0, h.height, 0, 1, h.texels.data());
  for (std::size_t t = 0; t < h.texels.size(); ++t)
    if (!std::isfinite(h.texels[t]))
      fail(ErrorCode::input, name,
           "texel (" + std::to_string(t % std::size_t(h.width)) + ", " + std::to_string(t / std::size_t(h.width)) +
               ") is not finite; fix the height map");
  return h;
}

namespace {

// A colour texture for --base-color as linear RGB: R G B by name (else the first three channels), or one
// grey channel (Y, a --solid output without a colour table) repeated; 8- and 16-bit files are sRGB-encoded
// (as glTF's baseColorTexture), float files linear. Throws Failure(ErrorCode::input).
NormalImage read_base_color(const fs::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) fail(ErrorCode::input, name, "does not exist or is not a file; check the path");
  const std::unique_ptr<ImageReader> in = open_image(path, "base colour texture");
  const ImageHeader& spec = in->header();
  const int nchannels = int(spec.channels.size());
  if (spec.width <= 0 || spec.height <= 0 || spec.depth > 1 || nchannels <= 0)
    fail(ErrorCode::input, name, "has zero size; give a colour texture of at least 1x1 texels");
  if (spec.width > 16384 || spec.height > 16384)
    fail(ErrorCode::input, name, "is larger than 16384 texels on a side (the preview's image limit)");
  const std::array<int, 3> channel = nchannels >= 3 ? rgb_channels(spec) : std::array<int, 3>{0, 0, 0};
  const int first = *std::min_element(channel.begin(), channel.end());
  const int last = *std::max_element(channel.begin(), channel.end()) + 1;
  const std::size_t n = std::size_t(last - first), texels = std::size_t(spec.width) * std::size_t(spec.height);
  std::vector<float> rows(texels * n);
  in->read_rows(0, spec.height, first, last, rows.data());
  const bool encoded = spec.pixel_type != "half" && spec.pixel_type != "float";
  NormalImage image;
  image.width = spec.width;
  image.height = spec.height;
  image.name = name;
  image.rgb.resize(texels * 3);
  for (std::size_t t = 0; t < texels; ++t)
    for (int k = 0; k < 3; ++k) {
      double v = rows[t * n + std::size_t(channel[std::size_t(k)] - first)];
      if (!std::isfinite(v)) fail(ErrorCode::input, name, "has a NaN or infinite texel; give finite colours");
      if (encoded) v = v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
      image.rgb[t * 3 + std::size_t(k)] = float(v);
    }
  return image;
}

PreviewResult run(const PreviewRequest& r) {
  const auto start = std::chrono::steady_clock::now();
  if (r.mesh_path.empty()) fail(ErrorCode::usage, "", "no mesh given; pass --mesh FILE");
  if (r.output.empty()) fail(ErrorCode::usage, "", "no output given; pass -o FILE.png or FILE.exr");
  const std::string extension = lower_extension(r.output);
  if (extension != ".png" && extension != ".exr")
    fail(ErrorCode::usage, r.output.string(), "previews are written as .png (8-bit sRGB) or .exr (linear float); choose one");
  check_output_location(r.output);
  PreviewResult result;
  PreviewInput input;
  NormalImage normal;
  ImageHeader header;
  const bool displaced = r.mode == PreviewMode::displaced;
  if (!r.normal_path.empty()) {
    normal = read_normal_image(r.normal_path, header);
    input.normal_map = &normal;
    input.decode = resolve_decode(header, r.normal_path.string(), r.normal_y, r.encoding, r.bitangent, r.space);
  } else if (!displaced) {
    fail(ErrorCode::usage, "", "--mode " + std::string(to_string(r.mode)) + " needs a normal map; pass --normal-ts, --normal-os or --normal-ws FILE");
  } else {
    input.decode.normal_y = r.normal_y.value_or(NormalY::up);
    input.decode.encoding = r.encoding.value_or(Encoding::unorm);
    input.decode.bitangent = r.bitangent.value_or(Bitangent::vertex);
  }
  double scale = 0.05;
  if (r.height_scale) {
    scale = *r.height_scale;
  } else if (const ImageAttribute* p = header.find("kiln:heightScale", ImageAttribute::Kind::float32)) {
    scale = p->number;
  }
  bool invert = false;
  if (r.invert_height) {
    invert = *r.invert_height;
  } else if (const ImageAttribute* p = header.find("kiln:invertHeight", ImageAttribute::Kind::int32)) {
    invert = p->integer != 0;
  }
  input.height_scale = invert ? -scale : scale;
  result.height_scale = scale;
  input.wrap = r.wrap.value_or(Wrap::repeat);
  if (!r.wrap) {
    const std::string w = attribute_text(header, "kiln:wrap");
    if (w == "clamp") input.wrap = Wrap::clamp;
    if (w == "mirror") input.wrap = Wrap::mirror;
  }
  NormalImage base_color;
  if (!r.base_color_path.empty()) {
    base_color = read_base_color(r.base_color_path);
    input.base_color = &base_color;
  }
  HeightField height;
  if (displaced || r.mode == PreviewMode::parallax) {
    if (r.height_path.empty())
      fail(ErrorCode::usage, "", "--mode " + std::string(to_string(r.mode)) + " needs a height map; pass --height FILE");
    height = read_height_map(r.height_path);
    input.height = &height;
    if (invert)
      for (float& v : height.texels) v = 1.0f - v;
    input.height_scale = scale;
  }
  SceneOptions scene_options;
  scene_options.uv_set = r.uv_set;
  scene_options.node = r.node;
  const Scene scene = load_scene(r.mesh_path, scene_options);
  const std::vector<PrimitiveFrames> frames = corner_frames(scene, r.recompute_tangents);
  input.scene = &scene;
  input.frames = &frames;
  result.mesh_triangles = scene.triangles;
  result.decode = input.decode;

  const std::unique_ptr<VulkanContext> context = VulkanContext::create({r.device, r.validate});
  result.device_name = context->device_info().name;
  PreviewView view = r.view;
  if (r.gltf_camera) {
    if (scene.cameras.empty())
      fail(ErrorCode::input, r.mesh_path.string(),
           "has no perspective camera in its default scene; give --camera yaw,pitch,distance instead");
    if (*r.gltf_camera < 0 || *r.gltf_camera >= int(scene.cameras.size()))
      fail(ErrorCode::usage, r.mesh_path.string(),
           "has " + std::to_string(scene.cameras.size()) + " perspective camera(s); --camera gltf:" +
               std::to_string(*r.gltf_camera) + " names none of them (they count from 0)");
    view.camera = scene.cameras[std::size_t(*r.gltf_camera)];
  }
  result.image = render_preview(*context, input, r.mode, view);
  write_preview_image(r.output, result.image, r.mode != PreviewMode::normals);
  result.image.rgba.clear();
  result.image.rgba.shrink_to_fit();
  result.output = r.output.string();
  result.validation_messages = context->take_validation_messages();
  result.seconds = seconds_since(start);
  return result;
}

}  // namespace

std::expected<PreviewResult, Error> run_preview(const PreviewRequest& request) {
  return guarded([&] { return run(request); }, "render a smaller image or subdivide less");
}

}  // namespace kiln
