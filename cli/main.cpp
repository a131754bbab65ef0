// kiln: the command-line front end. Parses options (CLI11) into the library's request, calls it, and
// maps the result to an exit code (docs/cli.md). Nothing else lives here.
#include <semaphore.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <atomic>
#include <charconv>
#include <climits>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <regex>
#include <set>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "compare_command.h"
#include "file_names.h"
#include "kiln/kiln.h"
#include "output_file.h"
#include "normal_eval.h"
#include "recipe_command.h"
#include "preview_cli.h"
#include "validators.h"

namespace {

// Exit codes (docs/cli.md).
constexpr int kExitOk = 0;
constexpr int kExitInternal = 1;
constexpr int kExitUsage = 2;
constexpr int kExitInput = 3;
constexpr int kExitDevice = 4;
constexpr int kExitOutput = 5;
constexpr int kExitRegression = 6;  // kiln bench --compare: a configuration got slower or less accurate
constexpr int kExitTimeLimit = 124;  // --time-limit reached (as timeout(1) exits)
constexpr int kExitCancelled = 130;

int exit_code(kiln::ErrorCode code) {
  switch (code) {
    case kiln::ErrorCode::usage: return kExitUsage;
    case kiln::ErrorCode::input: return kExitInput;
    case kiln::ErrorCode::device: return kExitDevice;
    case kiln::ErrorCode::output: return kExitOutput;
    case kiln::ErrorCode::cancelled: return kExitCancelled;
    case kiln::ErrorCode::internal: return kExitInternal;
  }
  return kExitInternal;
}

int report_error(const kiln::Error& e) {
  std::fprintf(stderr, "error: %s\n", e.describe().c_str());
  return exit_code(e.code);
}

// The command line as one string, and whether it asks for its report on stdout (`--report -` or
// `--report=-`): set first in main(), from argv itself, since a parse error can stop CLI11 before it sets
// the option.
std::string g_command_line;
bool g_report_to_stdout = false;

// A refused command line (exit 2): `message` on stderr, and for `--report -` the error report on stdout,
// as for a request the library refuses.
int refuse(const std::string& message) {
  std::fprintf(stderr, "error: %s\n", message.c_str());
  if (g_report_to_stdout)
    std::printf("%s", kiln::error_report_json(kiln::Error{kiln::ErrorCode::usage, "", message}, g_command_line).c_str());
  return kExitUsage;
}

// Cancellation (SIGINT, SIGTERM): the bake stops at its next progress report, leaving no output (exit
// 130). Some work reports nothing while it runs: a user pattern compiling for seconds, a driver building a
// pipeline, a dispatch that never ends. So the signal also wakes a watchdog, which stops the process
// itself kCancelGraceMs later if the bake has not: outputs are unnamed files until they are put in place
// (O_TMPFILE, src/output_file.h), so nothing is left behind, and it waits while files are being placed.
std::atomic<bool> interrupted{false};
std::atomic<bool> timed_out{false};  // the interruption is --time-limit's
sem_t interrupt_wake;
extern "C" void on_interrupt(int) {
  interrupted = true;
  sem_post(&interrupt_wake);  // async-signal-safe
}
constexpr int kCancelGraceMs = 2000;

// `recipe`: many bakes; the watchdog then stops the process even after some placed their files (theirs
// stay), where for one bake it stands down once the outputs are in place (the bake is then finishing).
void start_cancel_watchdog(bool recipe = false) {
  sem_init(&interrupt_wake, 0, 0);
  std::thread([recipe] {
    while (sem_wait(&interrupt_wake) != 0) {
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(kCancelGraceMs));
    const int code = timed_out ? kExitTimeLimit : kExitCancelled;
    const char* why = timed_out ? "error: --time-limit reached; " : "error: cancelled; ";
    if (recipe) {
      const std::string m = std::string(why) + "stopped without waiting for the running bakes, which wrote nothing "
                                               "(the finished ones' files stay)\n";
      kiln::exit_once_placing_done(code, m.c_str());
    }
    // Returns once outputs are in place: the bake then ends by itself.
    const std::string m = std::string(why) + "stopped without waiting for the running step, which wrote nothing\n";
    kiln::exit_unless_files_placed(code, m.c_str());
  }).detach();
}

// --time-limit: after `seconds`, the same as a SIGTERM (the bake stops at its next report, the watchdog
// two seconds on), but exit code 124.
void start_time_limit(double seconds) {
  if (!(seconds > 0)) return;
  std::thread([seconds] {
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    timed_out = true;
    interrupted = true;
    sem_post(&interrupt_wake);
  }).detach();
}

// A cancelled bake's exit: 124 and its own line when --time-limit stopped it, else the error as usual.
int cancelled_exit(const kiln::Error& e, double time_limit) {
  if (e.code == kiln::ErrorCode::cancelled && timed_out) {
    std::fprintf(stderr, "error: --time-limit %g s reached; stopped, nothing written\n", time_limit);
    return kExitTimeLimit;
  }
  return report_error(e);
}

template <class E>
std::map<std::string, E> names(std::initializer_list<E> values) {
  std::map<std::string, E> m;
  for (E v : values) m.emplace(std::string(kiln::to_string(v)), v);
  return m;
}

// An option taking one of an enum's names (case-insensitive), its default shown in --help.
template <class E>
CLI::Option* add_choice(CLI::App* app, const std::string& flag, E& target, std::initializer_list<E> values,
                        const std::string& help) {
  std::map<std::string, E> by_name = names(values);
  std::vector<std::string> keys;
  for (E v : values) {
    keys.emplace_back(kiln::to_string(v));
  }
  return app
      ->add_option_function<std::string>(
          flag, [&target, by_name](const std::string& v) { target = by_name.at(v); }, help)
      ->check(CLI::IsMember(keys, CLI::ignore_case))
      ->default_str(std::string(kiln::to_string(target)));
}

bool env_flag(const char* name) {
  const char* v = std::getenv(name);
  return v && *v && std::string(v) != "0";
}

std::string join_args(int argc, char** argv) {
  std::string s;
  for (int i = 0; i < argc; ++i) {
    if (i) s += ' ';
    s += argv[i];
  }
  return s;
}

void print_devices(const std::vector<kiln::DeviceInfo>& devices) {
  for (const kiln::DeviceInfo& d : devices) {
    std::printf("%d: %s\n", d.index, d.name.c_str());
    std::printf("   type %s, driver %s %s, Vulkan %s\n", d.type.c_str(), d.driver_name.c_str(),
                d.driver_info.c_str(), d.api_version.c_str());
    std::printf("   workgroup: %u invocations, size %ux%ux%u, count %ux%ux%u; subgroup size %u\n",
                d.max_workgroup_invocations, d.max_workgroup_size[0], d.max_workgroup_size[1],
                d.max_workgroup_size[2], d.max_workgroup_count[0], d.max_workgroup_count[1],
                d.max_workgroup_count[2], d.subgroup_size);
    std::printf("   storage buffer range %llu MiB, texel buffer %u Mi elements, 2D image side %u, push constants %u "
                "bytes\n",
                static_cast<unsigned long long>(d.max_storage_buffer_range >> 20), d.max_texel_buffer_elements >> 20,
                d.max_image_dimension_2d, d.max_push_constants_size);
    std::printf("   %s\n", d.usable ? "usable" : ("rejected: " + d.rejected_because).c_str());
    if (d.usable)
      std::printf("   solid textures: %s\n",
                  d.shader_float64 ? "yes (shaderFloat64)"
                                   : "no: lacks shaderFloat64, which the noise lattice split needs; --solid and --volume "
                                     "are refused on it");
  }
}

// ---------------------------------------------------------------------------------------------
// kiln eval: a baked normal map against an analytic height (src/normal_eval.h).

struct EvalCommand {
  CLI::App* app = nullptr;
  kiln::NormalEvalRequest request;
  std::filesystem::path tangent_map, object_map, world_map;
  std::string size_text;
  std::string tangent_mode = "auto";
  double height_scale = 0.05;
  kiln::NormalY normal_y = kiln::NormalY::up;
  kiln::Encoding encoding = kiln::Encoding::unorm;
  kiln::Bitangent bitangent = kiln::Bitangent::vertex;
  CLI::Option *height_scale_option = nullptr, *invert_option = nullptr, *normal_y_option = nullptr,
              *encoding_option = nullptr, *bitangent_option = nullptr;
  bool invert_height = false;
  bool json = false;
};

// "N", "WxH" or "NXxNYxNZ": the sides, each an optionally signed decimal integer (one past the int range
// reads as INT_MAX or INT_MIN, which every range check refuses, rather than wrapping round); empty when
// the text is none of them.
std::vector<int> parse_sides(const std::string& text) {
  std::vector<int> sides;
  std::size_t start = 0;
  while (true) {
    const std::size_t end = std::min(text.find_first_of("xX", start), text.size());
    const char* first = text.data() + start;
    const char* last = text.data() + end;
    if (first != last && *first == '+') ++first;  // from_chars takes no plus sign
    long long v = 0;
    const auto [stop, error] = std::from_chars(first, last, v);
    if (first == last || stop != last || (error != std::errc() && error != std::errc::result_out_of_range)) return {};
    if (error == std::errc::result_out_of_range) v = *first == '-' ? INT_MIN : INT_MAX;
    sides.push_back(int(std::clamp<long long>(v, INT_MIN, INT_MAX)));
    if (end == text.size()) return sides;
    start = end + 1;
  }
}

// Parses "N" or "WxH"; false when it is neither.
bool parse_size(const std::string& text, int& width, int& height) {
  const std::vector<int> sides = parse_sides(text);
  if (sides.size() != 1 && sides.size() != 2) return false;
  width = sides.front();
  height = sides.back();
  return true;
}

void add_eval_command(CLI::App& app, EvalCommand& c) {
  c.app = app.add_subcommand("eval", "Measure a baked normal map against an analytic height on a mesh (angles in "
                                     "degrees, docs/cli.md)");
  kiln::NormalEvalRequest& r = c.request;
  c.app->add_option("--mesh", r.mesh_path, "glTF 2.0 mesh the map was baked for")->required()->group("Inputs");
  auto* ts = c.app->add_option("--normal-ts", c.tangent_map, "Tangent-space normal map (EXR, PNG 8/16-bit)")
                 ->group("Inputs");
  auto* os = c.app->add_option("--normal-os", c.object_map,
                               "Object-space normal map (0.5 n + 0.5 in the primitive's own coordinates)")
                 ->group("Inputs");
  auto* ws = c.app->add_option("--normal-ws", c.world_map,
                               "World-space normal map (0.5 n + 0.5, node transforms applied: a --normal-ws bake)")
                 ->group("Inputs");
  ts->excludes(os);
  ts->excludes(ws);
  os->excludes(ws);
  c.app->add_option("--height", r.height, "The height it was baked from: analytic:NAME (sines, sines-hf, bumps, "
                                          "ramp); default: the map's kiln:height")
      ->group("Inputs");
  c.app->add_option("--uv", r.uv_set, "UV set: TEXCOORD_N")->check(CLI::Range(0, 7))->capture_default_str()->group("Inputs");
  c.app->add_option("--node", r.node, "Only the subtree of the node of this name")->group("Inputs");
  c.app->add_option("--tangents", c.tangent_mode, "auto: the mesh's TANGENTs when valid, else MikkTSpace; recompute")
      ->check(CLI::IsMember({"auto", "recompute"}))
      ->capture_default_str()
      ->group("Inputs");
  c.height_scale_option = c.app->add_option("--height-scale", c.height_scale,
                                            "World units per unit of height; default: the map's kiln:heightScale, "
                                            "else 0.05")
                              ->check(kiln::cli::finite_number())->check(CLI::Range(-1e6, 1e6))
                              ->group("Truth");
  c.invert_option = c.app->add_flag("--invert-height", c.invert_height, "The truth uses 1 - h; default: the map's kiln:invertHeight")
                        ->group("Truth");
  c.normal_y_option = add_choice(c.app, "--normal-y", c.normal_y, {kiln::NormalY::up, kiln::NormalY::down},
                                 "Green up or down (stores -y); default: the map's kiln:normalY, else up")
                          ->group("Decode");
  c.encoding_option = add_choice(c.app, "--encoding", c.encoding, {kiln::Encoding::unorm, kiln::Encoding::signed_values},
                                 "unorm: t = 2 rgb - 1; signed: t = rgb; default: the map's kiln:encoding, else unorm")
                          ->group("Decode");
  c.bitangent_option = add_choice(c.app, "--bitangent", c.bitangent, {kiln::Bitangent::vertex, kiln::Bitangent::pixel},
                                  "vertex: B_k = w cross(N_k, T_k) interpolated; pixel: w cross(N, T) per texel; "
                                  "default: the map's kiln:bitangent, else vertex")
                           ->group("Decode");
  c.app->add_option("--size", c.size_text, "Fail unless the map is N x N or W x H texels");
  c.app->add_flag("--json", c.json, "Print JSON");
}

int run_eval_command(EvalCommand& c) {
  kiln::NormalEvalRequest& r = c.request;
  r.recompute_tangents = c.tangent_mode == "recompute";
  r.map_path = !c.object_map.empty() ? c.object_map : !c.world_map.empty() ? c.world_map : c.tangent_map;
  if (r.map_path.empty()) {
    std::fprintf(stderr, "error: no normal map given; pass --normal-ts, --normal-os or --normal-ws FILE\n");
    return kExitUsage;
  }
  if (!c.object_map.empty()) r.space = kiln::NormalSpace::object;
  if (!c.world_map.empty()) r.space = kiln::NormalSpace::world;
  if (!c.tangent_map.empty()) r.space = kiln::NormalSpace::tangent;
  if (!c.size_text.empty() && !parse_size(c.size_text, r.expected_width, r.expected_height)) {
    std::fprintf(stderr, "error: --size %s: expected N or WxH, e.g. --size 2048\n", c.size_text.c_str());
    return kExitUsage;
  }
  if (c.height_scale_option->count()) r.height_scale = c.height_scale;
  if (c.invert_option->count()) r.invert_height = true;
  if (c.normal_y_option->count()) r.normal_y = c.normal_y;
  if (c.encoding_option->count()) r.encoding = c.encoding;
  if (c.bitangent_option->count()) r.bitangent = c.bitangent;
  auto result = kiln::evaluate_normal_map(r);
  if (!result) return report_error(result.error());
  if (c.json) {
    std::printf("%s", kiln::normal_eval_json(*result).c_str());
    return kExitOk;
  }
  const kiln::NormalEvalResult& e = *result;
  std::printf("%s: %dx%d %s-space map on %llu triangles against %s x %g%s\n", e.map.c_str(), e.width, e.height,
              std::string(kiln::to_string(e.decode.space)).c_str(), static_cast<unsigned long long>(e.triangles),
              e.field.c_str(), e.height_scale, e.invert_height ? " (inverted)" : "");
  std::printf("decode: normal-y %s (%s), encoding %s (%s), bitangent %s (%s)\n",
              std::string(kiln::to_string(e.decode.normal_y)).c_str(), e.normal_y_from.c_str(),
              std::string(kiln::to_string(e.decode.encoding)).c_str(), e.encoding_from.c_str(),
              std::string(kiln::to_string(e.decode.bitangent)).c_str(), e.bitangent_from.c_str());
  std::printf("error: mean %.5f deg, p99 %.5f deg, max %.5f deg over %llu texels (%llu uncovered, %llu degenerate) "
              "in %.2f s\n",
              e.stats.error.mean_deg, e.stats.error.p99_deg, e.stats.error.max_deg,
              static_cast<unsigned long long>(e.stats.error.count), static_cast<unsigned long long>(e.stats.uncovered),
              static_cast<unsigned long long>(e.stats.degenerate), e.stats.seconds);
  return kExitOk;
}

// ---------------------------------------------------------------------------------------------
// kiln analytic: an analytic height field as an image, for other tools to bake.

struct AnalyticCommand {
  CLI::App* app = nullptr;
  std::string name;
  std::string size_text = "1024";
  kiln::AnalyticImageRequest request;
};

void add_analytic_command(CLI::App& app, AnalyticCommand& c) {
  c.app = app.add_subcommand("analytic", "Write an analytic height field (docs/conventions.md) sampled at texel "
                                         "centres: float EXR or 16-bit PNG");
  std::vector<std::string> names;
  for (kiln::AnalyticField f : kiln::analytic_fields()) names.emplace_back(kiln::analytic_field_name(f));
  c.app->add_option("FIELD", c.name, "sines, sines-hf, bumps or ramp")->required()->check(CLI::IsMember(names));
  c.app->add_option("--size", c.size_text, "N or WxH texels, each side 1..32768")->capture_default_str();
  c.app->add_option("-o,--output", c.request.output, "OUT.exr (float, channel Y) or OUT.png (16-bit)")->required();
  add_choice(c.app, "--compression", c.request.compression,
             {kiln::Compression::none, kiln::Compression::rle, kiln::Compression::zips, kiln::Compression::zip,
              kiln::Compression::piz},
             "EXR compression");
}

int run_analytic_command(AnalyticCommand& c) {
  if (!parse_size(c.size_text, c.request.width, c.request.height)) {
    std::fprintf(stderr, "error: --size %s: expected N or WxH, e.g. --size 2048\n", c.size_text.c_str());
    return kExitUsage;
  }
  c.request.field = *kiln::parse_analytic_field(c.name);
  auto written = kiln::write_analytic_image(c.request);
  if (!written) return report_error(written.error());
  return kExitOk;
}

// ---------------------------------------------------------------------------------------------
// Solid textures: the option texts of `kiln bake` that need parsing (docs/cli.md, "Solid textures").

struct SolidTexts {
  std::string volume_res, bounds, phase;
  std::vector<std::string> transforms;
};

// Comma-separated finite numbers; false unless exactly `count` (or, when count is 0, any number of) parse.
bool parse_numbers(const std::string& text, std::size_t count, std::vector<double>& out) {
  out.clear();
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t end = std::min(text.find(',', start), text.size());
    const std::string word = text.substr(start, end - start);
    char* stop = nullptr;
    const double v = std::strtod(word.c_str(), &stop);
    if (word.empty() || *stop != '\0' || !std::isfinite(v)) return false;
    out.push_back(v);
    start = end + 1;
  }
  return count == 0 || out.size() == count;
}

