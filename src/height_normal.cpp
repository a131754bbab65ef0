// height_normal: height field -> tangent-space normal map on the device (compute/height_normal.comp),
// tiled to the device's limits and pipelined with the writer: three slots, each with its own height
// and normal texel buffers, so that band k + 1 is gathered and computed while band k is encoded on the
// writer thread.
#include "height_normal.h"

#include <Imath/half.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>

#include "failure.h"
#include "half_bits.h"
#include "layouts.h"
#include "shaders.h"
#include "tiling.h"
#include "stopwatch.h"

namespace kiln {
namespace {


constexpr int kSlots = 3;
// Bands of 256 Ki texels measured fastest on lavapipe (less fresh memory to fault in, better overlap
// with the writer); at least 64 rows, so that OpenEXR has several 16-row ZIP blocks to compress in
// parallel per band.
constexpr std::int64_t kDefaultBandTexels = std::int64_t(1) << 18;
constexpr int kMinDefaultBandRows = 64;

// Filter denominators of docs/conventions.md: a linear ramp gives its exact slope.
float filter_denominator(Filter f) {
  switch (f) {
    case Filter::central: return 2.0f;
    case Filter::sobel: return 8.0f;
    case Filter::scharr: return 32.0f;
    case Filter::prewitt: return 6.0f;
    case Filter::central4:
    case Filter::central6: break;  // not in the unit-quad stage: bake() sends them to the mesh stage
  }
  return 2.0f;
}

std::uint32_t filter_id(Filter f) {
  switch (f) {
    case Filter::central: return KILN_FILTER_CENTRAL;
    case Filter::sobel: return KILN_FILTER_SOBEL;
    case Filter::scharr: return KILN_FILTER_SCHARR;
    case Filter::prewitt: return KILN_FILTER_PREWITT;
    case Filter::central4:
    case Filter::central6: break;  // not in the unit-quad stage: bake() sends them to the mesh stage
  }
  return KILN_FILTER_CENTRAL;
}

struct Slot {
  SharedBuffer heights;   // height regions of the band's tiles, written by the host
  SharedBuffer normals;   // the band's normals, read by the host
  VkDescriptorSet set = VK_NULL_HANDLE;
  VkCommandBuffer commands = VK_NULL_HANDLE;
  VkFence fence = VK_NULL_HANDLE;
  int band = -1;       // the band it holds, -1 when free
};

// Hands finished bands to the sink on its own thread, in order, and frees their slots.
class BandWriter {
 public:
  BandWriter(const BandSink& sink, PixelFormat format) : sink_(sink), half_(format == PixelFormat::half) {
    thread_ = std::thread([this] { run(); });
  }
  ~BandWriter() {
    // Unwinding after a failure: drop what is queued, the output is discarded anyway.
    {
      std::lock_guard lock(mutex_);
      queue_.clear();
    }
    stop();
  }

  void push(Slot* slot, int y0, int rows, std::size_t row_stride) {
    std::lock_guard lock(mutex_);
    queue_.push_back({slot, y0, rows, row_stride});
    wake_.notify_all();
  }

  // Waits until the writer has released `slot`; rethrows a writer failure.
  void wait_free(const Slot& slot) {
    std::unique_lock lock(mutex_);
    freed_.wait(lock, [&] { return slot.band < 0 || failure_; });
    if (failure_) std::rethrow_exception(failure_);
  }

  // Waits for every queued band; rethrows a writer failure.
  void finish() {
    stop();
    if (failure_) std::rethrow_exception(failure_);
  }

  const AngleHistogram& histogram() const { return histogram_; }
  double seconds() const { return seconds_; }

 private:
  struct Job {
    Slot* slot;
    int y0, rows;
    std::size_t row_stride;
  };

  void stop() {
    {
      std::lock_guard lock(mutex_);
      stopping_ = true;
      wake_.notify_all();
    }
    if (thread_.joinable()) thread_.join();
  }

