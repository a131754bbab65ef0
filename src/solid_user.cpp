// solid_user: user GLSL patterns (`--pattern FILE.glsl`), checked and compiled at run time with the
// glslang library (the only run-time compilation in kiln, STYLE.md 4). The user's code sits between a
// head that declares no binding (noise, turbulence, the parameters: compute/solid_user_head.glsl) and a
// tail that declares the shader's bindings and main() (compute/solid_user_*_tail.glsl), so it can read
// nothing but its argument. Four guards make sure of it (docs/conventions.md, "User patterns"):
//   1. the source as the preprocessor reads it (continued lines joined, comments gone) is refused where
//      it names what could declare or reach memory (layout, buffer, uniform, shared, images, gl_
//      built-ins, #extension, token pasting, ...): the clear message for the usual mistake;
//   2. the proof: the user's code compiled after the same head and before a tail of stubs that declares
//      nothing (compute/solid_user_check_tail.glsl); that module's variables and instructions are the
//      user's own or the stubs', so any variable but a function's or a private one, any instruction that
//      reaches other invocations, and any function the user declares without defining it is refused;
//   3. in the bake's module, kiln's code calls no function of the user's but pattern() (an overload the
//      user defines must not capture a call of kiln's);
//   4. every access-chain index (arrays, matrices, vectors in variables) of the bake's module is clamped
//      into bounds (SPIRV-Tools' graphics robust access pass): past a local array's end a read or write
//      would reach the driver's stack (undefined in SPIR-V), now it reaches the last element.
// Macros the user defines are #undef'd before either tail.
#include <glslang/Public/ResourceLimits.h>
#include <glslang/Public/ShaderLang.h>
#include <glslang/SPIRV/GlslangToSpv.h>
#include <glslang/SPIRV/spirv.hpp>
#include <spirv-tools/optimizer.hpp>
#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <exception>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <string_view>
#include <vector>

#include "failure.h"
#include "solid.h"
#include "solid_glsl.h"

namespace kiln {
namespace {

bool is_identifier_start(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; }
bool is_identifier_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

// The source with every backslash-newline removed, as GLSL's preprocessor does before anything else (a
// continued line is one line, even inside a word or a comment); the removed newlines follow the joined
// line, so that the lines after it keep their numbers.
std::string join_continued_lines(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  int pending = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '\\') {
      std::size_t j = i + 1;
      if (j < s.size() && s[j] == '\r') ++j;
      if (j < s.size() && s[j] == '\n') {
        ++pending;
        i = j;
        continue;
      }
    }
    out += s[i];
    if (s[i] == '\n') {
      out.append(std::size_t(pending), '\n');
      pending = 0;
    }
  }
  out.append(std::size_t(pending), '\n');
  return out;
}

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
  // (prefix tests: std::regex recurses once a character, and a 30,000-character name overflowed the stack)
  const std::string_view v = w, typed = v.starts_with('u') || v.starts_with('i') ? v.substr(1) : v;
  for (std::string_view prefix : {"image", "sampler", "texture", "subpassInput"})
    if (v.starts_with(prefix) || typed.starts_with(prefix)) return true;
  for (std::string_view prefix : {"atomic", "subgroup", "memoryBarrier", "controlBarrier"})
    if (v.starts_with(prefix)) return true;
  return false;
}

// The identifiers and other characters of `code` (a preprocessor view: no comments), whitespace dropped:
// what the signature check below reads.
std::vector<std::string> code_tokens(const std::string& code) {
  std::vector<std::string> tokens;
  for (std::size_t i = 0; i < code.size();) {
    if (std::isspace(static_cast<unsigned char>(code[i]))) {
      ++i;
    } else if (is_identifier_start(code[i])) {
      std::size_t k = i;
      while (k < code.size() && is_identifier_char(code[k])) ++k;
      tokens.push_back(code.substr(i, k - i));
      i = k;
    } else {
      tokens.push_back(std::string(1, code[i++]));
    }
  }
  return tokens;
}

// What the preprocessor reads of the user's source: its lines joined where continued, its comments gone.
std::string preprocessor_view(const std::string& source) { return strip_comments(join_continued_lines(source)); }