// --transform: 16 numbers (row-major 4x4), translate:X,Y,Z, scale:S or scale:X,Y,Z; several compose, the
// first given applied first.
bool parse_transforms(const std::vector<std::string>& texts, std::array<double, 16>& m, std::string& bad) {
  auto multiply = [](const std::array<double, 16>& a, const std::array<double, 16>& b) {  // a * b
    std::array<double, 16> r{};
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        for (int k = 0; k < 4; ++k) r[std::size_t(4 * i + j)] += a[std::size_t(4 * i + k)] * b[std::size_t(4 * k + j)];
    return r;
  };
  for (const std::string& t : texts) {
    std::array<double, 16> step = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    std::vector<double> v;
    if (t.rfind("translate:", 0) == 0) {
      if (!parse_numbers(t.substr(10), 3, v)) return bad = t, false;
      step[3] = v[0], step[7] = v[1], step[11] = v[2];
    } else if (t.rfind("scale:", 0) == 0) {
      if (!parse_numbers(t.substr(6), 0, v) || (v.size() != 1 && v.size() != 3)) return bad = t, false;
      step[0] = v[0], step[5] = v.size() == 3 ? v[1] : v[0], step[10] = v.size() == 3 ? v[2] : v[0];
    } else {
      if (!parse_numbers(t, 16, v)) return bad = t, false;
      std::copy(v.begin(), v.end(), step.begin());
    }
    m = multiply(step, m);
  }
  return true;
}

