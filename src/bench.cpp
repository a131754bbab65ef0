// bench: `kiln bench`, run time and error side by side (docs/benchmarks.md). Every case bakes an
// analytic height field whose exact derivatives are known, so each row's error is against the truth,
// measured on the file as written (read back and decoded the engine's way).
#include <Imath/half.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <unistd.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <thread>

#include <nlohmann/json.hpp>

#include "analytic.h"
#include "bench_compare.h"
#include "exr_writer.h"
#include "kiln_bench_text.h"
#include "normal_eval.h"
#include "failure.h"
#include "gltf_asset.h"
#include "height_map.h"
#include "height_normal.h"
#include "image_read.h"
#include "png_writer.h"
#include "tangents.h"
#include "uv_raster.h"
#include "kiln/kiln.h"
#include "vk_context.h"
#include "stopwatch.h"

extern char** environ;

namespace kiln {
namespace {

namespace fs = std::filesystem;

// A periodic sum of sines: h(u, v) = 0.5 + sum_k a_k sin(2 pi (f_k u + g_k v) + p_k). Integer
// frequencies make it tile, so `repeat` is exact at the borders.
struct SineTerm {
  double a, f, g, p;
};
struct AnalyticHeight {
  std::string name;
  std::vector<SineTerm> terms;
  double height_scale;

  double h(double u, double v) const {
    double s = 0.5;
    for (const SineTerm& t : terms) s += t.a * std::sin(2 * std::numbers::pi * (t.f * u + t.g * v) + t.p);
    return s;
  }
  // Exact (h_u, h_v) of height_scale * h, per unit of u and v.
  void derivatives(double u, double v, double& hu, double& hv) const {
    hu = hv = 0;
    for (const SineTerm& t : terms) {
      double c = 2 * std::numbers::pi * t.a * std::cos(2 * std::numbers::pi * (t.f * u + t.g * v) + t.p);
      hu += c * t.f;
      hv += c * t.g;
    }
    hu *= height_scale;
    hv *= height_scale;
  }
};

AnalyticHeight smooth_sines() {
  return {"smooth sines", {{0.20, 1, 2, 0.3}, {0.08, 3, -2, 1.1}, {0.03, 5, 7, 2.0}}, 0.05};
}
// Close to the Nyquist limit of a 512 map (a quarter of the sampling rate at 512²).
AnalyticHeight high_frequency_sines() {
  return {"high-frequency sines", {{0.10, 2, 1, 0.5}, {0.004, 64, 48, 0.2}, {0.002, 100, -90, 1.0}}, 0.05};
}

HeightField sample_height(const AnalyticHeight& a, int w, int h) {
  HeightField f;
  f.width = w;
  f.height = h;
  f.name = a.name;
  f.texels.resize(std::size_t(w) * h);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) f.texels[std::size_t(j) * w + i] = float(a.h((i + 0.5) / w, (j + 0.5) / h));
  return f;
}

// Mean, p99 (the smallest angle with at least 99 % at or below it) and max of a set of angles whose sum
// is `sum`; reorders `angles`.
AngleStats angle_stats(std::vector<float>& angles, double sum) {
  AngleStats s;
  s.count = angles.size();
  if (angles.empty()) return s;
  s.mean_deg = sum / double(angles.size());
  s.max_deg = *std::max_element(angles.begin(), angles.end());
  const std::size_t p = std::min(angles.size() - 1, std::size_t(std::ceil(0.99 * double(angles.size()))) - 1);
  std::nth_element(angles.begin(), angles.begin() + std::ptrdiff_t(p), angles.end());
  s.p99_deg = angles[p];
  return s;
}

// Reads an RGB EXR as float.
std::vector<float> read_rgb(const fs::path& path, int& w, int& h) {
  const std::unique_ptr<ImageReader> in = open_image(path, "benchmark output");
  w = in->header().width;
  h = in->header().height;
  if (in->header().channels.size() < 3) fail(ErrorCode::input, path.string(), "cannot be read back: fewer than 3 channels");
  std::vector<float> rgb(std::size_t(w) * h * 3);
  in->read_rows(0, h, 0, 3, rgb.data());
  return rgb;
}

// Angles between the decoded file (unorm, Y up) and the exact bump normal at every texel centre.
AngleStats error_against_truth(const fs::path& exr, const AnalyticHeight& a) {
  int w = 0, h = 0;
  std::vector<float> rgb = read_rgb(exr, w, h);
  std::vector<float> angles(std::size_t(w) * h);
  double sum = 0;
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      const std::size_t k = std::size_t(j) * w + i;
      double hu, hv;
      a.derivatives((i + 0.5) / w, (j + 0.5) / h, hu, hv);
      double t[3] = {-hu, hv, 1.0};
      double d[3] = {2.0 * rgb[3 * k] - 1, 2.0 * rgb[3 * k + 1] - 1, 2.0 * rgb[3 * k + 2] - 1};
      double cx = t[1] * d[2] - t[2] * d[1], cy = t[2] * d[0] - t[0] * d[2], cz = t[0] * d[1] - t[1] * d[0];
      double angle = std::atan2(std::sqrt(cx * cx + cy * cy + cz * cz), t[0] * d[0] + t[1] * d[1] + t[2] * d[2]);
      angles[k] = float(angle * 180.0 / std::numbers::pi);
      sum += angles[k];
    }
  return angle_stats(angles, sum);
}

struct ProcessResult {
  int status = -1;
  double seconds = 0;
  double cpu_seconds = 0;  // user + system of the child
  double peak_rss_mib = 0;
};

// The peak resident memory of a running process: VmHWM of its address space. (wait4's ru_maxrss would
// count the parent's memory too: posix_spawn's vfork-style child carries the parent's high-water mark
// into the exec'd process.)
double peak_resident_mib(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;  // kB
  return 0.0;
}

