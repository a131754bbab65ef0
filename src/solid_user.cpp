// solid_user: user GLSL patterns (`--pattern FILE.glsl`), checked and compiled at run time with the
// glslang library (the only run-time compilation in kiln, STYLE.md 4). The user's code sits between a
// head that declares no binding (noise, turbulence, the parameters: compute/solid_user_head.glsl) and a
// tail that declares the shader's bindings and main() (compute/solid_user_*_tail.glsl), so it can read
// nothing but its argument: names declared after it are undeclared for it, and the words that could
// declare or reach memory (layout, buffer, uniform, shared, images, gl_ built-ins, #extension, ...) are
// refused before compiling. Macros it defines are #undef'd before the tail.
#include <glslang/Public/ResourceLimits.h>
#include <glslang/Public/ShaderLang.h>
#include <glslang/SPIRV/GlslangToSpv.h>

#include <mutex>
#include <regex>
#include <set>
#include <sstream>

#include "failure.h"
#include "solid.h"
#include "solid_glsl.h"

namespace kiln {
namespace {

bool is_identifier_start(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; }
bool is_identifier_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

// The source with comments replaced by spaces (newlines kept, so lines stay where they were).
std::string strip_comments(const std::string& s) {
  std::string out = s;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (out[i] == '/' && i + 1 < out.size() && out[i + 1] == '/') {
      while (i < out.size() && out[i] != '\n') out[i++] = ' ';
    } else if (out[i] == '/' && i + 1 < out.size() && out[i + 1] == '*') {
      out[i] = out[i + 1] = ' ';
      i += 2;
      while (i < out.size() && !(out[i] == '*' && i + 1 < out.size() && out[i + 1] == '/')) {
        if (out[i] != '\n') out[i] = ' ';
        ++i;
      }
      if (i < out.size()) out[i] = ' ';
      if (i + 1 < out.size()) out[i + 1] = ' ';
      ++i;
    }
  }
  return out;
}

bool refused_word(const std::string& w) {
  // Storage, memory and synchronization words; parameter qualifiers (in, out, inout) stay allowed.
  static const std::set<std::string> words = {"layout",   "buffer",   "uniform",  "shared",     "attribute",
                                              "varying",  "coherent", "volatile", "restrict",   "readonly",
                                              "writeonly", "subroutine", "barrier", "debugPrintf", "atomic_uint"};
  if (words.contains(w)) return true;
  if (w.starts_with("gl_") || w.starts_with("GL_")) return true;
  // image*, iimage*, uimage*, sampler*, texture*, subgroup*, atomic*, memoryBarrier*, imageLoad, ...
  static const std::regex opaque("^(u|i)?(image|sampler|texture|subpassInput)[A-Za-z0-9_]*$|^(atomic|subgroup|memoryBarrier|controlBarrier)[A-Za-z0-9_]*$");
  return std::regex_match(w, opaque);
}

}  // namespace

std::string check_user_pattern(const std::string& name, const std::string& source) {
  const std::string code = strip_comments(source);
  int line = 1;
  bool line_start = true;
  for (std::size_t i = 0; i < code.size();) {
    const char c = code[i];
    if (c == '\n') {
      ++line;
      line_start = true;
      ++i;
      continue;
    }
    if (c == ' ' || c == '\t' || c == '\r') {
      ++i;
      continue;
    }
    const std::string where = name + ":" + std::to_string(line) + ": ";
    if (c == '#' && line_start) {
      std::size_t j = i + 1;
      while (j < code.size() && (code[j] == ' ' || code[j] == '\t')) ++j;
      std::size_t k = j;
      while (k < code.size() && is_identifier_char(code[k])) ++k;
      const std::string directive = code.substr(j, k - j);
      static const std::set<std::string> allowed = {"define", "undef", "if", "ifdef", "ifndef", "else", "elif", "endif", "error", ""};
      if (!allowed.contains(directive))
        return where + "'#" + directive + "' is not allowed in a pattern (kiln sets the version and extensions)";
      i = k;
      line_start = false;
      continue;
    }
    line_start = false;
    if (is_identifier_start(c)) {
      std::size_t k = i;
      while (k < code.size() && is_identifier_char(code[k])) ++k;
      const std::string word = code.substr(i, k - i);
      if (refused_word(word))
        return where + "'" + word + "' is not allowed in a pattern: a pattern reads nothing but its argument p";
      if (word.starts_with("kiln_internal")) return where + "'" + word + "' is reserved";
      i = k;
      continue;
    }
    ++i;
  }
  static const std::regex signature(R"((^|[^A-Za-z0-9_])(float|vec4)\s+pattern\s*\(\s*vec3\s+[A-Za-z_][A-Za-z0-9_]*\s*\))");
  if (!std::regex_search(code, signature))
    return name + ": defines no pattern; write `float pattern(vec3 p)` or `vec4 pattern(vec3 p)`";
  return {};
}

