// cli: `kiln compare` (docs/cli.md, "kiln compare"): idiff's exit codes (0 match, 1 warning, 2 failure,
// 3 different sizes, 4 could not read), the thresholds, --angle's decode from each file's header, masks,
// the difference picture's values and the JSON report.
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "analytic.h"
#include "test_support.h"

using namespace kiln::test;
namespace fs = std::filesystem;

namespace {

constexpr int kMatch = 0, kWarning = 1, kFailure = 2, kDifferentSize = 3, kUnreadable = 4, kUsage = 2;

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// A float EXR with the given channel names and string attributes (uncompressed, so that two files of the
// same texels written with different compression hold different bytes).
void write_exr_with(const fs::path& path, const Image& image, const std::vector<std::string>& names,
                    const std::vector<std::pair<std::string, std::string>>& attributes, const char* compression = "none") {
  OIIO::ImageSpec spec(image.width, image.height, image.channels, OIIO::TypeDesc::FLOAT);
  if (!names.empty()) spec.channelnames = names;
  spec.attribute("compression", compression);
  for (const auto& [key, value] : attributes) spec.attribute(key, value);
  auto out = OIIO::ImageOutput::create(path.string());
  ASSERT_TRUE(out && out->open(path.string(), spec));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, image.texels.data()));
  ASSERT_TRUE(out->close());
}

// The unit quad's exact tangent-space map of an analytic height (docs/conventions.md), unorm; with
// `green_down` it stores -t.y (DirectX).
Image quad_normal_map(int size, bool green_down = false) {
  Image image{size, size, 3, {}};
  for (int j = 0; j < size; ++j)
    for (int i = 0; i < size; ++i) {
      const kiln::HeightSample h = kiln::evaluate_analytic(kiln::AnalyticField::bumps, (i + 0.5) / size, (j + 0.5) / size);
      glm::dvec3 n = glm::normalize(glm::dvec3(-0.2 * h.h_u, 0.2 * h.h_v, 1));
      if (green_down) n.y = -n.y;
      for (int c = 0; c < 3; ++c) image.texels.push_back(float(0.5 * n[c] + 0.5));
    }
  return image;
}

Image ramp(int width, int height, int channels) {
  Image image{width, height, channels, {}};
  for (int j = 0; j < height; ++j)
    for (int i = 0; i < width; ++i)
      for (int c = 0; c < channels; ++c) image.texels.push_back(float(0.1 + 0.8 * (i + 2 * j + c) / (width + 2 * height + channels)));
  return image;
}

float& at(Image& image, int i, int j, int c) { return image.texels[(std::size_t(j) * image.width + i) * image.channels + c]; }

nlohmann::json read_json(const fs::path& path) { return nlohmann::json::parse(read_file(path)); }

TEST(CliCompare, IdenticalFilesMatchWithoutDecoding) {
  TempDir tmp;
  write_exr_with(tmp / "a.exr", ramp(16, 8, 3), {}, {});
  fs::copy_file(tmp / "a.exr", tmp / "b.exr");
  const CommandResult r = run_kiln({"compare", (tmp / "a.exr").string(), (tmp / "b.exr").string(), "--report",
                                    (tmp / "r.json").string()});
  EXPECT_EQ(r.exit_code, kMatch) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "identical files")) << r.out;
  EXPECT_TRUE(contains(r.out, "result: match")) << r.out;
  const nlohmann::json j = read_json(tmp / "r.json");
  EXPECT_EQ(j["identical_bytes"], true);
  EXPECT_EQ(j["compared"], 128);
  EXPECT_EQ(j["exit_code"], 0);
}

TEST(CliCompare, SameTexelsInOtherBytesMatch) {
  TempDir tmp;
  write_exr_with(tmp / "a.exr", ramp(16, 8, 3), {}, {}, "none");
  write_exr_with(tmp / "b.exr", ramp(16, 8, 3), {}, {}, "zip");
  ASSERT_NE(read_file(tmp / "a.exr"), read_file(tmp / "b.exr"));
  const CommandResult r = run_kiln({"compare", (tmp / "a.exr").string(), (tmp / "b.exr").string(), "--report", "-"});
  EXPECT_EQ(r.exit_code, kMatch) << r.out << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["identical_bytes"], false);
  EXPECT_EQ(j["error"]["max"], 0.0);
  EXPECT_EQ(j["compared"], 128);
  EXPECT_EQ(j["verdict"], "match");
}

