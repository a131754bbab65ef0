// vk_context: instance, device selection with reasons, and the resources of a compute baker.
#include "vk_context.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <utility>

#include "failure.h"
#include "hash.h"

namespace kiln {
namespace {

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

// Subgroup operations compute/uv_raster.comp uses.
constexpr VkSubgroupFeatureFlags kRequiredSubgroupOperations =
    VK_SUBGROUP_FEATURE_BASIC_BIT | VK_SUBGROUP_FEATURE_VOTE_BIT | VK_SUBGROUP_FEATURE_ARITHMETIC_BIT |
    VK_SUBGROUP_FEATURE_BALLOT_BIT | VK_SUBGROUP_FEATURE_SHUFFLE_BIT;

// Formats kiln's stages use as storage texel buffers (compute/height_normal.comp).
constexpr std::uint32_t kMinTexelBufferElements = 1u << 22;
constexpr std::array kRequiredTexelFormats = {
    std::pair{VK_FORMAT_R32_SFLOAT, "r32f"},
    std::pair{VK_FORMAT_R32G32B32A32_SFLOAT, "rgba32f"},
};

std::string_view device_type_name(VkPhysicalDeviceType type) {
  switch (type) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
    default: return "other";
  }
}

// Preference order: discrete, integrated, virtual, CPU, other (lower is better).
int device_rank(std::string_view type) {
  if (type == "discrete") return 0;
  if (type == "integrated") return 1;
  if (type == "virtual") return 2;
  if (type == "cpu") return 3;
  return 4;
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool has_layer(const char* name) {
  std::uint32_t count = 0;
  vkEnumerateInstanceLayerProperties(&count, nullptr);
  std::vector<VkLayerProperties> layers(count);
  vkEnumerateInstanceLayerProperties(&count, layers.data());
  return std::any_of(layers.begin(), layers.end(),
                     [&](const VkLayerProperties& l) { return std::strcmp(l.layerName, name) == 0; });
}

int compute_queue_family(VkPhysicalDevice physical) {
  std::uint32_t count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physical, &count, nullptr);
  std::vector<VkQueueFamilyProperties> families(count);
  vkGetPhysicalDeviceQueueFamilyProperties(physical, &count, families.data());
  // Prefer a family with compute and graphics (the universal queue), then any compute family.
  for (std::uint32_t i = 0; i < count; ++i)
    if ((families[i].queueFlags & VK_QUEUE_COMPUTE_BIT) && (families[i].queueFlags & VK_QUEUE_GRAPHICS_BIT))
      return static_cast<int>(i);
  for (std::uint32_t i = 0; i < count; ++i)
    if (families[i].queueFlags & VK_QUEUE_COMPUTE_BIT) return static_cast<int>(i);
  return -1;
}

DeviceInfo describe_device(VkPhysicalDevice physical, int index) {
  VkPhysicalDeviceSubgroupProperties subgroup{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
  subgroup.pNext = &driver;
  VkPhysicalDeviceProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  props.pNext = &subgroup;
  VkPhysicalDeviceProperties basic{};
  vkGetPhysicalDeviceProperties(physical, &basic);
  const bool v11 = basic.apiVersion >= VK_API_VERSION_1_1;
  if (v11) vkGetPhysicalDeviceProperties2(physical, &props);
  else props.properties = basic;
  const VkPhysicalDeviceLimits& limits = props.properties.limits;

  DeviceInfo info;
  info.index = index;
  info.name = props.properties.deviceName;
  info.type = std::string(device_type_name(props.properties.deviceType));
  info.api_version = vulkan_version_string(props.properties.apiVersion);
  info.vendor_id = props.properties.vendorID;
  info.device_id = props.properties.deviceID;
  if (basic.apiVersion >= VK_API_VERSION_1_2) {
    info.driver_name = driver.driverName;
    info.driver_info = driver.driverInfo;
  }
  info.max_workgroup_invocations = limits.maxComputeWorkGroupInvocations;
  for (int i = 0; i < 3; ++i) {
    info.max_workgroup_size[i] = limits.maxComputeWorkGroupSize[i];
    info.max_workgroup_count[i] = limits.maxComputeWorkGroupCount[i];
  }
  info.subgroup_size = v11 ? subgroup.subgroupSize : 0;
  info.max_storage_buffer_range = limits.maxStorageBufferRange;
  info.max_image_dimension_2d = limits.maxImageDimension2D;
  info.max_texel_buffer_elements = limits.maxTexelBufferElements;
  info.max_push_constants_size = limits.maxPushConstantsSize;
  VkPhysicalDeviceFeatures features{};
  vkGetPhysicalDeviceFeatures(physical, &features);
  info.shader_float64 = features.shaderFloat64 == VK_TRUE;  // solid textures (src/solid.cpp) need it

  // Each requirement of kiln's stages, with the reason a device fails it.
  std::string why;
  if (basic.apiVersion < VK_API_VERSION_1_2) {
    why = "supports Vulkan " + info.api_version + ", kiln needs 1.2";
  } else if (compute_queue_family(physical) < 0) {
    why = "has no compute queue";
  } else if (limits.maxComputeWorkGroupInvocations < 256 || limits.maxComputeWorkGroupSize[0] < 64) {
    why = "allows only " + std::to_string(limits.maxComputeWorkGroupInvocations) +
          " invocations per workgroup, kiln needs 256";
  } else if (limits.maxImageDimension2D < 4096) {
    why = "allows 2D images of only " + std::to_string(limits.maxImageDimension2D) + " texels, kiln needs 4096";
  } else if (!v11 || !(subgroup.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT) ||
             (subgroup.supportedOperations & kRequiredSubgroupOperations) != kRequiredSubgroupOperations) {
    why = "lacks subgroup basic/vote/arithmetic/ballot/shuffle operations in compute shaders (uv_raster needs them)";
  } else if (limits.maxPushConstantsSize < 128) {
    why = "has only " + std::to_string(limits.maxPushConstantsSize) + " bytes of push constants, kiln needs 128";
  } else {
    if (limits.maxTexelBufferElements < kMinTexelBufferElements)
      why = "allows texel buffers of only " + std::to_string(limits.maxTexelBufferElements) +
            " elements, kiln needs " + std::to_string(kMinTexelBufferElements);
    for (auto [format, name] : kRequiredTexelFormats) {
      if (!why.empty()) break;
      VkFormatProperties fp{};
      vkGetPhysicalDeviceFormatProperties(physical, format, &fp);
      if (!(fp.bufferFeatures & VK_FORMAT_FEATURE_STORAGE_TEXEL_BUFFER_BIT))
        why = std::string("cannot use ") + name + " as a storage texel buffer";
    }
  }
  info.usable = why.empty();
  info.rejected_because = why;
  return info;
}

struct InstanceHandle {
  VkInstance instance = VK_NULL_HANDLE;
  ~InstanceHandle() {
    if (instance) vkDestroyInstance(instance, nullptr);
  }
};

VkInstance make_instance(bool validate, bool debug_utils) {
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "kiln";
  app.applicationVersion = VK_MAKE_API_VERSION(0, 0, 1, 0);
  app.pEngineName = "kiln";
  app.apiVersion = VK_API_VERSION_1_2;
  std::vector<const char*> layers;
  std::vector<const char*> extensions;
  if (validate) {
    if (!has_layer(kValidationLayer))
      fail(ErrorCode::device, "",
           "validation was asked for but VK_LAYER_KHRONOS_validation is not installed; "
           "install the vulkan-validationlayers package or drop --validate / KILN_VALIDATE");
    layers.push_back(kValidationLayer);
  }
  if (debug_utils) extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  VkInstanceCreateInfo create{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  create.pApplicationInfo = &app;
  create.enabledLayerCount = static_cast<std::uint32_t>(layers.size());
  create.ppEnabledLayerNames = layers.data();
  create.enabledExtensionCount = static_cast<std::uint32_t>(extensions.size());
  create.ppEnabledExtensionNames = extensions.data();
  VkInstance instance = VK_NULL_HANDLE;
  VkResult r = vkCreateInstance(&create, nullptr, &instance);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER || r == VK_ERROR_INITIALIZATION_FAILED)
    fail(ErrorCode::device, "",
         "no Vulkan driver could be loaded (vkCreateInstance: " + std::to_string(r) +
             "); install mesa-vulkan-drivers for the CPU device lavapipe, or your GPU's driver");
  VulkanContext::check(r, "vkCreateInstance");
  return instance;
}

std::vector<VkPhysicalDevice> physical_devices(VkInstance instance) {
  std::uint32_t count = 0;
  VulkanContext::check(vkEnumeratePhysicalDevices(instance, &count, nullptr), "vkEnumeratePhysicalDevices");
  std::vector<VkPhysicalDevice> devices(count);
  VulkanContext::check(vkEnumeratePhysicalDevices(instance, &count, devices.data()), "vkEnumeratePhysicalDevices");
  devices.resize(count);
  return devices;
}

}  // namespace

VkBool32 VKAPI_PTR record_validation_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                             VkDebugUtilsMessageTypeFlagsEXT,
                                             const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  auto* context = static_cast<VulkanContext*>(user);
  std::string text = (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) ? "error: " : "warning: ";
  text += data && data->pMessage ? data->pMessage : "(no message)";
  std::lock_guard lock(context->messages_mutex_);
  context->messages_.push_back(std::move(text));
  return VK_FALSE;
}

