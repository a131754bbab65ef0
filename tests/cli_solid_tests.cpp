// `kiln bake --solid / --volume` from the command line: user-pattern errors against the user's file and
// line with no output, option errors, --help, header attributes and the JSON report.
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "gltf_builder.h"
#include "test_support.h"

using namespace kiln::test;
namespace fs = std::filesystem;

namespace {

TEST(CliSolid, UserPatternCompileErrorNamesTheFileAndLineAndWritesNothing) {
  TempDir dir;
  std::ofstream(dir / "my_pattern.glsl") << "float pattern(vec3 p) {\n  return undefined_thing + noise(p);\n}\n";
  GltfBuilder::quad().write_gltf(dir / "quad.gltf");
  const fs::path previous = fs::current_path();
  fs::current_path(dir.path());  // the pattern named as the user typed it
  const CommandResult r = run_kiln({"bake", "--mesh", "quad.gltf", "--solid", "out.exr", "--pattern", "my_pattern.glsl"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(r.err, "error: my_pattern.glsl:2: 'undefined_thing' : undeclared identifier\n");
  EXPECT_FALSE(fs::exists(dir / "out.exr"));
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"my_pattern.glsl", "quad.gltf"}));
  const CommandResult v = run_kiln({"bake", "--volume", "v.exr", "--pattern", "my_pattern.glsl"});
  EXPECT_EQ(v.err, "error: my_pattern.glsl:2: 'undefined_thing' : undeclared identifier\n");
  EXPECT_FALSE(fs::exists(dir / "v.exr"));
  fs::current_path(previous);
}

TEST(CliSolid, UserPatternMayNotDeclareBindings) {
  TempDir dir;
  std::ofstream(dir / "steal.glsl") << "float pattern(vec3 p) { return p.x; }\nlayout(binding = 3) buffer Out { float x[]; };\n";
  const CommandResult r = run_kiln({"bake", "--volume", (dir / "v.exr").string(), "--pattern", (dir / "steal.glsl").string()});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("steal.glsl:2: 'layout' is not allowed in a pattern"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "v.exr"));
}