// The #undef of every macro the user's source defines (wherever it does: under an #if too).
std::string undefine_user_macros(const std::string& source) {
  std::string undefs = "\n";
  std::istringstream lines(preprocessor_view(source));
  std::string l;
  while (std::getline(lines, l)) {  // [ \t]* # [ \t]* define [ \t]+ NAME
    auto blanks = [&](std::size_t i) {
      while (i < l.size() && (l[i] == ' ' || l[i] == '\t')) ++i;
      return i;
    };
    std::size_t i = blanks(0);
    if (i >= l.size() || l[i] != '#') continue;
    i = blanks(i + 1);
    if (l.compare(i, 6, "define") != 0) continue;
    const std::size_t name = blanks(i + 6);
    if (name == i + 6 || name >= l.size() || !is_identifier_start(l[name])) continue;
    std::size_t end = name;
    while (end < l.size() && is_identifier_char(l[end])) ++end;
    undefs += "#undef " + l.substr(name, end - name) + "\n";
  }
  return undefs;
}

// A SPIR-V module's functions, their names (glslang's mangled ones: "pattern(vf3;"), the calls between
// them, and what in it a user pattern must not contain: the first variable outside a function's or the
// private storage, the first instruction that reaches other invocations, the first extended set but GLSL's.
struct SpirvSummary {
  std::map<std::uint32_t, std::string> function_names;      // OpFunction result id -> OpName
  std::map<std::uint32_t, std::string> function_returns;    // OpFunction result id -> "float", "vec4", or ""
  std::vector<std::pair<std::uint32_t, std::uint32_t>> calls;  // caller, callee
  std::string refused;                                         // why, or empty
};

std::string spirv_string(std::span<const std::uint32_t> words) {
  std::string out;
  for (std::uint32_t w : words)
    for (int b = 0; b < 4; ++b) {
      const char c = char((w >> (8 * b)) & 0xffu);
      if (c == '\0') return out;
      out += c;
    }
  return out;
}

bool reaches_other_invocations(std::uint32_t op) {
  using namespace spv;
  return op == OpControlBarrier || op == OpMemoryBarrier || (op >= OpAtomicLoad && op <= OpAtomicXor) ||
         op == OpAtomicFlagTestAndSet || op == OpAtomicFlagClear || (op >= OpGroupAsyncCopy && op <= OpGroupSMax) ||
         (op >= OpGroupNonUniformElect && op <= OpGroupNonUniformQuadSwap) ||
         (op >= OpSubgroupBallotKHR && op <= OpSubgroupReadInvocationKHR) ||
         (op >= OpGroupIAddNonUniformAMD && op <= OpGroupSMaxNonUniformAMD) || op == OpReadClockKHR ||
         op == OpGroupNonUniformPartitionNV || op == OpBeginInvocationInterlockEXT ||
         op == OpEndInvocationInterlockEXT || op == OpKill || op == OpTerminateInvocation ||
         op == OpDemoteToHelperInvocation || op == OpConvertUToPtr ||
         (op >= OpSubgroupShuffleINTEL && op <= OpSubgroupImageMediaBlockWriteINTEL);
}

// The most bytes of variables a pattern's invocation may hold (functions' and private ones, each counted
// once): arrays of thousands of values are a mistake that costs lavapipe gigabytes and minutes to compile.
constexpr std::uint64_t kMaxPatternVariableBytes = 64 * 1024;