std::string vulkan_version_string(std::uint32_t v) {
  return std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v)) + "." +
         std::to_string(VK_API_VERSION_PATCH(v));
}

void VulkanContext::check(VkResult result, const char* what) {
  if (result == VK_SUCCESS) return;
  std::string reason;
  switch (result) {
    case VK_ERROR_OUT_OF_HOST_MEMORY: reason = "out of host memory"; break;
    case VK_ERROR_OUT_OF_DEVICE_MEMORY: reason = "out of device memory"; break;
    case VK_ERROR_DEVICE_LOST: reason = "device lost"; break;
    case VK_ERROR_INITIALIZATION_FAILED: reason = "initialization failed"; break;
    case VK_ERROR_FEATURE_NOT_PRESENT: reason = "feature not present"; break;
    case VK_ERROR_LAYER_NOT_PRESENT: reason = "layer not present"; break;
    case VK_ERROR_EXTENSION_NOT_PRESENT: reason = "extension not present"; break;
    default: reason = "VkResult " + std::to_string(static_cast<int>(result)); break;
  }
  fail(ErrorCode::device, "", std::string(what) + " failed: " + reason +
                                  "; try another device (--device) or a smaller bake");
}

std::vector<DeviceInfo> enumerate_devices(bool validate) {
  InstanceHandle handle;
  handle.instance = make_instance(validate, false);
  std::vector<DeviceInfo> devices;
  int index = 0;
  for (VkPhysicalDevice physical : physical_devices(handle.instance))
    devices.push_back(describe_device(physical, index++));
  return devices;
}