std::vector<std::uint32_t> compile_user_pattern(const std::string& name, const std::string& source, bool rgba,
                                                SolidTarget target) {
  (void)rgba;  // the tail's kiln_user_value overloads pick float or vec4
  static std::once_flag init;
  std::call_once(init, [] { glslang::InitializeProcess(); });

  // Macros the user defined must not reach the tail.
  std::string undefs = "\n";
  static const std::regex define(R"(^[ \t]*#[ \t]*define[ \t]+([A-Za-z_][A-Za-z0-9_]*))");
  {
    std::istringstream lines(strip_comments(source));
    std::string l;
    std::smatch m;
    while (std::getline(lines, l))
      if (std::regex_search(l, m, define)) undefs += "#undef " + m[1].str() + "\n";
  }
  // glslang inserts the preamble after the #version line, which must come first: a string of its own.
  const std::string version = "#version 460\n";
  const std::string preamble = kiln_glsl_user_head;
  const std::string tail =
      undefs + (target == SolidTarget::atlas ? kiln_glsl_user_atlas_tail : kiln_glsl_user_volume_tail);
  const std::string user = source + "\n";
  const char* strings[] = {version.c_str(), user.c_str(), tail.c_str()};
  const int lengths[] = {int(version.size()), int(user.size()), int(tail.size())};
  const char* names[] = {"kiln-pattern-version", name.c_str(), "kiln-pattern-tail"};

  glslang::TShader shader(EShLangCompute);
  shader.setPreamble(preamble.c_str());
  shader.setStringsWithLengthsAndNames(strings, lengths, names, 3);
  shader.setEnvInput(glslang::EShSourceGlsl, EShLangCompute, glslang::EShClientVulkan, 100);
  shader.setEnvClient(glslang::EShClientVulkan, glslang::EShTargetVulkan_1_2);
  shader.setEnvTarget(glslang::EShTargetSpv, glslang::EShTargetSpv_1_5);
  const EShMessages messages = EShMessages(EShMsgSpvRules | EShMsgVulkanRules);
  auto first_error = [&](const char* log) {
    // "ERROR: FILE:LINE: message" -> "FILE:LINE: message" (the first error; glslang stops soon after).
    std::istringstream lines(log);
    std::string l;
    while (std::getline(lines, l)) {
      if (l.rfind("ERROR: ", 0) == 0) {
        l = l.substr(7);
        while (!l.empty() && (l.back() == ' ' || l.back() == '\r')) l.pop_back();
        if (l.find(name + ":") == 0) return l;
        if (l.find("kiln-pattern-tail") != std::string::npos)
          return name + ": " + l + " (the pattern clashes with kiln's shader; check that it defines pattern() once "
                                   "and no main())";
        return name + ": " + l;
      }
    }
    return name + ": " + std::string(log);
  };
  if (!shader.parse(GetDefaultResources(), 460, false, messages)) fail(ErrorCode::input, "", first_error(shader.getInfoLog()));
  glslang::TProgram program;
  program.addShader(&shader);
  if (!program.link(messages)) fail(ErrorCode::input, "", first_error(program.getInfoLog()));
  std::vector<std::uint32_t> spirv;
  glslang::SpvOptions options;
  // Unoptimized, unlike the built-in shaders (cmake/KilnShaders.cmake -Os): SPIRV-Tools' optimizer saves
  // lavapipe ~5 ms of pipeline creation for a user pattern's module but costs the host 40-60 ms at every
  // bake (docs/benchmarks.md, "Optimized SPIR-V").
  options.disableOptimizer = true;
  glslang::GlslangToSpv(*program.getIntermediate(EShLangCompute), spirv, &options);
  if (spirv.empty()) fail(ErrorCode::internal, "", name + ": glslang produced no SPIR-V");
  return spirv;
}

}  // namespace kiln