TEST(CliCompare, SmallDifferenceWarnsAboveWarnAndFailsAboveFail) {
  TempDir tmp;
  Image a = ramp(10, 10, 3), b = a;
  at(b, 3, 7, 1) += 0.002f;
  write_exr_with(tmp / "a.exr", a, {}, {});
  write_exr_with(tmp / "b.exr", b, {}, {});
  const std::string pa = (tmp / "a.exr").string(), pb = (tmp / "b.exr").string();
  CommandResult r = run_kiln({"compare", pa, pb, "--warn", "0.001", "--fail", "0.01"});
  EXPECT_EQ(r.exit_code, kWarning) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "at texel (3, 7) channel G")) << r.out;
  EXPECT_TRUE(contains(r.out, "result: warning")) << r.out;
  r = run_kiln({"compare", pa, pb, "--warn", "0.003", "--fail", "0.01"});  // below --warn
  EXPECT_EQ(r.exit_code, kMatch) << r.out << r.err;
  r = run_kiln({"compare", pa, pb});  // defaults 1e-6: any difference fails
  EXPECT_EQ(r.exit_code, kFailure) << r.out << r.err;
  r = run_kiln({"compare", pa, pb, "--fail", "0.001", "--report", "-"});
  EXPECT_EQ(r.exit_code, kFailure) << r.out << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j["error"]["max"].get<double>(), 0.002, 1e-6);
  EXPECT_EQ(j["worst"]["x"], 3);
  EXPECT_EQ(j["worst"]["y"], 7);
  EXPECT_EQ(j["over_fail"]["texels"], 1);
  EXPECT_NEAR(j["error"]["mean"].get<double>(), 0.002 / 100, 1e-7);
  r = run_kiln({"compare", pa, pb, "--warn", "0.1", "--fail", "0.01"});  // --warn above --fail
  EXPECT_EQ(r.exit_code, kUsage);
  EXPECT_TRUE(contains(r.err, "--warn")) << r.err;
}

TEST(CliCompare, FailPercentAllowsThatShareOfFailingTexels) {
  TempDir tmp;
  Image a = ramp(10, 10, 1), b = a;  // 100 texels, one of them off by 0.8
  at(b, 9, 0, 0) += 0.8f;
  write_exr_with(tmp / "a.exr", a, {"Y"}, {});
  write_exr_with(tmp / "b.exr", b, {"Y"}, {});
  const std::string pa = (tmp / "a.exr").string(), pb = (tmp / "b.exr").string();
  EXPECT_EQ(run_kiln({"compare", pa, pb, "--fail", "0.5", "--fail-percent", "0.5"}).exit_code, kFailure);
  // 1 % of the texels fail: allowed by 1 %, reported as a warning (they are above --warn).
  CommandResult r = run_kiln({"compare", pa, pb, "--fail", "0.5", "--fail-percent", "1"});
  EXPECT_EQ(r.exit_code, kWarning) << r.out;
  EXPECT_TRUE(contains(r.out, "1 texels (1.0000 %, allowed 1 %)")) << r.out;
  EXPECT_EQ(run_kiln({"compare", pa, pb, "--fail", "0.5", "--fail-percent", "1", "--warn-percent", "1"}).exit_code, kMatch);
  EXPECT_EQ(run_kiln({"compare", pa, pb, "--fail", "0.5", "--fail-percent", "1", "--hard-fail", "0.7"}).exit_code, kFailure);
}

TEST(CliCompare, FlippedGreenFailsWithAngle) {
  TempDir tmp;
  const Image map = quad_normal_map(32);
  Image flipped = map;
  for (int j = 0; j < 32; ++j)
    for (int i = 0; i < 32; ++i) at(flipped, i, j, 1) = 1.0f - at(flipped, i, j, 1);
  write_exr_with(tmp / "a.exr", map, {}, {});
  write_exr_with(tmp / "b.exr", flipped, {}, {});
  const CommandResult r = run_kiln({"compare", (tmp / "a.exr").string(), (tmp / "b.exr").string(), "--angle", "--fail",
                                    "0.5", "--report", (tmp / "r.json").string()});
  EXPECT_EQ(r.exit_code, kFailure) << r.out << r.err;
  const nlohmann::json j = read_json(tmp / "r.json");
  EXPECT_EQ(j["unit"], "degrees");
  EXPECT_GT(j["error"]["max"].get<double>(), 10.0);  // bumps at scale 0.2 tilt normals by more than 5 deg
  EXPECT_GT(j["over_fail"]["percent"].get<double>(), 50.0);
  // The same map against itself (other bytes): 0 deg.
  write_exr_with(tmp / "c.exr", map, {}, {}, "zip");
  EXPECT_EQ(run_kiln({"compare", (tmp / "a.exr").string(), (tmp / "c.exr").string(), "--angle"}).exit_code, kMatch);
}