  void run() {
    for (;;) {
      Job job;
      {
        std::unique_lock lock(mutex_);
        wake_.wait(lock, [&] { return !queue_.empty() || stopping_; });
        if (queue_.empty()) return;
        job = queue_.front();
        queue_.pop_front();
      }
      if (!failure_) {
        try {
          Clock::time_point start = Clock::now();
          const char* texels = static_cast<const char*>(job.slot->normals.host.mapped);
          sink_(job.y0, job.rows, texels, half_ ? 8 : 16, job.row_stride);
          accumulate(texels, job.rows, job.row_stride);
          seconds_ += seconds_since(start);
        } catch (...) {
          std::lock_guard lock(mutex_);
          failure_ = std::current_exception();
        }
      }
      std::lock_guard lock(mutex_);
      job.slot->band = -1;
      freed_.notify_all();
    }
  }

  // The alpha channel holds each texel's file loss in degrees.
  void accumulate(const char* texels, int rows, std::size_t row_stride) {
    const std::size_t texel_stride = half_ ? 8 : 16;
    const std::size_t width = row_stride / texel_stride;
    for (int r = 0; r < rows; ++r) {
      const char* row = texels + std::size_t(r) * row_stride;
      for (std::size_t i = 0; i < width; ++i) {
        if (half_) {
          std::uint16_t bits;
          std::memcpy(&bits, row + i * 8 + 6, 2);
          histogram_.add_half_bits(bits);
        } else {
          float loss;
          std::memcpy(&loss, row + i * 16 + 12, 4);
          histogram_.add(loss);
        }
      }
    }
  }

