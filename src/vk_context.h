// vk_context: Vulkan instance and device set-up, in the spirit of vk-bootstrap: every physical device
// is examined, each rejection has a reason, and the best usable device is taken (discrete GPU, then
// integrated, virtual, CPU such as lavapipe) unless the caller names one. Also the few resources a
// baker needs: buffers with texel views, compute pipelines, command submission, timestamps.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "kiln/kiln.h"

namespace kiln {

struct VulkanContextOptions {
  std::string device;     // "" best; a decimal index; or a case-insensitive part of the device name
  bool validate = false;  // VK_LAYER_KHRONOS_validation with a messenger that records every message
};

class VulkanContext;

// A buffer with its own memory, persistently mapped when host visible.
class Buffer {
 public:
  Buffer() = default;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  Buffer(Buffer&& other) noexcept { *this = std::move(other); }
  Buffer& operator=(Buffer&& other) noexcept;
  ~Buffer() { reset(); }
  void reset();

  VkBuffer handle = VK_NULL_HANDLE;
  VkBufferView view = VK_NULL_HANDLE;       // texel views, when create_texel_view() made them
  VkBufferView quad_view = VK_NULL_HANDLE;  //   (a second format over the same memory)
  VkDeviceSize size = 0;
  void* mapped = nullptr;  // non-null for host-visible buffers
  bool coherent = true;

 private:
  friend class VulkanContext;
  VkDevice device_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
};

// A compute pipeline whose descriptor set 0 has one descriptor per binding 0..n-1, of the given types,
// and whose push constants are `push_constant_bytes` long.
struct ComputePipeline {
  VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
  VkPipelineLayout layout = VK_NULL_HANDLE;
  VkPipeline pipeline = VK_NULL_HANDLE;
  std::vector<VkDescriptorType> bindings;
};

// What one binding of a descriptor set points at: a texel buffer's view or a whole storage buffer.
struct DescriptorResource {
  VkBufferView texels = VK_NULL_HANDLE;
  VkBuffer buffer = VK_NULL_HANDLE;
};

struct SpecializationConstant {
  std::uint32_t id;
  std::uint32_t value;  // int, uint, bool (0/1) or float bits
};

class VulkanContext {
 public:
  // Throws Failure (ErrorCode::device) when no usable device exists or the named one is unusable.
  static std::unique_ptr<VulkanContext> create(const VulkanContextOptions& options);
  ~VulkanContext();
  VulkanContext(const VulkanContext&) = delete;
  VulkanContext& operator=(const VulkanContext&) = delete;

  const DeviceInfo& device_info() const { return info_; }
  const std::vector<DeviceInfo>& devices_considered() const { return considered_; }
  VkDevice device() const { return device_; }
  VkQueue queue() const { return queue_; }
  VkPhysicalDevice physical_device() const { return physical_; }
  // A memory type for an image or buffer of `type_bits` (src/preview.cpp allocates images with it).
  std::uint32_t find_memory_type(std::uint32_t type_bits, VkMemoryPropertyFlags required,
                                 VkMemoryPropertyFlags preferred) const {
    return memory_type(type_bits, required, preferred);
  }

  // Validation messages recorded so far (WARNING and ERROR severities), and clears them.
  std::vector<std::string> take_validation_messages();

  Buffer create_buffer(VkDeviceSize size, VkBufferUsageFlags usage, bool host_visible, bool host_cached);
  // A texel view of the whole buffer (storage texel buffer of `format`); owned by the buffer.
  void create_texel_view(Buffer& buffer, VkFormat format, int slot = 0);
  // Pipelines are kept for the context's lifetime, keyed by their SPIR-V, bindings, push constant size and
  // specialization constants: a second request for the same one (the next bake of a recipe) gets the
  // pipeline the driver already compiled. destroy() of such a pipeline only clears the caller's copy.
  ComputePipeline create_compute_pipeline(std::span<const std::uint32_t> spirv,
                                          std::span<const VkDescriptorType> bindings,
                                          std::uint32_t push_constant_bytes,
                                          std::span<const SpecializationConstant> constants);
  void destroy(ComputePipeline& pipeline);
  std::size_t pipelines_created() const { return pipelines_created_; }  // driver pipelines, not memo hits
  // Host seconds in the driver's vkCreateShaderModule and vkCreateComputePipelines over those pipelines:
  // its translation of the SPIR-V, which it repeats at every creation whatever its shader cache holds
  // (lavapipe compiles the machine code, or takes it from the cache, at the first dispatch).
  double pipeline_seconds() const { return pipeline_seconds_; }

  VkDescriptorSet allocate_descriptor_set(const ComputePipeline& pipeline,
                                          std::span<const DescriptorResource> resources);

  // For memory that is not host coherent: make host writes visible to the device / device writes
  // visible to the host. No-ops for coherent memory.
  void flush(const Buffer& buffer);
  void invalidate(const Buffer& buffer);

  VkCommandBuffer allocate_command_buffer();
  void free(VkCommandBuffer commands);
  void free(VkDescriptorSet set);
  VkFence create_fence(bool signaled);
  void destroy_fence(VkFence fence);
  void submit(VkCommandBuffer commands, VkFence fence);
  void wait(VkFence fence);