SpirvSummary summarize_spirv(std::span<const std::uint32_t> spirv) {
  SpirvSummary s;
  std::map<std::uint32_t, std::string> names;
  std::map<std::uint32_t, std::uint64_t> type_bytes;  // sized types; a runtime array has none
  std::map<std::uint32_t, std::uint32_t> pointee;     // pointer type -> the type it points to
  std::map<std::uint32_t, std::uint64_t> constants;   // 32-bit integer constants (array lengths)
  std::map<std::uint32_t, std::string> float_types;   // float and vec4 (of 32-bit floats) type ids
  auto bytes_of = [&](std::uint32_t type) {
    const auto found = type_bytes.find(type);
    return found == type_bytes.end() ? std::uint64_t(0) : found->second;
  };
  std::uint64_t variable_bytes = 0;
  std::uint32_t function = 0;
  for (std::size_t i = 5; i < spirv.size();) {
    const std::uint32_t op = spirv[i] & 0xffffu, count = spirv[i] >> 16;
    if (count == 0 || i + count > spirv.size()) fail(ErrorCode::internal, "", "glslang produced malformed SPIR-V");
    const std::span<const std::uint32_t> w = spirv.subspan(i, count);
    auto capped = [](std::uint64_t v) { return std::min<std::uint64_t>(v, std::uint64_t(1) << 40); };
    switch (op) {
      case spv::OpName:
        if (count >= 3) names[w[1]] = spirv_string(w.subspan(2));
        break;
      case spv::OpTypeBool: type_bytes[w[1]] = 4; break;
      case spv::OpTypeInt:
      case spv::OpTypeFloat:
        if (count >= 3) type_bytes[w[1]] = w[2] / 8;
        if (count >= 3 && op == spv::OpTypeFloat && w[2] == 32) float_types[w[1]] = "float";
        break;
      case spv::OpTypeVector:
      case spv::OpTypeMatrix:
        if (count >= 4) type_bytes[w[1]] = capped(bytes_of(w[2]) * w[3]);
        if (count >= 4 && op == spv::OpTypeVector && w[3] == 4 && float_types[w[2]] == "float")
          float_types[w[1]] = "vec4";
        break;
      case spv::OpTypeArray:
        if (count >= 4 && !constants.contains(w[3]) && s.refused.empty())
          s.refused = "declares an array whose length is not a constant";
        if (count >= 4) type_bytes[w[1]] = capped(bytes_of(w[2]) * constants[w[3]]);
        break;
      case spv::OpTypeStruct: {
        std::uint64_t sum = 0;
        for (std::uint32_t k = 2; k < count; ++k) sum = capped(sum + bytes_of(w[k]));
        type_bytes[w[1]] = sum;
        break;
      }
      case spv::OpTypePointer:
        if (count >= 4) pointee[w[1]] = w[3];
        // A pointer to anything but a function's or a private variable (a buffer reference, a built-in)
        if (count >= 4 && w[2] != spv::StorageClassFunction && w[2] != spv::StorageClassPrivate && s.refused.empty())
          s.refused = "declares or reads memory outside its own variables (SPIR-V storage class " +
                      std::to_string(w[2]) + "): a pattern reads nothing but its argument p";
        break;
      case spv::OpTypeForwardPointer:
        if (s.refused.empty()) s.refused = "declares a pointer: a pattern reads nothing but its argument p";
        break;
      case spv::OpExtension:
        if (s.refused.empty())
          s.refused = "needs the SPIR-V extension " + spirv_string(w.subspan(1)) + ": a pattern is plain GLSL 4.60";
        break;
      case spv::OpCapability:
        // Plain GLSL 4.60 with doubles and 64-bit integers: what the head and the user's code may need.
        if (count >= 2 && w[1] != spv::CapabilityShader && w[1] != spv::CapabilityMatrix &&
            w[1] != spv::CapabilityFloat64 && w[1] != spv::CapabilityInt64 && s.refused.empty())
          s.refused = "needs the SPIR-V capability " + std::to_string(w[1]) + ": a pattern is plain GLSL 4.60";
        break;
      case spv::OpConstant:
      case spv::OpSpecConstant:  // its default (kiln's octaves, 1..16, may replace it: a small array)
        if (count >= 4) constants[w[2]] = w[3];
        break;
      case spv::OpFunction:
        if (count >= 3) s.function_names[w[2]] = names[w[2]], s.function_returns[w[2]] = float_types[w[1]], function = w[2];
        break;
      case spv::OpFunctionCall:
        if (count >= 4) s.calls.emplace_back(function, w[3]);
        break;
      default: break;
    }
    if (s.refused.empty()) {
      if (op == spv::OpVariable && count >= 4 && w[3] != spv::StorageClassFunction && w[3] != spv::StorageClassPrivate)
        s.refused = "declares or reads memory outside its own variables (SPIR-V storage class " +
                    std::to_string(w[3]) + "): a pattern reads nothing but its argument p";
      else if (op == spv::OpVariable && count >= 4 &&
               (variable_bytes = capped(variable_bytes + bytes_of(pointee[w[1]]))) > kMaxPatternVariableBytes)
        s.refused = "holds at least " + std::to_string(variable_bytes) + " bytes of variables; at most " +
                    std::to_string(kMaxPatternVariableBytes) + " are allowed (an array of thousands of values?)";
      else if (op == spv::OpExtInstImport && count >= 3 && spirv_string(w.subspan(2)) != "GLSL.std.450")
        s.refused = "uses the instruction set " + spirv_string(w.subspan(2)) + ": a pattern may use GLSL's";
      else if (reaches_other_invocations(op))
        s.refused = "reaches other invocations or the device (SPIR-V instruction " + std::to_string(op) +
                    "): a pattern computes its value from p alone";
    }
    i += count;
  }
  return s;
}