  const BandSink& sink_;
  const bool half_;
  std::thread thread_;
  std::mutex mutex_;
  std::condition_variable wake_, freed_;
  std::deque<Job> queue_;
  bool stopping_ = false;
  std::exception_ptr failure_;
  AngleHistogram histogram_;
  double seconds_ = 0.0;
};

}  // namespace

void AngleHistogram::add_half_bits(std::uint16_t bits) {
  bits &= 0x7fff;  // angles are >= 0; a -0 counts as 0
  if (bits > 0x7c00) bits = 0x7c00;  // NaN counts as the worst (never produced: guarded upstream)
  ++bins_[bits];
  Imath::half h;
  h.setBits(bits);
  const float v = float(h);
  sum_ += v;
  max_ = std::max(max_, v);
  ++count_;
}

void AngleHistogram::add(float degrees) {
  const std::uint16_t bits = half_bits(std::max(degrees, 0.0f)) & 0x7fff;
  ++bins_[std::min<std::uint16_t>(bits, 0x7c00)];
  sum_ += degrees;
  max_ = std::max(max_, degrees);
  ++count_;
}

void AngleHistogram::merge(const AngleHistogram& other) {
  for (std::size_t i = 0; i < bins_.size(); ++i) bins_[i] += other.bins_[i];
  sum_ += other.sum_;
  max_ = std::max(max_, other.max_);
  count_ += other.count_;
}

AngleStats AngleHistogram::stats() const {
  AngleStats s;
  s.count = count_;
  if (count_ == 0) return s;
  s.mean_deg = sum_ / double(count_);
  s.max_deg = max_;
  // p99: the smallest value with at least 99% of the texels at or below it.
  const std::uint64_t target = (count_ * 99 + 99) / 100;
  std::uint64_t seen = 0;
  for (std::size_t i = 0; i < bins_.size(); ++i) {
    seen += bins_[i];
    if (seen >= target) {
      Imath::half h;
      h.setBits(static_cast<std::uint16_t>(i));
      s.p99_deg = std::min<double>(float(h), s.max_deg);
      break;
    }
  }
  return s;
}

HeightNormalVariant variant_of(const HeightNormalJob& job) {
  HeightNormalVariant v;
  v.filter = job.filter;
  v.encoding = job.encoding;
  v.normal_y = job.normal_y;
  v.format = job.format;
  v.resample = job.output_width != job.height->width || job.output_height != job.height->height;
  return v;
}

HeightNormalPipeline::HeightNormalPipeline(VulkanContext& context, const HeightNormalVariant& variant)
    : context_(context), variant_(variant) {
  // Only the variant this bake needs is built (specialization constants).
  const SpecializationConstant constants[] = {
      {KILN_SPEC_FILTER, filter_id(variant.filter)},
      {KILN_SPEC_ENCODING, variant.encoding == Encoding::unorm ? std::uint32_t(KILN_ENCODING_UNORM)
                                                              : std::uint32_t(KILN_ENCODING_SIGNED)},
      {KILN_SPEC_Y_DOWN, variant.normal_y == NormalY::down ? 1u : 0u},
      {KILN_SPEC_RESAMPLE, variant.resample ? 1u : 0u},
  };
  const VkDescriptorType bindings[] = {VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                                       VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER};
  const bool half = variant.format == PixelFormat::half;
  pipeline_ = context.create_compute_pipeline(
      shader_code(half ? ShaderId::height_normal_half : ShaderId::height_normal_float), bindings,
      sizeof(gpu::HeightNormalPush), constants);
}

HeightNormalPipeline::~HeightNormalPipeline() { context_.destroy(pipeline_); }

void HeightNormalPipeline::warm_up() {
  // One workgroup over an empty tile: every invocation returns at once, but the driver compiles.
  Buffer heights = context_.create_buffer(64, VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT, true, false);
  Buffer normals = context_.create_buffer(64, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, true, false);
  context_.create_texel_view(heights, VK_FORMAT_R32_SFLOAT);
  context_.create_texel_view(heights, VK_FORMAT_R32G32B32A32_SFLOAT, 1);
  const DescriptorResource resources[] = {{heights.view, VK_NULL_HANDLE},
                                          {VK_NULL_HANDLE, normals.handle},
                                          {heights.quad_view, VK_NULL_HANDLE}};
  VkDescriptorSet set = context_.allocate_descriptor_set(pipeline_, resources);
  VkCommandBuffer cb = context_.allocate_command_buffer();
  VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  VulkanContext::check(vkBeginCommandBuffer(cb, &begin), "vkBeginCommandBuffer");
  vkCmdBindPipeline(cb, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline_.pipeline);
  vkCmdBindDescriptorSets(cb, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline_.layout, 0, 1, &set, 0, nullptr);
  gpu::HeightNormalPush push{};  // tile_width = 0: nothing to do
  vkCmdPushConstants(cb, pipeline_.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof push, &push);
  vkCmdDispatch(cb, 1, 1, 1);
  VulkanContext::check(vkEndCommandBuffer(cb), "vkEndCommandBuffer");
  VkFence fence = context_.create_fence(false);
  context_.submit(cb, fence);
  context_.wait(fence);
  context_.destroy_fence(fence);
  context_.free(set);
  context_.free(cb);
}

HeightNormalStats bake_height_normals(VulkanContext& context, const HeightNormalJob& job, const BandSink& sink,
                                      const ProgressFn& progress, const HeightNormalPipeline* prepared) {
  const Clock::time_point start = Clock::now();
  const HeightField& height = *job.height;
  const int out_w = job.output_width, out_h = job.output_height;
  const bool resample = out_w != height.width || out_h != height.height;
  const bool half = job.format == PixelFormat::half;
  const std::size_t texel_bytes = half ? 8 : 16;

  TileLimits limits;
  limits.max_buffer_texels = std::int64_t(context.device_info().max_texel_buffer_elements);
  limits.max_tile_width = job.max_tile_width;
  limits.max_band_texels = job.max_band_texels > 0
                               ? job.max_band_texels
                               : std::max(kDefaultBandTexels, std::int64_t(kMinDefaultBandRows) * out_w);
  limits.max_band_texels = std::min<std::int64_t>(
      {limits.max_band_texels, limits.max_buffer_texels,
       std::int64_t(context.device_info().max_storage_buffer_range / texel_bytes)});
  limits.row_multiple = KILN_STRIP_ROWS;
  limits.left_halo = resample ? 0 : KILN_SOURCE_LEFT_HALO;
  limits.pitch_multiple = 4;
  const TilePlan plan = plan_tiles(out_w, out_h, height.width, height.height, limits);

  std::optional<HeightNormalPipeline> own_pipeline;
  if (!prepared || !(prepared->variant() == variant_of(job))) own_pipeline.emplace(context, variant_of(job));
  const ComputePipeline& pipeline = own_pipeline ? own_pipeline->pipeline() : prepared->pipeline();

  std::size_t max_upload_texels = 0;
  std::size_t max_tiles_per_band = 0;
  for (const Band& band : plan.bands) {
    std::size_t texels = 0;
    for (const Tile& t : band.tiles) texels += std::size_t(t.source_width) * std::size_t(t.source_height);
    max_upload_texels = std::max(max_upload_texels, texels);
    max_tiles_per_band = std::max(max_tiles_per_band, band.tiles.size());
  }
  const std::size_t slots_used = std::min<std::size_t>(kSlots, plan.bands.size());
  std::array<Slot, kSlots> slots;
  struct SlotGuard {
    VulkanContext& c;
    std::array<Slot, kSlots>& s;
    ~SlotGuard() {
      vkDeviceWaitIdle(c.device());
      for (Slot& slot : s) c.destroy_fence(slot.fence);
    }
  } slot_guard{context, slots};
  // On a CPU or integrated device the shader reads and writes the host-visible buffers themselves; a
  // discrete GPU gets device-local copies and transfers.
  const bool staged = wants_staging(context.device_info());
  const VkDeviceSize upload_bytes = max_upload_texels * sizeof(float);
  const VkDeviceSize normal_bytes = std::size_t(plan.max_band_texels) * texel_bytes;
  for (std::size_t i = 0; i < slots_used; ++i) {
    Slot& s = slots[i];
    s.heights.create(context, upload_bytes, staged, true, VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT);
    s.normals.create(context, normal_bytes, staged, false, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    Buffer* heights = &s.heights.gpu();
    Buffer* normals = &s.normals.gpu();
    context.create_texel_view(*heights, VK_FORMAT_R32_SFLOAT);
    context.create_texel_view(*heights, VK_FORMAT_R32G32B32A32_SFLOAT, 1);
    const DescriptorResource resources[] = {{heights->view, VK_NULL_HANDLE},
                                            {VK_NULL_HANDLE, normals->handle},
                                            {heights->quad_view, VK_NULL_HANDLE}};
    s.set = context.allocate_descriptor_set(pipeline, resources);
    s.commands = context.allocate_command_buffer();
    s.fence = context.create_fence(false);
  }
  SubmissionClock clock(context, std::uint32_t(plan.bands.size()), std::uint32_t(2 * max_tiles_per_band));

  HeightNormalStats stats;
  stats.bands = int(plan.bands.size());
  const float scale_u = job.height_scale * float(height.width) / filter_denominator(job.filter);
  const float scale_v = job.height_scale * float(height.height) / filter_denominator(job.filter);

  auto record = [&](Slot& s, const Band& band, std::uint32_t b) {
    VkCommandBuffer cb = s.commands;
    begin_commands(cb);
    clock.record_reset(cb, b);
    std::size_t upload_texels = 0;
    for (const Tile& t : band.tiles) upload_texels += std::size_t(t.source_width) * std::size_t(t.source_height);
    record_upload(cb, s.heights, upload_texels * sizeof(float));
    vkCmdBindPipeline(cb, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.pipeline);
    vkCmdBindDescriptorSets(cb, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.layout, 0, 1, &s.set, 0, nullptr);
    // The tiles of a band read only heights and write disjoint columns of the band: no barriers between.
    std::size_t source_offset = 0;
    for (std::size_t ti = 0; ti < band.tiles.size(); ++ti) {
      const Tile& t = band.tiles[ti];
      gpu::HeightNormalPush push{};
      push.tile_origin_x = t.x0;
      push.tile_origin_y = t.y0;
      push.tile_width = t.width;
      push.tile_height = t.height;
      push.output_width = out_w;
      push.output_height = out_h;
      push.height_width = height.width;
      push.height_height = height.height;
      push.source_origin_x = t.source_x0;
      push.source_origin_y = t.source_y0;
      push.scale_u = scale_u;
      push.scale_v = scale_v;
      push.source_offset = std::int32_t(source_offset);
      push.source_pitch = t.source_width;
      push.output_offset = t.x0;
      push.output_pitch = out_w;
      source_offset += std::size_t(t.source_width) * std::size_t(t.source_height);
      vkCmdPushConstants(cb, pipeline.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof push, &push);
      clock.record_stamp(cb, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, b, std::uint32_t(2 * ti));
      const int columns = resample ? t.width : (t.width + KILN_COLUMNS_PER_INVOCATION - 1) / KILN_COLUMNS_PER_INVOCATION;
      vkCmdDispatch(cb, std::uint32_t((columns + KILN_WORKGROUP_X - 1) / KILN_WORKGROUP_X),
                    std::uint32_t((t.height + KILN_STRIP_ROWS - 1) / KILN_STRIP_ROWS), 1);
      clock.record_stamp(cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, b, std::uint32_t(2 * ti + 1));
    }
    record_to_host(cb, s.normals, std::size_t(band.height) * std::size_t(out_w) * texel_bytes);
    VulkanContext::check(vkEndCommandBuffer(cb), "vkEndCommandBuffer");
  };

  BandWriter writer(sink, job.format);
  double device_seconds = 0.0;
  const std::size_t row_stride = std::size_t(out_w) * texel_bytes;

  // Band b is done on the device: collect its timings and hand it to the writer.
  auto hand_over = [&](std::size_t b) {
    Slot& s = slots[b % slots_used];
    context.wait(s.fence);
    context.invalidate(s.normals.host);
    writer.push(&s, plan.bands[b].y0, plan.bands[b].height, row_stride);
  };

  for (std::size_t b = 0; b < plan.bands.size(); ++b) {
    Slot& s = slots[b % slots_used];
    writer.wait_free(s);
    const Band& band = plan.bands[b];
    float* upload = static_cast<float*>(s.heights.host.mapped);
    for (const Tile& t : band.tiles) {
      gather_height_region(height.texels.data(), height.width, height.height, job.wrap, t.source_x0, t.source_y0,
                           t.source_width, t.source_height, upload);
      upload += std::size_t(t.source_width) * std::size_t(t.source_height);
    }
    context.flush(s.heights.host);
    record(s, band, std::uint32_t(b));
    s.band = int(b);
    context.submit(s.commands, s.fence);
    clock.submitted(std::uint32_t(b));
    stats.tiles += int(band.tiles.size());
    if (b > 0) hand_over(b - 1);
    if (progress && !progress("height_normal", double(b + 1) / double(plan.bands.size() + 1))) {
      writer.finish();
      fail(ErrorCode::cancelled, "", "cancelled");
    }
  }
  hand_over(plan.bands.size() - 1);
  writer.finish();
  for (std::uint32_t b : clock.submissions())
    for (std::size_t ti = 0; ti < plan.bands[b].tiles.size(); ++ti)
      device_seconds += clock.seconds(b, std::uint32_t(2 * ti), std::uint32_t(2 * ti + 1));

  stats.file_loss = writer.histogram().stats();
  stats.device_seconds = context.has_timestamps() ? device_seconds : -1.0;
  stats.writer_seconds = writer.seconds();
  stats.host_seconds = seconds_since(start);
  return stats;
}

}  // namespace kiln