std::unique_ptr<VulkanContext> VulkanContext::create(const VulkanContextOptions& options) {
  std::unique_ptr<VulkanContext> context(new VulkanContext());
  VulkanContext& c = *context;
  c.instance_ = make_instance(options.validate, options.validate);

  if (options.validate) {
    VkDebugUtilsMessengerCreateInfoEXT messenger{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    // NOTES.md: INFO would add ~70 loader lines; warnings and errors are what a test must fail on.
    messenger.messageSeverity =
        VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    messenger.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                            VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                            VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    messenger.pfnUserCallback = record_validation_message;
    messenger.pUserData = &c;
    auto create_messenger = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(c.instance_, "vkCreateDebugUtilsMessengerEXT"));
    if (!create_messenger) fail(ErrorCode::device, "", "VK_EXT_debug_utils is missing; cannot record validation");
    check(create_messenger(c.instance_, &messenger, nullptr, &c.messenger_), "vkCreateDebugUtilsMessengerEXT");
  }

  std::vector<VkPhysicalDevice> physicals = physical_devices(c.instance_);
  for (std::size_t i = 0; i < physicals.size(); ++i)
    c.considered_.push_back(describe_device(physicals[i], static_cast<int>(i)));
  if (physicals.empty())
    fail(ErrorCode::device, "",
         "Vulkan found no device; install mesa-vulkan-drivers for the CPU device lavapipe, or your GPU's driver");

  int chosen = -1;
  if (!options.device.empty()) {
    int index = -1;
    const std::string& d = options.device;
    auto [end, ec] = std::from_chars(d.data(), d.data() + d.size(), index);
    if (ec == std::errc() && end == d.data() + d.size()) {
      if (index < 0 || index >= static_cast<int>(physicals.size()))
        fail(ErrorCode::device, "",
             "--device " + d + ": " +
                 (physicals.size() == 1 ? std::string("there is one device (0)")
                                        : "there are " + std::to_string(physicals.size()) + " devices (0.." +
                                              std::to_string(physicals.size() - 1) + ")") +
                 "; `kiln devices` lists them");
    } else {
      for (const DeviceInfo& info : c.considered_)
        if (lower(info.name).find(lower(d)) != std::string::npos) {
          index = info.index;
          break;
        }
      if (index < 0)
        fail(ErrorCode::device, "", "--device " + d + ": no device name contains it; `kiln devices` lists them");
    }
    if (!c.considered_[index].usable)
      fail(ErrorCode::device, "",
           "--device " + d + " (" + c.considered_[index].name + ") " + c.considered_[index].rejected_because);
    chosen = index;
  } else {
    for (const DeviceInfo& info : c.considered_) {
      if (!info.usable) continue;
      if (chosen < 0 || device_rank(info.type) < device_rank(c.considered_[chosen].type)) chosen = info.index;
    }
    if (chosen < 0) {
      std::string reasons;
      for (const DeviceInfo& info : c.considered_)
        reasons += (reasons.empty() ? "" : "; ") + info.name + " " + info.rejected_because;
      fail(ErrorCode::device, "", "no usable Vulkan device: " + reasons);
    }
  }
  c.physical_ = physicals[chosen];
  c.info_ = c.considered_[chosen];
  c.queue_family_ = static_cast<std::uint32_t>(compute_queue_family(c.physical_));
  vkGetPhysicalDeviceMemoryProperties(c.physical_, &c.memory_properties_);

  float priority = 1.0f;
  VkDeviceQueueCreateInfo queue{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  queue.queueFamilyIndex = c.queue_family_;
  queue.queueCount = 1;
  queue.pQueuePriorities = &priority;
  VkDeviceCreateInfo create{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  create.queueCreateInfoCount = 1;
  create.pQueueCreateInfos = &queue;
  // Solid textures split the noise lattice in double (compute/common/noise.glsl).
  VkPhysicalDeviceFeatures enabled{};
  enabled.shaderFloat64 = c.info_.shader_float64 ? VK_TRUE : VK_FALSE;
  create.pEnabledFeatures = &enabled;
  check(vkCreateDevice(c.physical_, &create, nullptr, &c.device_), "vkCreateDevice");
  vkGetDeviceQueue(c.device_, c.queue_family_, 0, &c.queue_);

  VkCommandPoolCreateInfo pool{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pool.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pool.queueFamilyIndex = c.queue_family_;
  check(vkCreateCommandPool(c.device_, &pool, nullptr, &c.command_pool_), "vkCreateCommandPool");

  const VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, 64},
                                        {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 64}};
  VkDescriptorPoolCreateInfo dpool{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  dpool.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
  dpool.maxSets = 32;
  dpool.poolSizeCount = 2;
  dpool.pPoolSizes = sizes;
  check(vkCreateDescriptorPool(c.device_, &dpool, nullptr, &c.descriptor_pool_), "vkCreateDescriptorPool");

  std::uint32_t count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(c.physical_, &count, nullptr);
  std::vector<VkQueueFamilyProperties> families(count);
  vkGetPhysicalDeviceQueueFamilyProperties(c.physical_, &count, families.data());
  VkPhysicalDeviceProperties props{};
  vkGetPhysicalDeviceProperties(c.physical_, &props);
  if (families[c.queue_family_].timestampValidBits > 0 && props.limits.timestampPeriod > 0)
    c.timestamp_period_ns_ = props.limits.timestampPeriod;
  return context;
}

VulkanContext::~VulkanContext() {
  if (device_) {
    vkDeviceWaitIdle(device_);
    for (auto& [key, p] : pipelines_) {
      vkDestroyPipeline(device_, p.pipeline, nullptr);
      vkDestroyPipelineLayout(device_, p.layout, nullptr);
      vkDestroyDescriptorSetLayout(device_, p.set_layout, nullptr);
    }
    for (VkQueryPool pool : query_pools_) vkDestroyQueryPool(device_, pool, nullptr);
    if (descriptor_pool_) vkDestroyDescriptorPool(device_, descriptor_pool_, nullptr);
    if (command_pool_) vkDestroyCommandPool(device_, command_pool_, nullptr);
    vkDestroyDevice(device_, nullptr);
  }
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance_, messenger_, nullptr);
  }
  if (instance_) vkDestroyInstance(instance_, nullptr);
}