// glslang's parser and its SPIR-V writer recurse once per operand of a long expression: a sum of 20000
// terms overflows a thread's usual 8 MiB. The compiles run on a thread of their own with this stack (only
// the pages touched are memory), and a pattern may expand to at most kMaxExpandedBytes.
constexpr std::size_t kCompileStackBytes = std::size_t(256) << 20;
constexpr std::size_t kMaxExpandedBytes = std::size_t(256) << 10;

// Runs `work` on a thread with a stack of `bytes`, waits for it, and rethrows what it threw.
void run_with_stack(std::size_t bytes, const std::function<void()>& work) {
  struct Job {
    const std::function<void()>* work;
    std::exception_ptr thrown;
  } job{&work, nullptr};
  auto entry = [](void* arg) -> void* {
    Job& j = *static_cast<Job*>(arg);
    try {
      (*j.work)();
    } catch (...) {
      j.thrown = std::current_exception();
    }
    return nullptr;
  };
  pthread_attr_t attributes;
  pthread_t thread;
  bool started = pthread_attr_init(&attributes) == 0 && pthread_attr_setstacksize(&attributes, bytes) == 0 &&
                 pthread_create(&thread, &attributes, entry, &job) == 0;
  pthread_attr_destroy(&attributes);
  if (!started) {
    work();  // no thread to be had: the caller's stack
    return;
  }
  pthread_join(thread, nullptr);
  if (job.thrown) std::rethrow_exception(job.thrown);
}

// Every glslang shader of a user pattern: GLSL for Vulkan 1.2, SPIR-V 1.5 (one environment, so that the
// built-in tables built once serve every compile).
void target_vulkan_1_2(glslang::TShader& shader) {
  shader.setEnvInput(glslang::EShSourceGlsl, EShLangCompute, glslang::EShClientVulkan, 100);
  shader.setEnvClient(glslang::EShClientVulkan, glslang::EShTargetVulkan_1_2);
  shader.setEnvTarget(glslang::EShTargetSpv, glslang::EShTargetSpv_1_5);
}

// glslang's preprocessor expands without bound (ten lines of macros that repeat each other make
// gigabytes), its parser folds constants without bound (const arrays of const arrays: 2 KB of text
// parsed in 2.3 s and 1.6 GB, then took 24 s to compile; twice the sizes would need 26 GB), and a glslang
// left running on a thread corrupts the next compile of the process: the text is preprocessed, then
// parsed, in a child process (fork: the same glslang, nothing of the parent's to share), at most
// kExpandSeconds and kExpandMemoryBytes for both (a pattern's parse takes a few MB), and killed past
// them. The size of the text once expanded (0 where glslang cannot preprocess it: its compile gives the
// error), or nothing past a limit.
constexpr int kExpandSeconds = 3;
constexpr rlim_t kExpandMemoryBytes = rlim_t(1) << 30;