void add_solid_options(CLI::App* bake, kiln::BakeRequest& request, SolidTexts& texts) {
  const std::string g = "Solid textures";
  kiln::SolidOptions& o = request.solid;
  bake->add_option("--solid", request.solid_path,
                   "Solid texture of the mesh's atlas (.exr): the pattern at each texel's surface point, averaged over "
                   "--samples, padded as --padding says")
      ->group(g);
  bake->add_option("--volume", request.volume_path,
                   "Solid texture of a volume (.exr): slices stacked top to bottom, width Nx, height Ny*Nz; no mesh")
      ->group(g);
  bake->add_option("--volume-res", texts.volume_res, "Voxels N or NXxNYxNZ, each 1..16384, at most 1024^3 in all")->default_str("64")->group(g);
  bake->add_option("--bounds", texts.bounds, "The volume's box x0,y0,z0,x1,y1,z1 (world units, each within "
                                             "+-1e12, x1 != x0 ...; x1 < x0 mirrors); voxel centres x0 + (i + 0.5)(x1 - x0)/Nx")
      ->default_str("0,0,0,1,1,1")
      ->group(g);
  bake->add_option("--pattern", o.pattern,
                   "noise, turbulence, marble, wood, stripes, rings, ramp (docs/conventions.md), or FILE.glsl defining "
                   "float pattern(vec3 p) or vec4 pattern(vec3 p)")
      ->capture_default_str()
      ->group(g);
  bake->add_option("--frequency", o.frequency, "f: the pattern's frequency; -1e6..1e6")->capture_default_str()->group(g);
  bake->add_option("--noise-frequency", o.noise_frequency, "g: the noise frequency of marble and wood; -1e6..1e6")
      ->capture_default_str()
      ->group(g);
  bake->add_option("--phase", texts.phase, "phi x,y,z added to the noise's coordinates after scaling; each within +-1e12")
      ->default_str("0,0,0")
      ->group(g);
  bake->add_option("--amplitude", o.amplitude, "A: the noise's amplitude in marble and wood; -1e6..1e6")
      ->capture_default_str()
      ->group(g);
  bake->add_option("--octaves", o.octaves, "Turbulence octaves, 1..16")->check(CLI::Range(1, 16))->capture_default_str()->group(g);
  bake->add_flag("--abs", o.absolute, "Turbulence sums |noise| (veins at the zero crossings)")->group(g);
  bake->add_option("--colors", o.colors,
                   "Colour table: marble, wood, grey, or FILE (lines 'position r g b [a]', linear RGB); default: none, "
                   "the raw value in channel Y")
      ->group(g);
  add_choice(bake, "--space", o.space, {kiln::SolidSpace::world, kiln::SolidSpace::object},
             "The atlas's pattern coordinates: world, or object (the primitive's own: the pattern moves with it)")
      ->group(g);
  bake->add_option("--transform", texts.transforms,
                   "Applied to the point before the pattern: 16 numbers (row-major 4x4, last row 0,0,0,1; each within "
                   "+-1e12), translate:X,Y,Z, scale:S or scale:X,Y,Z; repeat to compose (the first given applies first)")
      ->group(g);
}