TEST(CliCompare, AngleDecodesEachFileByItsHeaderElseTheOptions) {
  TempDir tmp;
  write_exr_with(tmp / "up.exr", quad_normal_map(16), {}, {{"kiln:normalY", "up"}});
  write_exr_with(tmp / "down.exr", quad_normal_map(16, true), {}, {{"kiln:normalY", "down"}});
  write_exr_with(tmp / "bare_down.exr", quad_normal_map(16, true), {}, {});
  const std::string up = (tmp / "up.exr").string(), down = (tmp / "down.exr").string(),
                    bare = (tmp / "bare_down.exr").string();
  // A DirectX map and an OpenGL map of the same normals: equal within float rounding of 1 - g.
  CommandResult r = run_kiln({"compare", up, down, "--angle", "--fail", "0.001", "--warn", "0.001"});
  EXPECT_EQ(r.exit_code, kMatch) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "B encoding unorm (default), normal-y down (file)")) << r.out;
  // Without a header, the DirectX file is read as --normal-y says (default up: the green is flipped).
  EXPECT_EQ(run_kiln({"compare", up, bare, "--angle", "--fail", "0.5"}).exit_code, kFailure);
  r = run_kiln({"compare", up, bare, "--angle", "--fail", "0.001", "--warn", "0.001", "--normal-y", "down"});
  EXPECT_EQ(r.exit_code, kMatch) << r.out;
  EXPECT_TRUE(contains(r.out, "B encoding unorm (default), normal-y down (option)")) << r.out;
  // Per-channel comparison ignores the header: the green channels differ.
  EXPECT_EQ(run_kiln({"compare", up, down, "--fail", "0.01"}).exit_code, kFailure);
}

TEST(CliCompare, KilnBakesWithGreenUpAndDownCompareEqualByAngle) {
  TempDir tmp;
  const std::string up = (tmp / "up.exr").string(), down = (tmp / "down.png").string();
  for (const std::vector<std::string>& bake :
       {std::vector<std::string>{"--normal-ts", up}, std::vector<std::string>{"--normal-y", "down", "--normal-ts", down}}) {
    std::vector<std::string> args = {"bake", "--quiet", "--height", "analytic:bumps", "--size", "16", "--height-scale", "0.1"};
    args.insert(args.end(), bake.begin(), bake.end());
    const CommandResult r = run_kiln(args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  // The half EXR and the 16-bit PNG differ by their rounding only (a half step is at most ~0.03 deg).
  CommandResult r = run_kiln({"compare", down, up, "--angle", "--fail", "0.1", "--warn", "0.1", "--report", "-"});
  EXPECT_EQ(r.exit_code, kMatch) << r.out << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["a"]["normal_y"]["value"], "down");
  EXPECT_EQ(j["a"]["normal_y"]["from"], "file");
  EXPECT_GT(j["error"]["max"].get<double>(), 0.0);
  EXPECT_LT(j["error"]["max"].get<double>(), 0.05);
  // As stored, their green channels are mirror images.
  r = run_kiln({"compare", down, up, "--fail", "0.01"});
  EXPECT_EQ(r.exit_code, kFailure) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "channel G")) << r.out;
}

TEST(CliCompare, SignedAgainstUnormDecodesBoth) {
  TempDir tmp;
  Image unorm = quad_normal_map(8), signed_map = unorm;
  for (float& v : signed_map.texels) v = 2.0f * v - 1.0f;
  write_exr_with(tmp / "u.exr", unorm, {}, {{"kiln:encoding", "unorm"}});
  write_exr_with(tmp / "s.exr", signed_map, {}, {{"kiln:encoding", "signed"}});
  EXPECT_EQ(run_kiln({"compare", (tmp / "u.exr").string(), (tmp / "s.exr").string(), "--angle", "--fail", "0.001",
                      "--warn", "0.001"})
                .exit_code,
            kMatch);
  write_exr_with(tmp / "bad.exr", unorm, {}, {{"kiln:encoding", "octahedral"}});
  const CommandResult r = run_kiln({"compare", (tmp / "u.exr").string(), (tmp / "bad.exr").string(), "--angle"});
  EXPECT_EQ(r.exit_code, kUnreadable);
  EXPECT_TRUE(contains(r.err, "bad.exr") && contains(r.err, "kiln:encoding")) << r.err;
}

