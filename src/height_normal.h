// height_normal: the device stage that turns a height field into a tangent-space normal map on the
// unit quad, band by band, handing each finished band to a sink on a writer thread so the device
// computes band k + 1 while band k is encoded.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>

#include "kiln/kiln.h"
#include "vk_context.h"

namespace kiln {

struct HeightNormalJob {
  const HeightField* height = nullptr;
  int output_width = 0;
  int output_height = 0;
  float height_scale = 0.05f;  // negative when --invert-height: d(1 - h) = -dh
  Filter filter = Filter::central;
  Wrap wrap = Wrap::repeat;
  NormalY normal_y = NormalY::up;
  Encoding encoding = Encoding::unorm;
  PixelFormat format = PixelFormat::half;
  int max_tile_width = 0;
  std::int64_t max_band_texels = 0;
};

// The pipeline variant a job needs (specialization constants and output type).
struct HeightNormalVariant {
  Filter filter = Filter::central;
  Encoding encoding = Encoding::unorm;
  NormalY normal_y = NormalY::up;
  PixelFormat format = PixelFormat::half;
  bool resample = false;
  bool operator==(const HeightNormalVariant&) const = default;
};
HeightNormalVariant variant_of(const HeightNormalJob& job);

// The compute pipeline of one variant. Creating it can run while the height map is still being read;
// warm_up() then makes a driver that compiles at first use (lavapipe's LLVM) compile it right away.
class HeightNormalPipeline {
 public:
  HeightNormalPipeline(VulkanContext& context, const HeightNormalVariant& variant);
  ~HeightNormalPipeline();
  HeightNormalPipeline(const HeightNormalPipeline&) = delete;
  HeightNormalPipeline& operator=(const HeightNormalPipeline&) = delete;

  void warm_up();
  const HeightNormalVariant& variant() const { return variant_; }
  const ComputePipeline& pipeline() const { return pipeline_; }

 private:
  VulkanContext& context_;
  HeightNormalVariant variant_;
  ComputePipeline pipeline_;
};

// A finished band: rows [y0, y0 + rows) of RGBA texels, 2-byte halves or 4-byte floats per channel
// (channel A holds the per-texel file loss in degrees). Called on the writer thread, in row order.
using BandSink = std::function<void(int y0, int rows, const void* texels, std::size_t texel_stride,
                                    std::size_t row_stride)>;

struct HeightNormalStats {
  AngleStats file_loss;
  double device_seconds = -1.0;  // sum of dispatch times from device timestamps
  double host_seconds = 0.0;     // wall time of the whole stage, writing included
  double writer_seconds = 0.0;   // time the writer thread spent in the sink
  int tiles = 0;
  int bands = 0;
};

// Throws Failure: ErrorCode::cancelled when `progress` returns false, device and output errors.
// `prepared` is used when it is the variant the job needs; otherwise a pipeline is made here.
HeightNormalStats bake_height_normals(VulkanContext& context, const HeightNormalJob& job, const BandSink& sink,
                                      const ProgressFn& progress, const HeightNormalPipeline* prepared = nullptr);

// The file-loss figures of a set of per-texel angles, from a histogram of their half-float bits
// (exact for half outputs; p99 to half precision for float outputs).
class AngleHistogram {
 public:
  void add_half_bits(std::uint16_t bits);
  void add(float degrees);
  void merge(const AngleHistogram& other);
  AngleStats stats() const;

 private:
  std::vector<std::uint64_t> bins_ = std::vector<std::uint64_t>(1 << 15, 0);
  double sum_ = 0.0;
  float max_ = 0.0f;
  std::uint64_t count_ = 0;
};

}  // namespace kiln
