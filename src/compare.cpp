// compare: `kiln compare`, two images texel by texel (src/compare.h). Both files are read with kiln's
// image reader (src/image_read.h) in bands of rows; the per-texel errors are kept (one float a texel)
// for the exact p99 and the difference picture. Verdicts follow OpenImageIO's idiff.
#include "compare.h"

#include <png.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <memory>
#include <thread>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include "failure.h"
#include "image_read.h"
#include "output_file.h"

namespace kiln {
namespace fs = std::filesystem;

std::string_view to_string(CompareVerdict v) {
  switch (v) {
    case CompareVerdict::match: return "match";
    case CompareVerdict::warning: return "warning";
    case CompareVerdict::failure: return "failure";
    case CompareVerdict::different_size: return "different size";
    case CompareVerdict::unreadable: return "could not read";
  }
  return "?";
}

namespace {

constexpr double kDegrees = 57.29577951308232;  // 180 / pi

// True when the two files hold the same bytes (sizes first, then 1 MiB at a time).
bool same_bytes(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  const auto size_a = fs::file_size(a, ec);
  if (ec) return false;
  const auto size_b = fs::file_size(b, ec);
  if (ec || size_a != size_b) return false;
  std::ifstream fa(a, std::ios::binary), fb(b, std::ios::binary);
  if (!fa || !fb) return false;
  std::vector<char> ba(std::size_t(1) << 20), bb(ba.size());
  while (fa && fb) {
    fa.read(ba.data(), std::streamsize(ba.size()));
    fb.read(bb.data(), std::streamsize(bb.size()));
    if (fa.gcount() != fb.gcount()) return false;
    if (std::memcmp(ba.data(), bb.data(), std::size_t(fa.gcount())) != 0) return false;
  }
  return fa.eof() && fb.eof();
}

std::unique_ptr<ImageReader> open_input(const fs::path& path, std::string_view role) {
  const std::string name = path.string();
  std::error_code ec;
  if (!fs::exists(path, ec)) fail(ErrorCode::input, name, "does not exist; check the path");
  if (!fs::is_regular_file(path, ec)) fail(ErrorCode::input, name, "is not a regular file");
  std::unique_ptr<ImageReader> in = open_image(path, role);
  const ImageHeader& h = in->header();
  if (h.width <= 0 || h.height <= 0 || h.depth > 1)
    fail(ErrorCode::input, name, "has zero size or is a volume; give a 2D image of at least 1x1 texels");
  if (h.width > 32768 || h.height > 32768) fail(ErrorCode::input, name, "is larger than 32768 texels on a side");
  if (h.channels.empty()) fail(ErrorCode::input, name, "has no channels");
  return in;
}

std::string attribute_text(const ImageHeader& h, const char* name) {
  const ImageAttribute* p = h.find(name, ImageAttribute::Kind::string);
  return p ? p->text : std::string();
}

int channel_index(const ImageHeader& h, const std::string& name) {
  for (std::size_t c = 0; c < h.channels.size(); ++c)
    if (h.channels[c] == name) return int(c);
  return -1;
}

std::string join(const std::vector<std::string>& names, const char* separator = " ") {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "" : separator) + n;
  return s;
}

// The channels to compare in one file: indices into its channel list.
std::vector<int> pick_channels(const ImageHeader& h, const std::string& name, const CompareRequest& r) {
  std::vector<int> picked;
  if (!r.channels.empty()) {
    for (const std::string& c : r.channels) {
      const int k = channel_index(h, c);
      if (k < 0)
        fail(ErrorCode::input, name, "has no channel " + c + " (it has " + join(h.channels) + "); fix --channels");
      picked.push_back(k);
    }
    return picked;
  }
  if (r.mode == CompareMode::angle) {
    const int rgb[3] = {channel_index(h, "R"), channel_index(h, "G"), channel_index(h, "B")};
    if (rgb[0] >= 0 && rgb[1] >= 0 && rgb[2] >= 0) return {rgb[0], rgb[1], rgb[2]};
    if (h.channels.size() < 3)
      fail(ErrorCode::input, name,
           "has " + std::to_string(h.channels.size()) + " channel(s); --angle needs a normal map's three (R G B)");
    return {0, 1, 2};
  }
  for (std::size_t c = 0; c < h.channels.size(); ++c) picked.push_back(int(c));
  return picked;
}

// The coverage mask (docs/conventions.md: frames files' `mask`; an alpha channel A).
int mask_index(const ImageHeader& h) {
  const int a = channel_index(h, "A");
  return a >= 0 ? a : channel_index(h, "mask");
}

// A file's decode (CompareMode::angle): its own kiln:* attribute, else the option, else the default.
template <class E>
E pick_decode(const ImageHeader& h, const std::string& name, const char* attribute, std::optional<E> option,
              E fallback, std::initializer_list<std::pair<const char*, E>> words, std::string& from) {
  const std::string text = attribute_text(h, attribute);
  if (!text.empty()) {
    for (const auto& [word, value] : words)
      if (text == word) {
        from = "file";
        return value;
      }
    fail(ErrorCode::input, name, std::string("has an unknown ") + attribute + " \"" + text + "\"");
  }
  from = option ? "option" : "default";
  return option ? *option : fallback;
}

CompareFile describe_file(const ImageHeader& h, const std::string& name, const std::vector<int>& picked,
                          const CompareRequest& r) {
  CompareFile f;
  f.path = name;
  f.format = h.format;
  f.pixel_type = h.pixel_type;
  f.width = h.width;
  f.height = h.height;
  f.channels = h.channels;
  for (int k : picked) f.compared.push_back(h.channels[std::size_t(k)]);
  const int m = mask_index(h);
  if (m >= 0) f.mask_channel = h.channels[std::size_t(m)];
  if (r.mode == CompareMode::angle) {
    f.encoding = pick_decode(h, name, "kiln:encoding", r.encoding, Encoding::unorm,
                             {{"unorm", Encoding::unorm}, {"signed", Encoding::signed_values}}, f.encoding_from);
    f.normal_y = pick_decode(h, name, "kiln:normalY", r.normal_y, NormalY::up,
                             {{"up", NormalY::up}, {"down", NormalY::down}}, f.normal_y_from);
    f.space = attribute_text(h, "kiln:space");
    f.bitangent = attribute_text(h, "kiln:bitangent");
  }
  return f;
}

// One band of rows of one file: all its channels, interleaved.
struct Band {
  std::vector<float> values;
  int channels = 0;
  const float* texel(std::size_t t) const { return values.data() + t * std::size_t(channels); }
};

// Per-thread sums over a run of texels.
struct Partial {
  std::uint64_t compared = 0, skipped = 0, nonfinite = 0, over_warn = 0, over_fail = 0;
  double sum = 0.0;
  double max = -1.0;
  std::uint64_t worst = 0;  // texel index of the first maximum
  int worst_channel = -1;
  std::vector<double> channel_sum, channel_max;
};

struct Job {
  const CompareRequest* request = nullptr;
  CompareMode mode = CompareMode::channels;
  std::vector<int> channels_a, channels_b;
  int mask_a = -1, mask_b = -1;
  double sign_a[3] = {1, 1, 1}, sign_b[3] = {1, 1, 1};  // -1 for y of a normal-y down file
  bool signed_a = false, signed_b = false;
  std::vector<float>* errors = nullptr;                 // per texel of the image; NaN: skipped
  std::vector<std::uint8_t>* diff = nullptr;            // RGB8 per texel, or null
  int diff_per_channel = 0;                             // > 0: channel k's error goes to diff channel k
};

glm::dvec3 decode(const float* v, const int* channels, bool is_signed, const double* sign) {
  glm::dvec3 t;
  for (int k = 0; k < 3; ++k) {
    const double s = v[channels[k]];
    t[k] = (is_signed ? s : 2.0 * s - 1.0) * sign[k];
  }
  return t;
}

std::uint8_t diff_byte(double e, double fail_at) {
  if (!(e > 0.0)) return 0;
  if (!(fail_at > 0.0) || e >= fail_at || !std::isfinite(e)) return 255;
  return std::uint8_t(std::lround(255.0 * e / fail_at));
}

// Texels [t0, t1) of a band that starts at image texel `base`.
void compare_texels(const Job& job, const Band& a, const Band& b, std::size_t t0, std::size_t t1, std::uint64_t base,
                    Partial& p) {
  const CompareRequest& r = *job.request;
  const std::size_t nch = job.channels_a.size();
  for (std::size_t t = t0; t < t1; ++t) {
    const float* va = a.texel(t);
    const float* vb = b.texel(t);
    const std::uint64_t at = base + t;
    const bool masked_a = job.mask_a >= 0 ? va[job.mask_a] == 0.0f : false;
    const bool masked_b = job.mask_b >= 0 ? vb[job.mask_b] == 0.0f : false;
    if (masked_a && masked_b) {
      ++p.skipped;
      (*job.errors)[at] = std::numeric_limits<float>::quiet_NaN();
      continue;
    }
    double e = 0.0;
    int worst_channel = -1;
    bool nonfinite = false;
    std::uint8_t* out = job.diff ? job.diff->data() + 3 * at : nullptr;
    if (job.mode == CompareMode::channels) {
      for (std::size_t k = 0; k < nch; ++k) {
        const float x = va[job.channels_a[k]], y = vb[job.channels_b[k]];
        double d;
        if (std::isfinite(x) && std::isfinite(y)) {
          d = std::fabs(double(x) - double(y));
          p.channel_sum[k] += d;
        } else {
          const bool same = std::memcmp(&x, &y, sizeof x) == 0;
          d = same ? 0.0 : std::numeric_limits<double>::infinity();
          nonfinite = nonfinite || !same;
        }
        p.channel_max[k] = std::max(p.channel_max[k], d);
        if (d > e || worst_channel < 0) {
          e = std::max(e, d);
          worst_channel = int(k);
        }
        if (out && job.diff_per_channel > 0) out[k] = diff_byte(d, r.fail);
      }
    } else {
      bool same = true;
      for (int k = 0; k < 3; ++k) same = same && va[job.channels_a[std::size_t(k)]] == vb[job.channels_b[std::size_t(k)]];
      if (!same || job.signed_a != job.signed_b || job.sign_a[1] != job.sign_b[1]) {
        const glm::dvec3 n = decode(va, job.channels_a.data(), job.signed_a, job.sign_a);
        const glm::dvec3 m = decode(vb, job.channels_b.data(), job.signed_b, job.sign_b);
        const double cross = glm::length(glm::cross(n, m)), dot = glm::dot(n, m);
        // atan2 of |n x m| and n . m: exact for small angles, and 0 for parallel vectors of any length.
        if (!std::isfinite(cross) || !std::isfinite(dot) || glm::dot(n, n) == 0.0 || glm::dot(m, m) == 0.0) {
          e = 180.0;
          nonfinite = true;
        } else {
          e = std::atan2(cross, dot) * kDegrees;
        }
      }
    }
    if (out && job.diff_per_channel == 0) out[0] = out[1] = out[2] = diff_byte(e, r.fail);
    (*job.errors)[at] = float(e);
    ++p.compared;
    if (nonfinite) {
      ++p.nonfinite;
    } else {
      p.sum += e;
    }
    if (e > r.warn) ++p.over_warn;
    if (e > r.fail) ++p.over_fail;
    if (e > p.max) {
      p.max = e;
      p.worst = at;
      p.worst_channel = worst_channel;
    }
  }
}

// An 8-bit RGB PNG (libpng's simplified API, into memory) written atomically.
void write_diff_png(const fs::path& path, int width, int height, const std::vector<std::uint8_t>& rgb) {
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  image.width = png_uint_32(width);
  image.height = png_uint_32(height);
  image.format = PNG_FORMAT_RGB;
  png_alloc_size_t size = 0;
  if (!png_image_write_to_memory(&image, nullptr, &size, 0, rgb.data(), 0, nullptr))
    fail(ErrorCode::output, path.string(), std::string("cannot encode the difference picture (libpng: ") +
                                               image.message + ")");
  std::vector<std::uint8_t> bytes(size);
  if (!png_image_write_to_memory(&image, bytes.data(), &size, 0, rgb.data(), 0, nullptr))
    fail(ErrorCode::output, path.string(), std::string("cannot encode the difference picture (libpng: ") +
                                               image.message + ")");
  OutputFile file(path);
  file.write_at(0, bytes.data(), std::size_t(size));
  file.commit();
}

void check_request(const CompareRequest& r) {
  auto finite_nonnegative = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!finite_nonnegative(r.fail)) fail(ErrorCode::usage, "", "--fail must be a finite number >= 0");
  if (!finite_nonnegative(r.warn)) fail(ErrorCode::usage, "", "--warn must be a finite number >= 0");
  if (r.warn > r.fail)
    fail(ErrorCode::usage, "",
         "--warn " + std::to_string(r.warn) + " is above --fail " + std::to_string(r.fail) +
             ": a texel over --fail already fails; lower --warn or raise --fail");
  if (!(r.fail_percent >= 0.0 && r.fail_percent <= 100.0)) fail(ErrorCode::usage, "", "--fail-percent must be within [0, 100]");
  if (!(r.warn_percent >= 0.0 && r.warn_percent <= 100.0)) fail(ErrorCode::usage, "", "--warn-percent must be within [0, 100]");
  if (!(r.hard_fail >= 0.0)) fail(ErrorCode::usage, "", "--hard-fail must be a number >= 0");
  if (r.mode == CompareMode::angle && !r.channels.empty() && r.channels.size() != 3)
    fail(ErrorCode::usage, "", "--angle compares three channels (x y z); --channels names " +
                                   std::to_string(r.channels.size()));
  if (!r.diff_path.empty()) {
    if (r.diff_path.extension() != ".png")
      fail(ErrorCode::usage, r.diff_path.string(), "the difference picture is a PNG; name it .png");
    std::error_code ec;
    for (const fs::path& in : {r.a, r.b})
      if (fs::equivalent(in, r.diff_path, ec))
        fail(ErrorCode::usage, r.diff_path.string(), "is also an input; give the difference picture another name");
    check_output_location(r.diff_path);
  }
}