TEST(CliCompare, DifferentSizesOrChannelsExit3) {
  TempDir tmp;
  write_exr_with(tmp / "a.exr", ramp(8, 8, 3), {}, {});
  write_exr_with(tmp / "b.exr", ramp(8, 9, 3), {}, {});
  write_exr_with(tmp / "c.exr", ramp(8, 8, 4), {}, {});
  CommandResult r = run_kiln({"compare", (tmp / "a.exr").string(), (tmp / "b.exr").string(), "--report",
                              (tmp / "r.json").string()});
  EXPECT_EQ(r.exit_code, kDifferentSize) << r.err;
  EXPECT_TRUE(contains(r.err, "8x8") && contains(r.err, "8x9")) << r.err;
  EXPECT_EQ(read_json(tmp / "r.json")["verdict"], "different size");
  r = run_kiln({"compare", (tmp / "a.exr").string(), (tmp / "c.exr").string()});
  EXPECT_EQ(r.exit_code, kDifferentSize) << r.err;
  // The three colour channels of both, by name: the same values.
  EXPECT_EQ(run_kiln({"compare", (tmp / "a.exr").string(), (tmp / "c.exr").string(), "--channels", "R,G,B", "--fail",
                      "0.2"})
                .exit_code,
            kWarning);
}

TEST(CliCompare, UnreadableOrMissingFileExit4NamingIt) {
  TempDir tmp;
  write_exr_with(tmp / "a.exr", ramp(8, 8, 3), {}, {});
  CommandResult r = run_kiln({"compare", (tmp / "a.exr").string(), (tmp / "missing.exr").string()});
  EXPECT_EQ(r.exit_code, kUnreadable);
  EXPECT_EQ(r.err.rfind("error: ", 0), 0u) << r.err;
  EXPECT_TRUE(contains(r.err, "missing.exr") && contains(r.err, "does not exist")) << r.err;
  std::ofstream(tmp / "text.png") << "not an image\n";
  r = run_kiln({"compare", (tmp / "text.png").string(), (tmp / "a.exr").string()});
  EXPECT_EQ(r.exit_code, kUnreadable);
  EXPECT_TRUE(contains(r.err, "text.png")) << r.err;
  // A truncated file: the header reads, the texels do not.
  const std::string bytes = read_file(tmp / "a.exr");
  std::ofstream(tmp / "cut.exr", std::ios::binary) << bytes.substr(0, bytes.size() - 100);
  r = run_kiln({"compare", (tmp / "a.exr").string(), (tmp / "cut.exr").string()});
  EXPECT_EQ(r.exit_code, kUnreadable) << r.out << r.err;
  EXPECT_TRUE(contains(r.err, "cut.exr")) << r.err;
  r = run_kiln({"compare", (tmp / "a.exr").string(), (tmp / "a.exr").string(), "--channels", "R,Q"});
  EXPECT_EQ(r.exit_code, kUnreadable);
  EXPECT_TRUE(contains(r.err, "no channel Q")) << r.err;
}

TEST(CliCompare, TexelsMaskedInBothAreSkipped) {
  TempDir tmp;
  Image a = ramp(4, 4, 4), b = a;
  for (int i = 0; i < 4; ++i) {
    at(a, i, 0, 3) = at(b, i, 0, 3) = 0.0f;  // row 0: uncovered in both, colours differ
    at(b, i, 0, 0) += 0.5f;
  }
  at(a, 2, 1, 3) = 0.0f;  // covered in B only: compared
  write_exr_with(tmp / "a.exr", a, {}, {});
  write_exr_with(tmp / "b.exr", b, {}, {});
  CommandResult r = run_kiln({"compare", (tmp / "a.exr").string(), (tmp / "b.exr").string(), "--fail", "0.01",
                              "--channels", "R,G,B", "--report", "-"});
  EXPECT_EQ(r.exit_code, kMatch) << r.out << r.err;
  nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["skipped_masked"], 4);
  EXPECT_EQ(j["compared"], 12);
  at(b, 2, 1, 0) += 0.5f;
  write_exr_with(tmp / "b.exr", b, {}, {});
  r = run_kiln({"compare", (tmp / "a.exr").string(), (tmp / "b.exr").string(), "--fail", "0.01", "--channels", "R,G,B"});
  EXPECT_EQ(r.exit_code, kFailure) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "at texel (2, 1) channel R")) << r.out;
}