std::optional<std::size_t> expanded_bytes(const std::string& version, const std::string& preamble,
                                          const std::string& user, const std::string& name) {
  int pipe_ends[2];
  if (pipe2(pipe_ends, O_CLOEXEC) != 0) fail(ErrorCode::internal, "", "pipe: " + std::string(std::strerror(errno)));
  const pid_t child = fork();
  if (child < 0) {
    close(pipe_ends[0]);
    close(pipe_ends[1]);
    fail(ErrorCode::internal, "", "fork: " + std::string(std::strerror(errno)));
  }
  if (child == 0) {
    close(pipe_ends[0]);
    // The child answers through the pipe alone: a sanitizer's out-of-memory report (the limit below,
    // reached) is not the user's to read.
    if (const int null = open("/dev/null", O_WRONLY); null >= 0) dup2(null, STDERR_FILENO);
    // kExpandMemoryBytes beyond what the process already maps (its threads' stacks, the driver; under
    // AddressSanitizer terabytes of shadow): a limit on the growth, not on the total.
    rlim_t mapped = 0;
    if (FILE* statm = std::fopen("/proc/self/statm", "r")) {
      unsigned long pages = 0;
      if (std::fscanf(statm, "%lu", &pages) == 1) mapped = rlim_t(pages) * rlim_t(sysconf(_SC_PAGESIZE));
      std::fclose(statm);
    }
    const rlimit memory{mapped + kExpandMemoryBytes, mapped + kExpandMemoryBytes};
    setrlimit(RLIMIT_AS, &memory);
    std::uint64_t bytes = 0;
    try {
      const char* strings[] = {version.c_str(), user.c_str()};
      const int lengths[] = {int(version.size()), int(user.size())};
      const char* names[] = {"kiln-pattern-version", name.c_str()};
      glslang::TShader shader(EShLangCompute);
      shader.setPreamble(preamble.c_str());
      shader.setStringsWithLengthsAndNames(strings, lengths, names, 2);
      target_vulkan_1_2(shader);
      glslang::TShader::ForbidIncluder includer;
      std::string expanded;
      const EShMessages rules = EShMessages(EShMsgSpvRules | EShMsgVulkanRules);
      if (shader.preprocess(GetDefaultResources(), 460, ENoProfile, false, false, rules, &expanded, includer))
        bytes = expanded.size();
      if (bytes > 0 && bytes <= kMaxExpandedBytes) {  // the parse the compiles will make, errors or not
        glslang::TShader parsed(EShLangCompute);
        parsed.setPreamble(preamble.c_str());
        parsed.setStringsWithLengthsAndNames(strings, lengths, names, 2);
        target_vulkan_1_2(parsed);
        (void)parsed.parse(GetDefaultResources(), 460, false, rules);
      }
    } catch (...) {
      _exit(3);  // out of memory
    }
    const bool sent = write(pipe_ends[1], &bytes, sizeof bytes) == ssize_t(sizeof bytes);
    _exit(sent ? 0 : 4);
  }
  close(pipe_ends[1]);
  pollfd wait{pipe_ends[0], POLLIN, 0};
  std::uint64_t bytes = 0;
  const bool answered = poll(&wait, 1, kExpandSeconds * 1000) == 1 &&
                        read(pipe_ends[0], &bytes, sizeof bytes) == ssize_t(sizeof bytes);
  close(pipe_ends[0]);
  if (!answered) kill(child, SIGKILL);
  while (waitpid(child, nullptr, 0) < 0 && errno == EINTR) {
  }
  if (!answered) return std::nullopt;
  return std::size_t(bytes);
}

std::string plain_name(const std::string& mangled) { return mangled.substr(0, mangled.find('(')); }

}  // namespace