// Runs a command as a child process: its wall time, CPU time and peak resident memory (sampled every
// 5 ms). Its standard output goes to /dev/null, and its standard error too when `quiet`.
ProcessResult run_process(const std::vector<std::string>& args, bool quiet = false) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  if (quiet) posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  ProcessResult r;
  Clock::time_point start = Clock::now();
  pid_t pid = 0;
  const int spawned = posix_spawnp(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) return r;
  int status = 0;
  rusage usage{};
  for (;;) {
    r.peak_rss_mib = std::max(r.peak_rss_mib, peak_resident_mib(pid));
    pid_t done = wait4(pid, &status, WNOHANG, &usage);
    if (done == pid || done < 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  r.seconds = seconds_since(start);
  r.cpu_seconds = double(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
                  1e-6 * double(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// The best of `runs` whole processes: seconds, CPU seconds and memory of the fastest, the spread
// (slowest - fastest) / fastest that `kiln bench --compare` takes as this row's noise. `fresh`, when
// given, is removed before each run, so that every run writes a new file: replacing an existing one
// frees its blocks inside rename (40-60 ms for 48 MB on ext4 here), a cost of the previous run.
BenchRow timed_process(const std::vector<std::string>& args, int runs, const std::string& what,
                       const fs::path& fresh = {}) {
  BenchRow row;
  double slowest = 0;
  row.seconds = 1e30;
  for (int k = 0; k < runs; ++k) {
    if (!fresh.empty()) fs::remove(fresh);
    const ProcessResult r = run_process(args);
    if (r.status != 0) fail(ErrorCode::internal, what, "the benchmark process failed (exit " + std::to_string(r.status) + ")");
    slowest = std::max(slowest, r.seconds);
    if (r.seconds < row.seconds) {
      row.seconds = r.seconds;
      row.cpu_seconds = r.cpu_seconds;
      row.peak_rss_mib = r.peak_rss_mib;
    }
  }
  row.runs = runs;
  row.spread = runs > 1 ? (slowest - row.seconds) / row.seconds : 0.0;
  return row;
}

// The seconds a bake's JSON report gives a stage (-1 when absent).
double stage_seconds(const fs::path& report, const std::string& stage) {
  std::ifstream in(report);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (!j.is_object() || !j.contains("stages")) return -1;
  for (const auto& st : j["stages"])
    if (st.value("name", std::string()) == stage) return st.value("seconds", -1.0);
  return -1;
}

std::string fixed(double v, int digits) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", digits, v);
  return text;
}

// The full path of an executable on PATH, or "".
std::string find_on_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "";
  std::size_t start = 0;
  while (start <= dirs.size()) {
    const std::size_t end = std::min(dirs.find(':', start), dirs.size());
    const fs::path candidate = fs::path(dirs.substr(start, end - start)) / name;
    if (end > start && access(candidate.c_str(), X_OK) == 0) return candidate.string();
    start = end + 1;
  }
  return "";
}

void write_png16(const fs::path& path, const HeightField& f) {
  std::vector<std::uint16_t> texels(f.texels.size());
  for (std::size_t k = 0; k < texels.size(); ++k)
    texels[k] = std::uint16_t(std::lround(std::clamp(f.texels[k], 0.0f, 1.0f) * 65535.0f));
  PngLayout layout;
  layout.width = f.width;
  layout.height = f.height;
  layout.channels = 1;
  PngWriter writer(path, layout);
  writer.write_rows(0, f.height, texels.data(), sizeof(std::uint16_t), sizeof(std::uint16_t) * std::size_t(f.width));
  writer.finish();
}

// A one-primitive .glb of float positions, normals and UVs (3, 3, 2 per vertex) and 32-bit indices.
void write_glb(const fs::path& glb, const std::vector<float>& positions, const std::vector<float>& normals,
               const std::vector<float>& uvs, const std::vector<std::uint32_t>& indices) {
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.buffers.emplace_back();
  const int array = TINYGLTF_TARGET_ARRAY_BUFFER;
  auto floats = [&](const std::vector<float>& v, int type, std::size_t count) {
    return append_accessor(m, append_view(m, v.data(), v.size() * 4, array), TINYGLTF_COMPONENT_TYPE_FLOAT, false,
                           type, count);
  };
  tinygltf::Primitive prim;
  const std::size_t vertices = positions.size() / 3;
  prim.attributes["POSITION"] = floats(positions, TINYGLTF_TYPE_VEC3, vertices);
  std::vector<double> lo(3, 1e300), hi(3, -1e300);
  for (std::size_t k = 0; k < positions.size(); ++k) {
    lo[k % 3] = std::min(lo[k % 3], double(positions[k]));
    hi[k % 3] = std::max(hi[k % 3], double(positions[k]));
  }
  m.accessors.back().minValues = lo;
  m.accessors.back().maxValues = hi;
  prim.attributes["NORMAL"] = floats(normals, TINYGLTF_TYPE_VEC3, vertices);
  prim.attributes["TEXCOORD_0"] = floats(uvs, TINYGLTF_TYPE_VEC2, vertices);
  prim.indices = append_accessor(
      m, append_view(m, indices.data(), indices.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
      TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, false, TINYGLTF_TYPE_SCALAR, indices.size());
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  tinygltf::Mesh mesh;
  mesh.primitives.push_back(prim);
  m.meshes.push_back(mesh);
  tinygltf::Node node;
  node.mesh = 0;
  m.nodes.push_back(node);
  tinygltf::Scene scene;
  scene.nodes = {0};
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToFile(&m, glb.string(), true, true, false, true))
    fail(ErrorCode::output, glb.string(), "cannot write the benchmark mesh");
}

// A unit UV sphere of about `triangles` triangles (segments = 2 rings), u = longitude, v = colatitude,
// seam duplicated, one pole vertex per segment: the mesh of the normal-map benchmarks (and of
// bench/vs_blender.sh's comparison).
void write_uv_sphere(const fs::path& glb, std::uint64_t triangles) {
  const int rings = std::max(3, int(std::sqrt(double(triangles) / 4.0)));
  const int segments = 2 * rings;
  std::vector<float> positions, normals, uvs;
  std::vector<std::uint32_t> indices;
  auto vertex = [&](double u, double v) {
    const double phi = 2 * std::numbers::pi * u, theta = std::numbers::pi * v;
    const double n[3] = {std::sin(theta) * std::cos(phi), std::cos(theta), -std::sin(theta) * std::sin(phi)};
    for (double c : n) positions.push_back(float(c)), normals.push_back(float(c));
    uvs.insert(uvs.end(), {float(u), float(v)});
    return std::uint32_t(positions.size() / 3 - 1);
  };
  std::vector<std::uint32_t> grid;
  for (int i = 1; i < rings; ++i)
    for (int j = 0; j <= segments; ++j) grid.push_back(vertex(double(j) / segments, double(i) / rings));
  auto at = [&](int i, int j) { return grid[std::size_t(i - 1) * std::size_t(segments + 1) + std::size_t(j)]; };
  for (int j = 0; j < segments; ++j) {
    const std::uint32_t north = vertex((j + 0.5) / segments, 0.0), south = vertex((j + 0.5) / segments, 1.0);
    indices.insert(indices.end(), {north, at(1, j), at(1, j + 1), at(rings - 1, j), south, at(rings - 1, j + 1)});
  }
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < segments; ++j)
      indices.insert(indices.end(), {at(i, j), at(i + 1, j), at(i, j + 1), at(i, j + 1), at(i + 1, j), at(i + 1, j + 1)});
  write_glb(glb, positions, normals, uvs, indices);
}

// A torus (major radius 1, minor 0.4, around +y) of about `triangles` triangles whose second half is a
// mirrored UV island: phi in [0, pi] maps to u in [0, 0.5], phi in [pi, 2 pi] to u falling from 1 to 0.5,
// so MikkTSpace gives that half w = -1. v = tube angle / 2 pi.
void write_mirrored_torus(const fs::path& glb, std::uint64_t triangles) {
  const int tube = std::max(4, int(std::sqrt(double(triangles) / 5.0)));
  const int half = std::max(2, int(double(triangles) / (4.0 * tube)));
  std::vector<float> positions, normals, uvs;
  std::vector<std::uint32_t> indices;
  for (int side = 0; side < 2; ++side) {
    const std::uint32_t base = std::uint32_t(positions.size() / 3);
    for (int j = 0; j <= half; ++j)
      for (int k = 0; k <= tube; ++k) {
        const double s = double(j) / half, phi = std::numbers::pi * (side + s), theta = 2 * std::numbers::pi * k / tube;
        const double c[3] = {std::cos(phi), 0.0, -std::sin(phi)};
        const double n[3] = {std::cos(theta) * c[0], std::sin(theta), std::cos(theta) * c[2]};
        for (int a = 0; a < 3; ++a) positions.push_back(float(c[a] + 0.4 * n[a])), normals.push_back(float(n[a]));
        uvs.insert(uvs.end(), {float(side == 0 ? 0.5 * s : 1.0 - 0.5 * s), float(double(k) / tube)});
      }
    for (int j = 0; j < half; ++j)
      for (int k = 0; k < tube; ++k) {
        const std::uint32_t a = base + std::uint32_t(j * (tube + 1) + k), b = a + 1,
                            c = a + std::uint32_t(tube + 1), d = c + 1;
        indices.insert(indices.end(), {a, b, c, b, d, c});
      }
  }
  write_glb(glb, positions, normals, uvs, indices);
}

std::string size_name(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

class Bench {
 public:
  Bench(const BenchOptions& o, const std::function<void(const BenchRow&)>& on_row) : options_(o), on_row_(on_row) {
    fs::create_directories(o.work_dir);
  }

  void add(BenchRow row) {
    if (on_row_) on_row_(row);
    result_.rows.push_back(std::move(row));
  }

  BakeRequest request_for(const HeightField& field, const fs::path& out, Filter filter, PixelFormat format,
                          float scale) {
    BakeRequest r;
    r.height_field = field;
    r.normal_ts_path = out;
    r.filter = filter;
    r.format = format;
    r.height_scale = scale;
    r.device = options_.device;
    r.validate = options_.validate;
    return r;
  }

  // Each filter against the analytic derivatives, half and float files.
  void filter_errors(const AnalyticHeight& a, const std::vector<int>& sizes) {
    for (int size : sizes) {
      const HeightField field = sample_height(a, size, size);
      for (Filter filter : {Filter::central, Filter::sobel, Filter::scharr, Filter::prewitt})
        for (PixelFormat format : {PixelFormat::half, PixelFormat::float32}) {
          const fs::path out = options_.work_dir / ("filter_" + std::string(to_string(filter)) + ".exr");
          Clock::time_point start = Clock::now();
          auto baked = bake(request_for(field, out, filter, format, float(a.height_scale)));
          const double seconds = seconds_since(start);
          if (!baked) throw Failure(baked.error());
          BenchRow row;
          row.name = "filter error: " + a.name;
          row.config = size_name(size, size) + " " + std::string(to_string(filter)) + " " +
                       std::string(to_string(format));
          row.seconds = seconds;
          row.mtexel_per_s = double(size) * size / seconds * 1e-6;
          row.error = error_against_truth(out, a);
          row.note = "file loss p99 " + std::to_string(baked->outputs[0].file_loss.p99_deg) + " deg";
          add(row);
        }
    }
  }

  // The compute stage alone: gather, upload, dispatch, readback; the sink discards. Best of 3, the
  // pipeline compiled by a warm-up run first (Mesa's shader cache may be warm or cold: the first row
  // says which it paid).
  void compute_throughput(int size) {
    const AnalyticHeight a = smooth_sines();
    const HeightField field = sample_height(a, size, size);
    auto context = VulkanContext::create({options_.device, options_.validate});
    describe_machine(*context);
    for (Filter filter : {Filter::central, Filter::sobel}) {
      HeightNormalJob job;
      job.height = &field;
      job.output_width = size;
      job.output_height = size;
      job.height_scale = float(a.height_scale);
      job.filter = filter;
      BandSink discard = [](int, int, const void*, std::size_t, std::size_t) {};
      double best = 1e30, best_device = -1, first = 0;
      for (int run = 0; run < 4; ++run) {
        Clock::time_point start = Clock::now();
        HeightNormalStats stats = bake_height_normals(*context, job, discard, {});
        const double seconds = seconds_since(start);
        if (run == 0) first = seconds;
        else if (seconds < best) {
          best = seconds;
          best_device = stats.device_seconds;
        }
      }
      BenchRow row;
      row.name = "compute stage";
      row.config = size_name(size, size) + " " + std::string(to_string(filter)) + " half";
      row.seconds = best;
      row.mtexel_per_s = double(size) * size / best * 1e-6;
      row.note = "host wall, best of 3 (gather + upload + dispatch + readback); device timestamps " +
                 (best_device >= 0 ? std::to_string(best_device) + " s" : std::string("n/a")) +
                 "; first run with pipeline compile " + std::to_string(first) + " s";
      add(row);
    }
  }

  // 16-bit PNG -> half ZIP EXR, whole kiln process, against two I/O floors: oiiotool reading the same
  // PNG and writing an EXR of the same size, type and compression (a whole process, as kiln is), and
  // this process reading the PNG with kiln's reader and writing kiln's own pixels with kiln's writer
  // (no process start, no device: the strictest floor). Best of 3 each.
  void png_to_exr(int size, bool floors) {
    const AnalyticHeight a = smooth_sines();
    const fs::path png = options_.work_dir / ("height_" + std::to_string(size) + ".png");
    const fs::path out = options_.work_dir / ("normal_" + std::to_string(size) + ".exr");
    write_png16(png, sample_height(a, size, size));
    std::vector<std::string> args = {options_.kiln_exe.string(), "bake", "--force", "--height", png.string(), "--normal-ts",
                                     out.string(), "--height-scale", std::to_string(a.height_scale), "--quiet"};
    if (!options_.device.empty()) args.insert(args.end(), {"--device", options_.device});
    const int runs = floors ? 3 : 1;
    auto best_of = [&](const std::vector<std::string>& command) {
      ProcessResult best{-1, 1e30, 0};
      for (int run = 0; run < runs; ++run) {
        ProcessResult r = run_process(command);
        if (r.status == 0 && r.seconds < best.seconds) best = r;
      }
      return best;
    };
    const ProcessResult kiln = best_of(args);
    if (kiln.status != 0) fail(ErrorCode::internal, out.string(), "the benchmark bake failed");

    BenchRow row;
    row.name = "png16 -> exr half zip (whole process)";
    row.config = size_name(size, size) + " kiln bake";
    row.seconds = kiln.seconds;
    row.mtexel_per_s = double(size) * size / kiln.seconds * 1e-6;
    row.peak_rss_mib = kiln.peak_rss_mib;
    row.error = error_against_truth(out, a);
    row.note = "peak resident memory " + std::to_string(int(kiln.peak_rss_mib)) + " MiB (target <= 2048)";
    if (!floors) {
      add(row);
      return;
    }

    const ProcessResult tool =
        best_of({"oiiotool", "--threads", "0", png.string(), "--ch", "R=Y,G=Y,B=Y", "-d", "half", "--compression", "zip",
                 "-o", (options_.work_dir / "oiiotool.exr").string()});
    int w = 0, h = 0;
    std::vector<float> rgb = read_rgb(out, w, h);
    std::vector<std::uint16_t> halves(rgb.size());
    for (std::size_t k = 0; k < rgb.size(); ++k) halves[k] = Imath::half(rgb[k]).bits();
    double in_process = 1e30;
    for (int run = 0; run < 3; ++run) {
      Clock::time_point start = Clock::now();
      BakeRequest read;
      read.height_path = png;
      const LoadedHeight loaded = load_height(read);
      ExrLayout layout;
      layout.width = w;
      layout.height = h;
      layout.channels = {"R", "G", "B"};
      ExrWriter writer(options_.work_dir / "floor.exr", layout);
      writer.write_rows(0, h, halves.data(), 6, std::size_t(w) * 6);
      writer.finish();
      in_process = std::min(in_process, seconds_since(start));
    }
    if (tool.status == 0)
      row.note += "; kiln / oiiotool floor = " + std::to_string(kiln.seconds / tool.seconds) + " (target <= 1.5)";
    row.note += "; kiln / in-process floor = " + std::to_string(kiln.seconds / in_process);
    add(row);
    if (tool.status == 0) {
      BenchRow t;
      t.name = "png16 -> exr half zip (whole process)";
      t.config = size_name(size, size) + " oiiotool floor";
      t.seconds = tool.seconds;
      t.mtexel_per_s = double(size) * size / tool.seconds * 1e-6;
      t.peak_rss_mib = tool.peak_rss_mib;
      t.note = "oiiotool --threads 0 PNG --ch R=Y,G=Y,B=Y -d half --compression zip: read + write only";
      add(t);
    }
    BenchRow f;
    f.name = "png16 -> exr half zip (in process)";
    f.config = size_name(size, size) + " read + write floor";
    f.seconds = in_process;
    f.mtexel_per_s = double(size) * size / in_process * 1e-6;
    f.note = "kiln's reader and writer on kiln's own pixels, no process start, no device";
    add(f);
  }

  // 16-bit PNG output (PngWriter) of the exact normal map of the smooth sines, quantized as the device
  // does, round(v · 65535): write time and size at kiln's level and filter, then (not --quick) at other
  // zlib levels and filters. The error column is the file's own quantization loss.
  void png_write(int size, bool alternatives) {
    const AnalyticHeight a = smooth_sines();
    std::vector<std::uint16_t> rgb(std::size_t(size) * size * 3);
    for (int j = 0; j < size; ++j)
      for (int i = 0; i < size; ++i) {
        double hu, hv;
        a.derivatives((i + 0.5) / size, (j + 0.5) / size, hu, hv);
        const double t[3] = {-hu, hv, 1.0}, length = std::sqrt(hu * hu + hv * hv + 1.0);
        for (int c = 0; c < 3; ++c)
          rgb[(std::size_t(j) * size + i) * 3 + c] = std::uint16_t(std::lround((0.5 * t[c] / length + 0.5) * 65535.0));
      }
    const PngLayout chosen;
    std::vector<std::pair<int, PngFilter>> configs = {{chosen.compression_level, chosen.filter}};
    if (alternatives)
      configs.insert(configs.end(), {{1, PngFilter::none}, {1, PngFilter::up}, {1, PngFilter::paeth},
                                     {1, PngFilter::adaptive}, {3, PngFilter::sub}, {6, PngFilter::sub},
                                     {6, PngFilter::up}});
    const fs::path out = options_.work_dir / "normal_16.png";
    for (std::size_t k = 0; k < configs.size(); ++k) {
      PngLayout layout;
      layout.width = layout.height = size;
      layout.compression_level = configs[k].first;
      layout.filter = configs[k].second;
      layout.attributes = {{"kiln:map", "normal"}, {"kiln:space", "tangent"}};
      double best = 1e30;
      std::uint64_t bytes = 0;
      for (int run = 0; run < (k == 0 && alternatives ? 3 : 1); ++run) {
        const Clock::time_point start = Clock::now();
        PngWriter writer(out, layout);
        for (int y = 0; y < size; y += 256)  // in bands, as a bake delivers them
          writer.write_rows(y, std::min(256, size - y), rgb.data() + std::size_t(y) * size * 3, 6,
                            std::size_t(size) * 6);
        bytes = writer.finish();
        best = std::min(best, seconds_since(start));
      }
      BenchRow row;
      row.name = "png16 write (PngWriter)";
      row.config = size_name(size, size) + " rgb zlib " + std::to_string(layout.compression_level) + " " +
                   std::string(to_string(layout.filter)) + (k == 0 ? " (kiln's)" : "");
      row.seconds = best;
      row.mtexel_per_s = double(size) * size / best * 1e-6;
      char note[160];
      std::snprintf(note, sizeof note, "%.1f MiB (%.0f %% of the raw %.0f MiB)%s", double(bytes) / 1048576.0,
                    100.0 * double(bytes) / (double(size) * size * 6), double(size) * size * 6 / 1048576.0,
                    k == 0 && alternatives ? ", best of 3" : "");
      row.note = note;
      if (k == 0) row.error = error_against_truth(out, a);
      add(row);
    }
  }

  // MikkTSpace on a UV sphere of about `triangles` triangles (u = longitude, v = colatitude). The
  // analytic tangent is dP/du, the direction of increasing longitude, and w = +1 (v grows downwards in
  // the image, so the bitangent w * cross(N, T) points to decreasing v: north). Poles excluded from the
  // error (the parameterization is singular there).
  void tangents(std::uint64_t triangles) {
    const int rings = std::max(4, int(std::sqrt(double(triangles) / 2.0)));
    const int segments = std::max(4, int(double(triangles) / (2.0 * rings)));
    std::vector<glm::vec3> positions, normals;
    std::vector<glm::vec2> uvs;
    std::vector<std::uint32_t> indices;
    for (int r = 0; r <= rings; ++r)
      for (int k = 0; k <= segments; ++k) {
        const double u = double(k) / segments, v = double(r) / rings;
        const double phi = 2 * std::numbers::pi * u, theta = std::numbers::pi * v;
        const glm::dvec3 n(std::sin(theta) * std::cos(phi), std::cos(theta), -std::sin(theta) * std::sin(phi));
        positions.emplace_back(n);
        normals.emplace_back(n);
        uvs.emplace_back(u, v);
      }
    for (int r = 0; r < rings; ++r)
      for (int k = 0; k < segments; ++k) {
        const std::uint32_t a = std::uint32_t(r * (segments + 1) + k), b = a + 1,
                            c = a + std::uint32_t(segments + 1), d = c + 1;
        indices.insert(indices.end(), {a, c, b, b, c, d});
      }
    const Clock::time_point start = Clock::now();
    const std::vector<glm::vec4> t = mikktspace_tangents({positions, normals, uvs, indices});
    const double seconds = seconds_since(start);
    std::vector<float> angles;
    double sum = 0;
    for (std::size_t c = 0; c < indices.size(); ++c) {
      const glm::vec2 uv = uvs[indices[c]];
      if (uv.y < 0.05f || uv.y > 0.95f) continue;
      const double phi = 2 * std::numbers::pi * uv.x;
      const double exact[3] = {-std::sin(phi), 0.0, -std::cos(phi)};  // dP/dphi, normalized
      const double got[3] = {t[c].x, t[c].y, t[c].z};
      double cross[3] = {exact[1] * got[2] - exact[2] * got[1], exact[2] * got[0] - exact[0] * got[2],
                         exact[0] * got[1] - exact[1] * got[0]};
      double angle = std::atan2(std::sqrt(cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]),
                                exact[0] * got[0] + exact[1] * got[1] + exact[2] * got[2]) * 180 / std::numbers::pi;
      if (t[c].w != 1.0f) angle = 180.0;  // a wrong handedness is the worst error there is
      angles.push_back(float(angle));
      sum += angle;
    }
    BenchRow row;
    row.name = "tangents: MikkTSpace";
    row.config = "UV sphere " + std::to_string(indices.size() / 3) + " triangles";
    row.seconds = seconds;
    row.mtexel_per_s = double(indices.size() / 3) / seconds * 1e-6;
    row.error = angle_stats(angles, sum);
    row.note = "Mtri/s in the Mtexel/s column; error against dP/du away from the poles (target: 1M triangles <= 1 s)";
    add(row);
  }

  // Normal maps on a mesh, whole `kiln bake` processes on a UV sphere with analytic heights: run time and
  // the report's error against the exact bump normal. `sines-hf` reaches 10 texels a cycle at 2048^2.
  void mesh_normals(bool quick) {
    struct Case {
      int size;
      std::uint64_t triangles;
      const char* height;
      Filter filter;
      int samples;
      const char* format;
      const char* compression;
      float scale;
      const char* mesh = "sphere";  // or "torus": mirrored UV islands
    };
    std::vector<Case> cases;
    if (quick) {
      cases = {{1024, 20'000, "sines", Filter::central, 1, "half", "zip", 0.3f},
               {1024, 20'000, "sines-hf", Filter::central, 1, "float", "none", 0.01f},
               {1024, 20'000, "sines-hf", Filter::central6, 1, "float", "none", 0.01f}};
    } else {
      for (const char* h : {"sines", "sines-hf"})
        for (Filter f : {Filter::central, Filter::sobel, Filter::central4, Filter::central6})
          for (int samples : {1, 4})
            cases.push_back({2048, 20'000, h, f, samples, "float", "none", std::string(h) == "sines" ? 0.3f : 0.01f});
      // Steep Gaussian bumps (slopes to ~80 degrees on the sphere) and a torus whose second half is a
      // mirrored UV island (MikkTSpace w = -1 there).
      for (Filter f : {Filter::central, Filter::central6}) {
        cases.push_back({2048, 20'000, "bumps", f, 1, "float", "none", 1.0f});
        cases.push_back({2048, 20'000, "sines", f, 1, "float", "none", 0.3f, "torus"});
      }
      cases.push_back({4096, 100'000, "sines", Filter::central, 4, "half", "zip", 0.3f});
      cases.push_back({4096, 100'000, "sines", Filter::central, 1, "half", "zip", 0.3f});
    }
    std::string written;
    const fs::path glb = options_.work_dir / "mesh.glb";
    for (const Case& c : cases) {
      const std::string mesh = std::string(c.mesh) + " " + std::to_string(c.triangles);
      if (mesh != written) {
        if (std::string(c.mesh) == "torus") {
          write_mirrored_torus(glb, c.triangles);
        } else {
          write_uv_sphere(glb, c.triangles);
        }
        written = mesh;
      }
      const fs::path out = options_.work_dir / "sphere_n.exr", report = options_.work_dir / "sphere_n.json";
      std::vector<std::string> args = {options_.kiln_exe.string(), "bake", "--force", "--mesh", glb.string(), "--height",
                                       std::string("analytic:") + c.height, "--size", std::to_string(c.size),
                                       "--height-scale", std::to_string(c.scale), "--filter",
                                       std::string(to_string(c.filter)), "--samples", std::to_string(c.samples),
                                       "--format", c.format, "--compression", c.compression, "--normal-ts",
                                       out.string(), "--report", report.string(), "--quiet"};
      if (!options_.device.empty()) args.insert(args.end(), {"--device", options_.device});
      const ProcessResult r = run_process(args);
      if (r.status != 0) fail(ErrorCode::internal, out.string(), "the benchmark normal bake failed");
      std::ifstream in(report);
      const nlohmann::json j = nlohmann::json::parse(in);
      const nlohmann::json& e = j["outputs"][0]["error"];
      BenchRow row;
      row.name = std::string("normal-ts: ") + c.mesh + " " + c.height;
      row.plane = row.name + " " + size_name(c.size, c.size);  // one time-vs-error picture per case
      row.config = size_name(c.size, c.size) + " " + std::string(to_string(c.filter)) + " s" + std::to_string(c.samples) +
                   " " + c.format + (std::string(c.compression) == "none" ? "" : " zip");
      row.seconds = r.seconds;
      row.mtexel_per_s = double(c.size) * c.size / r.seconds * 1e-6;
      row.peak_rss_mib = r.peak_rss_mib;
      row.error.mean_deg = e["analytic"]["mean_deg"];
      row.error.p99_deg = e["analytic"]["p99_deg"];
      row.error.max_deg = e["analytic"]["max_deg"];
      row.error.count = e["analytic"]["texels"];
      double stage = 0;
      for (const auto& st : j["stages"])
        if (st["name"] == "mesh_normal") stage = st["seconds"];
      row.compute_seconds = stage;
      row.cpu_seconds = r.cpu_seconds;
      row.note = "whole process, " + std::to_string(j["mesh"]["triangles"].get<std::uint64_t>()) + " tris, scale " +
                 std::to_string(c.scale).substr(0, 4) + "; mesh stage " + std::to_string(stage).substr(0, 5) +
                 " s; discretization estimate mean " + std::to_string(e["discretization"]["mean_deg"].get<double>()) +
                 " deg; file loss mean " + std::to_string(e["file_loss"]["mean_deg"].get<double>()) + " deg";
      add(row);
    }
  }

  // UV rasterization into frames (uv_raster) of a flat grid mesh of about `triangles` triangles whose
  // UVs cover the whole texture (100 %) or ten square islands (10 %). The mesh lies in the plane
  // P = (u, 1 - v, 0) with N = +z, T = +x, so every covered texel has an exact answer: the error column is
  // the worst normal/tangent angle, the note gives the worst position error.
  void frames(int size, std::uint64_t triangles) {
    auto context = VulkanContext::create({options_.device, options_.validate});
    for (double coverage : {1.0, 0.1}) {
      const int islands = coverage < 1.0 ? 10 : 1;
      const double side = coverage < 1.0 ? std::sqrt(coverage / islands) : 1.0;
      const int cells = std::max(1, int(std::sqrt(double(triangles) / (2.0 * islands))));
      std::vector<RasterTriangle> tris;
      for (int island = 0; island < islands; ++island) {
        const double u0 = islands == 1 ? 0.0 : 0.05 + 0.3 * (island % 3);
        const double v0 = islands == 1 ? 0.0 : 0.05 + 0.24 * (island / 3);
        auto corner = [&](int i, int j, RasterTriangle& t, int k) {
          const double u = u0 + side * i / cells, v = v0 + side * j / cells;
          t.uv[k][0] = float(u);
          t.uv[k][1] = float(v);
          const float p[3] = {float(u), float(1 - v), 0.0f}, n[3] = {0, 0, 1}, tg[4] = {1, 0, 0, 1};
          std::copy(p, p + 3, t.position[k]);
          std::copy(n, n + 3, t.normal[k]);
          std::copy(tg, tg + 4, t.tangent[k]);
        };
        for (int j = 0; j < cells; ++j)
          for (int i = 0; i < cells; ++i) {
            RasterTriangle a{}, b{};
            corner(i, j, a, 0), corner(i, j + 1, a, 1), corner(i + 1, j, a, 2);
            corner(i + 1, j, b, 0), corner(i, j + 1, b, 1), corner(i + 1, j + 1, b, 2);
            tris.push_back(a);
            tris.push_back(b);
          }
      }
      FrameOptions o;
      o.width = o.height = size;
      o.padding = 0;
      bake_frames(*context, tris, o);  // warm-up: pipeline compile, first touch of memory
      // The best of 3 by device time: this VM's speed drifts by tens of percent within minutes.
      FrameMap map;
      double seconds = 0;
      for (int run = 0; run < 3; ++run) {
        Clock::time_point start = Clock::now();
        FrameMap this_map = bake_frames(*context, tris, o);
        const double this_seconds = seconds_since(start);
        if (run == 0 || this_map.stats.device_seconds < map.stats.device_seconds) {
          map = std::move(this_map);
          seconds = this_seconds;
        }
      }
      double worst_angle = 0, worst_position = 0;
      for (int j = 0; j < size; ++j)
        for (int i = 0; i < size; ++i) {
          const float* t = map.texels.data() + (std::size_t(j) * size + i) * kFrameFloats;
          if (t[kFrameMask] <= 0) continue;
          const double u = (i + 0.5) / size, v = (j + 0.5) / size;
          worst_position = std::max({worst_position, std::fabs(t[0] - u), std::fabs(t[1] - (1 - v)), double(std::fabs(t[2]))});
          worst_angle = std::max({worst_angle, std::acos(std::min(1.0, double(t[kFrameNormal + 2]))),
                                  std::acos(std::min(1.0, double(t[kFrameTangent])))});
        }
      BenchRow row;
      row.name = "frames: uv raster";
      row.config = size_name(size, size) + " " + std::to_string(tris.size()) + " tris " +
                   std::to_string(int(coverage * 100)) + "% covered";
      row.seconds = seconds;
      row.mtexel_per_s = double(size) * size / seconds * 1e-6;
      row.error.count = map.stats.covered_texels;
      row.error.max_deg = row.error.p99_deg = worst_angle * 180 / std::numbers::pi;
      const std::string split = map.stats.fused_coverage
                                    ? std::string("coverage and frames in one pass")
                                    : "coverage " + std::to_string(map.stats.coverage_seconds) + ", shading " +
                                          std::to_string(map.stats.shading_seconds);
      row.note = "best of 3; host wall; device timestamps " + std::to_string(map.stats.device_seconds) + " s (" + split +
                 "); " +
                 std::to_string(map.stats.tiles_dispatched) + "/" + std::to_string(map.stats.tiles_total) +
                 " tiles; max |P - exact| " + std::to_string(worst_position) + " (targets: 100k tris <= 0.5 s, 10% <= 25% of 100%)";
      add(row);
    }
  }

  // The whole `kiln bake --mesh GRID.glb --frames OUT.exr` process on a flat grid of about `triangles`
  // triangles covering the texture (the frames row above is the device stage alone).
  void frames_process(int size, std::uint64_t triangles) {
    const int cells = std::max(1, int(std::sqrt(double(triangles) / 2.0)));
    std::vector<float> positions, uvs, normals;
    std::vector<std::uint32_t> indices;
    for (int j = 0; j <= cells; ++j)
      for (int i = 0; i <= cells; ++i) {
        const float u = float(i) / cells, v = float(j) / cells;
        positions.insert(positions.end(), {u, 1 - v, 0});
        uvs.insert(uvs.end(), {u, v});
        normals.insert(normals.end(), {0, 0, 1});
      }
    for (int j = 0; j < cells; ++j)
      for (int i = 0; i < cells; ++i) {
        const std::uint32_t a = std::uint32_t(j * (cells + 1) + i), b = a + 1, c = a + std::uint32_t(cells + 1),
                            d = c + 1;
        indices.insert(indices.end(), {a, c, b, b, c, d});
      }
    const fs::path glb = options_.work_dir / "grid.glb";
    const fs::path out = options_.work_dir / "grid_frames.exr";
    write_glb(glb, positions, normals, uvs, indices);
    std::vector<std::string> args = {options_.kiln_exe.string(), "bake", "--force", "--mesh", glb.string(), "--frames",
                                     out.string(), "--size", size_name(size, size), "--padding", "0", "--quiet"};
    if (!options_.device.empty()) args.insert(args.end(), {"--device", options_.device});
    const ProcessResult r = run_process(args);
    if (r.status != 0) fail(ErrorCode::internal, out.string(), "the benchmark frames bake failed");
    BenchRow row;
    row.name = "frames: whole process";
    row.config = size_name(size, size) + " " + std::to_string(indices.size() / 3) + " tris 100% covered";
    row.seconds = r.seconds;
    row.mtexel_per_s = double(size) * size / r.seconds * 1e-6;
    row.peak_rss_mib = r.peak_rss_mib;
    row.note = "kiln bake --mesh --frames (read, MikkTSpace, raster, float ZIP EXR); peak " +
               std::to_string(int(r.peak_rss_mib)) + " MiB";
    add(row);
  }

  // Issue 4's large bake as a user runs it: the 4096^2 normal map of a ~100k-triangle UV sphere from a
  // float height file (the `sines` field written at texel centres, uncompressed), --samples 4, the
  // default half ZIP output; the best of 3 whole processes after one that fills the caches, the error by
  // kiln eval against the exact bump normal. Target: <= 2 s.
  void big_normals(int size) {
    const fs::path glb = options_.work_dir / "big_sphere.glb", h = options_.work_dir / "big_height.exr";
    write_uv_sphere(glb, 100'000);
    AnalyticImageRequest image;
    image.field = AnalyticField::sines;
    image.width = image.height = size;
    image.output = h;
    image.compression = Compression::none;
    if (auto written = write_analytic_image(image); !written) throw Failure(written.error());
    const double scale = 0.3;
    const fs::path out = options_.work_dir / "big_n.exr", report = options_.work_dir / "big_n.json";
    std::vector<std::string> args = {options_.kiln_exe.string(), "bake", "--force", "--mesh", glb.string(), "--height",
                                     h.string(), "--height-scale", std::to_string(scale), "--samples", "4",
                                     "--normal-ts", out.string(), "--report", report.string(), "--quiet"};
    if (!options_.device.empty()) args.insert(args.end(), {"--device", options_.device});
    run_process(args);  // Mesa's shader cache, the page cache
    BenchRow row = timed_process(args, 3, out.string(), out);
    row.name = "normal-ts: big sphere sines from a file";
    row.plane = row.name;
    row.config = size_name(size, size) + " central s4 half zip";
    row.compute_seconds = stage_seconds(report, "mesh_normal");
    row.mtexel_per_s = double(size) * size / row.seconds * 1e-6;
    NormalEvalRequest q;
    q.mesh_path = glb;
    q.map_path = out;
    q.space = NormalSpace::tangent;
    q.height = "analytic:sines";
    q.height_scale = scale;
    auto e = evaluate_normal_map(q);
    if (!e) throw Failure(e.error());
    row.error = e->stats.error;
    row.note = "whole process, best of 3, float height in; mesh stage " +
               std::to_string(row.compute_seconds).substr(0, 5) + " s, write_normals " +
               std::to_string(stage_seconds(report, "write_normals")).substr(0, 5) + " s (target <= 2 s)";
    add(row);
  }

  // Time against error on planes shared with Blender (docs/benchmarks.md, "Pareto planes"): the bench
  // UV sphere (~4k triangles) with the `sines` and `sines-hf` heights written as float EXRs that both
  // tools read, height scale 0.003 (= Blender's Bump Distance), both writing an uncompressed float EXR.
  // kiln: filters central and central6 at 1, 4 and 16 samples, each the best of two whole processes;
  // Blender 3.4 Cycles (when on PATH and asked for) at 1, 4 and 16 samples, the best of two runs at 1,
  // one run at 4 and 16. Every map is measured by kiln eval's CPU evaluation against the exact bump
  // normal (Blender's decoded with its per-pixel bitangent, green up: measured in docs/benchmarks.md).
  void pareto(int size, bool quick) {
    const fs::path glb = options_.work_dir / "pareto_sphere.glb";
    write_uv_sphere(glb, 4000);
    const std::string blender = options_.blender && !quick ? find_on_path("blender") : "";
    const fs::path script = options_.work_dir / "bake_normal.py";
    if (!blender.empty()) std::ofstream(script) << kiln_text_blender_bake_normal;
    const double scale = 0.003;
    const std::vector<int> sample_counts = quick ? std::vector<int>{1, 4} : std::vector<int>{1, 4, 16};
    bool warm = false;
    for (AnalyticField field : {AnalyticField::sines, AnalyticField::sines_hf}) {
      const std::string height(analytic_field_name(field));
      const fs::path h = options_.work_dir / ("pareto_h_" + height + ".exr");
      AnalyticImageRequest image;
      image.field = field;
      image.width = image.height = size;
      image.output = h;
      image.compression = Compression::none;
      if (auto written = write_analytic_image(image); !written) throw Failure(written.error());
      const std::string plane = "normal-ts: sphere " + height + " " + size_name(size, size);
      auto measure = [&](const fs::path& map, Bitangent bitangent) {
        NormalEvalRequest q;
        q.mesh_path = glb;
        q.map_path = map;
        q.space = NormalSpace::tangent;
        q.height = "analytic:" + height;
        q.height_scale = scale;
        q.normal_y = NormalY::up;
        q.encoding = Encoding::unorm;
        q.bitangent = bitangent;
        auto r = evaluate_normal_map(q);
        if (!r) throw Failure(r.error());
        return r->stats.error;
      };
      for (Filter filter : {Filter::central, Filter::central6})
        for (int samples : sample_counts) {
          const fs::path out = options_.work_dir / "pareto_kiln.exr", report = options_.work_dir / "pareto_kiln.json";
          std::vector<std::string> args = {options_.kiln_exe.string(), "bake", "--force", "--mesh", glb.string(), "--height",
                                           h.string(), "--height-scale", std::to_string(scale), "--size",
                                           std::to_string(size), "--filter", std::string(to_string(filter)),
                                           "--samples", std::to_string(samples), "--format", "float",
                                           "--compression", "none", "--padding", "0",  // Blender's margin 0
                                           "--normal-ts", out.string(), "--report", report.string(), "--quiet"};
          if (!options_.device.empty()) args.insert(args.end(), {"--device", options_.device});
          if (!warm) run_process(args), warm = true;  // Mesa's shader cache, the page cache
          BenchRow row = timed_process(args, quick ? 1 : 2, out.string(), out);  // as Blender's, below
          row.name = "pareto: " + plane;
          row.plane = plane;
          row.config = std::string(to_string(filter)) + " s" + std::to_string(samples);
          row.compute_seconds = stage_seconds(report, "mesh_normal");
          row.mtexel_per_s = double(size) * size / row.seconds * 1e-6;
          row.error = measure(out, Bitangent::vertex);
          row.note = "whole process, float uncompressed EXR in and out";
          add(row);
        }
      if (blender.empty()) continue;
      for (int samples : sample_counts) {
        const fs::path out = options_.work_dir / "pareto_blender.exr";
        const std::vector<std::string> args = {blender, "-b", "--factory-startup", "--python-exit-code", "1", "--python", script.string(), "--",
                                               "--mesh", glb.string(), "--height", h.string(), "--distance",
                                               std::to_string(scale), "--size", std::to_string(size), "--samples",
                                               std::to_string(samples), "--out", out.string()};
        // At 1 sample, the plane's decisive point, the best of two runs as kiln's (this VM's speed drifts
        // by tens of percent within minutes); at 4 and 16 samples one run (9-30 s each).
        const int runs = samples == 1 ? 2 : 1;
        ProcessResult r;
        for (int run = 0; run < runs; ++run) {
          fs::remove(out);  // every run writes a new file, as kiln's
          ProcessResult t = run_process(args, true);
          if (run == 0 || t.status != 0 || (r.status == 0 && t.seconds < r.seconds)) r = t;
          if (t.status != 0) break;
        }
        BenchRow row;
        row.name = "pareto: " + plane;
        row.plane = plane;
        row.tool = "blender";
        row.config = "cycles s" + std::to_string(samples);
        if (r.status != 0 || !fs::exists(out)) {
          row.seconds = -1;
          row.note = "Blender failed (exit " + std::to_string(r.status) + "): run " + script.string() + " by hand";
          add(row);
          continue;
        }
        row.seconds = r.seconds;
        row.cpu_seconds = r.cpu_seconds;
        row.mtexel_per_s = double(size) * size / r.seconds * 1e-6;
        row.peak_rss_mib = r.peak_rss_mib;
        row.error = measure(out, Bitangent::pixel);
        row.runs = runs;
        row.note =
            std::string("Blender 3.4 Cycles Bump node, ") + (runs == 1 ? "1 run" : "best of 2") + ", whole process";
        add(row);
      }
    }
    if (options_.blender && !quick && blender.empty())
      result_.summary.push_back("Blender not found on PATH: the Pareto planes have kiln's points only");
  }

  // "Skip what the scene doesn't need": pairs of whole processes where the second asks for less, or for
  // the same in a way kiln can shortcut, each with the stages its report says ran and were skipped.
  void skips(int size) {
    const fs::path quad = options_.work_dir / "skip_quad.glb", sphere = options_.work_dir / "skip_sphere.glb",
                   tangents = options_.work_dir / "skip_sphere_t.glb";
    write_glb(quad, {0, 1, 0, 0, 0, 0, 1, 1, 0, 1, 0, 0}, {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1},
              {0, 0, 0, 1, 1, 0, 1, 1}, {0, 1, 2, 2, 1, 3});
    write_uv_sphere(sphere, 20'000);
    const std::string n = std::to_string(size);
    const fs::path h = options_.work_dir / "skip_h.exr";
    AnalyticImageRequest image;
    image.width = image.height = size;
    image.output = h;
    if (auto written = write_analytic_image(image); !written) throw Failure(written.error());
    const fs::path out = options_.work_dir / "skip_out.exr", out2 = options_.work_dir / "skip_out2.exr",
                   glb_out = options_.work_dir / "skip_out.glb";
    // Makes the sphere with valid tangents for the third pair.
    run_process({options_.kiln_exe.string(), "bake", "--force", "--mesh", sphere.string(), "--mesh-out", tangents.string(),
                 "--quiet"});
    struct Pair {
      const char* what;
      std::vector<std::string> full, lean;
      const char* full_name;
      const char* lean_name;
    };
    const std::vector<std::string> normal = {"--height", h.string(), "--normal-ts", out.string(), "--size", n};
    auto join = [](std::vector<std::string> a, const std::vector<std::string>& b) {
      a.insert(a.end(), b.begin(), b.end());
      return a;
    };
    const std::vector<Pair> pairs = {
        {"unit quad: no mesh stages", join({"--mesh", quad.string()}, normal), normal, "the quad as a mesh",
         "no --mesh (unit quad)"},
        {"--mesh-out only: no device", join({"--mesh", sphere.string(), "--mesh-out", glb_out.string()}, normal),
         {"--mesh", sphere.string(), "--mesh-out", glb_out.string()}, "with --normal-ts", "--mesh-out only"},
        {"valid tangents: no MikkTSpace",
         {"--mesh", tangents.string(), "--tangents", "recompute", "--mesh-out", glb_out.string()},
         {"--mesh", tangents.string(), "--mesh-out", glb_out.string()}, "--tangents recompute", "tangents kept"},
        {"second output from the same frames", join({"--mesh", sphere.string(), "--normal-os", out2.string()}, normal),
         join({"--mesh", sphere.string()}, normal), "--normal-ts + --normal-os", "--normal-ts alone"},
        {"volume: no mesh stages",
         {"--mesh", sphere.string(), "--volume", out.string(), "--volume-res", "64", "--bounds", "-1,-1,-1,1,1,1",
          "--pattern", "marble"},
         {"--volume", out.string(), "--volume-res", "64", "--bounds", "-1,-1,-1,1,1,1", "--pattern", "marble"},
         "with --mesh", "no --mesh"},
    };
    for (const Pair& p : pairs)
      for (int lean = 0; lean < 2; ++lean) {
        const fs::path report = options_.work_dir / "skip_report.json";
        std::vector<std::string> args = {options_.kiln_exe.string(), "bake", "--force"};
        const std::vector<std::string>& extra = lean ? p.lean : p.full;
        args.insert(args.end(), extra.begin(), extra.end());
        args.insert(args.end(), {"--report", report.string(), "--quiet"});
        if (!options_.device.empty()) args.insert(args.end(), {"--device", options_.device});
        run_process(args);  // warm-up
        BenchRow row = timed_process(args, 2, p.what);
        row.mtexel_per_s = double(size) * size / row.seconds * 1e-6;
        row.name = std::string("skip: ") + p.what;
        row.config = lean ? p.lean_name : p.full_name;
        std::ifstream in(report);
        const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
        std::string ran, skipped;
        if (j.is_object() && j.contains("stages"))
          for (const auto& st : j["stages"]) {
            const bool did = st.value("ran", false);
            std::string& list = did ? ran : skipped;
            list += (list.empty() ? "" : " ") + st.value("name", std::string("?"));
          }
        row.note = "cpu " + fixed(row.cpu_seconds, 2) + " s; ran: " + ran + "; skipped: " + skipped;
        add(row);
      }
  }

  // The CPU under the device (lavapipe's speed is the CPU's): /proc/cpuinfo's model name, family and
  // model (which name the microarchitecture where a VM's model name does not: AMD family 23 model 1 is
  // Zen 1, whose AVX2 units are 128 bits wide, half the speed of later cores' for llvmpipe's 256-bit
  // code) and the widest SIMD it reports. Empty where there is no /proc/cpuinfo.
  static std::string describe_cpu() {
    std::ifstream in("/proc/cpuinfo");
    std::string line, name, family, model, simd;
    const auto value = [&line] {
      const std::size_t start = line.find_first_not_of(" \t", line.find(':') + 1);
      return line.find(':') == std::string::npos || start == std::string::npos ? std::string() : line.substr(start);
    };
    while (std::getline(in, line)) {
      if (line.empty()) break;  // the first processor's block is enough
      if (line.starts_with("model name")) name = value();
      else if (line.starts_with("cpu family")) family = value();
      else if (line.starts_with("model\t") || line.starts_with("model ")) model = value();
      else if (line.starts_with("flags")) {
        const std::string flags = " " + value() + " ";
        simd = flags.find(" avx512f ") != std::string::npos ? "avx512f"
               : flags.find(" avx2 ") != std::string::npos ? "avx2"
               : "sse";
      }
    }
    if (name.empty()) return {};
    std::string out = name;
    if (!family.empty()) out += " (family " + family + " model " + model + ", " + simd + ")";
    return out;
  }

  void describe_machine(VulkanContext& context) {
    const std::string cpu = describe_cpu();
    result_.machine = context.device_info().name + " (" + context.device_info().driver_info + "), " +
                      std::to_string(std::thread::hardware_concurrency()) + " CPU threads" + (cpu.empty() ? "" : " of " + cpu);
  }

  // One whole `kiln bake --volume` process of a res^3 volume over the box [offset, offset + 4]^3 writing float
  // uncompressed EXR, run 4 times: the first fills Mesa's shader cache (the pipeline's constants differ per
  // pattern and offset), the best of the other 3 by the volume stage's device time (timestamps) is kept:
  // this VM's speed drifts by tens of percent within minutes (docs/benchmarks.md).
  struct VolumeRun {
    ProcessResult process;
    double device = -1;
    nlohmann::json report;
  };
  VolumeRun volume_run(int res, double offset, const std::vector<std::string>& pattern) {
    const fs::path out = options_.work_dir / "volume.exr", report = options_.work_dir / "volume.json";
    std::string bounds;
    for (int i = 0; i < 6; ++i) bounds += (i ? "," : "") + std::to_string(offset + (i < 3 ? 0.0 : 4.0));
    std::vector<std::string> args = {options_.kiln_exe.string(), "bake", "--force", "--volume", out.string(), "--volume-res",
                                     std::to_string(res), "--bounds", bounds};
    args.insert(args.end(), pattern.begin(), pattern.end());
    args.insert(args.end(), {"--format", "float", "--compression", "none", "--report", report.string(), "--quiet"});
    if (!options_.device.empty()) args.insert(args.end(), {"--device", options_.device});
    VolumeRun best;
    for (int run = 0; run < 4; ++run) {
      const ProcessResult this_run = run_process(args);
      if (this_run.status != 0) fail(ErrorCode::internal, out.string(), "the benchmark volume bake failed");
      if (run == 0) continue;
      std::ifstream in(report);
      nlohmann::json this_report = nlohmann::json::parse(in);
      double this_device = -1;
      for (const auto& st : this_report["stages"])
        if (st["name"] == "volume" && st.contains("device_seconds")) this_device = st["device_seconds"];
      if (best.device < 0 || (this_device >= 0 && this_device < best.device)) {
        best.device = this_device;
        best.process = this_run;
        best.report = std::move(this_report);
      }
    }
    return best;
  }

  // A row of a volume run: M samples/s in the Mtexel/s column, the device time as the compute seconds.
  void add_volume_row(const std::string& name, const std::string& config, const VolumeRun& run, double rate,
                      const std::string& note) {
    BenchRow row;
    row.name = name;
    row.config = config;
    row.seconds = run.process.seconds;
    row.mtexel_per_s = rate;
    row.peak_rss_mib = run.process.peak_rss_mib;
    row.cpu_seconds = run.process.cpu_seconds;
    row.compute_seconds = run.device;
    row.note = note;
    add(row);
  }

  // Solid textures (docs/benchmarks.md, "Solid textures"): first the machine's own yardstick, a res^3
  // volume of one octave of noise (the issue states its 50 M samples/s marble target beside "one octave
  // of noise runs at about 280 M samples/s there"), then a res^3 volume of 6-octave marble (frequency 4,
  // amplitude 3) at offsets 0 and 1e6 on every axis. Samples/s from the volume stage's device timestamps;
  // the marble rows also give their rate as a fraction of the noise row's, a figure that travels between
  // machines better than samples/s (the target's is 50 / 280 = 0.18). The error is the report's, the
  // device against kiln's double CPU evaluation on its checked voxels (tests/gpu_solid.cpp holds the
  // targets against an independent reference).
  void solid_volume(int res) {
    const double samples = double(res) * res * res;
    // The load average says how far the wall and device times are to be trusted on shared cores.
    const auto load = [] {
      std::string l = "?";
      std::ifstream("/proc/loadavg") >> l;
      return l;
    };
    const VolumeRun noise = volume_run(res, 0.0, {"--pattern", "noise", "--frequency", "4"});
    const double noise_rate = noise.device > 0 ? samples / noise.device * 1e-6 : 0.0;
    {
      const nlohmann::json& e = noise.report["outputs"][0]["error"];
      char note[320];
      std::snprintf(note, sizeof note,
                    "device %.3f s, best of 3: the machine's yardstick for the marble rows (the issue's machine: about 280 M "
                    "samples/s); whole process %.2f s wall, %.2f s CPU; |device - double CPU| max %.2e over %llu voxels; load "
                    "average %s",
                    noise.device, noise.process.seconds, noise.process.cpu_seconds, e["max_abs"].get<double>(),
                    static_cast<unsigned long long>(e["values"].get<std::uint64_t>()), load().c_str());
      add_volume_row("solid: noise volume, 1 octave", std::to_string(res) + "^3 float, offset 0", noise, noise_rate, note);
    }
    for (double offset : {0.0, 1e6}) {
      const VolumeRun marble = volume_run(
          res, offset, {"--pattern", "marble", "--frequency", "4", "--amplitude", "3", "--octaves", "6"});
      const nlohmann::json& e = marble.report["outputs"][0]["error"];
      const double rate = marble.device > 0 ? samples / marble.device * 1e-6 : 0.0;
      char note[480];
      std::snprintf(note, sizeof note,
                    "device %.3f s, best of 3 (target <= 1 s at 256^3); whole process %.2f s wall, %.2f s CPU; |device - double CPU| "
                    "max %.2e mean %.2e over %llu voxels (targets %s); M samples/s from device timestamps (target >= 50), "
                    "%.2f of the 1-octave noise row's (target's 50 / 280 = 0.18); load average %s",
                    marble.device, marble.process.seconds, marble.process.cpu_seconds, e["max_abs"].get<double>(),
                    e["mean_abs"].get<double>(), static_cast<unsigned long long>(e["values"].get<std::uint64_t>()),
                    offset == 0.0 ? "2e-4 at 0" : "2e-3 far from the origin", noise_rate > 0 ? rate / noise_rate : 0.0,
                    load().c_str());
      add_volume_row("solid: marble volume, 6 octaves",
                     std::to_string(res) + "^3 float, offset " + (offset == 0.0 ? std::string("0") : std::string("1e6")), marble,
                     rate, note);
    }
  }

  BenchResult finish() {
    if (result_.machine.empty()) describe_machine(*VulkanContext::create({options_.device, options_.validate}));
    for (const ParetoVerdict& v : pareto_verdicts(result_.rows))
      result_.summary.push_back("pareto " + v.plane + ": kiln " + (v.kiln_dominates ? "dominates " : "does not dominate ") +
                                v.other + " (" + std::to_string(v.dominated) + " of " + std::to_string(v.other_points) +
                                " " + v.other + " settings beaten in time, mean and p99 by a kiln setting: " + v.detail +
                                ")");
    nlohmann::json rows = nlohmann::json::array();
    std::ofstream csv(options_.work_dir / "bench.csv");
    csv << "name,config,tool,plane,seconds,cpu_seconds,compute_seconds,runs,spread,mtexel_per_s,peak_rss_mib,"
           "mean_deg,p99_deg,max_deg,note\n";
    for (const BenchRow& r : result_.rows) {
      rows.push_back({{"name", r.name},
                      {"config", r.config},
                      {"tool", r.tool},
                      {"plane", r.plane},
                      {"seconds", r.seconds},
                      {"cpu_seconds", r.cpu_seconds},
                      {"compute_seconds", r.compute_seconds},
                      {"runs", r.runs},
                      {"spread", r.spread},
                      {"mtexel_per_s", r.mtexel_per_s},
                      {"peak_rss_mib", r.peak_rss_mib},
                      {"error", {{"mean_deg", r.error.mean_deg}, {"p99_deg", r.error.p99_deg},
                                 {"max_deg", r.error.max_deg}, {"texels", r.error.count}}},
                      {"note", r.note}});
      csv << '"' << r.name << "\",\"" << r.config << "\"," << r.tool << ",\"" << r.plane << "\"," << r.seconds << ','
          << r.cpu_seconds << ',' << r.compute_seconds << ',' << r.runs << ',' << r.spread << ',' << r.mtexel_per_s
          << ',' << r.peak_rss_mib << ',' << r.error.mean_deg << ',' << r.error.p99_deg << ',' << r.error.max_deg
          << ",\"" << r.note << "\"\n";
    }
    if (!options_.compare.empty()) {
      const BenchComparison c = compare_bench(options_.compare, result_.rows);
      nlohmann::json changes = nlohmann::json::array();
      for (const BenchChange& ch : c.changes) {
        changes.push_back({{"name", ch.name}, {"config", ch.config}, {"tool", ch.tool},
                           {"old_seconds", ch.old_seconds}, {"new_seconds", ch.new_seconds}, {"noise", ch.noise},
                           {"old_mean_deg", ch.old_mean}, {"new_mean_deg", ch.new_mean},
                           {"old_p99_deg", ch.old_p99}, {"new_p99_deg", ch.new_p99},
                           {"slower", ch.slower}, {"less_accurate", ch.less_accurate}});
        if (!ch.slower && !ch.less_accurate) continue;
        std::string line = "regression: " + ch.name + " [" + ch.config + "]";
        if (ch.slower)
          line += " slower: " + fixed(ch.old_seconds, 3) + " -> " + fixed(ch.new_seconds, 3) + " s (noise " +
                  fixed(100 * ch.noise, 0) + " %)";
        if (ch.less_accurate)
          line += " less accurate: mean " + fixed(ch.old_mean, 5) + " -> " + fixed(ch.new_mean, 5) + ", p99 " +
                  fixed(ch.old_p99, 5) + " -> " + fixed(ch.new_p99, 5) + " deg";
        result_.summary.push_back(line);
      }
      result_.regressions = c.regressions();
      result_.summary.push_back("compared with " + options_.compare.string() + ": " + std::to_string(c.changes.size()) +
                                " configurations matched, " + std::to_string(c.regressions()) + " slower or less accurate, " +
                                std::to_string(c.unmatched_new) + " new, " + std::to_string(c.unmatched_old) + " gone");
      std::ofstream(options_.work_dir / "compare.json") << nlohmann::json{{"against", options_.compare.string()},
                                                                          {"regressions", c.regressions()},
                                                                          {"changes", changes}}.dump(2) << "\n";
    }
    const fs::path json = options_.work_dir / "bench.json";
    std::ofstream(json) << nlohmann::json{{"machine", result_.machine}, {"rows", rows}, {"summary", result_.summary}}.dump(2)
                        << "\n";
    plot(json);
    return result_;
  }

  // The time-vs-error pictures: bench/pareto.py (embedded) when python3 and matplotlib are here.
  void plot(const fs::path& json) {
    bool planes = false;
    for (const BenchRow& r : result_.rows) planes = planes || !r.plane.empty();
    if (!planes) return;
    // The python3 on PATH first, then Debian's (where python3-matplotlib installs) if that one lacks it.
    std::vector<std::string> pythons;
    for (const std::string& p : {find_on_path("python3"), std::string("/usr/bin/python3")})
      if (!p.empty() && access(p.c_str(), X_OK) == 0 && std::find(pythons.begin(), pythons.end(), p) == pythons.end())
        pythons.push_back(p);
    const fs::path script = options_.work_dir / "pareto.py";
    std::ofstream(script) << kiln_text_pareto;
    for (const std::string& python : pythons)
      if (run_process({python, script.string(), json.string(), options_.work_dir.string()}, true).status == 0) {
        result_.summary.push_back("Pareto plots: " + (options_.work_dir / "pareto_*.png").string());
        return;
      }
    result_.summary.push_back(pythons.empty() ? "no python3: the Pareto plots were not drawn"
                                              : "the Pareto plots need matplotlib (Debian: python3-matplotlib; "
                                                "scripts/install-deps.sh --bench installs it)");
  }

  BenchResult& result() { return result_; }

 private:
  BenchOptions options_;
  std::function<void(const BenchRow&)> on_row_;
  BenchResult result_;
};

}  // namespace

std::expected<BenchResult, Error> run_bench(const BenchOptions& options,
                                            const std::function<void(const BenchRow&)>& on_row) {
  try {
    if (!options.compare.empty()) read_bench_rows(options.compare);  // a bad file fails before the suite runs
    Bench bench(options, on_row);
    // --only: the sections whose names contain one of the comma-separated words.
    auto want = [&](std::string_view section) {
      if (options.only.empty()) return true;
      for (std::size_t start = 0; start <= options.only.size();) {
        const std::size_t end = std::min(options.only.find(',', start), options.only.size());
        const std::string_view word = std::string_view(options.only).substr(start, end - start);
        if (!word.empty() && section.find(word) != std::string_view::npos) return true;
        start = end + 1;
      }
      return false;
    };
    if (want("compute")) bench.compute_throughput(4096);
    if (want("filters")) {
      bench.filter_errors(smooth_sines(), options.quick ? std::vector<int>{512} : std::vector<int>{512, 2048, 4096});
      bench.filter_errors(high_frequency_sines(), {512});
    }
    if (want("tangents")) bench.tangents(options.quick ? 100'000 : 1'000'000);
    if (want("frames")) {
      bench.frames(options.quick ? 1024 : 4096, 100'000);
      bench.frames_process(options.quick ? 1024 : 4096, 100'000);
    }
    if (want("normals")) bench.mesh_normals(options.quick);
    if (want("big-normals")) bench.big_normals(options.quick ? 1024 : 4096);
    if (want("solid")) bench.solid_volume(options.quick ? 64 : 256);
    if (want("pareto")) bench.pareto(options.quick ? 512 : 2048, options.quick);
    if (want("skips")) bench.skips(options.quick ? 256 : 1024);
    if (want("png")) {
      bench.png_write(4096, !options.quick);
      if (!options.quick) bench.png_to_exr(4096, true);
      if (options.full) bench.png_to_exr(16384, false);
    }
    return bench.finish();
  } catch (const Failure& f) {
    return std::unexpected(f.error());
  } catch (const std::exception& e) {
    return std::unexpected(Error{ErrorCode::internal, "", std::string("benchmark failed: ") + e.what()});
  }
}

}  // namespace kiln