std::vector<std::string> VulkanContext::take_validation_messages() {
  std::lock_guard lock(messages_mutex_);
  return std::exchange(messages_, {});
}

std::uint32_t VulkanContext::memory_type(std::uint32_t type_bits, VkMemoryPropertyFlags required,
                                         VkMemoryPropertyFlags preferred) const {
  int fallback = -1;
  for (std::uint32_t i = 0; i < memory_properties_.memoryTypeCount; ++i) {
    if (!(type_bits & (1u << i))) continue;
    VkMemoryPropertyFlags flags = memory_properties_.memoryTypes[i].propertyFlags;
    if ((flags & required) != required) continue;
    if ((flags & preferred) == preferred) return i;
    if (fallback < 0) fallback = static_cast<int>(i);
  }
  if (fallback < 0) fail(ErrorCode::device, "", "the device has no memory type for a kiln buffer or image");
  return static_cast<std::uint32_t>(fallback);
}

Buffer VulkanContext::create_buffer(VkDeviceSize size, VkBufferUsageFlags usage, bool host_visible,
                                    bool host_cached) {
  Buffer buffer;
  buffer.device_ = device_;
  buffer.size = size;
  VkBufferCreateInfo create{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  create.size = size;
  create.usage = usage;
  create.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  check(vkCreateBuffer(device_, &create, nullptr, &buffer.handle), "vkCreateBuffer");
  VkMemoryRequirements req{};
  vkGetBufferMemoryRequirements(device_, buffer.handle, &req);
  VkMemoryPropertyFlags required = host_visible ? VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT
                                                : VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
  VkMemoryPropertyFlags preferred =
      host_visible ? (host_cached ? VK_MEMORY_PROPERTY_HOST_CACHED_BIT : VK_MEMORY_PROPERTY_HOST_COHERENT_BIT) |
                         VK_MEMORY_PROPERTY_HOST_COHERENT_BIT
                   : VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
  std::uint32_t type = memory_type(req.memoryTypeBits, required, preferred);
  VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  alloc.allocationSize = req.size;
  alloc.memoryTypeIndex = type;
  check(vkAllocateMemory(device_, &alloc, nullptr, &buffer.memory_), "vkAllocateMemory (buffer)");
  check(vkBindBufferMemory(device_, buffer.handle, buffer.memory_, 0), "vkBindBufferMemory");
  if (host_visible) {
    buffer.coherent = memory_properties_.memoryTypes[type].propertyFlags & VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
    check(vkMapMemory(device_, buffer.memory_, 0, VK_WHOLE_SIZE, 0, &buffer.mapped), "vkMapMemory");
  }
  return buffer;
}

void VulkanContext::create_texel_view(Buffer& buffer, VkFormat format, int slot) {
  VkBufferViewCreateInfo create{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
  create.buffer = buffer.handle;
  create.format = format;
  create.offset = 0;
  create.range = VK_WHOLE_SIZE;
  check(vkCreateBufferView(device_, &create, nullptr, slot == 0 ? &buffer.view : &buffer.quad_view),
        "vkCreateBufferView");
}

ComputePipeline VulkanContext::create_compute_pipeline(std::span<const std::uint32_t> spirv,
                                                       std::span<const VkDescriptorType> types,
                                                       std::uint32_t push_constant_bytes,
                                                       std::span<const SpecializationConstant> constants) {
  std::string key = hash_bytes(spirv.data(), spirv.size_bytes());
  for (VkDescriptorType t : types) key += ',' + std::to_string(int(t));
  key += ';' + std::to_string(push_constant_bytes);
  for (const SpecializationConstant& c : constants) key += ';' + std::to_string(c.id) + '=' + std::to_string(c.value);
  if (auto found = pipelines_.find(key); found != pipelines_.end()) return found->second;
  ComputePipeline p;
  p.bindings.assign(types.begin(), types.end());
  std::vector<VkDescriptorSetLayoutBinding> bindings(types.size());
  for (std::uint32_t i = 0; i < types.size(); ++i)
    bindings[i] = {i, types[i], 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
  VkDescriptorSetLayoutCreateInfo set{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  set.bindingCount = std::uint32_t(bindings.size());
  set.pBindings = bindings.data();
  check(vkCreateDescriptorSetLayout(device_, &set, nullptr, &p.set_layout), "vkCreateDescriptorSetLayout");

  VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, push_constant_bytes};
  VkPipelineLayoutCreateInfo layout{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  layout.setLayoutCount = 1;
  layout.pSetLayouts = &p.set_layout;
  layout.pushConstantRangeCount = push_constant_bytes ? 1 : 0;
  layout.pPushConstantRanges = &range;
  check(vkCreatePipelineLayout(device_, &layout, nullptr, &p.layout), "vkCreatePipelineLayout");

  const auto driver_start = std::chrono::steady_clock::now();
  VkShaderModuleCreateInfo module_info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  module_info.codeSize = spirv.size_bytes();
  module_info.pCode = spirv.data();
  VkShaderModule module = VK_NULL_HANDLE;
  check(vkCreateShaderModule(device_, &module_info, nullptr, &module), "vkCreateShaderModule");

  std::vector<VkSpecializationMapEntry> entries;
  std::vector<std::uint32_t> values;
  for (const SpecializationConstant& c : constants) {
    entries.push_back({c.id, static_cast<std::uint32_t>(values.size() * 4), 4});
    values.push_back(c.value);
  }
  VkSpecializationInfo spec{static_cast<std::uint32_t>(entries.size()), entries.data(), values.size() * 4,
                            values.data()};
  VkComputePipelineCreateInfo create{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  create.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
  create.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  create.stage.module = module;
  create.stage.pName = "main";
  create.stage.pSpecializationInfo = entries.empty() ? nullptr : &spec;
  create.layout = p.layout;
  VkResult r = vkCreateComputePipelines(device_, VK_NULL_HANDLE, 1, &create, nullptr, &p.pipeline);
  vkDestroyShaderModule(device_, module, nullptr);
  check(r, "vkCreateComputePipelines");
  ++pipelines_created_;
  pipeline_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - driver_start).count();
  pipelines_.emplace(std::move(key), p);
  return p;
}

void VulkanContext::destroy(ComputePipeline& p) {
  for (const auto& [key, kept] : pipelines_)
    if (kept.pipeline == p.pipeline) {
      p = {};
      return;
    }
  if (p.pipeline) vkDestroyPipeline(device_, p.pipeline, nullptr);
  if (p.layout) vkDestroyPipelineLayout(device_, p.layout, nullptr);
  if (p.set_layout) vkDestroyDescriptorSetLayout(device_, p.set_layout, nullptr);
  p = {};
}

VkDescriptorSet VulkanContext::allocate_descriptor_set(const ComputePipeline& pipeline,
                                                       std::span<const DescriptorResource> resources) {
  VkDescriptorSetAllocateInfo alloc{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  alloc.descriptorPool = descriptor_pool_;
  alloc.descriptorSetCount = 1;
  alloc.pSetLayouts = &pipeline.set_layout;
  VkDescriptorSet set = VK_NULL_HANDLE;
  check(vkAllocateDescriptorSets(device_, &alloc, &set), "vkAllocateDescriptorSets");
  std::vector<VkDescriptorBufferInfo> buffers(resources.size());
  std::vector<VkWriteDescriptorSet> writes(resources.size());
  for (std::size_t i = 0; i < resources.size(); ++i) {
    writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    writes[i].dstSet = set;
    writes[i].dstBinding = static_cast<std::uint32_t>(i);
    writes[i].descriptorCount = 1;
    writes[i].descriptorType = pipeline.bindings.at(i);
    if (resources[i].buffer) {
      buffers[i] = {resources[i].buffer, 0, VK_WHOLE_SIZE};
      writes[i].pBufferInfo = &buffers[i];
    } else {
      writes[i].pTexelBufferView = &resources[i].texels;
    }
  }
  vkUpdateDescriptorSets(device_, static_cast<std::uint32_t>(writes.size()), writes.data(), 0, nullptr);
  return set;
}

void VulkanContext::flush(const Buffer& buffer) {
  if (buffer.coherent || !buffer.mapped) return;
  VkMappedMemoryRange range{VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE};
  range.memory = buffer.memory_;
  range.size = VK_WHOLE_SIZE;
  check(vkFlushMappedMemoryRanges(device_, 1, &range), "vkFlushMappedMemoryRanges");
}

void VulkanContext::invalidate(const Buffer& buffer) {
  if (buffer.coherent || !buffer.mapped) return;
  VkMappedMemoryRange range{VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE};
  range.memory = buffer.memory_;
  range.size = VK_WHOLE_SIZE;
  check(vkInvalidateMappedMemoryRanges(device_, 1, &range), "vkInvalidateMappedMemoryRanges");
}

VkCommandBuffer VulkanContext::allocate_command_buffer() {
  VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  alloc.commandPool = command_pool_;
  alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  alloc.commandBufferCount = 1;
  VkCommandBuffer commands = VK_NULL_HANDLE;
  check(vkAllocateCommandBuffers(device_, &alloc, &commands), "vkAllocateCommandBuffers");
  return commands;
}

void VulkanContext::free(VkCommandBuffer commands) { vkFreeCommandBuffers(device_, command_pool_, 1, &commands); }

void VulkanContext::free(VkDescriptorSet set) { vkFreeDescriptorSets(device_, descriptor_pool_, 1, &set); }

VkFence VulkanContext::create_fence(bool signaled) {
  VkFenceCreateInfo create{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  if (signaled) create.flags = VK_FENCE_CREATE_SIGNALED_BIT;
  VkFence fence = VK_NULL_HANDLE;
  check(vkCreateFence(device_, &create, nullptr, &fence), "vkCreateFence");
  return fence;
}

void VulkanContext::destroy_fence(VkFence fence) {
  if (fence) vkDestroyFence(device_, fence, nullptr);
}

void VulkanContext::submit(VkCommandBuffer commands, VkFence fence) {
  check(vkResetFences(device_, 1, &fence), "vkResetFences");
  VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &commands;
  check(vkQueueSubmit(queue_, 1, &submit, fence), "vkQueueSubmit");
}

void VulkanContext::wait(VkFence fence) {
  check(vkWaitForFences(device_, 1, &fence, VK_TRUE, UINT64_MAX), "vkWaitForFences");
}

VkQueryPool VulkanContext::create_timestamp_pool(std::uint32_t count) {
  if (!has_timestamps()) return VK_NULL_HANDLE;
  VkQueryPoolCreateInfo create{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
  create.queryType = VK_QUERY_TYPE_TIMESTAMP;
  create.queryCount = count;
  VkQueryPool pool = VK_NULL_HANDLE;
  check(vkCreateQueryPool(device_, &create, nullptr, &pool), "vkCreateQueryPool");
  query_pools_.push_back(pool);
  return pool;
}

double VulkanContext::timestamp_seconds(VkQueryPool pool, std::uint32_t first, std::uint32_t second) {
  if (!pool) return -1.0;
  std::uint64_t stamps[2] = {0, 0};
  const std::uint32_t queries[2] = {first, second};
  for (int k = 0; k < 2; ++k)
    check(vkGetQueryPoolResults(device_, pool, queries[k], 1, sizeof(std::uint64_t), &stamps[k],
                                sizeof(std::uint64_t), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
          "vkGetQueryPoolResults");
  return static_cast<double>(stamps[1] - stamps[0]) * timestamp_period_ns_ * 1e-9;
}

SubmissionClock::SubmissionClock(VulkanContext& context, std::uint32_t submissions, std::uint32_t per_submission)
    : context_(&context), per_(per_submission) {
  if (submissions > 0 && per_submission > 0) pool_ = context.create_timestamp_pool(submissions * per_submission);
}

void SubmissionClock::record_reset(VkCommandBuffer commands, std::uint32_t k) const {
  if (pool_) vkCmdResetQueryPool(commands, pool_, k * per_, per_);
}

void SubmissionClock::record_stamp(VkCommandBuffer commands, VkPipelineStageFlagBits stage, std::uint32_t k,
                                   std::uint32_t i) const {
  if (pool_) vkCmdWriteTimestamp(commands, stage, pool_, k * per_ + i);
}

double SubmissionClock::seconds(std::uint32_t k, std::uint32_t i, std::uint32_t j) const {
  return context_->timestamp_seconds(pool_, k * per_ + i, k * per_ + j);
}

void SharedBuffer::create(VulkanContext& context, VkDeviceSize bytes, bool staged, bool upload,
                          VkBufferUsageFlags shader_usage) {
  const VkBufferUsageFlags transfer = upload ? VK_BUFFER_USAGE_TRANSFER_SRC_BIT : VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  host = context.create_buffer(bytes, staged ? transfer : shader_usage, true, !upload);
  device = {};
  if (staged)
    device = context.create_buffer(
        bytes, shader_usage | (upload ? VK_BUFFER_USAGE_TRANSFER_DST_BIT : VK_BUFFER_USAGE_TRANSFER_SRC_BIT), false,
        false);
}

bool wants_staging(const DeviceInfo& device) { return device.type == "discrete" || device.type == "virtual"; }

void record_memory_barrier(VkCommandBuffer cb, VkPipelineStageFlags src_stage, VkAccessFlags src_access,
                           VkPipelineStageFlags dst_stage, VkAccessFlags dst_access) {
  VkMemoryBarrier b{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  b.srcAccessMask = src_access;
  b.dstAccessMask = dst_access;
  vkCmdPipelineBarrier(cb, src_stage, dst_stage, 0, 1, &b, 0, nullptr, 0, nullptr);
}

void record_copy(VkCommandBuffer cb, const Buffer& from, const Buffer& to, VkDeviceSize bytes) {
  const VkBufferCopy region{0, 0, bytes};
  vkCmdCopyBuffer(cb, from.handle, to.handle, 1, &region);
}

void record_upload(VkCommandBuffer cb, SharedBuffer& b, VkDeviceSize bytes) {
  // Host writes before vkQueueSubmit are visible to the device (Vulkan's host write ordering guarantee).
  if (!b.device.handle) return;
  record_copy(cb, b.host, b.device, bytes);
  record_memory_barrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                        VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT);
}

void record_to_host(VkCommandBuffer cb, SharedBuffer& b, VkDeviceSize bytes) {
  if (b.device.handle) {
    record_memory_barrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                          VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_READ_BIT);
    record_copy(cb, b.device, b.host, bytes);
    record_memory_barrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_HOST_BIT,
                          VK_ACCESS_HOST_READ_BIT);
  } else {
    record_memory_barrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                          VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
  }
}

void begin_commands(VkCommandBuffer cb) {
  VulkanContext::check(vkResetCommandBuffer(cb, 0), "vkResetCommandBuffer");
  VkCommandBufferBeginInfo info{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  info.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  VulkanContext::check(vkBeginCommandBuffer(cb, &info), "vkBeginCommandBuffer");
}

Buffer& Buffer::operator=(Buffer&& other) noexcept {
  if (this != &other) {
    reset();
    handle = std::exchange(other.handle, VK_NULL_HANDLE);
    view = std::exchange(other.view, VK_NULL_HANDLE);
    quad_view = std::exchange(other.quad_view, VK_NULL_HANDLE);
    size = std::exchange(other.size, 0);
    mapped = std::exchange(other.mapped, nullptr);
    coherent = other.coherent;
    device_ = std::exchange(other.device_, VK_NULL_HANDLE);
    memory_ = std::exchange(other.memory_, VK_NULL_HANDLE);
  }
  return *this;
}

void Buffer::reset() {
  if (!device_) return;
  if (view) vkDestroyBufferView(device_, view, nullptr);
  if (quad_view) vkDestroyBufferView(device_, quad_view, nullptr);
  if (handle) vkDestroyBuffer(device_, handle, nullptr);
  if (memory_) vkFreeMemory(device_, memory_, nullptr);
  handle = VK_NULL_HANDLE;
  view = VK_NULL_HANDLE;
  quad_view = VK_NULL_HANDLE;
  memory_ = VK_NULL_HANDLE;
  mapped = nullptr;
  device_ = VK_NULL_HANDLE;
}

bool skip_vulkan_drivers_without_devices() {
  for (const char* chosen : {"VK_ICD_FILENAMES", "VK_DRIVER_FILES", "VK_ADD_DRIVER_FILES", "VK_LOADER_DRIVERS_SELECT",
                             "VK_LOADER_DRIVERS_DISABLE"})
    if (std::getenv(chosen)) return false;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/dev/dri", ec))
    if (entry.path().filename().string().starts_with("renderD")) return false;
  // Mesa's manifests of the drivers that need a render node (the loader matches these globs against
  // the manifests' file names; loaders before 1.3.234 ignore the variable). lavapipe (lvp_icd) and
  // drivers outside Mesa (NVIDIA's nvidia_icd, ...) stay.
  return ::setenv("VK_LOADER_DRIVERS_DISABLE",
                  "intel_icd.*,intel_hasvk_icd.*,radeon_icd.*,nouveau_icd.*,freedreno_icd.*,broadcom_icd.*,"
                  "panfrost_icd.*,asahi_icd.*,virtio_icd.*,lima_icd.*,powervr_mesa_icd.*",
                  0) == 0;
}

}  // namespace kiln