std::string check_user_pattern(const std::string& name, const std::string& source) {
  // Lines end as kiln reads them: glslang also ends a line at a lone carriage return (and continues one
  // at a backslash before it), and other control characters are whitespace to it but not to the scan
  // below, so either could hide a directive in what kiln takes for a comment.
  int text_line = 1;
  for (std::size_t i = 0; i < source.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(source[i]);
    if (c == '\n') ++text_line;
    const bool crlf = c == '\r' && i + 1 < source.size() && source[i + 1] == '\n';
    if ((c < 0x20 && c != '\t' && c != '\n' && !crlf) || c == 0x7f) {
      char code[8];
      std::snprintf(code, sizeof code, "0x%02x", unsigned(c));
      return name + ":" + std::to_string(text_line) + ": holds the control character " + code +
             (c == '\r' ? " (a carriage return not followed by a line feed)" : "") +
             "; a pattern is plain text with LF or CRLF line ends";
    }
  }
  const std::string code = preprocessor_view(source);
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
    if (c == '#' && i + 1 < code.size() && code[i + 1] == '#')
      return where + "'##' (token pasting) is not allowed in a pattern: write the names out";
    if (c == '#') return where + "'#' may only begin a directive's line";
    // GLSL has no strings, but glslang's preprocessor reads "..." as one token: a "/*" in one would
    // start a comment for the scan here and not for glslang, hiding what follows from this check.
    if (c == '"' || c == '\'')
      return where + "'" + std::string(1, c) + "' is not allowed in a pattern outside comments (GLSL has no strings)";
    if (is_identifier_start(c)) {
      std::size_t k = i;
      while (k < code.size() && is_identifier_char(code[k])) ++k;
      const std::string word = code.substr(i, k - i);
      if (refused_word(word))
        return where + "'" + (word.size() > 64 ? word.substr(0, 64) + "..." : word) +
               "' is not allowed in a pattern: a pattern reads nothing but its argument p";
      if (word.starts_with("kiln_internal")) return where + "'" + word + "' is reserved";
      i = k;
      continue;
    }
    ++i;
  }
  // TYPE pattern ( vec3 NAME ): float or vec4.
  const std::vector<std::string> tokens = code_tokens(code);
  std::string other;
  for (std::size_t t = 0; t + 5 < tokens.size(); ++t)
    if (is_identifier_start(tokens[t][0]) && tokens[t + 1] == "pattern" && tokens[t + 2] == "(" && tokens[t + 3] == "vec3" &&
        is_identifier_start(tokens[t + 4][0]) && tokens[t + 5] == ")") {
      if (tokens[t] == "float" || tokens[t] == "vec4") return {};
      if (other.empty()) other = tokens[t];
    }
  if (!other.empty()) return name + ": pattern(vec3) returns " + other + "; it must return float or vec4";
  return name + ": defines no pattern; write `float pattern(vec3 p)` or `vec4 pattern(vec3 p)`";
}