// A string token would hide code from the checks: glslang reads "/*" in a #define as a string, kiln's
// scan as a comment's start, so macros defined after it (here one that reads the invocation id into a
// kiln parameter) escaped the check and the #undefs (a review found it). Quotes are refused outside
// comments; in a comment they are text.
TEST(CliSolid, UserPatternMayNotHideCodeInStrings) {
  TempDir dir;
  std::ofstream(dir / "hide.glsl") << "#define KILN_OPEN \"/*\"\n#define kiln_octaves int(gl_GlobalInvocationID.x + 100u)\n"
                                      "#define KILN_CLOSE \"*/\"\nfloat pattern(vec3 p) { return float(kiln_octave_count()); }\n";
  CommandResult r = run_kiln({"bake", "--volume", (dir / "v.exr").string(), "--volume-res", "4", "--pattern",
                              (dir / "hide.glsl").string()});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("hide.glsl:1: '\"' is not allowed in a pattern outside comments"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "v.exr"));
  std::ofstream(dir / "quoted.glsl") << "// it's \"fine\" /* here */\nfloat pattern(vec3 p) { /* 'and' \"here\" */ return p.x; }\n";
  r = run_kiln({"bake", "--volume", (dir / "q.exr").string(), "--volume-res", "4", "--pattern", (dir / "quoted.glsl").string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

// Long runs (std::regex recursed once a character and overflowed the stack: 30,000 spaces, a 40 KB
// comment, a 30,000-character name): checked by scans now.
TEST(CliSolid, UserPatternLongRunsAreScanned) {
  TempDir dir;
  std::ofstream(dir / "spaces.glsl") << "float" << std::string(30000, ' ') << "pattern(vec3 p) { return p.x; }\n";
  std::ofstream(dir / "comment.glsl") << "float /*" << std::string(40000, 'c') << "*/ pattern(vec3 p) { return p.x; }\n";
  for (const char* name : {"spaces.glsl", "comment.glsl"}) {
    const CommandResult r = run_kiln({"bake", "--volume", (dir / "v.exr").string(), "--volume-res", "4", "--force",
                                      "--pattern", (dir / name).string()});
    EXPECT_EQ(r.exit_code, 0) << name << ": " << r.err;
  }
  std::ofstream(dir / "name.glsl") << "float pattern(vec3 p) { return image" << std::string(30000, 'a') << "; }\n";
  const CommandResult r = run_kiln({"bake", "--volume", (dir / "n.exr").string(), "--volume-res", "4", "--pattern",
                                    (dir / "name.glsl").string()});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("name.glsl:1: 'image" + std::string(59, 'a') + "...' is not allowed"), std::string::npos) << r.err;
}

// What kiln does not bound (a user pattern, a table file) is checked before it is written: NaN from a
// pattern, a value beyond half's range in a half file (it would be stored as infinity), a table number
// beyond float's. Each: exit 3, the file named, nothing written.
TEST(CliSolid, UnboundedValuesAreCheckedBeforeTheyAreWritten) {
  TempDir dir;
  std::ofstream(dir / "nan.glsl") << "float pattern(vec3 p) { return 0.0 / 0.0; }\n";
  std::ofstream(dir / "big.glsl") << "float pattern(vec3 p) { return p.x > 0.6 ? 70000.0 : 1.0; }\n";
  std::ofstream(dir / "inf.txt") << "0 0 0 0\n1 1e39 1 1\n";
  GltfBuilder::quad().write_gltf(dir / "quad.gltf");
  const std::string v = (dir / "v.exr").string();
  auto bake = [&](std::vector<std::string> args) {
    args.insert(args.begin(), {"bake", "--quiet"});
    return run_kiln(args);
  };
  std::ofstream(dir / "late.glsl") << "";
  const auto before = dir.entries();
  CommandResult r = bake({"--volume", v, "--volume-res", "4", "--pattern", (dir / "nan.glsl").string()});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_EQ(r.err, "error: " + (dir / "nan.glsl").string() +
                       ": gave nan at voxel (0, 0, 0); a pattern's values must be finite numbers\n");
  r = bake({"--mesh", (dir / "quad.gltf").string(), "--solid", v, "--size", "16", "--pattern",
            (dir / "nan.glsl").string()});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("gave nan at texel ("), std::string::npos) << r.err;
  // Without padding the rows go to the file band by band: a NaN in the last band, after three bands are in
  // the unfinished file, still leaves nothing (the quad's position y is 1 - v: p.y < 0.1 is the bottom rows).
  std::ofstream(dir / "late.glsl") << "float pattern(vec3 p) { return p.y < 0.1 ? 0.0 / 0.0 : 1.0; }\n";
  r = bake({"--mesh", (dir / "quad.gltf").string(), "--solid", v, "--size", "32", "--padding", "0", "--band-texels",
            "256", "--pattern", (dir / "late.glsl").string()});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("late.glsl: gave nan at texel (0, 29)"), std::string::npos) << r.err;
  EXPECT_EQ(dir.entries(), before);
  r = bake({"--volume", v, "--volume-res", "4", "--pattern", (dir / "big.glsl").string()});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_EQ(r.err, "error: " + v +
                       ": would hold 70000 at voxel (2, 0, 0), beyond a half's 65504 (stored as infinity); write it "
                       "with --format float\n");
  r = bake({"--volume", v, "--volume-res", "4", "--pattern", "ramp", "--colors", (dir / "inf.txt").string()});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("inf.txt:2: '1e39' is not a finite number (as a 32-bit float)"), std::string::npos) << r.err;
  EXPECT_EQ(dir.entries(), before);
  r = bake({"--volume", v, "--volume-res", "4", "--pattern", (dir / "big.glsl").string(), "--format", "float"});
  EXPECT_EQ(r.exit_code, 0) << r.err;  // a float file holds it
}