  // Timestamps: a query pool of `count` queries; seconds between two of them (< 0 when unsupported).
  VkQueryPool create_timestamp_pool(std::uint32_t count);
  double timestamp_seconds(VkQueryPool pool, std::uint32_t first, std::uint32_t second);
  bool has_timestamps() const { return timestamp_period_ns_ > 0.0; }

  // Throws Failure(ErrorCode::device) naming `what` when result is not VK_SUCCESS.
  static void check(VkResult result, const char* what);

 private:
  VulkanContext() = default;
  std::uint32_t memory_type(std::uint32_t type_bits, VkMemoryPropertyFlags required,
                            VkMemoryPropertyFlags preferred) const;

  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  std::uint32_t queue_family_ = 0;
  VkCommandPool command_pool_ = VK_NULL_HANDLE;
  VkDescriptorPool descriptor_pool_ = VK_NULL_HANDLE;
  std::vector<VkQueryPool> query_pools_;
  VkPhysicalDeviceMemoryProperties memory_properties_{};
  double timestamp_period_ns_ = 0.0;
  DeviceInfo info_;
  std::vector<DeviceInfo> considered_;

  std::map<std::string, ComputePipeline> pipelines_;  // key: see create_compute_pipeline
  std::size_t pipelines_created_ = 0;
  double pipeline_seconds_ = 0.0;

  std::mutex messages_mutex_;
  std::vector<std::string> messages_;
  friend VkBool32 VKAPI_PTR record_validation_message(VkDebugUtilsMessageSeverityFlagBitsEXT,
                                                      VkDebugUtilsMessageTypeFlagsEXT,
                                                      const VkDebugUtilsMessengerCallbackDataEXT*, void*);
};

// The timestamps of a pipelined loop's submissions, read once its last submission is done. A query read
// on lavapipe takes the queue's lock, so reading submission k's while k + 1 runs waits for k + 1 to end,
// and the device then idles while the host does its work for k before it can submit k + 2
// (docs/benchmarks.md, "Timestamps read after the loop").
class SubmissionClock {
 public:
  // `per_submission` timestamps for each of `submissions` submissions; none when the device has none.
  SubmissionClock(VulkanContext& context, std::uint32_t submissions, std::uint32_t per_submission);
  // Recorded into submission k's command buffer: the reset of its queries (before any stamp), stamp i.
  void record_reset(VkCommandBuffer commands, std::uint32_t k) const;
  void record_stamp(VkCommandBuffer commands, VkPipelineStageFlagBits stage, std::uint32_t k, std::uint32_t i) const;
  // Submission k was submitted: its stamps will be written.
  void submitted(std::uint32_t k) {
    if (pool_) submitted_.push_back(k);
  }
  const std::vector<std::uint32_t>& submissions() const { return submitted_; }
  // Seconds from stamp i to stamp j of submission k; only once k is done (the loop's end).
  double seconds(std::uint32_t k, std::uint32_t i, std::uint32_t j) const;

 private:
  VulkanContext* context_;
  VkQueryPool pool_ = VK_NULL_HANDLE;
  std::uint32_t per_ = 0;
  std::vector<std::uint32_t> submitted_;
};

// A buffer a shader uses and the host fills or reads. On a CPU or integrated device the shader uses the
// host-visible buffer itself (copies would only add memory traffic); a discrete or virtual GPU gets a
// device-local twin, and record_upload() / record_to_host() copy between the two.
struct SharedBuffer {
  Buffer host;
  Buffer device;
  Buffer& gpu() { return device.handle ? device : host; }
  // `shader_usage`: how the shader binds it; `upload`: the host writes it (else reads it).
  void create(VulkanContext& context, VkDeviceSize bytes, bool staged, bool upload, VkBufferUsageFlags shader_usage);
};

// Whether buffers the shaders use should live in device-local memory with host-visible twins.
bool wants_staging(const DeviceInfo& device);

void record_memory_barrier(VkCommandBuffer cb, VkPipelineStageFlags src_stage, VkAccessFlags src_access,
                           VkPipelineStageFlags dst_stage, VkAccessFlags dst_access);
void record_copy(VkCommandBuffer cb, const Buffer& from, const Buffer& to, VkDeviceSize bytes);
// Host writes of the first `bytes` of `b` made visible to compute shaders (copied when staged).
void record_upload(VkCommandBuffer cb, SharedBuffer& b, VkDeviceSize bytes);
// Compute shader writes of the first `bytes` of `b` made visible to the host (copied when staged).
void record_to_host(VkCommandBuffer cb, SharedBuffer& b, VkDeviceSize bytes);
// Resets and begins a one-time-submit command buffer.
void begin_commands(VkCommandBuffer cb);

// The devices of a fresh instance, each with its limits and whether kiln can use it.
std::vector<DeviceInfo> enumerate_devices(bool validate);

std::string vulkan_version_string(std::uint32_t version);

}  // namespace kiln