namespace {

// `spirv` with every access chain's indices clamped into its arrays', vectors' and matrices' bounds
// (SPIRV-Tools' graphics robust access pass: Vulkan's robustBufferAccess rules, for a module's own
// composites too), the module validated first. Only this pass: the whole optimizer costs 40-60 ms a bake
// (compile_on_this_thread, "Unoptimized").
std::vector<std::uint32_t> clamp_indices(const std::vector<std::uint32_t>& spirv, const std::string& name) {
  spvtools::Optimizer optimizer(SPV_ENV_VULKAN_1_2);
  std::string messages;
  optimizer.SetMessageConsumer([&](spv_message_level_t, const char*, const spv_position_t&, const char* message) {
    if (messages.empty()) messages = message;
  });
  optimizer.RegisterPass(spvtools::CreateGraphicsRobustAccessPass());
  std::vector<std::uint32_t> clamped;
  if (!optimizer.Run(spirv.data(), spirv.size(), &clamped))
    fail(ErrorCode::internal, "", name + ": clamping its indices failed: " + (messages.empty() ? "no message" : messages));
  return clamped;
}

// compile_user_pattern's work, on a thread with kCompileStackBytes of stack.
UserPatternCode compile_on_this_thread(const std::string& name, const std::string& source, SolidTarget target) {
  const std::string undefs = undefine_user_macros(source);  // the user's macros reach no tail
  // glslang inserts the preamble after the #version line, which must come first: a string of its own.
  const std::string version = "#version 460\n";
  const std::string preamble = kiln_glsl_user_head;
  const std::string user = source + "\n";
  const EShMessages messages = EShMessages(EShMsgSpvRules | EShMsgVulkanRules);
  // glslang builds its built-in symbol tables at the first parse of a process (most of a compile's
  // time): built here, before the fork below, so that the child inherits them and the compiles reuse them.
  static std::once_flag built_ins;
  std::call_once(built_ins, [&] {
    const char* text = "#version 460\nvoid main() {}\n";
    glslang::TShader shader(EShLangCompute);
    shader.setStrings(&text, 1);
    target_vulkan_1_2(shader);
    (void)shader.parse(GetDefaultResources(), 460, false, messages);
  });
  // A few lines of macros can expand to megabytes, and a few const arrays fold to gigabytes: measured,
  // before glslang parses them here, with the same head (its macros decide what an #ifdef keeps).
  if (const std::optional<std::size_t> bytes = expanded_bytes(version, preamble, user, name); !bytes)
    fail(ErrorCode::input, "",
         name + ": its macros or constants take more than " + std::to_string(kExpandSeconds) +
             " s or 1 GiB to expand (macros that repeat other macros, or const arrays built of const arrays, grow "
             "exponentially); at most " +
             std::to_string(kMaxExpandedBytes) + " bytes once expanded");
  else if (*bytes > kMaxExpandedBytes)
    fail(ErrorCode::input, "",
         name + ": is " + std::to_string(*bytes) + " bytes once its macros are expanded; at most " +
             std::to_string(kMaxExpandedBytes));
  // The module of the user's code between the head and `tail` (whose name glslang's messages give).
  // keep_uncalled: every function of the user's in the module, called or not (the proof reads them all:
  // a function no call of the user's reaches might still be taken by one of kiln's).
  auto compile = [&](const std::string& tail, const char* tail_name, bool keep_uncalled) {
    const EShMessages rules = keep_uncalled ? EShMessages(messages | EShMsgKeepUncalled) : messages;
    const std::string after = undefs + tail;
    const char* strings[] = {version.c_str(), user.c_str(), after.c_str()};
    const int lengths[] = {int(version.size()), int(user.size()), int(after.size())};
    const char* names[] = {"kiln-pattern-version", name.c_str(), tail_name};
    auto first_error = [&](const char* log) {
      // "ERROR: FILE:LINE: message" -> "FILE:LINE: message" (the first error; glslang stops soon after).
      std::istringstream lines(log);
      std::string l;
      bool missing_body = false;
      while (std::getline(lines, l)) {
        while (!l.empty() && (l.back() == ' ' || l.back() == '\r')) l.pop_back();
        if (missing_body) {  // the function's mangled name, on the line after the message
          while (!l.empty() && (l.front() == ' ' || l.front() == '\t')) l.erase(l.begin());
          return name + ": calls " + plain_name(l) + "(), which it declares but does not define (a pattern may "
                                                    "call its own functions, GLSL's, noise, turbulence and the "
                                                    "kiln_ parameters)";
        }
        if (l.rfind("ERROR: ", 0) != 0) continue;
        l = l.substr(7);
        if (l.find("No function definition (body) found") != std::string::npos) {
          missing_body = true;
          continue;
        }
        if (l.find(name + ":") == 0) return l;
        if (const std::size_t at = l.find(tail_name); at != std::string::npos) {
          // "TAIL:LINE: message": the tail's line means nothing to the user.
          std::string what = l.substr(at + std::strlen(tail_name));
          // Without its ":LINE: " prefix.
          if (what.starts_with(':')) {
            std::size_t k = 1;
            while (k < what.size() && std::isdigit(static_cast<unsigned char>(what[k]))) ++k;
            if (k > 1 && k < what.size() && what[k] == ':') {
              ++k;
              while (k < what.size() && std::isspace(static_cast<unsigned char>(what[k]))) ++k;
              what = what.substr(k);
            }
          }
          return name + ": after its last line: " + what +
                 " (the pattern clashes with kiln's shader: check that it defines pattern() once, no main(), "
                 "and no function of noise, turbulence or the kiln_ parameters, and closes every brace and #if)";
        }
        return name + ": " + l;
      }
      return name + ": " + std::string(log);
    };
    glslang::TShader shader(EShLangCompute);
    shader.setPreamble(preamble.c_str());
    shader.setStringsWithLengthsAndNames(strings, lengths, names, 3);
    target_vulkan_1_2(shader);
    if (!shader.parse(GetDefaultResources(), 460, false, rules))
      fail(ErrorCode::input, "", first_error(shader.getInfoLog()));
    glslang::TProgram program;
    program.addShader(&shader);
    if (!program.link(rules)) fail(ErrorCode::input, "", first_error(program.getInfoLog()));
    std::vector<std::uint32_t> spirv;
    glslang::SpvOptions options;
    // Unoptimized, unlike the built-in shaders (cmake/KilnShaders.cmake -Os): SPIRV-Tools' optimizer saves
    // lavapipe ~5 ms of pipeline creation for a user pattern's module but costs the host 40-60 ms at every
    // bake (docs/benchmarks.md, "Optimized SPIR-V"). Function names kept: the guards below read them.
    options.disableOptimizer = true;
    glslang::GlslangToSpv(*program.getIntermediate(EShLangCompute), spirv, &options);
    if (spirv.size() < 5) fail(ErrorCode::internal, "", name + ": glslang produced no SPIR-V");
    return spirv;
  };

  // Guard 2, the proof: alone with stubs, everything in the module but main() and the stubs is the user's.
  const SpirvSummary alone = summarize_spirv(compile(kiln_glsl_user_check_tail, "kiln-pattern-check", true));
  if (!alone.refused.empty()) fail(ErrorCode::input, "", name + ": " + alone.refused);
  static const std::set<std::string> stubs = {
      "main(",          "noise(vf3;",      "turbulence(vf3;",      "kiln_frequency_d(", "kiln_noise_frequency_d(",
      "kiln_amplitude_d(", "kiln_phase_d(", "kiln_frequency(",     "kiln_noise_frequency(", "kiln_amplitude(",
      "kiln_phase(",    "kiln_octave_count(", "kiln_user_value(f1;", "kiln_user_value(vf4;"};
  std::set<std::string> user_functions;
  UserPatternCode code;
  bool has_pattern = false;
  for (const auto& [id, function] : alone.function_names) {
    if (!stubs.contains(function)) user_functions.insert(function);
    if (function != "pattern(vf3;") continue;
    const std::string& returns = alone.function_returns.at(id);
    if (returns != "float" && returns != "vec4")
      fail(ErrorCode::input, "", name + ": pattern(vec3) must return float or vec4");
    has_pattern = true;
    code.rgba = returns == "vec4";
  }
  if (!has_pattern)
    fail(ErrorCode::input, "", name + ": defines no pattern; write `float pattern(vec3 p)` or `vec4 pattern(vec3 p)`");

  code.spirv =
      compile(target == SolidTarget::atlas ? kiln_glsl_user_atlas_tail : kiln_glsl_user_volume_tail, "kiln-pattern-tail", false);
  // Guard 3: kiln's functions call the user's pattern() and nothing else of the user's.
  const SpirvSummary bake = summarize_spirv(code.spirv);
  auto function_name = [&](std::uint32_t id) {
    const auto found = bake.function_names.find(id);
    return found == bake.function_names.end() ? std::string() : found->second;
  };
  for (const auto& [caller, callee] : bake.calls) {
    const std::string to = function_name(callee);
    if (user_functions.contains(to) && !user_functions.contains(function_name(caller)) && to != "pattern(vf3;")
      fail(ErrorCode::input, "",
           name + ": defines " + plain_name(to) + "(), which kiln's shader calls with these arguments: rename it");
  }
  // Guard 4: indices clamped (the guards above read the module as glslang wrote it).
  code.spirv = clamp_indices(code.spirv, name);
  return code;
}

}  // namespace

UserPatternCode compile_user_pattern(const std::string& name, const std::string& source, SolidTarget target) {
  static std::once_flag init;
  std::call_once(init, [] { glslang::InitializeProcess(); });
  // One compile at a time (a recipe's bakes may run together): no other thread is inside glslang when
  // the expansion's child is forked, so the child finds none of glslang's locks held.
  static std::mutex one_at_a_time;
  const std::lock_guard lock(one_at_a_time);
  UserPatternCode code;
  run_with_stack(kCompileStackBytes, [&] { code = compile_on_this_thread(name, source, target); });
  return code;
}

}  // namespace kiln