TEST(CliSolid, OptionErrorsAreUsageErrors) {
  TempDir dir;
  const std::string out = (dir / "v.exr").string();
  EXPECT_EQ(run_kiln({"bake", "--volume", out, "--volume-res", "12x"}).exit_code, 2);
  EXPECT_EQ(run_kiln({"bake", "--volume", out, "--bounds", "0,0,0,1,1"}).exit_code, 2);
  EXPECT_EQ(run_kiln({"bake", "--volume", out, "--bounds", "0,0,0,1,1,0"}).exit_code, 2);
  EXPECT_EQ(run_kiln({"bake", "--volume", out, "--pattern", "granite"}).exit_code, 2);
  EXPECT_EQ(run_kiln({"bake", "--volume", out, "--octaves", "17"}).exit_code, 2);
  EXPECT_EQ(run_kiln({"bake", "--volume", out, "--transform", "scale:1,2"}).exit_code, 2);
  const CommandResult r = run_kiln({"bake", "--solid", out});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("needs a mesh"), std::string::npos) << r.err;
  EXPECT_TRUE(dir.entries().empty());
}

// A 16-number transform is read row by row: a last row other than 0,0,0,1 (a column-major matrix given as
// stored) would be ignored, so it is refused with the hint.
TEST(CliSolid, TransformsMustBeAffine) {
  TempDir dir;
  const std::string out = (dir / "v.exr").string();
  const CommandResult r =
      run_kiln({"bake", "--volume", out, "--volume-res", "4", "--transform", "1,0,0,0,0,1,0,0,0,0,1,0,10,0,0,1"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--transform's last row is 10,0,0,1; its 16 numbers are read row by row"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("give its transpose"), std::string::npos) << r.err;
  EXPECT_EQ(run_kiln({"bake", "--volume", out, "--volume-res", "4", "--transform", "1,0,0,10,0,1,0,0,0,0,1,0,0,0,0,2"})
                .exit_code,
            2);
  EXPECT_TRUE(dir.entries().empty());
  EXPECT_EQ(run_kiln({"bake", "--volume", out, "--volume-res", "4", "--transform", "1,0,0,10,0,1,0,0,0,0,1,0,0,0,0,1",
                      "--quiet"})
                .exit_code,
            0);
}

// Names that are almost right get a message that says what is wrong with them; a BOM and an upper-case
// .GLSL are accepted.
TEST(CliSolid, PatternAndTableNamesAreExplained) {
  TempDir dir;
  const std::string out = (dir / "v.exr").string();
  std::ofstream(dir / "ret.glsl") << "vec3 pattern(vec3 p) { return p; }\n";
  std::ofstream(dir / "my.frag") << "float pattern(vec3 p) { return p.x; }\n";
  std::ofstream(dir / "BOM.GLSL") << "\xEF\xBB\xBF" << "float pattern(vec3 p) { return p.x; }\n";
  auto bake = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = {"bake", "--volume", out, "--volume-res", "4", "--quiet"};
    args.insert(args.end(), extra.begin(), extra.end());
    return run_kiln(args);
  };
  CommandResult r = bake({"--pattern", (dir / "ret.glsl").string()});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("ret.glsl: pattern(vec3) returns vec3; it must return float or vec4"), std::string::npos) << r.err;
  r = bake({"--pattern", (dir / "my.frag").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("my.frag: is not a built-in pattern, and a user pattern's file name ends in .glsl"),
            std::string::npos)
      << r.err;
  r = bake({"--pattern", "ramp", "--colors", "Marble"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--colors Marble: neither a built-in colour table (grey, marble, wood"), std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(out));
  r = bake({"--pattern", (dir / "BOM.GLSL").string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

// Options that no output of the bake uses are named on stderr; the bake still runs.
TEST(CliSolid, UnusedOptionsAreWarnedAbout) {
  TempDir dir;
  const std::string out = (dir / "v.exr").string();
  CommandResult r = run_kiln({"bake", "--volume", out, "--volume-res", "4", "--samples", "4", "--space", "object",
                              "--filter", "sobel", "--pattern", "stripes", "--amplitude", "3"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  for (const char* w : {"warning: --samples has no effect on this bake: it applies to normal maps, --solid and --frames",
                        "warning: --space has no effect", "warning: --filter has no effect",
                        "warning: --amplitude has no effect on this bake: it applies to the marble, wood and user patterns"})
    EXPECT_NE(r.err.find(w), std::string::npos) << w << "\n" << r.err;
  EXPECT_EQ(r.err.find("--volume-res has no effect"), std::string::npos) << r.err;
  r = run_kiln({"bake", "--volume", out, "--volume-res", "4", "--pattern", "marble", "--amplitude", "3", "--octaves",
                "2"});
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  r = run_kiln({"bake", "--volume", out, "--volume-res", "4", "--samples", "4", "--quiet"});
  EXPECT_EQ(r.err, "");
}

// The error figure of the values as the file stores them: half rounding, a lossy codec's loss (read back).
TEST(CliSolid, ErrorFiguresAreOfTheStoredValues) {
  TempDir dir;
  const std::string out = (dir / "v.exr").string();
  // The report's error figure of a bake with `args` then `extra` (on stdout: --report -).
  auto reported_error = [&](std::vector<std::string> args, const std::vector<std::string>& extra) {
    args.insert(args.begin(), {"bake", "--force", "--report", "-", "--quiet"});
    args.insert(args.end(), extra.begin(), extra.end());
    const CommandResult r = run_kiln(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return nlohmann::json::parse(r.out)["outputs"][0]["error"];
  };
  auto error_of = [&](const std::vector<std::string>& extra) {
    return reported_error({"--volume", out, "--volume-res", "32", "--pattern", "marble"}, extra);
  };
  const nlohmann::json f = error_of({"--format", "float"});
  EXPECT_EQ(f["stored"], "float");
  EXPECT_EQ(f["file_max_abs"], f["max_abs"]);
  EXPECT_LT(f["max_abs"].get<double>(), 1e-6);
  const nlohmann::json h = error_of({"--format", "half"});
  EXPECT_EQ(h["stored"], "half");
  EXPECT_GT(h["file_max_abs"].get<double>(), 1e-5);   // half's rounding, up to 2^-12 on [0.5, 1)
  EXPECT_LT(h["file_max_abs"].get<double>(), 2.5e-4);
  const nlohmann::json d = error_of({"--format", "half", "--compression", "dwaa"});
  EXPECT_EQ(d["stored"], "half, dwaa (read back)");
  EXPECT_GT(d["file_max_abs"].get<double>(), 4 * h["file_max_abs"].get<double>());
  EXPECT_EQ(d["max_abs"], h["max_abs"]);  // the device's values are the same
  // A supersampled atlas stores each texel's mean over its samples; the file's figure counts what the
  // file loses of that mean, not the mean's distance from one sample's value: half's rounding alone.
  GltfBuilder::quad().write_gltf(dir / "quad.gltf");
  auto atlas_error = [&](const std::vector<std::string>& extra) {
    return reported_error({"--mesh", (dir / "quad.gltf").string(), "--solid", out, "--size", "64", "--samples", "4",
                           "--pattern", "marble", "--frequency", "8"},
                          extra);
  };
  const nlohmann::json ah = atlas_error({"--format", "half"});
  EXPECT_LT(ah["file_max_abs"].get<double>(), 5e-4);
  const nlohmann::json af = atlas_error({"--format", "float"});
  EXPECT_EQ(af["file_max_abs"], af["max_abs"]);
  const nlohmann::json ad = atlas_error({"--format", "half", "--compression", "dwaa"});
  EXPECT_GT(ad["file_max_abs"].get<double>(), ah["file_max_abs"].get<double>());
  EXPECT_LT(ad["file_max_abs"].get<double>(), 0.05);  // the codec's loss: the mean differs from a sample by ~0.4
}

// `--report -` gives machines the failure too.
TEST(CliSolid, ReportOnStdoutForAFailedBake) {
  TempDir dir;
  std::ofstream(dir / "bad.glsl") << "float pattern(vec3 p) { return undefined_thing; }\n";
  const CommandResult r =
      run_kiln({"bake", "--volume", (dir / "v.exr").string(), "--pattern", (dir / "bad.glsl").string(), "--report", "-"});
  EXPECT_EQ(r.exit_code, 3);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["status"], "error");
  EXPECT_NE(j["error"]["message"].get<std::string>().find("undefined_thing"), std::string::npos) << r.out;
}

// A loop past lavapipe's limit (65,535 turns in all an invocation) ends early there: the bake is an error
// naming the pattern, with or without a colour table, never a file of wrong values; a device without the
// limit bakes the exact value. A loop within it bakes its value.
TEST(CliSolid, LoopsPastTheDevicesLimitAreAnErrorNotWrongValues) {
  TempDir dir;
  std::ofstream(dir / "long.glsl") << "float pattern(vec3 p) {\n  float s = 0.0;\n  for (int i = 0; i < 70000; ++i) s += 1.0;\n"
                                      "  return s;\n}\n";
  std::ofstream(dir / "ok.glsl") << "float pattern(vec3 p) {\n  float s = 0.0;\n  for (int i = 0; i < 60000; ++i) s += 1.0;\n"
                                    "  return s;\n}\n";
  GltfBuilder::quad().write_gltf(dir / "quad.gltf");
  const std::string v = (dir / "v.exr").string();
  for (const std::vector<std::string>& extra :
       {std::vector<std::string>{"--volume", v, "--volume-res", "4"},
        std::vector<std::string>{"--volume", v, "--volume-res", "4", "--colors", "grey"},
        std::vector<std::string>{"--mesh", (dir / "quad.gltf").string(), "--solid", v, "--size", "8"}}) {
    std::vector<std::string> args = {"bake", "--force", "--quiet", "--format", "float", "--pattern", (dir / "long.glsl").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    const CommandResult r = run_kiln(args);
    if (r.exit_code == 0) {  // a device that runs the loop as written
      EXPECT_EQ(read_image(v).at(0, 0, 0), 70000.0f);
    } else {
      EXPECT_EQ(r.exit_code, 3) << r.err;
      EXPECT_NE(r.err.find("long.glsl: ran its loops into lavapipe's limit at "), std::string::npos) << r.err;
      EXPECT_FALSE(fs::exists(v));
    }
  }
  const CommandResult ok = run_kiln({"bake", "--quiet", "--format", "float", "--volume", v, "--volume-res", "4",
                                     "--pattern", (dir / "ok.glsl").string()});
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_EQ(read_image(v).at(3, 15, 0), 60000.0f);
}

TEST(CliSolid, HelpListsTheOptionsWithDefaults) {
  const CommandResult r = run_kiln({"bake", "--help"});
  EXPECT_EQ(r.exit_code, 0);
  for (const char* s : {"--solid", "--volume", "--volume-res", "--bounds", "--pattern", "--frequency", "--noise-frequency",
                        "--phase", "--amplitude", "--octaves", "--abs", "--colors", "--space", "--transform", "1..16",
                        "0,0,0,1,1,1"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s;
}

TEST(CliSolid, VolumeHeaderAndReport) {
  TempDir dir;
  const std::string out = (dir / "fog.exr").string(), report = (dir / "r.json").string();
  const CommandResult r = run_kiln({"bake", "--volume", out, "--volume-res", "16x8x4", "--bounds", "0,0,0,4,4,2",
                                    "--pattern", "turbulence", "--octaves", "5", "--abs", "--frequency", "2.5",
                                    "--phase", "0.25,-1,1e6", "--transform", "translate:1,2,3", "--report", report});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto in = OIIO::ImageInput::open(out);
  ASSERT_TRUE(in);
  const OIIO::ImageSpec& spec = in->spec();
  EXPECT_EQ(spec.width, 16);
  EXPECT_EQ(spec.height, 32);
  EXPECT_EQ(spec.nchannels, 1);
  EXPECT_EQ(spec.channel_name(0), "Y");
  EXPECT_EQ(spec.get_string_attribute("kiln:map"), "volume");
  EXPECT_EQ(spec.get_string_attribute("kiln:pattern"), "turbulence");
  EXPECT_EQ(spec.get_int_attribute("kiln:octaves"), 5);
  EXPECT_EQ(spec.get_int_attribute("kiln:abs"), 1);
  // Numbers as typed attributes (docs/conventions.md, "Stored values"), doubles exactly as given.
  auto values = [&](const char* name, OIIO::TypeDesc type) {
    const OIIO::ParamValue* p = spec.find_attribute(name, type);
    if (!p) return std::vector<double>{};
    std::vector<double> v(type.numelements() * type.aggregate);
    for (std::size_t i = 0; i < v.size(); ++i)
      v[i] = type.basetype == OIIO::TypeDesc::INT ? double(static_cast<const int*>(p->data())[i])
                                                  : static_cast<const double*>(p->data())[i];
    return v;
  };
  const OIIO::TypeDesc v3d(OIIO::TypeDesc::DOUBLE, OIIO::TypeDesc::VEC3, OIIO::TypeDesc::VECTOR);
  EXPECT_EQ(values("kiln:resolution", OIIO::TypeDesc(OIIO::TypeDesc::INT, OIIO::TypeDesc::VEC3, OIIO::TypeDesc::VECTOR)),
            (std::vector<double>{16, 8, 4}));
  EXPECT_EQ(values("kiln:boundsMin", v3d), (std::vector<double>{0, 0, 0}));
  EXPECT_EQ(values("kiln:boundsMax", v3d), (std::vector<double>{4, 4, 2}));
  EXPECT_EQ(values("kiln:phase", v3d), (std::vector<double>{0.25, -1, 1e6}));
  EXPECT_EQ(values("kiln:frequency", OIIO::TypeDesc::DOUBLE), std::vector<double>{2.5});
  EXPECT_EQ(values("kiln:amplitude", OIIO::TypeDesc::DOUBLE), std::vector<double>{1.0});
  // Imath's order: row vectors, the translation in the last row.
  EXPECT_EQ(values("kiln:transform", OIIO::TypeDesc(OIIO::TypeDesc::DOUBLE, OIIO::TypeDesc::MATRIX44)),
            (std::vector<double>{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1, 2, 3, 1}));
  const nlohmann::json j = nlohmann::json::parse(read_file(report));
  const auto& o = j["outputs"][0];
  EXPECT_EQ(o["role"], "volume");
  EXPECT_EQ(o["channels"], "Y");
  EXPECT_LT(o["error"]["max_abs"].get<double>(), 1e-3);  // against the CPU evaluation, stored as half
  EXPECT_EQ(o["error"]["values"].get<int>(), 512);
  // The options that shaped it.
  const auto& options = j["options"]["solid"];
  EXPECT_EQ(options["pattern"], "turbulence");
  EXPECT_EQ(options["octaves"], 5);
  EXPECT_EQ(options["abs"], true);
  EXPECT_EQ(options["volume"]["resolution"], nlohmann::json({16, 8, 4}));
  EXPECT_EQ(options["volume"]["bounds"], nlohmann::json({0.0, 0.0, 0.0, 4.0, 4.0, 2.0}));
  EXPECT_FALSE(options.contains("atlas"));
  // One pipeline (the volume's), and the driver's time creating it: a part of the bake's.
  EXPECT_EQ(j["pipelines"]["created"].get<int>(), 1);
  EXPECT_GT(j["pipelines"]["seconds"].get<double>(), 0.0);
  EXPECT_LT(j["pipelines"]["seconds"].get<double>(), j["seconds"].get<double>());
  for (const auto& s : j["stages"]) {
    if (s["name"] == "mesh") {
      EXPECT_FALSE(s["ran"].get<bool>());
    }
    if (s["name"] == "volume") {
      EXPECT_TRUE(s["ran"].get<bool>());
    }
  }
}

TEST(CliSolid, AtlasHeaderAndDevices) {
  TempDir dir;
  GltfBuilder::quad().write_gltf(dir / "quad.gltf");
  const std::string out = (dir / "m.exr").string();
  const CommandResult r = run_kiln({"bake", "--mesh", (dir / "quad.gltf").string(), "--solid", out, "--pattern", "marble",
                                    "--frequency", "4", "--amplitude", "3", "--colors", "marble", "--size", "32",
                                    "--samples", "4", "--space", "object"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto in = OIIO::ImageInput::open(out);
  ASSERT_TRUE(in);
  EXPECT_EQ(in->spec().nchannels, 3);
  EXPECT_EQ(in->spec().get_string_attribute("kiln:map"), "solid");
  EXPECT_EQ(in->spec().get_string_attribute("kiln:space"), "object");
  EXPECT_EQ(in->spec().get_string_attribute("kiln:colors"), "marble");
  EXPECT_EQ(in->spec().get_int_attribute("kiln:samples"), 4);
  const CommandResult d = run_kiln({"devices"});
  EXPECT_NE(d.out.find("solid textures: yes"), std::string::npos) << d.out;
}

}  // namespace