CompareResult run_compare(const CompareRequest& r) {
  const auto start = std::chrono::steady_clock::now();
  check_request(r);
  CompareResult result;
  result.mode = r.mode;
  result.thresholds = r;

  // Both headers first; a file that cannot be read, then a size mismatch, is the verdict.
  std::unique_ptr<ImageReader> in_a, in_b;
  std::vector<int> pick_a, pick_b;
  try {
    in_a = open_input(r.a, "image");
    pick_a = pick_channels(in_a->header(), r.a.string(), r);
    in_b = open_input(r.b, "image");
    pick_b = pick_channels(in_b->header(), r.b.string(), r);
    result.a = describe_file(in_a->header(), r.a.string(), pick_a, r);
    result.b = describe_file(in_b->header(), r.b.string(), pick_b, r);
  } catch (const Failure& f) {
    if (f.error().code != ErrorCode::input) throw;
    result.verdict = CompareVerdict::unreadable;
    result.problem = f.error().describe();
    return result;
  }
  const ImageHeader& ha = in_a->header();
  const ImageHeader& hb = in_b->header();
  if (ha.width != hb.width || ha.height != hb.height) {
    result.verdict = CompareVerdict::different_size;
    result.problem = r.a.string() + " is " + std::to_string(ha.width) + "x" + std::to_string(ha.height) + ", " +
                     r.b.string() + " is " + std::to_string(hb.width) + "x" + std::to_string(hb.height);
    return result;
  }
  if (pick_a.size() != pick_b.size()) {
    result.verdict = CompareVerdict::different_size;
    result.problem = r.a.string() + " has " + std::to_string(pick_a.size()) + " channels (" + join(result.a.compared) +
                     "), " + r.b.string() + " has " + std::to_string(pick_b.size()) + " (" + join(result.b.compared) +
                     "); pick the same ones with --channels";
    return result;
  }
  if (result.a.compared != result.b.compared)
    result.notes.push_back("the channels have different names (" + join(result.a.compared) + " and " +
                           join(result.b.compared) + "): compared in order");
  if (r.mode == CompareMode::angle) {
    if (!result.a.space.empty() && !result.b.space.empty() && result.a.space != result.b.space)
      result.notes.push_back("the maps are in different spaces (kiln:space " + result.a.space + " and " +
                             result.b.space + "): their angles are not comparable");
    if (!result.a.bitangent.empty() && !result.b.bitangent.empty() && result.a.bitangent != result.b.bitangent)
      result.notes.push_back("the maps are baked for different bitangents (kiln:bitangent " + result.a.bitangent +
                             " and " + result.b.bitangent + "): compared as stored, in tangent space");
  }
  const std::size_t nch = pick_a.size();
  for (std::size_t k = 0; k < nch; ++k) {
    const std::string& na = result.a.compared[k];
    const std::string& nb = result.b.compared[k];
    result.per_channel.push_back({na == nb ? na : na + "/" + nb, 0.0, 0.0});
  }
  if (r.mode != CompareMode::channels) result.per_channel.clear();

  const int width = ha.width, height = ha.height;
  const std::uint64_t texels = std::uint64_t(width) * std::uint64_t(height);
  result.texels = texels;
  std::vector<std::uint8_t> diff;
  Job job;
  job.request = &r;
  job.mode = r.mode;
  job.channels_a = pick_a;
  job.channels_b = pick_b;
  job.mask_a = mask_index(ha);
  job.mask_b = mask_index(hb);
  job.signed_a = result.a.encoding == Encoding::signed_values;
  job.signed_b = result.b.encoding == Encoding::signed_values;
  if (result.a.normal_y == NormalY::down) job.sign_a[1] = -1.0;
  if (result.b.normal_y == NormalY::down) job.sign_b[1] = -1.0;
  if (!r.diff_path.empty()) {
    diff.assign(std::size_t(texels) * 3, 0);
    job.diff = &diff;
    job.diff_per_channel = r.mode == CompareMode::channels && nch <= 3 ? int(nch) : 0;
  }

  // Byte-identical files (the common case of a golden test that passes): no texel is decoded.
  if (same_bytes(r.a, r.b)) {
    result.identical_bytes = true;
    result.compared = texels;
    result.max = 0.0;
    result.worst_x = result.worst_y = -1;
    if (!r.diff_path.empty()) {
      write_diff_png(r.diff_path, width, height, diff);
      result.diff_path = r.diff_path.string();
    }
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return result;
  }

  std::vector<float> errors(static_cast<std::size_t>(texels));
  job.errors = &errors;
  const int threads = std::max(1, r.threads > 0 ? r.threads : int(std::thread::hardware_concurrency()));
  std::vector<Partial> partials(static_cast<std::size_t>(threads));
  for (Partial& p : partials) {
    p.channel_sum.assign(nch, 0.0);
    p.channel_max.assign(nch, 0.0);
  }
  const int ca = int(ha.channels.size()), cb = int(hb.channels.size());
  const int band_rows = std::max(1, int((std::size_t(4) << 20) / (sizeof(float) * std::size_t(std::max(ca, cb)) *
                                                                 std::size_t(width))));
  Band band_a, band_b;
  band_a.channels = ca;
  band_b.channels = cb;
  band_a.values.resize(std::size_t(std::min(band_rows, height)) * std::size_t(width) * std::size_t(ca));
  band_b.values.resize(std::size_t(std::min(band_rows, height)) * std::size_t(width) * std::size_t(cb));
  for (int y = 0; y < height; y += band_rows) {
    const int rows = std::min(band_rows, height - y);
    try {
      in_a->read_rows(y, rows, 0, ca, band_a.values.data());
    } catch (const Failure& f) {
      if (f.error().code != ErrorCode::input) throw;
      result.verdict = CompareVerdict::unreadable;
      result.problem = f.error().describe();
      return result;
    }
    try {
      in_b->read_rows(y, rows, 0, cb, band_b.values.data());
    } catch (const Failure& f) {
      if (f.error().code != ErrorCode::input) throw;
      result.verdict = CompareVerdict::unreadable;
      result.problem = f.error().describe();
      return result;
    }
    const std::size_t n = std::size_t(rows) * std::size_t(width);
    const std::uint64_t base = std::uint64_t(y) * std::uint64_t(width);
    const std::size_t per = (n + std::size_t(threads) - 1) / std::size_t(threads);
    if (threads == 1 || n < 65536) {
      compare_texels(job, band_a, band_b, 0, n, base, partials[0]);
    } else {
      std::vector<std::jthread> workers;
      for (int k = 1; k < threads; ++k) {
        const std::size_t t0 = std::min(n, per * std::size_t(k)), t1 = std::min(n, t0 + per);
        workers.emplace_back([&, t0, t1, k] { compare_texels(job, band_a, band_b, t0, t1, base, partials[std::size_t(k)]); });
      }
      compare_texels(job, band_a, band_b, 0, std::min(n, per), base, partials[0]);
    }
  }

  // The partial sums, in thread order (the worst texel: the first maximum in row-major order).
  double sum = 0.0;
  double max = -1.0;
  std::uint64_t worst = 0;
  int worst_channel = -1;
  std::vector<double> channel_sum(nch, 0.0);
  for (const Partial& p : partials) {
    result.compared += p.compared;
    result.skipped += p.skipped;
    result.nonfinite += p.nonfinite;
    result.over_warn += p.over_warn;
    result.over_fail += p.over_fail;
    sum += p.sum;
    if (p.max > max || (p.max == max && p.max >= 0.0 && p.worst < worst)) {
      max = p.max;
      worst = p.worst;
      worst_channel = p.worst_channel;
    }
    for (std::size_t k = 0; k < nch && k < result.per_channel.size(); ++k) {
      channel_sum[k] += p.channel_sum[k];
      result.per_channel[k].max = std::max(result.per_channel[k].max, p.channel_max[k]);
    }
  }
  const std::uint64_t finite = result.compared - result.nonfinite;
  result.mean = finite ? sum / double(finite) : 0.0;
  for (std::size_t k = 0; k < result.per_channel.size(); ++k) result.per_channel[k].mean = finite ? channel_sum[k] / double(finite) : 0.0;
  if (result.compared > 0) {
    result.max = max;
    result.worst_x = int(worst % std::uint64_t(width));
    result.worst_y = int(worst / std::uint64_t(width));
    if (worst_channel >= 0 && std::size_t(worst_channel) < nch) result.worst_channel = result.a.compared[std::size_t(worst_channel)];
    // p99: the smallest error with at least 99 % of the compared texels at or below it.
    std::vector<float> compared;
    compared.reserve(std::size_t(result.compared));
    for (float e : errors)
      if (!std::isnan(e)) compared.push_back(e);
    const std::size_t rank = std::size_t(std::ceil(0.99 * double(compared.size()))) - 1;
    std::nth_element(compared.begin(), compared.begin() + std::ptrdiff_t(rank), compared.end());
    result.p99 = compared[rank];
    result.over_warn_percent = 100.0 * double(result.over_warn) / double(result.compared);
    result.over_fail_percent = 100.0 * double(result.over_fail) / double(result.compared);
  }
  if (double(result.over_fail) > r.fail_percent / 100.0 * double(result.compared) || result.max > r.hard_fail) {
    result.verdict = CompareVerdict::failure;
  } else if (double(result.over_warn) > r.warn_percent / 100.0 * double(result.compared)) {
    result.verdict = CompareVerdict::warning;
  } else {
    result.verdict = CompareVerdict::match;
  }
  if (!r.diff_path.empty()) {
    write_diff_png(r.diff_path, width, height, diff);
    result.diff_path = r.diff_path.string();
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

nlohmann::json number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json file_json(const CompareFile& f, CompareMode mode) {
  nlohmann::json j = {{"path", f.path},       {"format", f.format},     {"pixel_type", f.pixel_type},
                      {"width", f.width},     {"height", f.height},     {"channels", f.channels},
                      {"compared", f.compared}, {"mask_channel", f.mask_channel}};
  if (mode == CompareMode::angle) {
    j["encoding"] = {{"value", std::string(to_string(f.encoding))}, {"from", f.encoding_from}};
    j["normal_y"] = {{"value", std::string(to_string(f.normal_y))}, {"from", f.normal_y_from}};
    j["space"] = f.space;
    j["bitangent"] = f.bitangent;
  }
  return j;
}

}  // namespace

std::expected<CompareResult, Error> compare_images(const CompareRequest& request) {
  return guarded([&] { return run_compare(request); }, "compare smaller images");
}

std::string compare_json(const CompareResult& r) {
  const CompareRequest& t = r.thresholds;
  nlohmann::json j = {
      {"kiln_compare", 1},
      {"verdict", std::string(to_string(r.verdict))},
      {"exit_code", int(r.verdict)},
      {"problem", r.problem},
      {"mode", r.mode == CompareMode::angle ? "angle" : "channels"},
      {"unit", r.mode == CompareMode::angle ? "degrees" : "value"},
      {"thresholds",
       {{"fail", t.fail}, {"warn", t.warn}, {"fail_percent", t.fail_percent}, {"warn_percent", t.warn_percent},
        {"hard_fail", number(t.hard_fail)}}},
      {"a", file_json(r.a, r.mode)},
      {"b", file_json(r.b, r.mode)},
      {"identical_bytes", r.identical_bytes},
      {"texels", r.texels},
      {"compared", r.compared},
      {"skipped_masked", r.skipped},
      {"nonfinite", r.nonfinite},
      {"error", {{"mean", number(r.mean)}, {"p99", number(r.p99)}, {"max", number(r.max)}}},
      {"worst", {{"x", r.worst_x}, {"y", r.worst_y}, {"channel", r.worst_channel}}},
      {"over_warn", {{"texels", r.over_warn}, {"percent", r.over_warn_percent}}},
      {"over_fail", {{"texels", r.over_fail}, {"percent", r.over_fail_percent}}},
      {"notes", r.notes},
      {"diff", r.diff_path},
      {"seconds", r.seconds},
  };
  nlohmann::json channels = nlohmann::json::array();
  for (const CompareChannel& c : r.per_channel) channels.push_back({{"name", c.name}, {"mean", number(c.mean)}, {"max", number(c.max)}});
  j["per_channel"] = channels;
  return j.dump(2) + "\n";
}

}  // namespace kiln