// What is wrong with a malformed text, or "" when every one parses.
std::string apply_solid_texts(const SolidTexts& texts, kiln::BakeRequest& request) {
  std::vector<double> v;
  if (!texts.volume_res.empty()) {
    std::vector<int> n = parse_sides(texts.volume_res);
    if (n.size() == 1) n = {n[0], n[0], n[0]};
    if (n.size() != 3) return "--volume-res " + texts.volume_res + ": expected N or NXxNYxNZ, e.g. 128 or 128x128x64";
    request.volume_resolution = {n[0], n[1], n[2]};
  }
  if (!texts.bounds.empty()) {
    if (!parse_numbers(texts.bounds, 6, v)) return "--bounds " + texts.bounds + ": expected six finite numbers x0,y0,z0,x1,y1,z1";
    std::copy(v.begin(), v.end(), request.volume_bounds.begin());
  }
  if (!texts.phase.empty()) {
    if (!parse_numbers(texts.phase, 3, v)) return "--phase " + texts.phase + ": expected three finite numbers x,y,z";
    std::copy(v.begin(), v.end(), request.solid.phase.begin());
  }
  std::string bad;
  if (!parse_transforms(texts.transforms, request.solid.transform, bad))
    return "--transform " + bad + ": expected 16 finite numbers (row-major 4x4), translate:X,Y,Z, scale:S or scale:X,Y,Z";
  return "";
}

// A warning for each option given that no output of this bake uses (a typo'd output option, a volume
// given --samples), so that a command line does what it reads as. Not an error: one set of options is
// often shared by several bakes of a build.
void warn_unused_options(const CLI::App& bake, const kiln::BakeRequest& r) {
  const bool ts = !r.normal_ts_path.empty();
  const bool normals = ts || !r.normal_os_path.empty() || !r.normal_ws_path.empty();
  const bool atlas = !r.solid_path.empty(), volume = !r.volume_path.empty(), frames = !r.frames_path.empty();
  const bool mesh_out = !r.mesh_out_path.empty();
  const bool texels = normals || atlas || frames;
  const bool mesh = !r.mesh_path.empty() && (texels || mesh_out);
  const bool solid = atlas || volume;
  if (!texels && !volume && !mesh_out) return;  // no output at all: the bake's own error says so
  const std::string& pattern = r.solid.pattern;
  const bool user = kiln::lower_extension(pattern) == ".glsl";
  auto uses = [&](std::initializer_list<const char*> names) {
    return user || std::find(names.begin(), names.end(), pattern) != names.end();
  };
  struct Rule {
    const char* option;
    bool used;
    const char* applies;
  };
  const Rule rules[] = {
      {"--height", normals, "normal maps (--normal-ts, --normal-os, --normal-ws)"},
      {"--height-channel", normals, "normal maps"},
      {"--invert-height", normals, "normal maps"},
      {"--height-scale", normals, "normal maps"},
      {"--filter", normals, "normal maps"},
      {"--wrap", normals, "normal maps"},
      {"--encoding", ts, "tangent-space normal maps (--normal-ts; object- and world-space ones are unorm)"},
      {"--normal-y", ts, "tangent-space normal maps (--normal-ts)"},
      {"--bitangent", ts, "tangent-space normal maps (--normal-ts)"},
      {"--samples", texels, "normal maps, --solid and --frames"},
      {"--padding", texels, "normal maps, --solid and --frames"},
      {"--size", texels, "normal maps, --solid and --frames (a volume's is --volume-res)"},
      {"--uv", mesh, "bakes on a --mesh"},
      {"--node", mesh, "bakes on a --mesh"},
      {"--tangents", mesh && (normals || frames || mesh_out), "normal maps, --frames and --mesh-out on a --mesh"},
      {"--mesh", texels || mesh_out, "normal maps, --solid, --frames and --mesh-out (a --volume reads no mesh)"},
      {"--volume-res", volume, "--volume"},
      {"--bounds", volume, "--volume"},
      {"--space", atlas, "--solid (a volume's points are its --bounds' world units)"},
      {"--pattern", solid, "--solid and --volume"},
      {"--frequency", solid, "--solid and --volume"},
      {"--colors", solid, "--solid and --volume"},
      {"--transform", solid, "--solid and --volume"},
      {"--phase", solid && uses({"noise", "turbulence", "marble", "wood"}), "the noise, turbulence, marble, wood and user patterns"},
      {"--octaves", solid && uses({"turbulence", "marble"}), "the turbulence, marble and user patterns"},
      {"--abs", solid && uses({"turbulence", "marble"}), "the turbulence, marble and user patterns"},
      {"--noise-frequency", solid && uses({"marble", "wood"}), "the marble, wood and user patterns"},
      {"--amplitude", solid && uses({"marble", "wood"}), "the marble, wood and user patterns"},
  };
  for (const Rule& rule : rules)
    if (!rule.used && bake.count(rule.option) > 0)
      std::fprintf(stderr, "warning: %s has no effect on this bake: it applies to %s\n", rule.option, rule.applies);
}

