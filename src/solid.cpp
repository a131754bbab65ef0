// solid: solid textures on the device (volumes and mesh atlases) and kiln's CPU evaluation of the same
// definitions in double (docs/conventions.md, "Solid textures"; Perlin 2002 for the noise).
#include "solid.h"
#include "bake_record.h"

#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>

#include <algorithm>
#include <bit>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <numbers>
#include <sstream>

#include <Imath/half.h>

#include "exr_writer.h"
#include "image_read.h"
#include "failure.h"
#include "half_bits.h"
#include "hash.h"
#include "kiln_version.h"
#include "layouts.h"
#include "shaders.h"
#include "solid_layout.h"
#include "file_names.h"
#include "stopwatch.h"

namespace kiln {
namespace {


// Perlin's reference permutation (Perlin 2002, ImprovedNoise.java).
constexpr int kPerm[256] = {
    151, 160, 137, 91,  90,  15,  131, 13,  201, 95,  96,  53,  194, 233, 7,   225, 140, 36,  103, 30,  69,  142,
    8,   99,  37,  240, 21,  10,  23,  190, 6,   148, 247, 120, 234, 75,  0,   26,  197, 62,  94,  252, 219, 203,
    117, 35,  11,  32,  57,  177, 33,  88,  237, 149, 56,  87,  174, 20,  125, 136, 171, 168, 68,  175, 74,  165,
    71,  134, 139, 48,  27,  166, 77,  146, 158, 231, 83,  111, 229, 122, 60,  211, 133, 230, 220, 105, 92,  41,
    55,  46,  245, 40,  244, 102, 143, 54,  65,  25,  63,  161, 1,   216, 80,  73,  209, 76,  132, 187, 208, 89,
    18,  169, 200, 196, 135, 130, 116, 188, 159, 86,  164, 100, 109, 198, 173, 186, 3,   64,  52,  217, 226, 250,
    124, 123, 5,   202, 38,  147, 118, 126, 255, 82,  85,  212, 207, 206, 59,  227, 47,  16,  58,  17,  182, 189,
    28,  42,  223, 183, 170, 213, 119, 248, 152, 2,   44,  154, 163, 70,  221, 153, 101, 155, 167, 43,  172, 9,
    129, 22,  39,  253, 19,  98,  108, 110, 79,  113, 224, 232, 178, 185, 112, 104, 218, 246, 97,  228, 251, 34,
    242, 193, 238, 210, 144, 12,  191, 179, 162, 241, 81,  51,  145, 235, 249, 14,  239, 107, 49,  192, 214, 31,
    181, 199, 106, 157, 184, 84,  204, 176, 115, 121, 50,  45,  127, 4,   150, 254, 138, 236, 205, 93,  222, 114,
    67,  29,  24,  72,  243, 141, 128, 195, 78,  66,  215, 61,  156, 180};

int perm(int i) { return kPerm[i & 255]; }
double fade(double t) { return t * t * t * (t * (t * 6 - 15) + 10); }
double lerp(double t, double a, double b) { return a + t * (b - a); }
// Perlin's grad(): u + v by the hash's low 4 bits h, u = x (h < 8) or y, v = y (h < 4), x (12, 14) or z,
// each negated by bit 0 and bit 1. As a table of the directions: the same sums exactly (the zero term
// adds a zero), without the branches, which the check's points, hashing at random, mispredicted so
// often that they made it 4x slower.
constexpr double kGradient[16][3] = {{1, 1, 0},  {-1, 1, 0},  {1, -1, 0}, {-1, -1, 0}, {1, 0, 1},   {-1, 0, 1},
                                     {1, 0, -1}, {-1, 0, -1}, {0, 1, 1},  {0, -1, 1},  {0, 1, -1},  {0, -1, -1},
                                     {1, 1, 0},  {0, -1, 1},  {-1, 1, 0}, {0, -1, -1}};
double grad(int hash, double x, double y, double z) {
  const double* g = kGradient[hash & 15];
  return g[0] * x + g[1] * y + g[2] * z;
}

// The lattice cell modulo 256 of floor(x), exactly for |x| < 2^53.
int cell(double fl) { return int(fl - 256.0 * std::floor(fl / 256.0)); }

double turbulence_cpu(const SolidOptions& o, const glm::dvec3& p, double g) {
  double sum = 0.0, scale = g, weight = 1.0;
  for (int i = 1; i <= o.octaves; ++i) {
    scale *= 2.0;
    weight *= 0.5;
    const glm::dvec3 q = scale * p + glm::dvec3(o.phase[0], o.phase[1], o.phase[2]);
    const double n = perlin_noise_cpu(q.x, q.y, q.z);
    sum += weight * (o.absolute ? std::fabs(n) : n);
  }
  return sum;
}

double parity(double x) {
  const double k = std::floor(x);
  return k - 2.0 * std::floor(k / 2.0);
}

double raw_value_cpu(const ResolvedSolid& s, const glm::dvec3& p) {
  const SolidOptions& o = s.options;
  const double f = o.frequency;
  const glm::dvec3 phase(o.phase[0], o.phase[1], o.phase[2]);
  switch (s.pattern_id) {
    case KILN_PATTERN_NOISE: {
      const glm::dvec3 q = f * p + phase;
      return perlin_noise_cpu(q.x, q.y, q.z);
    }
    case KILN_PATTERN_TURBULENCE: return turbulence_cpu(o, p, f);
    case KILN_PATTERN_MARBLE: return std::sin(f * p.x + o.amplitude * turbulence_cpu(o, p, o.noise_frequency));
    case KILN_PATTERN_WOOD: {
      const glm::dvec3 q = o.noise_frequency * p + phase;
      const double v = f * (p.x * p.x + p.y * p.y) + o.amplitude * perlin_noise_cpu(q.x, q.y, q.z);
      return v - std::floor(v);
    }
    case KILN_PATTERN_STRIPES: return parity(f * p.z);
    case KILN_PATTERN_RINGS: return parity(f * std::sqrt(p.x * p.x + p.y * p.y));
    case KILN_PATTERN_RAMP: {
      const double v = f * p.x;
      return v - std::floor(v);
    }
    default: return 0.0;
  }
}

std::array<double, 4> color_cpu(const ResolvedSolid& s, double v) {
  const double t = s.signed_value ? 0.5 * (v + 1.0) : v;
  const std::vector<ColorEntry>& c = s.colors;
  if (t <= c.front().position) return c.front().rgba;
  for (std::size_t k = 1; k < c.size(); ++k) {
    if (t <= c[k].position) {
      const double span = c[k].position - c[k - 1].position;
      if (!(span > 0)) return c[k].rgba;
      const double w = (t - c[k - 1].position) / span;
      std::array<double, 4> out{};
      for (int i = 0; i < 4; ++i) out[std::size_t(i)] = lerp(w, c[k - 1].rgba[std::size_t(i)], c[k].rgba[std::size_t(i)]);
      return out;
    }
  }
  return c.back().rgba;
}

void push_double(std::vector<SpecializationConstant>& out, std::uint32_t id, double value) {
  const std::uint64_t bits = std::bit_cast<std::uint64_t>(value);
  out.push_back({id, std::uint32_t(bits & 0xffffffffu)});
  out.push_back({id + 1, std::uint32_t(bits >> 32)});
}

int pattern_id(const std::string& name) {
  static const std::pair<const char*, int> names[] = {
      {"noise", KILN_PATTERN_NOISE},   {"turbulence", KILN_PATTERN_TURBULENCE}, {"marble", KILN_PATTERN_MARBLE},
      {"wood", KILN_PATTERN_WOOD},     {"stripes", KILN_PATTERN_STRIPES},       {"rings", KILN_PATTERN_RINGS},
      {"ramp", KILN_PATTERN_RAMP}};
  for (auto [n, id] : names)
    if (name == n) return id;
  return -1;
}

bool ends_with_glsl(const std::string& s) {
  const std::filesystem::path p(s);
  return lower_extension(p) == ".glsl" && p.stem() != "";
}

// The text without the UTF-8 byte order mark some editors put at its start.
std::string without_bom(std::string text) {
  if (text.starts_with("\xEF\xBB\xBF")) text.erase(0, 3);
  return text;
}

std::string read_text_file(const std::filesystem::path& path, std::size_t max_bytes) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) fail(ErrorCode::input, path.string(), "cannot be read (" + ec.message() + ")");
  if (size > max_bytes)
    fail(ErrorCode::input, path.string(), "is " + std::to_string(size) + " bytes; at most " +
                                              std::to_string(max_bytes) + " are accepted");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(ErrorCode::input, path.string(), "cannot be opened");
  note_input_file(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

glm::dmat4 transform_matrix(const SolidOptions& o) {
  glm::dmat4 m(1.0);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m[c][r] = o.transform[std::size_t(4 * r + c)];  // row-major in, glm column-major
  return m;
}

std::string number_text(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace

double perlin_noise_cpu(double x, double y, double z) {
  const double fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
  const int X = cell(fx), Y = cell(fy), Z = cell(fz);
  x -= fx;
  y -= fy;
  z -= fz;
  const double u = fade(x), v = fade(y), w = fade(z);
  const int A = perm(X) + Y, AA = perm(A) + Z, AB = perm(A + 1) + Z;
  const int B = perm(X + 1) + Y, BA = perm(B) + Z, BB = perm(B + 1) + Z;
  return lerp(w,
              lerp(v, lerp(u, grad(perm(AA), x, y, z), grad(perm(BA), x - 1, y, z)),
                   lerp(u, grad(perm(AB), x, y - 1, z), grad(perm(BB), x - 1, y - 1, z))),
              lerp(v, lerp(u, grad(perm(AA + 1), x, y, z - 1), grad(perm(BA + 1), x - 1, y, z - 1)),
                   lerp(u, grad(perm(AB + 1), x, y - 1, z - 1), grad(perm(BB + 1), x - 1, y - 1, z - 1))));
}

std::array<double, 4> solid_value_cpu(const ResolvedSolid& s, const glm::dvec3& p) {
  const double v = raw_value_cpu(s, p);
  if (s.colors.empty()) return {v, 0.0, 0.0, 0.0};
  return color_cpu(s, v);
}

void ValueErrorAccumulator::add(double device, double cpu) {
  const double e = std::fabs(device - cpu);
  max_abs = std::max(max_abs, std::isfinite(e) ? e : INFINITY);
  sum_abs += e;
  ++count;
}

OutputReport::ValueError ValueErrorAccumulator::figure() const {
  OutputReport::ValueError f;
  f.max_abs = max_abs;
  f.mean_abs = count ? sum_abs / double(count) : 0.0;
  f.count = count;
  return f;
}

bool lossy_compression(Compression compression, PixelFormat format) {
  switch (compression) {
    case Compression::b44:
    case Compression::b44a:
    case Compression::dwaa:
    case Compression::dwab:
      return true;
    case Compression::pxr24:  // keeps 24 of a float's 32 bits, a half's 16
      return format == PixelFormat::float32;
    default:
      return false;
  }
}

OutputReport::ValueError solid_error_figure(std::vector<SolidCheck> checks, std::size_t channels, PixelFormat format,
                                            Compression compression, const std::filesystem::path* written) {
  ValueErrorAccumulator device, file;
  for (const SolidCheck& c : checks)
    for (std::size_t k = 0; k < channels; ++k) device.add(c.device[k], c.cpu[k]);
  OutputReport::ValueError e = device.figure();
  e.stored = std::string(to_string(format));
  if (!written) {  // the file holds the device's floats, or their halves (rounded to nearest even)
    for (const SolidCheck& c : checks)
      for (std::size_t k = 0; k < channels; ++k) {
        const double stored = format == PixelFormat::half ? double(float(Imath::half(c.written[k]))) : c.written[k];
        file.add(c.device[k] + (stored - c.written[k]), c.cpu[k]);
      }
  } else {  // read back, in bands of rows in increasing order
    e.stored += ", " + std::string(to_string(compression)) + " (read back)";
    std::sort(checks.begin(), checks.end(), [](const SolidCheck& a, const SolidCheck& b) { return a.texel < b.texel; });
    const std::unique_ptr<ImageReader> image = open_exr_image(*written, "solid texture");
    const ImageHeader& h = image->header();
    if (h.channels.size() != channels || h.width < 1)
      fail(ErrorCode::internal, written->string(), "the written file reads back with other channels");
    const std::uint64_t width = std::uint64_t(h.width);
    constexpr int kBand = 64;
    std::vector<float> rows;
    int band_y0 = -1;
    for (const SolidCheck& c : checks) {
      const int y = int(c.texel / width);
      if (band_y0 < 0 || y >= band_y0 + kBand) {
        band_y0 = y;
        const int count = std::min(kBand, h.height - y);
        rows.resize(std::size_t(count) * std::size_t(width) * channels);
        image->read_rows(y, count, 0, int(channels), rows.data());
      }
      const float* t = &rows[(std::uint64_t(y - band_y0) * width + c.texel % width) * channels];
      for (std::size_t k = 0; k < channels; ++k) file.add(c.device[k] + (double(t[k]) - c.written[k]), c.cpu[k]);
    }
  }
  const OutputReport::ValueError f = file.figure();
  e.file_max_abs = f.max_abs;
  e.file_mean_abs = f.mean_abs;
  return e;
}

std::vector<ColorEntry> builtin_color_table(const std::string& name) {
  // Linear RGB. grey: black to white. marble: dark veins (where the sine is low) into off-white stone.
  // wood: the course notes' woodmap, brown earlywood (0) to tan latewood (1).
  if (name == "grey") return {{0.0, {0, 0, 0, 1}}, {1.0, {1, 1, 1, 1}}};
  if (name == "marble")
    return {{0.0, {0.05, 0.05, 0.07, 1}}, {0.25, {0.35, 0.33, 0.33, 1}}, {0.5, {0.75, 0.73, 0.70, 1}},
            {1.0, {0.93, 0.92, 0.90, 1}}};
  if (name == "wood") return {{0.0, {0.24, 0.11, 0.04, 1}}, {1.0, {0.70, 0.47, 0.25, 1}}};
  return {};
}

std::vector<ColorEntry> parse_color_table(const std::string& text, const std::string& file, bool& has_alpha) {
  std::vector<ColorEntry> out;
  int width = 0;
  std::istringstream lines(text);
  std::string line;
  int line_number = 0;
  while (std::getline(lines, line)) {
    ++line_number;
    const std::string where = file + ":" + std::to_string(line_number);
    if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    for (char& c : line)
      if (c == ',' || c == '\t' || c == '\r') c = ' ';
    std::vector<double> numbers;
    std::istringstream words(line);
    std::string word;
    while (words >> word) {
      double v = 0.0;
      const auto [end, ec] = std::from_chars(word.data(), word.data() + word.size(), v);
      // Finite as the float the device holds (1e39 is a finite double and an infinite float).
      if (ec != std::errc() || end != word.data() + word.size() || !std::isfinite(float(v)))
        fail(ErrorCode::input, where,
             "'" + word + "' is not a finite number (as a 32-bit float); a line is: position r g b [a]");
      numbers.push_back(v);
    }
    if (numbers.empty()) continue;
    if (numbers.size() != 4 && numbers.size() != 5)
      fail(ErrorCode::input, where, "has " + std::to_string(numbers.size()) + " numbers; a line is: position r g b [a]");
    if (width == 0) width = int(numbers.size());
    if (int(numbers.size()) != width)
      fail(ErrorCode::input, where, "every line needs the same count of numbers (all RGB or all RGBA)");
    ColorEntry e;
    e.position = numbers[0];
    if (e.position < 0.0 || e.position > 1.0) fail(ErrorCode::input, where, "positions must be within [0, 1]");
    if (!out.empty() && e.position < out.back().position)
      fail(ErrorCode::input, where, "positions must be in ascending order");
    for (std::size_t i = 1; i < numbers.size(); ++i) e.rgba[i - 1] = numbers[i];
    out.push_back(e);
    if (out.size() > KILN_SOLID_MAX_COLORS)
      fail(ErrorCode::input, file, "has more than " + std::to_string(KILN_SOLID_MAX_COLORS) + " colours");
  }
  if (out.empty()) fail(ErrorCode::input, file, "holds no colours; a line is: position r g b [a]");
  has_alpha = width == 5;
  return out;
}

ResolvedSolid resolve_solid(const SolidOptions& o, std::span<const SolidTarget> targets) {
  ResolvedSolid s;
  s.options = o;
  auto finite_within = [](double v, double limit) { return std::isfinite(v) && std::fabs(v) <= limit; };
  if (!finite_within(o.frequency, 1e6)) fail(ErrorCode::usage, "", "--frequency must be finite and within [-1e6, 1e6]");
  if (!finite_within(o.noise_frequency, 1e6))
    fail(ErrorCode::usage, "", "--noise-frequency must be finite and within [-1e6, 1e6]");
  if (!finite_within(o.amplitude, 1e6)) fail(ErrorCode::usage, "", "--amplitude must be finite and within [-1e6, 1e6]");
  for (double v : o.phase)
    if (!finite_within(v, 1e12)) fail(ErrorCode::usage, "", "--phase must be three finite numbers within [-1e12, 1e12]");
  for (double v : o.transform)
    if (!finite_within(v, 1e12)) fail(ErrorCode::usage, "", "--transform must hold finite numbers within [-1e12, 1e12]");
  // An affine transform: a last row other than 0,0,0,1 would be ignored (p' = M (p, 1) keeps x y z), and is
  // most often a column-major matrix (glTF's, many tools' order) given as it is stored.
  if (o.transform[12] != 0.0 || o.transform[13] != 0.0 || o.transform[14] != 0.0 || o.transform[15] != 1.0) {
    std::string row;
    for (std::size_t i = 12; i < 16; ++i) row += (i > 12 ? "," : "") + number_text(o.transform[i]);
    fail(ErrorCode::usage, "",
         "--transform's last row is " + row +
             "; its 16 numbers are read row by row and the last row must be 0,0,0,1 (an affine transform). A "
             "column-major matrix, as glTF stores one, has its translation there: give its transpose");
  }
  if (o.octaves < 1 || o.octaves > 16) fail(ErrorCode::usage, "", "--octaves must be within [1, 16]");

  s.pattern_id = pattern_id(o.pattern);
  if (s.pattern_id < 0) {
    if (!ends_with_glsl(o.pattern)) {
      std::error_code ec;
      if (std::filesystem::is_regular_file(o.pattern, ec))
        fail(ErrorCode::usage, o.pattern,
             "is not a built-in pattern, and a user pattern's file name ends in .glsl (kiln compiles it as GLSL); "
             "rename it");
      fail(ErrorCode::usage, "",
           "unknown pattern '" + o.pattern +
               "'; the built-in patterns are noise, turbulence, marble, wood, stripes, rings, ramp, or give a FILE.glsl");
    }
    s.pattern_id = KILN_PATTERN_USER;
    s.user.name = o.pattern;
    const std::string source = without_bom(read_text_file(o.pattern, 1 << 20));
    if (const std::string why = check_user_pattern(o.pattern, source); !why.empty()) fail(ErrorCode::input, "", why);
    for (SolidTarget t : targets) {
      UserPatternCode code = compile_user_pattern(o.pattern, source, t);
      s.user.rgba = code.rgba;
      (t == SolidTarget::atlas ? s.user.atlas : s.user.volume) = std::move(code.spirv);
    }
  }
  s.pattern_name = s.pattern_id == KILN_PATTERN_USER ? std::filesystem::path(o.pattern).filename().string() : o.pattern;
  s.signed_value = s.pattern_id == KILN_PATTERN_NOISE || s.pattern_id == KILN_PATTERN_MARBLE ||
                   (s.pattern_id == KILN_PATTERN_TURBULENCE && !o.absolute);

  if (!o.colors.empty()) {
    s.colors = builtin_color_table(o.colors);
    s.colors_name = o.colors;
    if (s.colors.empty()) {
      std::error_code ec;
      if (!std::filesystem::exists(o.colors, ec))
        fail(ErrorCode::usage, "",
             "--colors " + o.colors +
                 ": neither a built-in colour table (grey, marble, wood: lower case) nor a file; give one of "
                 "those or a table FILE (docs/conventions.md, \"Colour tables\")");
      s.colors = parse_color_table(without_bom(read_text_file(o.colors, 1 << 20)), o.colors, s.table_alpha);
      s.colors_name = std::filesystem::path(o.colors).filename().string();
    }
    if (s.user.rgba) fail(ErrorCode::usage, "", "--colors: the pattern " + o.pattern + " gives colours itself (vec4)");
  }
  s.channels = s.user.rgba || s.table_alpha ? 4 : s.colors.empty() ? 1 : 3;
  return s;
}

bool solid_unrolls_octaves(int octaves, int samples) {
  return std::int64_t(octaves) * std::int64_t(samples) <= KILN_SOLID_UNROLL_LIMIT;
}

std::vector<SpecializationConstant> solid_constants(const ResolvedSolid& s, bool unroll_octaves) {
  std::vector<SpecializationConstant> c = {
      {KILN_SOLID_SPEC_PATTERN, std::uint32_t(s.pattern_id)},
      {KILN_SOLID_SPEC_OCTAVES, std::uint32_t(s.options.octaves)},
      {KILN_SOLID_SPEC_ABS, s.options.absolute ? 1u : 0u},
      {KILN_SOLID_SPEC_COLORS, std::uint32_t(s.colors.size())},
      {KILN_SOLID_SPEC_SIGNED, s.signed_value ? 1u : 0u},
      {KILN_SOLID_SPEC_RGBA, s.user.rgba ? 1u : 0u},
      {KILN_SOLID_SPEC_CHANNELS, std::uint32_t(s.channels)},
      {KILN_SOLID_SPEC_UNROLL_OCTAVES, unroll_octaves ? 1u : 0u},
  };
  return c;
}

gpu::SolidParams solid_params(const ResolvedSolid& s, std::vector<SpecializationConstant>& constants) {
  gpu::SolidParams params{s.options.frequency, s.options.noise_frequency, s.options.amplitude,
                          {s.options.phase[0], s.options.phase[1], s.options.phase[2]}, {}, {}};
  for (std::size_t a = 0; a < 3; ++a) {  // common/noise.glsl kiln_lattice, the same operations
    const double fl = std::floor(params.phase[a]);
    params.phase_fraction[a] = float(params.phase[a] - fl);
    params.phase_cell[a] = std::int32_t(fl - 256.0 * std::floor(fl * (1.0 / 256.0)));
  }
  const bool phase_zero = s.options.phase[0] == 0.0 && s.options.phase[1] == 0.0 && s.options.phase[2] == 0.0;
  constants.push_back({KILN_SOLID_SPEC_PHASE_ZERO, phase_zero ? 1u : 0u});
  return params;
}

ShadingPass solid_atlas_shading(const ResolvedSolid& s, int samples, int unroll_octaves) {
  ShadingPass pass;
  pass.spirv = s.pattern_id == KILN_PATTERN_USER ? std::span<const std::uint32_t>(s.user.atlas)
                                                 : solid_shader_code(false, s.pattern_id);
  if (pass.spirv.empty()) fail(ErrorCode::internal, "", "no solid module for pattern " + std::to_string(s.pattern_id));
  pass.constants = solid_constants(s, unroll_octaves < 0 ? solid_unrolls_octaves(s.options.octaves, samples) : unroll_octaves != 0);
  const gpu::SolidParams params = solid_params(s, pass.constants);
  pass.push_words.resize(sizeof params / 4);
  std::memcpy(pass.push_words.data(), &params, sizeof params);
  return pass;
}

namespace {

// The pattern's table input (compute/solid_layout.h): the doubled permutation, then the colour table.
std::vector<float> table_texels(const ResolvedSolid& s) {
  std::vector<float> t((KILN_NOISE_TABLE_TEXELS + std::max<std::size_t>(1, s.colors.size()) * KILN_SOLID_TABLE_TEXELS) * 4,
                       0.0f);
  // common/noise.glsl: pairs of gradient indices G(p[i]) + 16 G(p[i + 1]) (channel x), then quads of
  // p[p[x] + y] and its neighbours packed two to a channel (x: AA + 256 AB, y: BA + 256 BB): exact
  // integers in float, and the shader gathers 6 channels an octave instead of 12 (a 6-octave marble
  // volume's device time -10 % on lavapipe). G: the hash's low 4 bits, with the repeated 12..15 renamed
  // to the same sums below 12.
  auto gradient = [](int hash) {
    constexpr int renamed[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 0, 9, 1, 11};
    return renamed[hash & 15];
  };
  // Channel y of the pair texels: the window word of i, G(p[i + k]) << 4 k for k < KILN_SOLID_WINDOW_LAYERS
  // (20 bits: exact in float).
  for (int i = 0; i < 512; ++i) {
    t[4 * std::size_t(KILN_NOISE_PAIRS + i)] = float(gradient(kPerm[i & 255]) + 16 * gradient(kPerm[(i + 1) & 255]));
    int window = 0;
    for (int k = 0; k < KILN_SOLID_WINDOW_LAYERS; ++k) window |= gradient(kPerm[(i + k) & 255]) << (4 * k);
    t[4 * std::size_t(KILN_NOISE_PAIRS + i) + 1] = float(window);
  }
  auto p2 = [](int x, int y) { return kPerm[(kPerm[x & 255] + y) & 255]; };  // p[p[x] + y], p doubled
  for (int x = 0; x < 256; ++x)
    for (int y = 0; y < 256; ++y) {
      float* q = t.data() + 4 * std::size_t(KILN_NOISE_QUADS + 256 * x + y);
      q[0] = float(p2(x, y) + 256 * p2(x, y + 1));
      q[1] = float(p2(x + 1, y) + 256 * p2(x + 1, y + 1));
    }
  float* colors = t.data() + 4 * KILN_NOISE_TABLE_TEXELS;
  for (std::size_t k = 0; k < s.colors.size(); ++k) {
    colors[8 * k] = float(s.colors[k].position);
    for (int i = 0; i < 4; ++i) colors[8 * k + 4 + std::size_t(i)] = float(s.colors[k].rgba[std::size_t(i)]);
  }
  return t;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Volumes

namespace {
// The default chunk: small enough that the host checks and writes chunk c while the device computes
// chunk c + 1 (a 256^3 float volume is 4 chunks) and that the two slots' buffers stay small.
constexpr std::size_t kDefaultChunkBytes = std::size_t(16) << 20;
}  // namespace

SolidVolumeStats bake_solid_volume(VulkanContext& context, const SolidVolumeJob& job, const VolumeSink& sink) {
  const ResolvedSolid& solid = *job.solid;
  const DeviceInfo& device = context.device_info();
  if (!device.shader_float64)
    fail(ErrorCode::device, "",
         device.name + " lacks shaderFloat64, which solid textures need (the noise lattice is split in double); "
                       "choose another --device");
  const int nx = job.resolution[0], ny = job.resolution[1], nz = job.resolution[2];
  const std::size_t channels = std::size_t(solid.channels);
  const std::size_t slice_bytes = std::size_t(nx) * std::size_t(ny) * channels * sizeof(float);
  if (slice_bytes > device.max_storage_buffer_range)
    fail(ErrorCode::usage, "",
         "--volume-res: one slice (" + std::to_string(nx) + "x" + std::to_string(ny) + ", " + std::to_string(channels) +
             " floats a voxel) exceeds the device's storage buffer range of " +
             std::to_string(device.max_storage_buffer_range >> 20) + " MiB; use fewer voxels per slice");
  std::size_t budget = job.max_chunk_bytes > 0 ? std::size_t(job.max_chunk_bytes) : kDefaultChunkBytes;
  budget = std::min<std::size_t>(budget, device.max_storage_buffer_range);
  int slices_per_chunk = int(std::clamp<std::size_t>(budget / slice_bytes, 1, std::size_t(nz)));
  // The dispatch grid: Nx x Ny x slices (common/solid_volume_main.glsl).
  const int max_rows = int(std::min<std::uint32_t>(device.max_workgroup_count[1], 65535u)) * KILN_SOLID_VOLUME_GROUP;
  slices_per_chunk = std::max(1, std::min(slices_per_chunk, int(std::min<std::uint32_t>(device.max_workgroup_count[2], 65535u))));
  if (ny > max_rows) fail(ErrorCode::usage, "", "--volume-res: Ny is larger than the device's dispatch grid allows");
  const int chunks = (nz + slices_per_chunk - 1) / slices_per_chunk;

  // The pattern-space point of voxel (i, j, k) (common/solid_volume_main.glsl).
  const glm::dmat4 m = transform_matrix(solid.options);
  const std::array<double, 6>& b = job.bounds;
  const glm::dvec3 origin = glm::dvec3(m * glm::dvec4(b[0], b[1], b[2], 1.0));
  const glm::dmat3 linear(m);
  const glm::dvec3 step_x = linear * glm::dvec3((b[3] - b[0]) / nx, 0, 0);
  const glm::dvec3 step_y = linear * glm::dvec3(0, (b[4] - b[1]) / ny, 0);
  const glm::dvec3 step_z = linear * glm::dvec3(0, 0, (b[5] - b[2]) / nz);
  std::vector<SpecializationConstant> constants = solid_constants(solid, solid_unrolls_octaves(solid.options.octaves, 1));
  const gpu::SolidParams params = solid_params(solid, constants);
  // Columns along z (compute/solid_layout.h) where the voxels of a column share x and y exactly.
  const bool columns = job.columns &&
                       (solid.pattern_id == KILN_PATTERN_TURBULENCE || solid.pattern_id == KILN_PATTERN_MARBLE) &&
                       step_z.x == 0.0 && step_z.y == 0.0;
  constants.push_back({KILN_SOLID_SPEC_COLUMNS, columns ? 1u : 0u});
  // The octaves that move less than one lattice cell over a block of points along z (2^I g |step z| per
  // point): blended once a block. The bound stays below 1 by a margin far above the float rounding of an
  // octave's z coordinate (at most 2^(I + 1) with 24-bit precision: a few 2^(I - 23) cells).
  std::uint32_t block_octaves = 0;
  if (columns) {
    const double g = solid.pattern_id == KILN_PATTERN_MARBLE ? solid.options.noise_frequency : solid.options.frequency;
    for (int octave = 1; octave <= solid.options.octaves; ++octave)
      if (std::ldexp(std::fabs(g * step_z.z), octave) * KILN_SOLID_COLUMN_BLOCK <=
          1.0 - std::max(1e-3, std::ldexp(1.0, octave - 18)))
        block_octaves |= 1u << (octave - 1);
  }
  constants.push_back({KILN_SOLID_SPEC_BLOCK_OCTAVES, block_octaves});
  // The other octaves that move at most one cell a point: the cells of a block's points then lie within
  // KILN_SOLID_COLUMN_BLOCK above the lowest (the points' rounding moves a cell boundary by far less than
  // a cell), so a window of KILN_SOLID_WINDOW_LAYERS layers' gradients holds every layer the block blends.
  std::uint32_t window_octaves = 0;
  if (columns) {
    const double g = solid.pattern_id == KILN_PATTERN_MARBLE ? solid.options.noise_frequency : solid.options.frequency;
    for (int octave = 1; octave <= solid.options.octaves; ++octave)
      if (!(block_octaves & (1u << (octave - 1))) && std::ldexp(std::fabs(g * step_z.z), octave) <= 1.0)
        window_octaves |= 1u << (octave - 1);
  }
  constants.push_back({KILN_SOLID_SPEC_WINDOW_OCTAVES, window_octaves});
  for (int a = 0; a < 3; ++a) {
    push_double(constants, KILN_SOLID_SPEC_ORIGIN + 2 * std::uint32_t(a), origin[a]);
    push_double(constants, KILN_SOLID_SPEC_STEP + 2 * std::uint32_t(a), step_x[a]);
    push_double(constants, KILN_SOLID_SPEC_STEP + 6 + 2 * std::uint32_t(a), step_y[a]);
    push_double(constants, KILN_SOLID_SPEC_STEP + 12 + 2 * std::uint32_t(a), step_z[a]);
  }
  const VkDescriptorType bindings[] = {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER};
  const std::span<const std::uint32_t> code =
      solid.pattern_id == KILN_PATTERN_USER ? std::span<const std::uint32_t>(solid.user.volume)
                                            : solid_shader_code(true, solid.pattern_id);
  if (code.empty()) fail(ErrorCode::internal, "", "no solid module for pattern " + std::to_string(solid.pattern_id));
  ComputePipeline pipeline = context.create_compute_pipeline(code, bindings, sizeof(gpu::SolidVolumePushAll), constants);

  const std::vector<float> table = table_texels(solid);
  Buffer table_buffer = context.create_buffer(table.size() * sizeof(float), VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT, true, false);
  std::memcpy(table_buffer.mapped, table.data(), table.size() * sizeof(float));
  context.flush(table_buffer);
  context.create_texel_view(table_buffer, VK_FORMAT_R32G32B32A32_SFLOAT);

  struct Slot {
    SharedBuffer out;
    VkDescriptorSet set = VK_NULL_HANDLE;
    VkCommandBuffer cb = VK_NULL_HANDLE;
    VkFence fence = VK_NULL_HANDLE;
    int z0 = 0, slices = 0;
  };
  const bool staged = wants_staging(device);
  const std::size_t slots_used = std::size_t(std::min(2, chunks));
  std::vector<Slot> slots(slots_used);
  for (Slot& s : slots) {
    s.out.create(context, slice_bytes * std::size_t(slices_per_chunk), staged, false, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    const DescriptorResource resources[] = {{VK_NULL_HANDLE, s.out.gpu().handle}, {table_buffer.view, VK_NULL_HANDLE}};
    s.set = context.allocate_descriptor_set(pipeline, resources);
    s.cb = context.allocate_command_buffer();
    s.fence = context.create_fence(false);
  }
  SubmissionClock clock(context, std::uint32_t(chunks), 2);

  SolidVolumeStats stats;
  stats.chunks = chunks;
  stats.columns = columns;
  stats.block_octaves = block_octaves;
  stats.window_octaves = window_octaves;
  double device_seconds = 0.0;
  const std::uint64_t total = std::uint64_t(nx) * std::uint64_t(ny) * std::uint64_t(nz);
  const std::uint64_t check_step = std::max<std::uint64_t>(1, total / std::uint64_t(std::max(1, job.check_voxels)));
  // The slot's chunk: read back, checked on its lattice of voxels, handed on.
  auto finish = [&](Slot& s) {
    context.wait(s.fence);
    context.invalidate(s.out.host);
    const float* voxels = static_cast<const float*>(s.out.host.mapped);
    if (solid.pattern_id != KILN_PATTERN_USER) {
      const std::uint64_t first = std::uint64_t(s.z0) * std::uint64_t(nx) * std::uint64_t(ny);
      const std::uint64_t end = first + std::uint64_t(s.slices) * std::uint64_t(nx) * std::uint64_t(ny);
      for (std::uint64_t v = (first + check_step - 1) / check_step * check_step; v < end; v += check_step) {
        const int i = int(v % std::uint64_t(nx)), j = int(v / std::uint64_t(nx) % std::uint64_t(ny));
        const int k = int(v / (std::uint64_t(nx) * std::uint64_t(ny)));
        const glm::dvec3 p(voxel_centre(b[0], b[3], nx, i), voxel_centre(b[1], b[4], ny, j), voxel_centre(b[2], b[5], nz, k));
        SolidCheck check;
        check.texel = v;
        check.cpu = solid_value_cpu(solid, glm::dvec3(m * glm::dvec4(p, 1.0)));
        for (std::size_t c = 0; c < channels; ++c) check.device[c] = check.written[c] = voxels[(v - first) * channels + c];
        stats.checks.push_back(check);
      }
    }
    sink(s.z0, s.slices, voxels);
  };
  for (int c = 0; c < chunks; ++c) {
    Slot& s = slots[std::size_t(c) % slots_used];
    s.z0 = c * slices_per_chunk;
    s.slices = std::min(slices_per_chunk, nz - s.z0);
    begin_commands(s.cb);
    clock.record_reset(s.cb, std::uint32_t(c));
    clock.record_stamp(s.cb, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, std::uint32_t(c), 0);
    vkCmdBindPipeline(s.cb, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.pipeline);
    vkCmdBindDescriptorSets(s.cb, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.layout, 0, 1, &s.set, 0, nullptr);
    gpu::SolidVolumePushAll push{};
    push.volume.nx = nx;
    push.volume.ny = ny;
    push.volume.nz = nz;
    push.volume.z0 = s.z0;
    push.volume.slices = s.slices;
    push.params = params;
    vkCmdPushConstants(s.cb, pipeline.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof push, &push);
    const std::uint32_t groups_x = std::uint32_t((nx + KILN_SOLID_VOLUME_GROUP - 1) / KILN_SOLID_VOLUME_GROUP);
    const std::uint32_t groups_y = std::uint32_t((ny + KILN_SOLID_VOLUME_GROUP - 1) / KILN_SOLID_VOLUME_GROUP);
    const int layers = columns ? (s.slices + KILN_SOLID_COLUMN - 1) / KILN_SOLID_COLUMN : s.slices;
    vkCmdDispatch(s.cb, groups_x, groups_y, std::uint32_t(layers));
    clock.record_stamp(s.cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, std::uint32_t(c), 1);
    record_to_host(s.cb, s.out, slice_bytes * std::size_t(s.slices));
    VulkanContext::check(vkEndCommandBuffer(s.cb), "vkEndCommandBuffer");
    vkResetFences(context.device(), 1, &s.fence);
    context.submit(s.cb, s.fence);
    clock.submitted(std::uint32_t(c));
    // The device computes chunk c while the previous chunk is checked and written.
    if (c > 0) finish(slots[std::size_t(c - 1) % slots_used]);
  }
  finish(slots[std::size_t(chunks - 1) % slots_used]);
  for (std::uint32_t c : clock.submissions()) device_seconds += clock.seconds(c, 0, 1);

  for (Slot& s : slots) {
    context.free(s.set);
    context.free(s.cb);
    context.destroy_fence(s.fence);
  }
  context.destroy(pipeline);
  stats.device_seconds = context.has_timestamps() ? device_seconds : -1.0;
  stats.error = solid_error_figure(stats.checks, channels, PixelFormat::float32, Compression::none, nullptr);
  return stats;
}

// ---------------------------------------------------------------------------------------------
// Atlas

namespace {
// The raster's options of an atlas job (bake_solid_atlas; prepare_solid_atlas bins with the same).
FrameOptions atlas_frame_options(const SolidAtlasJob& job) {
  FrameOptions options;
  options.width = job.width;
  options.height = job.height;
  options.samples = job.samples;
  options.padding = job.padding;
  options.max_band_texels = job.max_band_texels;
  options.prepared_map = job.prepared_map;
  options.bad_triangle = [scene = job.scene](std::size_t index, const std::string& what) {
    fail_on_triangle(*scene, index, what);
  };
  return options;
}
}  // namespace

SolidAtlasInputs prepare_solid_atlas(const SolidAtlasJob& job) {
  const ResolvedSolid& solid = *job.solid;
  const glm::dmat4 m = transform_matrix(solid.options);
  const bool object = solid.options.space == SolidSpace::object;

  // Per triangle: UVs for the coverage, and the pattern-space corners in double.
  SolidAtlasInputs inputs;
  std::vector<RasterTriangle>& triangles = inputs.triangles;
  triangles.reserve(job.scene->triangles);
  inputs.attributes.reserve(job.scene->triangles);
  for (const ScenePrimitive& p : job.scene->primitives) {
    const glm::dmat4 to_pattern = object ? m : m * p.world;
    for (std::size_t c = 0; c < p.indices.size(); c += 3) {
      RasterTriangle t{};
      glm::dvec3 q[3];
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = p.indices[c + std::size_t(k)];
        const glm::dvec3 world = glm::dvec3(p.world * glm::dvec4(p.positions[v], 1.0));
        q[k] = glm::dvec3(to_pattern * glm::dvec4(p.positions[v], 1.0));
        t.uv[k][0] = float(p.uvs[v].x);
        t.uv[k][1] = float(p.uvs[v].y);
        for (int a = 0; a < 3; ++a) t.position[k][a] = float(world[a]);
        t.normal[k][2] = 1.0f;
        t.tangent[k][0] = 1.0f;
        t.tangent[k][3] = 1.0f;
      }
      auto& a = inputs.attributes.emplace_back();
      for (auto& texel : a) texel.fill(0.0f);
      for (int i = 0; i < 3; ++i) {
        const float hi = float(q[0][i]);
        a[KILN_SOLID_ATTR_ANCHOR_HI][i] = hi;
        a[KILN_SOLID_ATTR_ANCHOR_LO][i] = float(q[0][i] - double(hi));
        a[KILN_SOLID_ATTR_EDGE1][i] = float(q[1][i] - q[0][i]);
        a[KILN_SOLID_ATTR_EDGE2][i] = float(q[2][i] - q[0][i]);
      }
      triangles.push_back(t);
    }
  }
  inputs.bins = bin_triangles(triangles, atlas_frame_options(job));
  return inputs;
}

SolidAtlasResult bake_solid_atlas(VulkanContext& context, const SolidAtlasJob& job) {
  const ResolvedSolid& solid = *job.solid;
  if (!context.device_info().shader_float64)
    fail(ErrorCode::device, "",
         context.device_info().name +
             " lacks shaderFloat64, which solid textures need (the noise lattice is split in double); choose another "
             "--device");
  SolidAtlasInputs own;
  if (!job.inputs) own = prepare_solid_atlas(job);
  SolidAtlasInputs& inputs = job.inputs ? *job.inputs : own;
  const std::vector<RasterTriangle>& triangles = inputs.triangles;
  const auto& attributes = inputs.attributes;

  const std::vector<float> table = table_texels(solid);
  ShadingPass pass = solid_atlas_shading(solid, job.samples, job.unroll_octaves);
  pass.output_floats = 1 + solid.channels;  // the mask and the output's channels, as the map keeps them
  pass.attribute_texels = KILN_SOLID_ATTRIBUTE_TEXELS;
  pass.inverse_area_float = KILN_SOLID_ATTR_INVERSE_AREA_FLOAT;
  pass.fill_attributes = [&attributes](std::size_t triangle, float (*texels)[4]) {
    std::memcpy(texels, attributes[triangle].data(), sizeof(attributes[triangle]));
  };
  pass.extra_texels = [&table](int, int) { return table.size() / 4; };
  pass.fill_extra = [&table](int, int, float* texels) { std::memcpy(texels, table.data(), table.size() * sizeof(float)); };
  pass.mask_channel = KILN_SOLID_MASK_CHANNEL;
  // The check records of the lattice's texels (compute/solid_layout.h).
  constexpr int E = KILN_SOLID_CHECK_EVERY;
  const std::size_t records_per_row = std::size_t((job.width + E - 1) / E);
  pass.tail_floats = [records_per_row](int rows) {
    return (std::size_t(rows) / E + 1) * records_per_row * KILN_SOLID_CHECK_FLOATS;
  };
  SolidAtlasResult result;
  result.checked = solid.pattern_id != KILN_PATTERN_USER && job.check;
  const int stride = solid_check_stride(job.width, job.height);
  if (result.checked) result.checks.reserve(kMaxSolidChecks);
  pass.on_texels = [&](const TexelSpan& span) {
    if (!result.checked || span.y % stride != 0) return;
    const std::size_t lattice_row = std::size_t(span.y / E - (span.band_y0 + E - 1) / E);  // in the band
    const float* row = span.tail + lattice_row * records_per_row * KILN_SOLID_CHECK_FLOATS;
    for (int x = (span.x0 + stride - 1) / stride * stride; x < span.x0 + span.count; x += stride) {
      const float* t = row + std::size_t(x / E) * KILN_SOLID_CHECK_FLOATS;
      if (!(t[3] > 0.0f)) continue;
      const std::size_t channels = std::size_t(solid.channels);  // the record holds only these (t[7]...)
      std::array<float, 4> value{}, written{};
      std::copy_n(t + 7, channels, value.begin());
      std::copy_n(span.texels + std::size_t(x - span.x0) * std::size_t(1 + solid.channels) + KILN_SOLID_VALUE_CHANNEL,
                  channels, written.begin());
      const glm::dvec3 point{double(t[0]) + double(t[4]), double(t[1]) + double(t[5]), double(t[2]) + double(t[6])};
      result.checks.push_back({point, value, written, x, span.y, solid_value_cpu(solid, point)});
    }
  };

  FrameOptions options = atlas_frame_options(job);
  options.bins = inputs.bins.get();
  options.band_sink = job.band_sink;
  std::vector<FrameMap> maps = rasterize_and_shade(context, triangles, options, {&pass, 1});
  result.map = std::move(maps.front());
  return result;
}

int solid_check_stride(int width, int height) {
  constexpr std::size_t E = KILN_SOLID_CHECK_EVERY;
  const std::size_t columns = (std::size_t(width) + E - 1) / E, rows = (std::size_t(height) + E - 1) / E;
  std::size_t step = 1;
  while (((columns + step - 1) / step) * ((rows + step - 1) / step) > kMaxSolidChecks) ++step;
  return int(E * step);
}

std::vector<SolidCheck> solid_atlas_checks(const SolidAtlasResult& atlas, int width) {
  std::vector<SolidCheck> checks;
  checks.reserve(atlas.checks.size());
  for (const SolidCheckPoint& c : atlas.checks) {
    checks.push_back({std::uint64_t(c.y) * std::uint64_t(width) + std::uint64_t(c.x), c.value, c.cpu, c.written});
  }
  return checks;
}

std::optional<OutputReport::ValueError> solid_atlas_error(const ResolvedSolid& solid, const SolidAtlasResult& atlas) {
  if (!atlas.checked) return std::nullopt;
  return solid_error_figure(solid_atlas_checks(atlas, atlas.map.width), std::size_t(solid.channels), PixelFormat::float32,
                            Compression::none, nullptr);
}

// ---------------------------------------------------------------------------------------------
// Outputs

namespace {

std::vector<std::string> channel_names(int channels) {
  if (channels == 1) return {"Y"};
  if (channels == 3) return {"R", "G", "B"};
  return {"R", "G", "B", "A"};
}

std::vector<ExrAttribute> solid_attributes(const BakeRequest& r, const ResolvedSolid& s, const std::string& map) {
  const SolidOptions& o = s.options;
  auto text = [](std::string name, std::string value) {
    return ExrAttribute{ExrAttribute::Kind::string, std::move(name), std::move(value), 0.0f, 0};
  };
  auto integer = [](std::string name, int value) {
    return ExrAttribute{ExrAttribute::Kind::int32, std::move(name), {}, 0.0f, value};
  };
  auto numbers = [](ExrAttribute::Kind kind, std::string name, std::vector<double> values) {
    return ExrAttribute{kind, std::move(name), {}, 0.0f, 0, std::move(values)};
  };
  // The transform in Imath's order (M44d multiplies row vectors): the transpose of --transform's row-major
  // matrix, whose translation is its last column.
  std::vector<double> transform(16);
  for (std::size_t i = 0; i < 16; ++i) transform[i] = o.transform[(i % 4) * 4 + i / 4];
  std::vector<ExrAttribute> a = {
      text("kiln:version", KILN_VERSION_STRING),
      text("kiln:map", map),
      text("kiln:pattern", s.pattern_name),
      numbers(ExrAttribute::Kind::float64, "kiln:frequency", {o.frequency}),
      numbers(ExrAttribute::Kind::float64, "kiln:noiseFrequency", {o.noise_frequency}),
      numbers(ExrAttribute::Kind::v3d, "kiln:phase", {o.phase[0], o.phase[1], o.phase[2]}),
      numbers(ExrAttribute::Kind::float64, "kiln:amplitude", {o.amplitude}),
      integer("kiln:octaves", o.octaves),
      integer("kiln:abs", o.absolute ? 1 : 0),
      text("kiln:colors", s.colors_name.empty() ? "none" : s.colors_name),
      numbers(ExrAttribute::Kind::m44d, "kiln:transform", transform),
      text("kiln:noise", "perlin-improved-2002"),
  };
  std::string inputs;
  if (s.pattern_id == KILN_PATTERN_USER) inputs += "pattern=" + s.pattern_name + " " + hash_file(o.pattern);
  if (!s.colors_name.empty() && builtin_color_table(o.colors).empty())
    inputs += (inputs.empty() ? "" : "; ") + ("colors=" + s.colors_name + " " + hash_file(o.colors));
  if (!inputs.empty()) a.push_back(text("kiln:inputs", inputs));
  (void)r;
  return a;
}

OutputReport solid_report(const std::string& role, const std::filesystem::path& path, int w, int h, const ResolvedSolid& s,
                          const BakeRequest& r, std::uint64_t bytes) {
  OutputReport out;
  out.role = role;
  out.path = path.string();
  out.width = w;
  out.height = h;
  out.channels = s.channels == 1 ? "Y" : s.channels == 3 ? "RGB" : "RGBA";
  out.pixel_type = std::string(to_string(r.format));
  out.compression = std::string(to_string(r.compression));
  out.bytes = bytes;
  out.pattern = s.pattern_name;
  return out;
}

// `count` values of `floats` (stride `stride`, the first `channels` of each) as the writer's type.
void convert(const float* in, std::size_t count, std::size_t stride, std::size_t channels, PixelFormat format,
             std::vector<std::uint8_t>& out) {
  if (format == PixelFormat::half) {
    out.resize(count * channels * 2);
    auto* o = reinterpret_cast<std::uint16_t*>(out.data());
    half_bits(in, stride, channels, count, o);
  } else {
    out.resize(count * channels * 4);
    auto* o = reinterpret_cast<float*>(out.data());
    for (std::size_t i = 0; i < count; ++i, in += stride)
      for (std::size_t c = 0; c < channels; ++c) *o++ = in[c];
  }
}

}  // namespace

void validate_solid_request(const BakeRequest& r) {
  const bool volume = !r.volume_path.empty(), atlas = !r.solid_path.empty();
  if (!volume && !atlas) return;
  if (atlas) {
    if (r.mesh_path.empty()) fail(ErrorCode::usage, r.solid_path.string(), "needs a mesh; pass --mesh FILE (or bake a --volume)");
    if (lower_extension(r.solid_path) != ".exr")
      fail(ErrorCode::usage, r.solid_path.string(), "solid textures are written as OpenEXR; give a name ending in .exr");
  }
  if (volume) {
    if (lower_extension(r.volume_path) != ".exr")
      fail(ErrorCode::usage, r.volume_path.string(), "volumes are written as OpenEXR; give a name ending in .exr");
    std::uint64_t rows = 1;
    for (int a = 0; a < 3; ++a)
      if (r.volume_resolution[std::size_t(a)] < 1 || r.volume_resolution[std::size_t(a)] > 16384)
        fail(ErrorCode::usage, "", "--volume-res must be N or NXxNYxNZ with each within [1, 16384]");
    rows = std::uint64_t(r.volume_resolution[1]) * std::uint64_t(r.volume_resolution[2]);
    // Each axis alone may reach 16384 (a long thin volume), but not all three: 4096^3 is 68.7 G voxels,
    // a 137 GB half file and hours of work from one typing slip. (The cap also keeps Ny x Nz, the file's
    // height, below 2^31.)
    const std::uint64_t voxels = rows * std::uint64_t(r.volume_resolution[0]);
    if (voxels > kMaxVolumeVoxels)
      fail(ErrorCode::usage, "",
           "--volume-res " + std::to_string(r.volume_resolution[0]) + "x" + std::to_string(r.volume_resolution[1]) + "x" +
               std::to_string(r.volume_resolution[2]) + " is " + std::to_string(voxels) +
               " voxels; a volume holds at most " + std::to_string(kMaxVolumeVoxels) +
               " (1024^3, the texels of a 32768^2 atlas): bake fewer, or split --bounds into several volumes");
    for (int a = 0; a < 3; ++a) {
      const double lo = r.volume_bounds[std::size_t(a)], hi = r.volume_bounds[std::size_t(a + 3)];
      if (!std::isfinite(lo) || !std::isfinite(hi) || std::fabs(lo) > 1e12 || std::fabs(hi) > 1e12 || !(hi != lo))
        fail(ErrorCode::usage, "",
             "--bounds must be x0,y0,z0,x1,y1,z1: finite, within [-1e12, 1e12], with x1 != x0, y1 != y0, z1 != z0");
    }
  }
  // Outputs against inputs and each other: bake.cpp check_files_are_distinct.
}

namespace {

// The values of a user pattern or a table file, which kiln does not bound, before they are written:
// each finite (a pattern dividing by zero gives NaN), and within half's range in a half file (65504:
// a larger value would be stored as infinity). `count` texels of `stride` floats, the values from
// `first`; `where(t)` names texel t. Throws naming the pattern, the table or the output. (Half rounds
// to nearest even: 65504 up to 65520 still stores 65504, 65520 and above infinity.)
void check_unbounded_values(const BakeRequest& request, const ResolvedSolid& solid, const std::filesystem::path& output,
                            const float* first, std::size_t count, std::size_t stride,
                            const std::function<std::string(std::size_t)>& where) {
  const bool user = solid.pattern_id == KILN_PATTERN_USER;
  const bool table_file = !solid.colors_name.empty() && builtin_color_table(solid.options.colors).empty();
  if (!user && !table_file) return;
  const bool half = request.format == PixelFormat::half;
  const std::size_t channels = std::size_t(solid.channels);
  for (std::size_t t = 0; t < count; ++t)
    for (std::size_t c = 0; c < channels; ++c) {
      const float v = first[t * stride + c];
      if (user && std::bit_cast<std::uint32_t>(v) == KILN_LOOP_LIMIT_NAN_BITS)
        fail(ErrorCode::input, solid.options.pattern,
             "ran its loops into lavapipe's limit at " + where(t) +
                 ": lavapipe ends every loop once a shader invocation's loops have taken 65,535 turns in all, so "
                 "the pattern's loops ended early and its value is not the pattern's; keep them shorter, or bake "
                 "on a GPU (--device)");
      if (!std::isfinite(v))
        fail(ErrorCode::input, user ? solid.options.pattern : solid.options.colors,
             "gave " + number_text(v) + " at " + where(t) + "; a pattern's values must be finite numbers");
      if (half && std::fabs(v) >= 65520.0f)
        fail(ErrorCode::input, output.string(),
             "would hold " + number_text(v) + " at " + where(t) +
                 ", beyond a half's 65504 (stored as infinity); write it with --format float");
    }
}

}  // namespace

SolidOutcome write_solid_volume(VulkanContext& context, const BakeRequest& request, const ResolvedSolid& solid) {
  SolidOutcome outcome;
  const int nx = request.volume_resolution[0], ny = request.volume_resolution[1], nz = request.volume_resolution[2];
  ExrLayout layout;
  layout.width = nx;
  layout.height = ny * nz;
  layout.channels = channel_names(solid.channels);
  layout.format = request.format;
  layout.compression = request.compression;
  layout.zip_level = request.zip_level;
  layout.attributes = solid_attributes(request, solid, "volume");
  const auto& b = request.volume_bounds;
  layout.attributes.push_back({ExrAttribute::Kind::v3i, "kiln:resolution", {}, 0.0f, 0, {double(nx), double(ny), double(nz)}});
  layout.attributes.push_back({ExrAttribute::Kind::v3d, "kiln:boundsMin", {}, 0.0f, 0, {b[0], b[1], b[2]}});
  layout.attributes.push_back({ExrAttribute::Kind::v3d, "kiln:boundsMax", {}, 0.0f, 0, {b[3], b[4], b[5]}});
  layout.attributes.push_back({ExrAttribute::Kind::string, "kiln:slices",
                               "z slices stacked top to bottom: slice z is rows [z Ny, (z + 1) Ny); row j = y index j, "
                               "column i = x index i; voxel centres x0 + (i + 0.5)(x1 - x0) / Nx",
                               0.0f, 0});
  ExrWriter writer(request.volume_path, layout);
  const Clock::time_point start = Clock::now();
  double write_seconds = 0.0;
  std::vector<std::uint8_t> rows;
  const std::size_t channels = std::size_t(solid.channels);
  const std::size_t bytes = request.format == PixelFormat::half ? 2 : 4;
  SolidVolumeJob job;
  job.solid = &solid;
  job.resolution = request.volume_resolution;
  job.bounds = request.volume_bounds;
  const SolidVolumeStats stats = bake_solid_volume(context, job, [&](int z0, int slices, const float* voxels) {
    const Clock::time_point t = Clock::now();
    const std::size_t count = std::size_t(nx) * std::size_t(ny) * std::size_t(slices);
    check_unbounded_values(request, solid, request.volume_path, voxels, count, channels, [&](std::size_t v) {
      return "voxel (" + std::to_string(v % std::size_t(nx)) + ", " + std::to_string(v / std::size_t(nx) % std::size_t(ny)) +
             ", " + std::to_string(std::size_t(z0) + v / (std::size_t(nx) * std::size_t(ny))) + ")";
    });
    if (request.format == PixelFormat::float32) {
      writer.write_rows(z0 * ny, ny * slices, voxels, channels * 4, std::size_t(nx) * channels * 4);
    } else {
      convert(voxels, count, channels, channels, request.format, rows);
      writer.write_rows(z0 * ny, ny * slices, rows.data(), channels * bytes, std::size_t(nx) * channels * bytes);
    }
    write_seconds += seconds_since(t);
  });
  const Clock::time_point t = Clock::now();
  // The error of the values as the file stores them: a lossy codec's read back before the file is placed.
  std::optional<OutputReport::ValueError> error;
  const std::uint64_t file_bytes = writer.finish([&](const std::filesystem::path& written) {
    if (solid.pattern_id == KILN_PATTERN_USER) return;
    const bool lossy = lossy_compression(request.compression, request.format);
    error = solid_error_figure(stats.checks, channels, request.format, request.compression, lossy ? &written : nullptr);
  });
  write_seconds += seconds_since(t);
  outcome.bake_seconds = seconds_since(start) - write_seconds;
  outcome.write_seconds = write_seconds;
  outcome.device_seconds = stats.device_seconds;
  outcome.output = solid_report("volume", request.volume_path, nx, ny * nz, solid, request, file_bytes);
  outcome.output.solid_error = error;
  outcome.detail = std::to_string(nx) + "x" + std::to_string(ny) + "x" + std::to_string(nz) + " voxels in " +
                   std::to_string(stats.chunks) + " chunk(s) of whole slices" +
                   (stats.columns ? ", columns of " + std::to_string(KILN_SOLID_COLUMN) + " voxels along z" : "") +
                   (stats.block_octaves ? " (" + std::to_string(std::popcount(stats.block_octaves)) +
                                              " octave(s) blended once per " + std::to_string(KILN_SOLID_COLUMN_BLOCK) +
                                              " voxels)"
                                        : "") +
                   (stats.window_octaves ? " (" + std::to_string(std::popcount(stats.window_octaves)) +
                                               " octave(s) with gradients loaded once per " +
                                               std::to_string(KILN_SOLID_COLUMN_BLOCK) + " voxels)"
                                         : "");
  return outcome;
}

namespace {
int atlas_width(const BakeRequest& r) { return r.output_width ? r.output_width : 1024; }
int atlas_height(const BakeRequest& r) { return r.output_height ? r.output_height : 1024; }

// The atlas job of a request but its scene (solid_atlas_job's).
SolidAtlasJob request_atlas_job(const BakeRequest& request, const ResolvedSolid& solid) {
  SolidAtlasJob job;
  job.solid = &solid;
  job.width = atlas_width(request);
  job.height = atlas_height(request);
  job.samples = request.samples;
  job.padding = request.padding;
  job.max_band_texels = request.max_band_texels;
  return job;
}

// The floats of the ring of rows the raster streams a padded atlas through (0 when it keeps the map or
// has no padding), from the raster options the bake will use.
std::size_t atlas_ring_floats(const BakeRequest& request, const ResolvedSolid& solid) {
  return streamed_ring_floats(atlas_frame_options(request_atlas_job(request, solid)), 1 + solid.channels);
}

// Whether the atlas's rows go to the file as they become final (FrameOptions::band_sink: no map): without
// padding, or with a padding the sink takes whose ring of rows is shorter than the image (from about
// 4096^2 at the default options). Otherwise they go from the whole map, written once the device is given
// back (a padding of all or beyond the exact search's, or an atlas whose one padding window is the image).
bool streams_rows(const BakeRequest& request, const ResolvedSolid& solid) {
  if (request.padding == 0) return true;
  const std::size_t ring = atlas_ring_floats(request, solid);
  return ring > 0 && ring < std::size_t(atlas_width(request)) * std::size_t(atlas_height(request)) * std::size_t(1 + solid.channels);
}
}  // namespace

TexelVector prepare_solid_map(const BakeRequest& request, const ResolvedSolid& solid) {
  if (streams_rows(request, solid)) {  // no map (write_solid_atlas): with padding, the ring of rows the raster pads in
    const std::size_t ring = atlas_ring_floats(request, solid);
    return ring ? touched_texels(ring) : TexelVector();
  }
  const std::size_t texels = std::size_t(atlas_width(request)) * std::size_t(atlas_height(request));
  return touched_texels(texels * std::size_t(1 + solid.channels));
}

SolidAtlasJob solid_atlas_job(const BakeRequest& request, const ResolvedSolid& solid, const Scene& scene) {
  SolidAtlasJob job = request_atlas_job(request, solid);
  job.scene = &scene;
  return job;
}

SolidOutcome write_solid_atlas(VulkanContext& context, const BakeRequest& request, const ResolvedSolid& solid,
                               const Scene& scene, const std::string& mesh_hash,
                               const std::function<void()>& device_done, TexelVector* prepared_map,
                               SolidAtlasInputs* inputs) {
  SolidOutcome outcome;
  SolidAtlasJob job = solid_atlas_job(request, solid, scene);
  job.prepared_map = prepared_map;
  job.inputs = inputs;

  ExrLayout layout;
  layout.width = job.width;
  layout.height = job.height;
  layout.channels = channel_names(solid.channels);
  layout.format = request.format;
  layout.compression = request.compression;
  layout.zip_level = request.zip_level;
  layout.attributes = solid_attributes(request, solid, "solid");
  layout.attributes.push_back({ExrAttribute::Kind::string, "kiln:space", std::string(to_string(solid.options.space)), 0.0f, 0});
  layout.attributes.push_back({ExrAttribute::Kind::int32, "kiln:samples", {}, 0.0f, request.samples});
  layout.attributes.push_back({ExrAttribute::Kind::int32, "kiln:padding", {}, 0.0f, request.padding});
  layout.attributes.push_back({ExrAttribute::Kind::int32, "kiln:uvSet", {}, 0.0f, request.uv_set});
  layout.attributes.push_back({ExrAttribute::Kind::string, "kiln:inputHash", mesh_hash, 0.0f, 0});
  ExrWriter writer(request.solid_path, layout);
  // Each band's rows checked and written (ExrWriter::write_float_rows: float rows copied by OpenEXR,
  // half rows converted first) as they become final (the raster's band sink, streams_rows: the file grows
  // while the device computes the next band, and no map is kept), or from the map.
  const std::size_t width = std::size_t(job.width), floats = std::size_t(1 + solid.channels);
  const std::size_t texel = floats * sizeof(float);
  auto write_rows = [&](int y0, int rows, const float* texels) {
    check_unbounded_values(request, solid, request.solid_path, texels + KILN_SOLID_VALUE_CHANNEL,
                           width * std::size_t(rows), floats, [&](std::size_t k) {
                             return "texel (" + std::to_string(k % width) + ", " + std::to_string(std::size_t(y0) + k / width) + ")";
                           });
    writer.write_float_rows(y0, rows, texels + KILN_SOLID_VALUE_CHANNEL, texel, texel * width);
  };
  if (streams_rows(request, solid)) job.band_sink = write_rows;

  Clock::time_point t = Clock::now();
  const SolidAtlasResult result = bake_solid_atlas(context, job);
  if (device_done) device_done();
  outcome.bake_seconds = seconds_since(t);
  outcome.device_seconds = result.map.stats.device_seconds;
  t = Clock::now();
  if (!job.band_sink) write_rows(0, job.height, result.map.texels.data());
  // The error of the values as the file stores them: a lossy codec's read back before the file is placed.
  std::optional<OutputReport::ValueError> error;
  const std::uint64_t file_bytes = writer.finish([&](const std::filesystem::path& written) {
    if (!result.checked) return;
    const bool lossy = lossy_compression(request.compression, request.format);
    error = solid_error_figure(solid_atlas_checks(result, job.width), std::size_t(solid.channels), request.format,
                               request.compression, lossy ? &written : nullptr);
  });
  outcome.write_seconds = seconds_since(t);
  outcome.output = solid_report("solid", request.solid_path, job.width, job.height, solid, request, file_bytes);
  outcome.output.solid_error = error;
  outcome.output.covered_texels = result.map.stats.covered_texels;
  outcome.detail = std::to_string(result.map.stats.tiles_dispatched) + " of " +
                   std::to_string(result.map.stats.tiles_total) + " tiles";
  return outcome;
}

std::string_view to_string(SolidSpace v) { return v == SolidSpace::world ? "world" : "object"; }

}  // namespace kiln
