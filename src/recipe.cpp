// recipe: many bakes from one TOML file (toml++) in one process, on one Vulkan device whose pipelines
// are compiled once (docs/pipeline.md). The keys are `kiln bake`'s option names and take the values
// those options take, so a bake reads the same in a recipe and on a command line.
#include "kiln/recipe.h"

#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "analytic.h"
#include "bake_record.h"
#include "failure.h"
#include "stopwatch.h"

namespace kiln {
namespace {

namespace fs = std::filesystem;

// A value a key cannot take; the caller adds the recipe, line and key.
struct BadValue {
  std::string message;
};

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// A number as a message shows it: 6 significant digits (std::to_string printed 1e301's 300 digits).
std::string number_text(double x) {
  std::ostringstream out;
  out << x;
  return out.str();
}

std::string describe(const toml::node& v) {
  if (auto s = v.as_string()) return "'" + s->get() + "'";
  if (auto i = v.as_integer()) return std::to_string(i->get());
  if (auto b = v.as_boolean()) return b->get() ? "true" : "false";
  if (auto f = v.as_floating_point()) {
    // As written where it is a whole number: 4.0, not 4 (which would read as an integer).
    const std::string shown = number_text(f->get());
    return std::isfinite(f->get()) && shown.find_first_of(".en") == std::string::npos ? shown + ".0" : shown;
  }
  return v.is_array() ? "an array" : v.is_table() ? "a table" : "a date or time";
}

std::string text(const toml::node& v) {
  if (auto s = v.as_string()) return s->get();
  throw BadValue{describe(v) + " is not a string; write it in quotes"};
}

// Integers as CLI11 takes them: a TOML integer, or a string of one.
long long integer(const toml::node& v, long long lo, long long hi) {
  long long n = 0;
  if (auto i = v.as_integer()) {
    n = i->get();
  } else if (auto s = v.as_string()) {
    std::size_t used = 0;
    try {
      n = std::stoll(s->get(), &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != s->get().size()) throw BadValue{describe(v) + " is not an integer"};
  } else {
    throw BadValue{describe(v) + " is not an integer"};
  }
  if (n < lo || n > hi) throw BadValue{std::to_string(n) + " is outside [" + std::to_string(lo) + ", " + std::to_string(hi) + "]"};
  return n;
}

double number(const toml::node& v, double lo, double hi) {
  double x = 0;
  if (auto f = v.as_floating_point()) {
    x = f->get();
  } else if (auto i = v.as_integer()) {
    x = double(i->get());
  } else if (auto s = v.as_string()) {
    std::size_t used = 0;
    try {
      x = std::stod(s->get(), &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != s->get().size()) throw BadValue{describe(v) + " is not a number"};
  } else {
    throw BadValue{describe(v) + " is not a number"};
  }
  if (!std::isfinite(x) || x < lo || x > hi) throw BadValue{describe(v) + " is outside [" + number_text(lo) + ", " + number_text(hi) + "]"};
  return x;
}

bool flag(const toml::node& v) {
  if (auto b = v.as_boolean()) return b->get();
  throw BadValue{describe(v) + " is not true or false"};
}

template <class E>
E choice(const toml::node& v, std::initializer_list<E> values) {
  const std::string given = lower(text(v));
  std::string names;
  for (E e : values) {
    if (lower(std::string(to_string(e))) == given) return e;
    names += (names.empty() ? "" : ", ") + std::string(to_string(e));
  }
  throw BadValue{describe(v) + " is not one of " + names};
}

// "a,b,c" or [a, b, c]: exactly `count` finite numbers.
std::vector<double> numbers(const toml::node& v, std::size_t count) {
  std::vector<double> out;
  if (auto a = v.as_array()) {
    for (const toml::node& e : *a) out.push_back(number(e, -1e300, 1e300));
  } else {
    const std::string s = text(v);
    std::size_t start = 0;
    while (start <= s.size()) {
      const std::size_t end = std::min(s.find(',', start), s.size());
      const std::string word = s.substr(start, end - start);
      char* stop = nullptr;
      const double x = std::strtod(word.c_str(), &stop);
      if (word.empty() || *stop != '\0' || !std::isfinite(x)) throw BadValue{describe(v) + " is not a list of numbers"};
      out.push_back(x);
      start = end + 1;
    }
  }
  if (count && out.size() != count)
    throw BadValue{describe(v) + " has " + std::to_string(out.size()) + " numbers; " + std::to_string(count) + " are needed"};
  return out;
}

// N or "WxH" (--size, --volume-res): `dims` sides, each within [1, hi].
std::vector<int> sides(const toml::node& v, int dims, int hi) {
  if (v.is_integer()) return std::vector<int>(std::size_t(dims), int(integer(v, 1, hi)));
  const std::string s = lower(text(v));
  std::vector<int> out;
  std::size_t start = 0;
  while (start <= s.size()) {
    const std::size_t end = std::min(s.find('x', start), s.size());
    const std::string word = s.substr(start, end - start);
    char* stop = nullptr;
    const long n = std::strtol(word.c_str(), &stop, 10);
    if (word.empty() || *stop != '\0' || n < 1 || n > hi)
      throw BadValue{describe(v) + " is not N or " + std::string(dims == 2 ? "WxH" : "NXxNYxNZ") + " with sides 1.." +
                     std::to_string(hi)};
    out.push_back(int(n));
    start = end + 1;
  }
  if (out.size() == 1) out.assign(std::size_t(dims), out[0]);
  if (out.size() != std::size_t(dims)) throw BadValue{describe(v) + " is not N or WxH"};
  return out;
}

// --transform: 16 numbers, translate:X,Y,Z, scale:S or scale:X,Y,Z; several compose, the first applied first.
std::array<double, 16> transforms(const toml::node& v) {
  std::vector<std::string> steps;
  if (auto a = v.as_array()) {
    for (const toml::node& e : *a) steps.push_back(text(e));
  } else {
    steps.push_back(text(v));
  }
  std::array<double, 16> m = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  for (const std::string& t : steps) {
    std::array<double, 16> step = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    toml::value<std::string> rest(t.substr(t.find(':') == std::string::npos ? 0 : t.find(':') + 1));
    if (t.rfind("translate:", 0) == 0) {
      std::vector<double> x = numbers(rest, 3);
      step[3] = x[0], step[7] = x[1], step[11] = x[2];
    } else if (t.rfind("scale:", 0) == 0) {
      std::vector<double> x = numbers(rest, 0);
      if (x.size() != 1 && x.size() != 3) throw BadValue{"'" + t + "' is not scale:S or scale:X,Y,Z"};
      step[0] = x[0], step[5] = x.size() == 3 ? x[1] : x[0], step[10] = x.size() == 3 ? x[2] : x[0];
    } else {
      std::vector<double> x = numbers(toml::value<std::string>(t), 16);
      std::copy(x.begin(), x.end(), step.begin());
    }
    std::array<double, 16> r{};
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        for (int k = 0; k < 4; ++k) r[std::size_t(4 * i + j)] += step[std::size_t(4 * i + k)] * m[std::size_t(4 * k + j)];
    m = r;
  }
  return m;
}

struct Context {
  fs::path folder;  // the recipe's: relative paths are taken from it
  fs::path path(const toml::node& v) const {
    const fs::path p = text(v);
    if (p.empty()) throw BadValue{"is empty; give a file name"};
    return p.is_absolute() ? p : (folder / p).lexically_normal();
  }
};

using Setter = void (*)(const toml::node&, BakeRequest&, const Context&);

// The keys, as `kiln bake` names its options (cli/main.cpp; tests/cli_recipe_tests.cpp checks that each
// is one of them).
const std::map<std::string, Setter>& setters() {
  static const std::map<std::string, Setter> table = {
      {"height", [](const toml::node& v, BakeRequest& r, const Context& c) {
         const std::string s = text(v);
         if (s.rfind("analytic:", 0) == 0) {
           r.analytic_height = s.substr(9);
           r.height_path.clear();
         } else {
           r.height_path = c.path(v);
           r.analytic_height.clear();
         }
       }},
      {"mesh", [](const toml::node& v, BakeRequest& r, const Context& c) { r.mesh_path = c.path(v); }},
      {"uv", [](const toml::node& v, BakeRequest& r, const Context&) { r.uv_set = int(integer(v, 0, 7)); }},
      {"node", [](const toml::node& v, BakeRequest& r, const Context&) { r.node = text(v); }},
      {"tangents", [](const toml::node& v, BakeRequest& r, const Context&) {
         const std::string s = text(v);
         if (s != "auto" && s != "recompute") throw BadValue{describe(v) + " is not auto or recompute"};
         r.recompute_tangents = s == "recompute";
       }},
      {"height-channel", [](const toml::node& v, BakeRequest& r, const Context&) {
         r.height_channel = choice(v, {HeightChannel::first, HeightChannel::r, HeightChannel::g, HeightChannel::b,
                                       HeightChannel::a, HeightChannel::luma});
       }},
      {"invert-height", [](const toml::node& v, BakeRequest& r, const Context&) { r.invert_height = flag(v); }},
      {"max-size", [](const toml::node& v, BakeRequest& r, const Context&) { r.max_size = int(integer(v, 1, 32768)); }},
      {"normal-ts", [](const toml::node& v, BakeRequest& r, const Context& c) { r.normal_ts_path = c.path(v); }},
      {"normal-os", [](const toml::node& v, BakeRequest& r, const Context& c) { r.normal_os_path = c.path(v); }},
      {"normal-ws", [](const toml::node& v, BakeRequest& r, const Context& c) { r.normal_ws_path = c.path(v); }},
      {"frames", [](const toml::node& v, BakeRequest& r, const Context& c) { r.frames_path = c.path(v); }},
      {"samples", [](const toml::node& v, BakeRequest& r, const Context&) {
         r.samples = int(integer(v, 1, 16));
         if (r.samples != 1 && r.samples != 4 && r.samples != 9 && r.samples != 16)
           throw BadValue{std::to_string(r.samples) + " is not 1, 4, 9 or 16"};
       }},
      {"padding", [](const toml::node& v, BakeRequest& r, const Context&) {
         if (auto s = v.as_string(); s && s->get() == "all") {
           r.padding = -1;
         } else {
           r.padding = int(integer(v, 0, 4096));
         }
       }},
      {"mesh-out", [](const toml::node& v, BakeRequest& r, const Context& c) { r.mesh_out_path = c.path(v); }},
      {"size", [](const toml::node& v, BakeRequest& r, const Context&) {
         const std::vector<int> s = sides(v, 2, 32768);
         r.output_width = s[0], r.output_height = s[1];
       }},
      {"format", [](const toml::node& v, BakeRequest& r, const Context&) {
         r.format = choice(v, {PixelFormat::half, PixelFormat::float32});
       }},
      {"compression", [](const toml::node& v, BakeRequest& r, const Context&) {
         r.compression = choice(v, {Compression::none, Compression::rle, Compression::zips, Compression::zip,
                                    Compression::piz, Compression::pxr24, Compression::b44, Compression::b44a,
                                    Compression::dwaa, Compression::dwab});
       }},
      {"zip-level", [](const toml::node& v, BakeRequest& r, const Context&) { r.zip_level = int(integer(v, 1, 9)); }},
      {"height-scale", [](const toml::node& v, BakeRequest& r, const Context&) { r.height_scale = float(number(v, -1e6, 1e6)); }},
      {"filter", [](const toml::node& v, BakeRequest& r, const Context&) {
         r.filter = choice(v, {Filter::central, Filter::sobel, Filter::scharr, Filter::prewitt, Filter::central4,
                               Filter::central6});
       }},
      {"wrap", [](const toml::node& v, BakeRequest& r, const Context&) {
         r.wrap = choice(v, {Wrap::repeat, Wrap::clamp, Wrap::mirror});
       }},
      {"normal-y", [](const toml::node& v, BakeRequest& r, const Context&) { r.normal_y = choice(v, {NormalY::up, NormalY::down}); }},
      {"encoding", [](const toml::node& v, BakeRequest& r, const Context&) {
         r.encoding = choice(v, {Encoding::unorm, Encoding::signed_values});
       }},
      {"bitangent", [](const toml::node& v, BakeRequest& r, const Context&) {
         r.bitangent = choice(v, {Bitangent::vertex, Bitangent::pixel});
       }},
      {"tile-width", [](const toml::node& v, BakeRequest& r, const Context&) { r.max_tile_width = int(integer(v, 1, 32768)); }},
      {"band-texels", [](const toml::node& v, BakeRequest& r, const Context&) {
         r.max_band_texels = integer(v, 1, std::int64_t(1) << 30);
       }},
      {"solid", [](const toml::node& v, BakeRequest& r, const Context& c) { r.solid_path = c.path(v); }},
      {"volume", [](const toml::node& v, BakeRequest& r, const Context& c) { r.volume_path = c.path(v); }},
      {"volume-res", [](const toml::node& v, BakeRequest& r, const Context&) {
         const std::vector<int> s = sides(v, 3, 16384);
         r.volume_resolution = {s[0], s[1], s[2]};
       }},
      {"bounds", [](const toml::node& v, BakeRequest& r, const Context&) {
         const std::vector<double> b = numbers(v, 6);
         std::copy(b.begin(), b.end(), r.volume_bounds.begin());
       }},
      {"pattern", [](const toml::node& v, BakeRequest& r, const Context& c) {
         const std::string s = text(v);
         r.solid.pattern = s.find('.') != std::string::npos || s.find('/') != std::string::npos ? c.path(v).string() : s;
       }},
      {"frequency", [](const toml::node& v, BakeRequest& r, const Context&) { r.solid.frequency = number(v, -1e6, 1e6); }},
      {"noise-frequency", [](const toml::node& v, BakeRequest& r, const Context&) {
         r.solid.noise_frequency = number(v, -1e6, 1e6);
       }},
      {"phase", [](const toml::node& v, BakeRequest& r, const Context&) {
         const std::vector<double> p = numbers(v, 3);
         std::copy(p.begin(), p.end(), r.solid.phase.begin());
       }},
      {"amplitude", [](const toml::node& v, BakeRequest& r, const Context&) { r.solid.amplitude = number(v, -1e6, 1e6); }},
      {"octaves", [](const toml::node& v, BakeRequest& r, const Context&) { r.solid.octaves = int(integer(v, 1, 16)); }},
      {"abs", [](const toml::node& v, BakeRequest& r, const Context&) { r.solid.absolute = flag(v); }},
      {"colors", [](const toml::node& v, BakeRequest& r, const Context& c) {
         const std::string s = text(v);
         r.solid.colors = s == "marble" || s == "wood" || s == "grey" || s.empty() ? s : c.path(v).string();
       }},
      {"space", [](const toml::node& v, BakeRequest& r, const Context&) {
         r.solid.space = choice(v, {SolidSpace::world, SolidSpace::object});
       }},
      {"transform", [](const toml::node& v, BakeRequest& r, const Context&) { r.solid.transform = transforms(v); }},
      {"depfile", [](const toml::node& v, BakeRequest& r, const Context& c) { r.depfile_path = c.path(v); }},
  };
  return table;
}

// Options of the whole process, given on the command line rather than per bake.
const std::set<std::string>& process_keys() {
  static const std::set<std::string> keys = {"report", "device", "validate", "quiet", "recipe", "jobs", "keep-going",
                                             "force"};
  return keys;
}

[[noreturn]] void bad(const fs::path& file, const toml::source_region& where, const std::string& key,
                      const std::string& message) {
  fail(ErrorCode::usage, file.string() + ":" + std::to_string(where.begin.line),
       (key.empty() ? "" : key + ": ") + message);
}

// Applies one table of keys (defaults, a group, a bake) to `request`.
void apply(const toml::table& table, const fs::path& file, const Context& context, BakeRequest& request,
           const std::set<std::string>& skip) {
  for (const auto& [k, v] : table) {
    const std::string key(k.str());
    if (skip.count(key)) continue;
    if (process_keys().count(key))
      bad(file, v.source(), key, "is an option of the whole run; pass --" + key + " on the command line");
    auto setter = setters().find(key);
    if (setter == setters().end()) {
      std::string hint;
      for (const auto& [known, unused] : setters()) {
        (void)unused;
        if (lower(known) == lower(key) || (known.size() > 2 && key.size() > 2 && known.substr(0, 3) == key.substr(0, 3)))
          hint = "; did you mean '" + known + "'?";
      }
      bad(file, v.source(), key, "is not an option of kiln bake" + hint + " (docs/pipeline.md lists the keys)");
    }
    try {
      setter->second(v, request, context);
    } catch (const BadValue& e) {
      bad(file, v.source(), key, e.message);
    }
  }
}

constexpr std::uintmax_t kMaxRecipeBytes = 4u << 20;
constexpr int kMaxRecipeKeyDots = 64;

Recipe parse(const fs::path& file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) fail(ErrorCode::input, file.string(), "does not exist or is not a file");
  // What toml++ 3.3 does not bound: a dotted key or table header of tens of thousands of parts recursed
  // once a part and overflowed the stack. A recipe is a page of text: its size is capped, and so are a
  // line's dots outside quotes (a recipe's keys have one at most, its numbers one each, its paths are
  // quoted).
  std::string text;  // read once: scanned here, then parsed
  {
    const std::uintmax_t bytes = fs::file_size(file, ec);
    if (!ec && bytes > kMaxRecipeBytes)
      fail(ErrorCode::usage, file.string(),
           "is " + std::to_string(bytes) + " bytes, more than a recipe may be (" + std::to_string(kMaxRecipeBytes) + ")");
    std::ifstream in(file, std::ios::binary);
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    std::istringstream lines(text);
    std::string line;
    for (int number = 1; std::getline(lines, line); ++number) {
      int dots = 0;
      char quote = 0;
      for (std::size_t i = 0; i < line.size(); ++i) {
        const char c = line[i];
        if (quote) {
          if (c == '\\' && quote == '"') ++i;
          else if (c == quote) quote = 0;
        } else if (c == '"' || c == '\'') {
          quote = c;
        } else if (c == '#') {
          break;
        } else if (c == '.') {
          ++dots;
        }
      }
      if (dots > kMaxRecipeKeyDots)
        fail(ErrorCode::usage, file.string() + ":" + std::to_string(number),
             "is not valid TOML for a recipe: more than " + std::to_string(kMaxRecipeKeyDots) +
                 " dots outside quotes (a dotted key of that many parts is no recipe's: [defaults], [group.NAME], "
                 "[[bake]] and single-word keys)");
    }
  }
  toml::table root;
  try {
    root = toml::parse(text, file.string());
  } catch (const toml::parse_error& e) {
    bad(file, e.source(), "", "is not valid TOML: " + std::string(e.description()));
  }
  Recipe recipe;
  recipe.file = file;
  Context context{file.parent_path()};
  for (const auto& [k, v] : root) {
    const std::string key(k.str());
    if (key != "defaults" && key != "group" && key != "bake")
      bad(file, v.source(), key, "is not a section of a recipe; expected [defaults], [group.NAME] or [[bake]]");
  }
  const toml::table* defaults = root["defaults"].as_table();
  if (root.contains("defaults") && !defaults) bad(file, root["defaults"].node()->source(), "defaults", "must be a table");
  const toml::table* groups = root["group"].as_table();
  if (root.contains("group") && !groups) bad(file, root["group"].node()->source(), "group", "must hold tables [group.NAME]");
  if (groups)
    for (const auto& [name, g] : *groups)
      if (!g.is_table()) bad(file, g.source(), "group." + std::string(name.str()), "must be a table");
  const toml::array* bakes = root["bake"].as_array();
  if (!bakes || bakes->empty())
    fail(ErrorCode::usage, file.string(), "holds no [[bake]] entries; add one per bake (docs/pipeline.md)");

  std::map<std::string, std::string> written_by;  // output path -> "line N"
  std::set<std::string> names;
  for (const toml::node& node : *bakes) {
    const toml::table* bake = node.as_table();
    if (!bake) bad(file, node.source(), "bake", "must be a table ([[bake]])");
    RecipeBake entry;
    entry.line = int(node.source().begin.line);
    BakeRequest& r = entry.request;
    if (defaults) apply(*defaults, file, context, r, {});
    if (const toml::node* g = bake->get("group")) {
      const std::string name = g->is_string() ? g->as_string()->get() : "";
      const toml::node* group = groups ? groups->get(name) : nullptr;
      if (!group) bad(file, g->source(), "group", describe(*g) + " is not a [group.NAME] of this recipe");
      apply(*group->as_table(), file, context, r, {});
    }
    apply(*bake, file, context, r, {"group", "name"});
    if (const toml::node* n = bake->get("name")) {
      if (!n->is_string() || n->as_string()->get().empty()) bad(file, n->source(), "name", "must be a non-empty string");
      entry.name = n->as_string()->get();
    }
    const std::vector<fs::path> outputs = output_paths(r);
    if (outputs.empty())
      bad(file, node.source(), "",
          "this bake has no output; give one of normal-ts, normal-os, frames, mesh-out, solid or volume");
    if (entry.name.empty()) entry.name = outputs.front().filename().string();
    if (!names.insert(entry.name).second)
      bad(file, node.source(), "name", "'" + entry.name + "' names two bakes; give each a different name");
    for (const fs::path& out : outputs) {
      const std::string key = fs::absolute(out, ec).lexically_normal().string();
      auto [it, added] = written_by.emplace(key, std::to_string(entry.line));
      if (!added)
        bad(file, node.source(), "", out.string() + " is also written by the bake at line " + it->second +
                                         "; give each output one bake");
    }
    r.command_line = "kiln bake --recipe " + file.string() + " (" + entry.name + ")";
    recipe.bakes.push_back(std::move(entry));
  }
  return recipe;
}

}  // namespace

std::expected<Recipe, Error> load_recipe(const fs::path& file) {
  return guarded([&] { return parse(file); }, "split the recipe");
}

const std::vector<std::string>& recipe_keys() {
  static const std::vector<std::string> keys = [] {
    std::vector<std::string> k;
    for (const auto& [name, unused] : setters()) {
      (void)unused;
      k.push_back(name);
    }
    return k;
  }();
  return keys;
}

std::string_view to_string(RecipeBakeStatus s) {
  switch (s) {
    case RecipeBakeStatus::baked: return "baked";
    case RecipeBakeStatus::up_to_date: return "up to date";
    case RecipeBakeStatus::failed: return "failed";
    case RecipeBakeStatus::not_run: return "not run";
  }
  return "not run";
}

bool RecipeResult::all_succeeded() const {
  return std::all_of(bakes.begin(), bakes.end(), [](const RecipeBakeOutcome& b) {
    return b.status == RecipeBakeStatus::baked || b.status == RecipeBakeStatus::up_to_date;
  });
}

std::expected<RecipeResult, Error> run_recipe(const Recipe& recipe, const RecipeOptions& options,
                                              const std::function<void(const RecipeBakeOutcome&)>& on_done) {
  const Clock::time_point start = Clock::now();
  RecipeResult result;
  result.bakes.resize(recipe.bakes.size());
  for (std::size_t i = 0; i < result.bakes.size(); ++i) result.bakes[i].index = i;

  // The device is created by the first bake that needs one (a recipe with nothing to do starts no Vulkan).
  auto opened = open_shared_device(options.device, options.validate);
  if (!opened) return std::unexpected(opened.error());
  SharedDevice& device = **opened;

  std::atomic<std::size_t> next{0};
  std::atomic<bool> stop{false};
  std::mutex done_mutex;
  auto running = [&] { return !options.keep_running || options.keep_running(); };
  const ProgressFn progress = [&](std::string_view, double) { return running(); };
  auto worker = [&] {
    for (;;) {
      const std::size_t i = next++;
      if (i >= recipe.bakes.size() || stop || !running()) return;
      const Clock::time_point t = Clock::now();
      RecipeBakeOutcome& outcome = result.bakes[i];
      BakeRequest request = recipe.bakes[i].request;
      request.validate = options.validate;
      request.device = options.device;
      request.incremental = !options.force;  // the records decide; a bake with nothing to do needs no device
      std::expected<BakeResult, Error> baked = bake(request, device, progress);
      outcome.seconds = seconds_since(t);
      if (baked) {
        outcome.status = baked->up_to_date ? RecipeBakeStatus::up_to_date : RecipeBakeStatus::baked;
        outcome.result = std::move(*baked);
      } else {
        outcome.status = RecipeBakeStatus::failed;
        outcome.error = baked.error();
        if (!options.keep_going) stop = true;
      }
      std::lock_guard lock(done_mutex);
      if (on_done) on_done(outcome);
    }
  };
  const int jobs = std::clamp(options.jobs, 1, 64);
  std::vector<std::thread> threads;
  for (int j = 1; j < jobs; ++j) threads.emplace_back(worker);
  worker();
  for (std::thread& t : threads) t.join();

  result.device = device_name(device);
  result.pipelines_compiled = pipelines_compiled(device);
  result.pipeline_seconds = pipeline_seconds(device);
  result.device_seconds = shared_device_seconds(device);
  result.seconds = seconds_since(start);
  if (!options.depfile.empty() && result.all_succeeded()) {
    auto written = guarded(
        [&] {
          std::vector<fs::path> targets, files;
          std::set<std::string> seen;
          for (const RecipeBake& b : recipe.bakes)
            for (const fs::path& p : output_paths(b.request)) targets.push_back(p);
          for (const RecipeBakeOutcome& o : result.bakes)
            for (const std::string& f : o.result.files_read)
              if (seen.insert(f).second) files.push_back(f);
          write_depfile(options.depfile, targets, files);
          return 0;
        },
        "");
    if (!written) return std::unexpected(written.error());
  }
  return result;
}

std::string recipe_report_json(const Recipe& recipe, const RecipeResult& result) {
  nlohmann::json bakes = nlohmann::json::array();
  for (const RecipeBakeOutcome& o : result.bakes) {
    const RecipeBake& b = recipe.bakes[o.index];
    nlohmann::json j = {{"name", b.name}, {"line", b.line}, {"status", to_string(o.status)}, {"seconds", o.seconds}};
    if (o.status == RecipeBakeStatus::failed)
      j["error"] = {{"kind", to_string(o.error.code)}, {"file", o.error.file}, {"message", o.error.message}};
    if (o.status == RecipeBakeStatus::baked || o.status == RecipeBakeStatus::up_to_date)
      j["report"] = nlohmann::json::parse(report_json(o.result));
    bakes.push_back(std::move(j));
  }
  nlohmann::json counts = {{"baked", 0}, {"up to date", 0}, {"failed", 0}, {"not run", 0}};
  for (const RecipeBakeOutcome& o : result.bakes) counts[std::string(to_string(o.status))] = counts[std::string(to_string(o.status))].get<int>() + 1;
  const nlohmann::json j = {{"recipe", recipe.file.string()},
                            {"status", result.all_succeeded() ? "ok" : "error"},
                            {"counts", counts},
                            {"seconds", result.seconds},
                            {"device", result.device},
                            {"device_seconds", result.device_seconds},
                            {"pipelines_compiled", result.pipelines_compiled},
                            {"pipeline_seconds", result.pipeline_seconds},
                            {"bakes", bakes}};
  return j.dump(2) + "\n";
}

}  // namespace kiln