// CLI11's message for a parse error, in kiln's words where CLI11's are its own jargon.
std::string parse_error_text(std::string text) {
  static const std::regex repeated(R"(^(\S+): At Most 1 required but received (\d+)$)");
  if (std::smatch m; std::regex_match(text, m, repeated)) return m[1].str() + " is given " + m[2].str() + " times; give it once";
  return text;
}

// " NAME" of the subcommand the command line names first (its --help lists the options), else "".
std::string subcommand_named(const CLI::App& app, int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    for (const CLI::App* s : app.get_subcommands({}))
      if (s->get_name() == argv[i]) return " " + s->get_name();
  return "";
}

// `--report -` or `--report=-` anywhere on the command line (g_report_to_stdout).
bool report_to_stdout(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "--report=-" || (a == "--report" && i + 1 < argc && std::string_view(argv[i + 1]) == "-")) return true;
  }
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  kiln::skip_vulkan_drivers_without_devices();  // first: before any thread
  g_command_line = join_args(argc, argv);
  g_report_to_stdout = report_to_stdout(argc, argv);
  CLI::App app{"kiln: bakes normal maps, tangent frames and solid textures from glTF meshes and height maps with Vulkan "
                "compute (docs/cli.md)", "kiln"};
  app.require_subcommand(0, 1);
  bool show_version = false;
  app.add_flag("--version", show_version, "Print the versions of kiln, Vulkan, the device drivers, OpenImageIO, "
                                          "OpenEXR and glslang");

  // kiln bake
  kiln::BakeRequest request;
  std::string size_text;
  std::string report_path;
  bool quiet = false;
  CLI::App* bake = app.add_subcommand("bake", "Bake normal maps, tangents and frames from a mesh and a height map, "
                                              "or a solid texture into a mesh's atlas or a volume");
  std::string height_text;
  bake->add_option("--height", height_text,
                   "Height map (EXR, PNG 8/16-bit, TIFF, ...), read as data; or analytic:NAME, a built-in field with "
                   "exact derivatives (sines, sines-hf, bumps, ramp): the report then gives the error against the truth")
      ->group("Inputs");
  bake->add_option("--mesh", request.mesh_path, "glTF 2.0 mesh (.gltf or .glb); without it, the unit quad")
      ->group("Inputs");
  bake->add_option("--uv", request.uv_set, "UV set of the mesh: TEXCOORD_N")
      ->check(CLI::Range(0, 7))
      ->capture_default_str()
      ->group("Inputs");
  bake->add_option("--node", request.node, "Only the subtree of the mesh's node of this name")->group("Inputs");
  std::string tangent_mode = "auto";
  bake->add_option("--tangents", tangent_mode,
                   "auto: use the mesh's TANGENTs when valid, else MikkTSpace; recompute: always MikkTSpace")
      ->check(CLI::IsMember({"auto", "recompute"}))
      ->capture_default_str()
      ->group("Inputs");
  add_choice(bake, "--height-channel", request.height_channel, {kiln::HeightChannel::first, kiln::HeightChannel::r, kiln::HeightChannel::g, kiln::HeightChannel::b,
                 kiln::HeightChannel::a, kiln::HeightChannel::luma}, "Channel holding the height")
      ->group("Inputs");
  bake->add_flag("--invert-height", request.invert_height, "Use 1 - h (dark is high)")->group("Inputs");
  bake->add_option("--max-size", request.max_size, "Largest accepted input side, checked before decoding")
      ->check(CLI::Range(1, 32768))
      ->capture_default_str()
      ->group("Inputs");
  bake->add_option("--normal-ts", request.normal_ts_path,
                   "Tangent-space normal map to write (.exr half/float, or .png 16-bit)")
      ->group("Outputs");
  bake->add_option("--normal-os", request.normal_os_path,
                   "Object-space normal map to write (.exr or .png), in the primitive's own coordinates")
      ->group("Outputs");
  bake->add_option("--normal-ws", request.normal_ws_path,
                   "World-space normal map to write (.exr or .png): node transforms applied, right only where the "
                   "object stays")
      ->group("Outputs");
  bake->add_option("--frames", request.frames_path,
                   "Per-texel world-space P N T and coverage of the mesh's UV atlas (.exr, float)")
      ->group("Outputs");
  bake->add_option("--samples", request.samples, "Sub-texel sample points per texel (a sqrt(N) x sqrt(N) grid): 1, 4, 9 or 16")
      ->check(CLI::IsMember({1, 4, 9, 16}))
      ->capture_default_str()
      ->group("Outputs");
  std::string padding_text = "16";
  bake->add_option("--padding", padding_text,
                   "Background texels filled from the nearest island: K texels 0..4096, or all")
      ->capture_default_str()
      ->group("Outputs");
  bake->add_option("--mesh-out", request.mesh_out_path,
                   "The mesh with MikkTSpace TANGENTs (and flat NORMALs where missing) added, and the baked "
                   "tangent-space map as its normalTexture (.gltf or .glb)")
      ->group("Outputs");
  bake->add_option("--size", size_text, "Output size N or WxH; default: the height map's size (another size samples "
                                        "the derivatives bilinearly), 1024 for an analytic height, --frames or "
                                        "--solid. Each side 1..32768")
      ->group("Outputs");
  add_choice(bake, "--format", request.format, {kiln::PixelFormat::half, kiln::PixelFormat::float32}, "EXR pixel type")
      ->group("Outputs");
  add_choice(bake, "--compression", request.compression, {kiln::Compression::none, kiln::Compression::rle, kiln::Compression::zips, kiln::Compression::zip,
                 kiln::Compression::piz, kiln::Compression::pxr24, kiln::Compression::b44, kiln::Compression::b44a,
                 kiln::Compression::dwaa, kiln::Compression::dwab}, "EXR compression")
      ->group("Outputs");
  bake->add_option("--zip-level", request.zip_level,
                   "deflate level of zip and zips EXR compression (libdeflate): 1 fastest, about the size of "
                   "OpenEXR's own default (a 4096^2 half map: 0.23 s) .. 4 (0.42 s, 3 % smaller) .. 9 smallest "
                   "(5.5 s, 15 % smaller); docs/cli.md")
      ->check(CLI::Range(1, 9))
      ->capture_default_str()
      ->group("Outputs");
  bake->add_option("--report", report_path, "Write a JSON report of the bake (inputs, options, device, stages, "
                                            "files, error figures) to FILE, or - for stdout")
      ->group("Outputs");
  bake->add_option("--height-scale", request.height_scale,
                   "World units of displacement per unit of height (the unit quad is 1 wide)")
      ->check(kiln::cli::finite_number())->check(CLI::Range(-1e6, 1e6))
      ->capture_default_str()
      ->group("Bake");
  add_choice(bake, "--filter", request.filter, {kiln::Filter::central, kiln::Filter::sobel, kiln::Filter::scharr, kiln::Filter::prewitt,
                 kiln::Filter::central4, kiln::Filter::central6},
             "Height derivative stencil (docs/conventions.md); central4/central6: 4th/6th-order wide stencils for "
             "high-frequency heights")
      ->group("Bake");
  add_choice(bake, "--wrap", request.wrap, {kiln::Wrap::repeat, kiln::Wrap::clamp, kiln::Wrap::mirror}, "Texel addressing at the borders")
      ->group("Bake");
  add_choice(bake, "--normal-y", request.normal_y, {kiln::NormalY::up, kiln::NormalY::down}, "Green channel: up (OpenGL, glTF) or down (DirectX: stores -y)")
      ->group("Bake");
  add_choice(bake, "--encoding", request.encoding, {kiln::Encoding::unorm, kiln::Encoding::signed_values}, "unorm: rgb = 0.5 n + 0.5; signed: rgb = n")
      ->group("Bake");
  add_choice(bake, "--bitangent", request.bitangent, {kiln::Bitangent::vertex, kiln::Bitangent::pixel},
             "The engine's bitangent: vertex (glTF, MikkTSpace: w N x T per vertex, interpolated) or pixel "
             "(w N x T of the interpolated N and T)")
      ->group("Bake");
  bake->add_option("--device", request.device, "Vulkan device: index or part of its name (`kiln devices`); "
                                               "default: discrete, then integrated, then CPU")
      ->group("Device");
  bake->add_flag("--validate", request.validate,
                 "Enable the Vulkan validation layer and fail on any message (also KILN_VALIDATE=1)")
      ->group("Device");
  bake->add_option("--tile-width", request.max_tile_width,
                   "Most output texels per tile row; default: the device's image limit")
      ->check(CLI::Range(1, 32768))
      ->group("Advanced");
  bake->add_option("--band-texels", request.max_band_texels,
                   "Output texels per band handed to the writer; default max(262144, 64 rows)")
      ->check(CLI::Range(std::int64_t(1), std::int64_t(1) << 30))
      ->group("Advanced");
  bake->add_flag("--quiet", quiet, "Print nothing but errors");
  // Build pipelines (docs/pipeline.md).
  RecipeCommand recipe_command;
  bool force = false;
  bake->add_option("--recipe", recipe_command.recipe, "Bake every [[bake]] of a TOML recipe in one process on one device")
      ->group("Pipeline");
  bake->add_option("--jobs", recipe_command.jobs, "Recipe bakes in flight (loading and writing overlap device work)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str()
      ->group("Pipeline");
  bake->add_flag("--keep-going", recipe_command.keep_going, "Recipe: after a failed bake, bake the rest")->group("Pipeline");
  double time_limit = 0.0;
  bake->add_option("--time-limit", time_limit,
                   "Seconds after which the bake (or the recipe) stops as if cancelled, nothing of the running work "
                   "written, exit code 124 (a pattern that never ends fails a CI job instead of blocking it); 0: none")
      ->check(kiln::cli::finite_number())->check(CLI::Range(0.0, 1e9))
      ->capture_default_str()
      ->group("Pipeline");
  bake->add_flag("--force", force, "Bake even when every output's kiln:record matches its inputs and options")
      ->group("Pipeline");
  bake->add_option("--depfile", request.depfile_path, "Write a Make-style depfile of every file the bake read")
      ->group("Pipeline");
  SolidTexts solid_texts;
  add_solid_options(bake, request, solid_texts);

  // kiln devices
  bool json_output = false;
  bool devices_validate = false;
  CLI::App* devices = app.add_subcommand("devices", "List the Vulkan devices, their limits, and why any is rejected");
  devices->add_flag("--json", json_output, "Print JSON");
  devices->add_flag("--validate", devices_validate, "Enable the Vulkan validation layer");

  // kiln inspect
  std::string inspect_mesh_path;
  kiln::MeshOptions mesh_options;
  bool inspect_json = false;
  CLI::App* inspect = app.add_subcommand("inspect", "Read a glTF asset as kiln will and list its triangle meshes");
  inspect->add_option("--mesh,mesh", inspect_mesh_path, "glTF 2.0 asset (.gltf or .glb), as --mesh FILE or just FILE")->required();
  inspect->add_option("--uv", mesh_options.uv_set, "UV set: TEXCOORD_N")->check(CLI::Range(0, 7))->capture_default_str();
  inspect->add_option("--node", mesh_options.node, "Only the subtree of the node of this name");
  inspect->add_flag("--json", inspect_json, "Print JSON");

  // kiln bench
  kiln::BenchOptions bench_options;
  std::string bench_out = "bench-out";
  CLI::App* bench = app.add_subcommand("bench", "Measure run time against error (docs/benchmarks.md)");
  bench->add_flag("--quick", bench_options.quick, "A short suite (under a minute on 2 cores)");
  bench->add_flag("--full", bench_options.full, "Add the 16384x16384 bake (wall time, peak memory)");
  bench->add_option("--out", bench_out, "Folder for inputs, outputs and results (bench.json, bench.csv)")
      ->capture_default_str();
  bench->add_option("--device", bench_options.device, "Vulkan device: index or part of its name");
  bench->add_flag("--validate", bench_options.validate, "Enable the Vulkan validation layer");
  bench->add_flag("!--no-blender", bench_options.blender,
                  "Leave Blender out of the Pareto planes even when `blender` is on PATH");
  bench->add_option("--compare", bench_options.compare,
                    "A former run's bench.json: mark every configuration slower (beyond the noise measured) or "
                    "less accurate; exit 6 when any is")
      ->check(CLI::ExistingFile);
  bench->add_option("--only", bench_options.only,
                    "Run only these sections (comma-separated): compute, filters, tangents, frames, normals, "
                    "big-normals (also run by normals), solid, pareto, skips, png");

  EvalCommand eval_command;
  add_eval_command(app, eval_command);
  AnalyticCommand analytic_command;
  add_analytic_command(app, analytic_command);
  kiln::cli::CompareCommand compare_command(app);
  const auto preview_commands = add_preview_commands(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    refuse(parse_error_text(e.what()));
    std::fprintf(stderr, "       run `kiln%s --help` for the options\n", subcommand_named(app, argc, argv).c_str());
    return kExitUsage;
  }

  if (show_version) {
    kiln::VersionInfo v = kiln::version_info();
    std::printf("kiln %s\n", v.kiln.c_str());
    std::printf("Vulkan loader %s, headers %s\n", v.vulkan_loader.c_str(), v.vulkan_headers.c_str());
    for (const std::string& d : v.drivers) std::printf("device %s\n", d.c_str());
    std::printf("OpenImageIO %s\nOpenEXR %s\nglslang %s\n", v.openimageio.c_str(), v.openexr.c_str(),
                v.glslang.c_str());
    return kExitOk;
  }

  if (*eval_command.app) return run_eval_command(eval_command);
  if (*analytic_command.app) return run_analytic_command(analytic_command);
  if (compare_command.selected()) return compare_command.run();
  if (const int code = run_preview_commands(*preview_commands); code >= 0) return code;

  if (*devices) {
    auto list = kiln::list_devices(devices_validate || env_flag("KILN_VALIDATE"));
    if (!list) return report_error(list.error());
    if (json_output) {
      std::printf("%s", kiln::devices_json(*list).c_str());
    } else {
      print_devices(*list);
    }
    return kExitOk;
  }

  if (*inspect) {
    auto info = kiln::inspect_mesh(inspect_mesh_path, mesh_options);
    if (!info) return report_error(info.error());
    if (inspect_json) {
      std::printf("%s", kiln::mesh_info_json(*info).c_str());
      return kExitOk;
    }
    std::printf("%s: %llu triangles in %zu primitive%s\n", info->file.c_str(),
                static_cast<unsigned long long>(info->triangles), info->primitives.size(),
                info->primitives.size() == 1 ? "" : "s");
    for (const kiln::PrimitiveInfo& p : info->primitives)
      std::printf("  mesh %d primitive %d (node %d %s): %s, %llu vertices, %llu triangles%s%s\n", p.mesh, p.primitive,
                  p.node, p.node_name.c_str(), p.mode.c_str(), static_cast<unsigned long long>(p.vertices),
                  static_cast<unsigned long long>(p.triangles), p.has_normals ? ", normals" : ", flat normals",
                  p.has_tangents ? ", tangents" : "");
    for (const std::string& n : info->notes) std::printf("  note: %s\n", n.c_str());
    return kExitOk;
  }

  if (*bench) {
    bench_options.work_dir = bench_out;
    bench_options.kiln_exe = "/proc/self/exe";
    bench_options.validate = bench_options.validate || env_flag("KILN_VALIDATE");
    std::printf("%-40s %-28s %9s %10s %10s %10s %10s  %s\n", "case", "configuration", "seconds", "Mtexel/s",
                "mean deg", "p99 deg", "max deg", "note");
    auto result = kiln::run_bench(bench_options, [](const kiln::BenchRow& r) {
      std::printf("%-40s %-28s %9.3f %10.1f %10.5f %10.5f %10.5f  %s\n", r.name.c_str(), r.config.c_str(), r.seconds,
                  r.mtexel_per_s, r.error.mean_deg, r.error.p99_deg, r.error.max_deg, r.note.c_str());
      std::fflush(stdout);
    });
    if (!result) return report_error(result.error());
    for (const std::string& line : result->summary) std::printf("%s\n", line.c_str());
    std::printf("machine: %s\nresults: %s/bench.json, %s/bench.csv\n", result->machine.c_str(), bench_out.c_str(),
                bench_out.c_str());
    return result->regressions > 0 ? kExitRegression : kExitOk;
  }

  if (!*bake) {
    std::printf("%s", app.help().c_str());
    return kExitUsage;
  }
  if (!recipe_command.recipe.empty()) {
    for (const CLI::Option* o : bake->get_options()) {
      static const std::set<std::string> process = {"--recipe", "--jobs",   "--keep-going", "--force",
                                                    "--depfile", "--report", "--device",     "--validate",
                                                    "--quiet",  "--help",   "--time-limit"};
      if (o->count() && !process.count(o->get_name()))
        return refuse(o->get_name() + ": with --recipe, bake options go into the recipe (docs/pipeline.md)");
    }
    recipe_command.force = force;
    recipe_command.quiet = quiet;
    recipe_command.validate = request.validate || env_flag("KILN_VALIDATE");
    recipe_command.device = request.device;
    recipe_command.report_path = report_path;
    recipe_command.depfile = request.depfile_path;
    // Cancellation as for one bake: running bakes stop at their next report, none starts, and the
    // watchdog ends a step that reports nothing (exit 130, nothing but the finished bakes' files).
    start_cancel_watchdog(true);
    std::signal(SIGINT, on_interrupt);
    std::signal(SIGTERM, on_interrupt);
    start_time_limit(time_limit);
    recipe_command.keep_running = [] { return !interrupted.load(); };
    const int code = run_recipe_command(recipe_command, exit_code);
    if (code == kExitCancelled && timed_out) {
      std::fprintf(stderr, "error: --time-limit %g s reached\n", time_limit);
      return kExitTimeLimit;
    }
    return code;
  }
  request.incremental = !force;

  if (!size_text.empty()) {
    int w = 0, h = 0;  // --size N: square
    if (!parse_size(size_text, w, h))
      return refuse("--size " + size_text + ": expected N or WxH, e.g. --size 2048 or --size 2048x1024");
    if (w < 1 || h < 1)  // 0 would read as "not given" (the height map's size) further on
      return refuse("--size " + size_text + ": each side must be within [1, 32768]");
    request.output_width = w;
    request.output_height = h;
  }
  if (height_text.rfind("analytic:", 0) == 0) {
    request.analytic_height = height_text.substr(9);
  } else {
    request.height_path = height_text;
  }
  request.validate = request.validate || env_flag("KILN_VALIDATE");
  request.recompute_tangents = tangent_mode == "recompute";
  if (padding_text == "all") {
    request.padding = -1;
  } else {
    char* end = nullptr;
    const long k = std::strtol(padding_text.c_str(), &end, 10);
    if (padding_text.empty() || *end != '\0' || k < 0 || k > 4096)
      return refuse("--padding " + padding_text + ": expected a number of texels 0..4096, or all");
    request.padding = int(k);
  }
  request.command_line = g_command_line;
  if (const std::string bad = apply_solid_texts(solid_texts, request); !bad.empty()) return refuse(bad);
  if (!quiet) warn_unused_options(*bake, request);

  start_cancel_watchdog();
  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
  start_time_limit(time_limit);
  const bool show_progress = !quiet && isatty(STDERR_FILENO);
  kiln::ProgressFn progress = [&](std::string_view stage, double fraction) {
    if (show_progress) {
      std::fprintf(stderr, "\r\033[Kkiln: %-14.*s %3d%%", int(stage.size()), stage.data(), int(fraction * 100));
      if (fraction >= 1.0) std::fprintf(stderr, "\r\033[K");
      std::fflush(stderr);
    }
    return !interrupted.load();
  };

  request.report_path = report_path;
  auto result = kiln::bake(request, progress);
  if (show_progress) std::fprintf(stderr, "\r\033[K");
  if (!result) {
    // A failed bake still leaves an account for machines: on stdout for `--report -`, in the file but for
    // a refused request (exit 2), whose --report may be the very path that was refused (one of the
    // inputs, another output).
    if (report_path == "-")
      std::printf("%s", kiln::error_report_json(result.error(), request.command_line).c_str());
    else if (!report_path.empty() && result.error().code != kiln::ErrorCode::usage)
      (void)kiln::write_file_atomically(report_path, kiln::error_report_json(result.error(), request.command_line));
    return cancelled_exit(result.error(), time_limit);
  }
  for (const std::string& m : result->validation_messages)
    std::fprintf(stderr, "warning: vulkan validation: %s\n", m.c_str());

  const std::string json = kiln::report_json(*result);
  if (report_path == "-") {
    std::printf("%s", json.c_str());
  } else if (!report_path.empty()) {
    auto written = kiln::write_file_atomically(report_path, json);
    if (!written) return report_error(written.error());
  }
  if (!quiet && report_path != "-" && result->up_to_date) {
    std::string names;
    for (const std::filesystem::path& p : {request.normal_ts_path, request.normal_os_path, request.normal_ws_path,
                                           request.frames_path,
                                           request.solid_path, request.volume_path, request.mesh_out_path})
      if (!p.empty()) names += (names.empty() ? "" : ", ") + p.string();
    std::printf("kiln: nothing to do: %s up to date (%s; --force bakes anyway)\n", names.c_str(),
                result->incremental_reason.c_str());
  }
  if (!quiet && report_path != "-") {
    for (const kiln::OutputReport& o : result->outputs) {
      if (o.role == "mesh") {
        const kiln::MeshReport& m = *result->mesh;
        std::printf("kiln: wrote %s (%llu triangles, %llu primitives: %llu with MikkTSpace tangents, %llu with "
                    "their own) in %.2f s\n",
                    o.path.c_str(), static_cast<unsigned long long>(m.triangles),
                    static_cast<unsigned long long>(m.primitives), static_cast<unsigned long long>(m.primitives_generated),
                    static_cast<unsigned long long>(m.primitives_with_valid_tangents), result->seconds);
        continue;
      }
      if (o.role == "solid" || o.role == "volume") {
        std::printf("kiln: wrote %s (%dx%d %s %s %s, pattern %s, %.1f MiB) in %.2f s on %s", o.path.c_str(), o.width,
                    o.height, o.channels.c_str(), o.pixel_type.c_str(), o.compression.c_str(), o.pattern.c_str(),
                    double(o.bytes) / (1 << 20), result->seconds, result->device.name.c_str());
        if (o.solid_error) {
          const kiln::OutputReport::ValueError& e = *o.solid_error;
          std::printf("; against the CPU reference: max %.3g, mean %.3g over %llu values", e.max_abs, e.mean_abs,
                      static_cast<unsigned long long>(e.count));
          if (e.stored != "float")  // the file's values differ from the device's
            std::printf(" (as the file stores them, %s: max %.3g, mean %.3g)", e.stored.c_str(), e.file_max_abs,
                        e.file_mean_abs);
        }
        std::printf("\n");
        continue;
      }
      if (o.role == "frames") {
        std::printf("kiln: wrote %s (%dx%d float frames, %.1f MiB, %d tiles rasterized) in %.2f s on %s\n",
                    o.path.c_str(), o.width, o.height, double(o.bytes) / (1 << 20), result->tiles, result->seconds,
                    result->device.name.c_str());
        continue;
      }
      std::printf("kiln: wrote %s (%dx%d %s %s, %.1f MiB) in %.2f s on %s; file loss: mean %.4f deg, "
                  "p99 %.4f deg, max %.4f deg\n",
                  o.path.c_str(), o.width, o.height, o.pixel_type.c_str(), o.compression.c_str(),
                  double(o.bytes) / (1 << 20), result->seconds, result->device.name.c_str(), o.file_loss.mean_deg,
                  o.file_loss.p99_deg, o.file_loss.max_deg);
      if (o.discretization)
        std::printf("      filter discretization (vs 8th-order stencil): mean %.4f deg, p99 %.4f deg, max %.4f deg\n",
                    o.discretization->mean_deg, o.discretization->p99_deg, o.discretization->max_deg);
      if (o.analytic_error)
        std::printf("      against the analytic truth: mean %.4f deg, p99 %.4f deg, max %.4f deg\n",
                    o.analytic_error->mean_deg, o.analytic_error->p99_deg, o.analytic_error->max_deg);
      if (o.singular_texels)
        std::printf("      %llu texels kept the smooth normal (singular frame or bump determinant)\n",
                    static_cast<unsigned long long>(o.singular_texels));
    }
  }
  if (request.validate && !result->validation_messages.empty()) {
    std::fprintf(stderr, "error: the Vulkan validation layer reported %zu message(s); this is a bug in kiln\n",
                 result->validation_messages.size());
    return kExitDevice;
  }
  return kExitOk;
}
