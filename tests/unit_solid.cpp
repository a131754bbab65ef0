// Solid textures without a device: the tests' reference against Perlin's published values, kiln's own
// CPU evaluation against the reference, colour-table files and the user-pattern checks.
#include <gtest/gtest.h>

#include <cmath>

#include "failure.h"
#include "solid.h"
#include "solid_layout.h"
#include "solid_reference.h"

namespace kiln {
namespace {

using test::PatternParams;

TEST(SolidReference, PerlinsPublishedValues) {
  // Perlin's ImprovedNoise.java gives these (the values every port checks against).
  EXPECT_EQ(test::ref_noise(3.14, 42, 7), 0.13691995878400012);
  EXPECT_EQ(test::ref_noise(-4.20, 10, 6), 0.14208000000000043);
  EXPECT_EQ(test::ref_noise(0.5, 0.5, 0.5), -0.25);
  for (int i = -3; i <= 3; ++i) EXPECT_EQ(test::ref_noise(i, 2 * i, -i), 0.0) << "zero at every lattice point";
}

TEST(SolidReference, NoisePeriodIs256AndFarPointsKeepIt) {
  for (double offset : {256.0, 1e3 * 256, 2.0 * 16777216.0})
    EXPECT_NEAR(test::ref_noise(0.3 + offset, 0.7, 0.1), test::ref_noise(0.3, 0.7, 0.1), 1e-6);
}

TEST(SolidCpu, KilnsEvaluationMatchesTheReference) {
  const char* patterns[] = {"noise", "turbulence", "marble", "wood", "stripes", "rings", "ramp"};
  for (const char* name : patterns) {
    for (bool abs : {false, true}) {
      SolidOptions o;
      o.pattern = name;
      o.frequency = 2.5;
      o.noise_frequency = 1.5;
      o.amplitude = 3.0;
      o.octaves = 5;
      o.absolute = abs;
      o.phase = {0.25, -1.5, 3.0};
      const ResolvedSolid s = resolve_solid(o, {});
      PatternParams k{2.5, 1.5, 3.0, {0.25, -1.5, 3.0}, 5, abs};
      for (int i = 0; i < 200; ++i) {
        const double x = 0.37 * i - 20.1, y = 0.11 * i + 3.3, z = -0.23 * i + 0.05;
        const double want = test::ref_pattern(name, k, x, y, z);
        EXPECT_NEAR(solid_value_cpu(s, {x, y, z})[0], want, 1e-12) << name << " at " << i;
      }
    }
  }
}

// The atlas's check lattice: every 7th texel up to kMaxSolidChecks of them, a sparser one beyond.
TEST(SolidCpu, CheckLatticeStaysBounded) {
  EXPECT_EQ(solid_check_stride(64, 50), KILN_SOLID_CHECK_EVERY);
  EXPECT_EQ(solid_check_stride(2048, 2048), KILN_SOLID_CHECK_EVERY);
  EXPECT_EQ(solid_check_stride(3584, 3584), KILN_SOLID_CHECK_EVERY);  // 512^2 = kMaxSolidChecks exactly
  EXPECT_EQ(solid_check_stride(3585, 3584), 2 * KILN_SOLID_CHECK_EVERY);
  EXPECT_EQ(solid_check_stride(4096, 4096), 2 * KILN_SOLID_CHECK_EVERY);
  EXPECT_EQ(solid_check_stride(16384, 16384), 5 * KILN_SOLID_CHECK_EVERY);
  EXPECT_EQ(solid_check_stride(32768, 1), 1 * KILN_SOLID_CHECK_EVERY);  // 4682 texels in one row
  for (int side : {1, 100, 3585, 5000, 16384, 32768}) {
    const std::size_t stride = std::size_t(solid_check_stride(side, side));
    const std::size_t per_axis = (std::size_t(side) + stride - 1) / stride;
    EXPECT_LE(per_axis * per_axis, kMaxSolidChecks) << side;
    if (stride > KILN_SOLID_CHECK_EVERY) {  // sparser only as far as it must be
      EXPECT_GT(per_axis * per_axis, kMaxSolidChecks / 4) << side;
    }
  }
}

TEST(SolidCpu, ColourTables) {
  SolidOptions o;
  o.pattern = "ramp";
  o.colors = "grey";
  ResolvedSolid s = resolve_solid(o, {});
  EXPECT_EQ(s.channels, 3);
  EXPECT_NEAR(solid_value_cpu(s, {0.25, 0, 0})[1], 0.25, 1e-12);
  bool alpha = false;
  const auto table = parse_color_table("# a table\n0 0 0 0 0\n0.5, 1, 0.5, 0, 0.5\n1 1 1 1 1 # white\n", "t.txt", alpha);
  ASSERT_EQ(table.size(), 3u);
  EXPECT_TRUE(alpha);
  s.colors = table;
  s.table_alpha = alpha;
  const std::vector<test::RefColor> ref = {{0, {0, 0, 0, 0}}, {0.5, {1, 0.5, 0, 0.5}}, {1, {1, 1, 1, 1}}};
  for (double t : {-0.5, 0.0, 0.2, 0.5, 0.75, 1.0, 3.0}) {
    const auto got = solid_value_cpu(s, {t, 0, 0});
    const auto want = test::ref_lookup(ref, t - std::floor(t));
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(got[c], want[c], 1e-12) << t;
  }
  auto error = [](const std::string& text) {
    bool a = false;
    try {
      parse_color_table(text, "t.txt", a);
    } catch (const Failure& f) {
      return f.error().describe();
    }
    return std::string();
  };
  EXPECT_EQ(error("0 1 2\n"), "t.txt:1: has 3 numbers; a line is: position r g b [a]");
  EXPECT_EQ(error("0.5 1 1 1\n0.2 0 0 0\n"), "t.txt:2: positions must be in ascending order");
  EXPECT_EQ(error("0 1 1 1\n1 1 1 1 1\n"), "t.txt:2: every line needs the same count of numbers (all RGB or all RGBA)");
  EXPECT_EQ(error("0 x 1 1\n"), "t.txt:1: 'x' is not a finite number (as a 32-bit float); a line is: position r g b [a]");
  EXPECT_EQ(error("0 0 0 0\n1 1e39 1 1\n"),
            "t.txt:2: '1e39' is not a finite number (as a 32-bit float); a line is: position r g b [a]");
  EXPECT_EQ(error("# nothing\n"), "t.txt: holds no colours; a line is: position r g b [a]");
}

TEST(SolidOptionsCheck, OutOfRangeIsAUsageError) {
  auto code = [](SolidOptions o) {
    try {
      resolve_solid(o, {});
    } catch (const Failure& f) {
      return f.error().code;
    }
    return ErrorCode::internal;
  };
  SolidOptions o;
  o.octaves = 0;
  EXPECT_EQ(code(o), ErrorCode::usage);
  o = {};
  o.frequency = NAN;
  EXPECT_EQ(code(o), ErrorCode::usage);
  o = {};
  o.pattern = "granite";
  EXPECT_EQ(code(o), ErrorCode::usage);
}

TEST(UserPattern, WordsThatReachMemoryAreRefusedWithTheirLine) {
  EXPECT_EQ(check_user_pattern("p.glsl", "float pattern(vec3 p) { return p.x; }\n"), "");
  EXPECT_EQ(check_user_pattern("p.glsl", "// layout in a comment is fine\nvec4 pattern(vec3 q) { return vec4(q, 1); }"), "");
  EXPECT_EQ(check_user_pattern("p.glsl", "#extension GL_EXT_debug_printf : enable\nfloat pattern(vec3 p) { return 0.0; }"),
            "p.glsl:1: '#extension' is not allowed in a pattern (kiln sets the version and extensions)");
  EXPECT_EQ(check_user_pattern("p.glsl", "\nlayout(binding = 3) buffer B { float x[]; };\nfloat pattern(vec3 p) { return x[0]; }"),
            "p.glsl:2: 'layout' is not allowed in a pattern: a pattern reads nothing but its argument p");
  for (const char* word : {"uniform", "buffer", "shared", "gl_GlobalInvocationID", "imageLoad", "samplerBuffer", "subgroupAdd",
                           "atomicAdd", "barrier"}) {
    const std::string code = "float pattern(vec3 p) {\n  return float(" + std::string(word) + ");\n}\n";
    EXPECT_EQ(check_user_pattern("p.glsl", code),
              "p.glsl:2: '" + std::string(word) + "' is not allowed in a pattern: a pattern reads nothing but its argument p");
  }
  EXPECT_EQ(check_user_pattern("p.glsl", "float patterns(vec3 p) { return 0.0; }"),
            "p.glsl: defines no pattern; write `float pattern(vec3 p)` or `vec4 pattern(vec3 p)`");
}

TEST(UserPattern, CompileErrorsNameTheUsersFileAndLine) {
  try {
    compile_user_pattern("my_pattern.glsl", "float pattern(vec3 p) {\n  return undefined_thing + noise(p);\n}\n",
                         SolidTarget::atlas);
    FAIL() << "compiled";
  } catch (const Failure& f) {
    EXPECT_EQ(f.error().code, ErrorCode::input);
    EXPECT_EQ(f.error().describe(), "my_pattern.glsl:2: 'undefined_thing' : undeclared identifier");
  }
  // The tail's bindings are declared after the user's code: undeclared there.
  for (const char* name : {"owners", "attributes", "extra", "solid", "records", "p.width", "voxels", "solid_table"}) {
    const std::string code = "float pattern(vec3 q) {\n\n  return float(" + std::string(name) + ");\n}\n";
    const std::string word = std::string(name).substr(0, std::string(name).find('.'));
    try {
      compile_user_pattern("u.glsl", code, SolidTarget::volume);
      compile_user_pattern("u.glsl", code, SolidTarget::atlas);
      ADD_FAILURE() << name << " compiled";
    } catch (const Failure& f) {
      EXPECT_EQ(f.error().describe(), "u.glsl:3: '" + word + "' : undeclared identifier") << name;
    }
  }
  const UserPatternCode ok = compile_user_pattern(
      "ok.glsl", "#define K 2.0\nvec4 pattern(vec3 p) { return vec4(turbulence(K * p)); }\n", SolidTarget::atlas);
  EXPECT_FALSE(ok.spirv.empty());
  EXPECT_TRUE(ok.rgba);
  // The return type is the compiled pattern's, not a word of the text.
  EXPECT_FALSE(compile_user_pattern("f.glsl", "// not a vec4 pattern(vec3 p)\nfloat pattern(vec3 p) { return p.x; }\n",
                                    SolidTarget::volume)
                   .rgba);
}

TEST(UserPattern, ContinuedLinesAndTokenPastingCannotSpellARefusedWord) {
  EXPECT_EQ(check_user_pattern("p.glsl", "lay\\\nout(binding = 0) buffer B { float x[]; };\nfloat pattern(vec3 p) { return 0.0; }"),
            "p.glsl:1: 'layout' is not allowed in a pattern: a pattern reads nothing but its argument p");
  EXPECT_EQ(check_user_pattern("p.glsl", "// a comment \\\nlayout\nfloat pattern(vec3 p) { return 0.0; }"), "")
      << "a continued comment goes on over the next line";
  EXPECT_EQ(check_user_pattern("p.glsl", "\n#define CAT(a, b) a##b\nfloat pattern(vec3 p) { return 0.0; }"),
            "p.glsl:2: '##' (token pasting) is not allowed in a pattern: write the names out");
  // glslang ends a line at a lone CR: "//\r#extension ..." would be a comment to kiln and a directive to it.
  EXPECT_EQ(check_user_pattern("p.glsl", "float pattern(vec3 p) { return 0.0; }\n//\r#extension GL_EXT_buffer_reference : enable\n"),
            "p.glsl:2: holds the control character 0x0d (a carriage return not followed by a line feed); a pattern is "
            "plain text with LF or CRLF line ends");
  EXPECT_EQ(check_user_pattern("p.glsl", "float pattern(vec3 p) { return 0.0; }\r\n// CRLF is fine\r\n"), "");
  EXPECT_EQ(check_user_pattern("p.glsl", "\f#extension GL_EXT_buffer_reference : enable\nfloat pattern(vec3 p) { return 0.0; }"),
            "p.glsl:1: holds the control character 0x0c; a pattern is plain text with LF or CRLF line ends");
  EXPECT_EQ(check_user_pattern("p.glsl", "float pattern(vec3 p) { return 0.0; } # define X\n"),
            "p.glsl:1: '#' may only begin a directive's line");
}

// What passes the words (compile_user_pattern alone, as if check_user_pattern had missed it) is refused
// by the proof: the user's code compiled with stubs, its variables, instructions and calls read.
TEST(UserPattern, TheProofRefusesMemoryInvocationsAndKilnsFunctions) {
  auto refusal = [](const std::string& code, SolidTarget target = SolidTarget::volume) -> std::string {
    try {
      compile_user_pattern("u.glsl", code, target);
      return "compiled";
    } catch (const Failure& f) {
      return f.error().describe();
    }
  };
  const std::string memory = "u.glsl: declares or reads memory outside its own variables (SPIR-V storage class ";
  EXPECT_EQ(refusal("layout(set = 0, binding = 0, std430) buffer B { float x[]; } b;\n"
                    "float pattern(vec3 p) { return b.x[0]; }\n"),
            memory + "12): a pattern reads nothing but its argument p");
  EXPECT_EQ(refusal("float pattern(vec3 p) { return float(gl_GlobalInvocationID.x); }\n", SolidTarget::atlas),
            memory + "1): a pattern reads nothing but its argument p");
  EXPECT_EQ(refusal("shared float s;\nfloat pattern(vec3 p) { s = p.x; return s; }\n"),
            memory + "4): a pattern reads nothing but its argument p");
  EXPECT_EQ(refusal("float pattern(vec3 p) { barrier(); return p.x; }\n"),
            "u.glsl: reaches other invocations or the device (SPIR-V instruction 224): a pattern computes its value from "
            "p alone");
  // A prototype of kiln's own function, which the bake's tail would define: its store.
  EXPECT_EQ(refusal("void kiln_store_voxel(int slice, int j, int i, vec4 value);\n"
                    "float pattern(vec3 p) { kiln_store_voxel(0, 0, 0, vec4(777.0)); return p.x; }\n"),
            "u.glsl: calls kiln_store_voxel(), which it declares but does not define (a pattern may call its own "
            "functions, GLSL's, noise, turbulence and the kiln_ parameters)");
  // A function of the user's that kiln's code would call: an int pattern() (its float signature hidden
  // from the words under #if 0) and the converter kiln calls with its value.
  EXPECT_EQ(refusal("#if 0\nfloat pattern(vec3 p);\n#endif\nint pattern(vec3 p) { return 1; }\n"
                    "vec4 kiln_user_value(int v) { return vec4(v); }\n"),
            "u.glsl: pattern(vec3) must return float or vec4");
  EXPECT_EQ(refusal("float pattern(vec3 p) { float a[100000000]; a[int(p.x)] = 1.0; return a[0]; }\n").substr(0, 32),
            "u.glsl: holds at least 400000032");  // the array and the call's copies
  EXPECT_NE(refusal("#define A(x) x x x x x x x x x x\n#define B(x) A(A(A(A(A(x)))))\n"
                    "float pattern(vec3 p) { return 0.0 B(+p.x); }\n")
                .find("bytes once its macros are expanded; at most 262144"),
            std::string::npos);
  // Ten lines of macros that repeat each other: 10^10 terms, refused at the deadline, not expanded.
  std::string bomb;
  for (int k = 1; k <= 10; ++k)
    bomb += "#define M" + std::to_string(k) + " M" + std::to_string(k - 1) + " M" + std::to_string(k - 1) + " M" +
            std::to_string(k - 1) + " M" + std::to_string(k - 1) + " M" + std::to_string(k - 1) + "\n";
  EXPECT_NE(refusal("#define M0 +p.x\n" + bomb + "float pattern(vec3 p) { return 0.0 M10 M10 M10 M10; }\n")
                .find("its macros or constants take more than 3 s or 1 GiB to expand"),
            std::string::npos);
  // Const arrays of const arrays: 2 KB that glslang's parser folds into 10^8 floats (1.6 GB, then 24 s
  // of compiling, when it ran in the process), refused at the memory limit.
  std::string arrays;
  for (int k = 0; k < 4; ++k) {
    std::string dims, parts;
    for (int d = 0; d <= k; ++d) dims += "[100]";
    for (int e = 0; e < 100; ++e) parts += std::string(e ? ", " : "") + (k == 0 ? "0.5" : "a" + std::to_string(k - 1));
    arrays += "const float a" + std::to_string(k) + dims + " = float" + dims + "(" + parts + ");\n";
  }
  EXPECT_NE(refusal(arrays + "float pattern(vec3 p) { return a3[0][0][0][int(p.x)]; }\n")
                .find("its macros or constants take more than 3 s or 1 GiB to expand"),
            std::string::npos);
  // A function no call of the user's reaches is in the proof too (kiln's code might reach it).
  EXPECT_EQ(refusal("float helper() { return float(gl_GlobalInvocationID.x); }\nfloat pattern(vec3 p) { return p.x; }\n"),
            memory + "1): a pattern reads nothing but its argument p");
  // A buffer reference (its #extension hidden from the words) needs capability 5347
  // (PhysicalStorageBufferAddresses), before its pointers of storage class 5349.
  EXPECT_NE(refusal("#extension GL_EXT_buffer_reference : enable\n#extension GL_EXT_buffer_reference_uvec2 : enable\n"
                    "layout(buffer_reference) buffer P { float v; };\n"
                    "float pattern(vec3 p) { return P(uvec2(uint(p.x), 0u)).v; }\n")
                .find("needs the SPIR-V capability 5347: a pattern is plain GLSL 4.60"),
            std::string::npos);
  EXPECT_EQ(refusal("float pattern(vec3 p) { float a[kiln_octaves * 1000000]; a[0] = p.x; return a[0]; }\n"),
            "u.glsl: declares an array whose length is not a constant");
  EXPECT_EQ(refusal("float pattern(vec3 p) { float a[1000]; a[int(p.x) & 7] = 1.0; return a[0]; }\n"), "compiled");
  // A sum of 20000 terms: glslang recurses once per term, past a usual thread's stack.
  std::string sum = "float pattern(vec3 p) { return 0.0";
  for (int k = 0; k < 20000; ++k) sum += "+p.x";
  EXPECT_EQ(refusal(sum + "; }\n"), "compiled");
  // A macro defined on a continued line is undefined before the tail like any other (it would turn the
  // tail's kiln_pattern_value into a number).
  EXPECT_EQ(refusal("#define \\\nkiln_pattern_value 1.0\nfloat pattern(vec3 p) { return p.x; }\n"), "compiled");
  EXPECT_EQ(refusal("#define \\\nkiln_pattern_value 1.0\nfloat pattern(vec3 p) { return p.x; }\n", SolidTarget::atlas),
            "compiled");
}

}  // namespace
}  // namespace kiln