TEST(CliCompare, NonFiniteValuesAndZeroNormalsFail) {
  TempDir tmp;
  Image a = ramp(4, 4, 3), b = a;
  at(a, 0, 0, 0) = at(b, 0, 0, 0) = std::numeric_limits<float>::quiet_NaN();  // the same NaN: no difference
  at(b, 2, 3, 1) = std::numeric_limits<float>::infinity();
  write_exr_with(tmp / "a.exr", a, {}, {});
  write_exr_with(tmp / "b.exr", b, {}, {});
  CommandResult r = run_kiln({"compare", (tmp / "a.exr").string(), (tmp / "b.exr").string(), "--fail", "0.5",
                              "--fail-percent", "10", "--report", "-"});
  EXPECT_EQ(r.exit_code, kWarning) << r.out << r.err;  // 1 of 16 texels fails: within 10 %
  nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["nonfinite"], 1);
  EXPECT_TRUE(j["error"]["max"].is_null());  // infinite
  EXPECT_EQ(j["worst"]["x"], 2);
  EXPECT_EQ(j["worst"]["y"], 3);
  EXPECT_EQ(j["error"]["mean"], 0.0);  // over the finite texels
  // --angle: a texel that decodes to a zero vector (0.5, 0.5, 0.5 in unorm) is 180 degrees from any normal.
  Image n = quad_normal_map(4), zero = n;
  for (int c = 0; c < 3; ++c) at(zero, 1, 1, c) = 0.5f;
  write_exr_with(tmp / "n.exr", n, {}, {});
  write_exr_with(tmp / "z.exr", zero, {}, {});
  r = run_kiln({"compare", (tmp / "n.exr").string(), (tmp / "z.exr").string(), "--angle", "--fail", "1", "--report", "-"});
  EXPECT_EQ(r.exit_code, kFailure) << r.out << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["error"]["max"], 180.0);
  EXPECT_EQ(j["nonfinite"], 1);
}

TEST(CliCompare, DiffPictureIsScaledToTheFailThreshold) {
  TempDir tmp;
  Image a = ramp(4, 4, 3), b = a;
  at(b, 1, 2, 0) += 0.05f;  // half the --fail threshold
  at(b, 1, 2, 1) += 0.3f;   // above it: full brightness
  at(b, 3, 0, 2) -= 0.01f;
  write_exr_with(tmp / "a.exr", a, {}, {});
  write_exr_with(tmp / "b.exr", b, {}, {});
  CommandResult r = run_kiln({"compare", (tmp / "a.exr").string(), (tmp / "b.exr").string(), "--fail", "0.1", "--diff",
                              (tmp / "d.png").string()});
  EXPECT_EQ(r.exit_code, kFailure) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "wrote " + (tmp / "d.png").string())) << r.out;
  auto in = OIIO::ImageInput::open((tmp / "d.png").string());
  ASSERT_TRUE(in);
  EXPECT_EQ(in->spec().format, OIIO::TypeDesc::UINT8);
  ASSERT_EQ(in->spec().nchannels, 3);
  std::vector<std::uint8_t> px(4 * 4 * 3);
  ASSERT_TRUE(in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, px.data()));
  auto value = [&](int i, int j, int c) { return int(px[std::size_t((j * 4 + i) * 3 + c)]); };
  // round(255 * |a - b| / fail), from float texels: 0.05 / 0.1 is 127.5 within float rounding.
  EXPECT_NEAR(value(1, 2, 0), 128, 1);
  EXPECT_EQ(value(1, 2, 1), 255);
  EXPECT_EQ(value(1, 2, 2), 0);
  EXPECT_NEAR(value(3, 0, 2), 26, 1);  // 0.01 / 0.1 * 255 = 25.5
  int others = 0;
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i)
      for (int c = 0; c < 3; ++c)
        if (!((i == 1 && j == 2) || (i == 3 && j == 0))) others += value(i, j, c);
  EXPECT_EQ(others, 0);
  // --angle: the angle in all three channels.
  write_exr_with(tmp / "n.exr", quad_normal_map(8), {}, {});
  Image tilted = quad_normal_map(8);
  at(tilted, 5, 6, 0) += 0.01f;
  write_exr_with(tmp / "t.exr", tilted, {}, {});
  r = run_kiln({"compare", (tmp / "n.exr").string(), (tmp / "t.exr").string(), "--angle", "--fail", "90", "--diff",
                (tmp / "a.png").string(), "--report", "-"});
  ASSERT_EQ(r.exit_code, kWarning) << r.out << r.err;
  const double angle = nlohmann::json::parse(r.out)["error"]["max"].get<double>();
  const Image d = read_image(tmp / "a.png");
  EXPECT_NEAR(d.at(5, 6, 0) * 255.0, std::round(255 * angle / 90), 0.01);
  EXPECT_EQ(d.at(5, 6, 0), d.at(5, 6, 2));
  EXPECT_EQ(d.at(4, 6, 0), 0.0f);
}

}  // namespace
