// Device tests of the unit-quad normal bake: against the independent CPU reference (every filter,
// wrap mode, green direction, encoding, format, several sizes, non-square, tiled and not), against
// analytic truth (a ramp's exact slope, a sum of sines' exact derivatives), and the bake's promises
// (report figures, determinism, cancellation, header). Every bake runs with validation on and fails
// on any validation message.
#include <ImfChannelList.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfStringAttribute.h>
#include <ImfFloatAttribute.h>
#include <Imath/half.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "reference.h"
#include "test_support.h"

namespace kiln {
namespace {

using test::TempDir;

BakeRequest request_for(const HeightField& h, const std::filesystem::path& out, const reference::NormalOptions& o,
                        PixelFormat format) {
  BakeRequest r;
  r.height_field = h;
  r.normal_ts_path = out;
  r.height_scale = float(o.height_scale);
  r.filter = o.filter;
  r.wrap = o.wrap;
  r.normal_y = o.normal_y;
  r.encoding = o.encoding;
  r.invert_height = o.invert_height;
  r.output_width = o.output_width;
  r.output_height = o.output_height;
  r.format = format;
  r.validate = true;
  return r;
}

BakeResult bake_ok(const BakeRequest& r) {
  auto result = bake(r);
  EXPECT_TRUE(result) << (result ? "" : result.error().describe());
  if (!result) return {};
  for (const std::string& m : result->validation_messages) ADD_FAILURE() << "validation: " << m;
  return *result;
}

// Compares a baked file with the reference. Float files: within float arithmetic. Half files: within
// half a unit in the last place of the reference value, and exactly its nearest half almost everywhere.
void expect_matches_reference(const std::filesystem::path& file, const HeightField& h,
                              const reference::NormalOptions& o, PixelFormat format, const std::string& what) {
  const test::Image image = test::read_image(file);
  const auto expected = reference::bake_normals(h, o);
  const int W = o.output_width ? o.output_width : h.width;
  const int H = o.output_height ? o.output_height : h.height;
  ASSERT_EQ(image.width, W) << what;
  ASSERT_EQ(image.height, H) << what;
  ASSERT_EQ(image.channels, 3) << what;
  double worst = 0;
  std::size_t exact_halves = 0;
  for (std::size_t k = 0; k < expected.size(); ++k)
    for (int c = 0; c < 3; ++c) {
      const double want = expected[k].rgb[c];
      const double got = image.texels[k * 3 + c];
      worst = std::max(worst, std::fabs(got - want));
      if (format == PixelFormat::half && float(Imath::half(float(want))) == float(got)) ++exact_halves;
    }
  if (format == PixelFormat::float32) {
    EXPECT_LT(worst, 2e-6) << what;
  } else {
    EXPECT_LE(worst, 2.45e-4) << what;  // 2^-12: half an ulp in [0.5, 1)
    EXPECT_GE(double(exact_halves), 0.999 * 3 * double(expected.size())) << what;
  }
}

struct Case {
  Filter filter;
  Wrap wrap;
  NormalY y;
  Encoding encoding;
};

class MatchesReference : public ::testing::TestWithParam<Case> {};

TEST_P(MatchesReference, SeveralSizesTiledAndNot) {
  const Case c = GetParam();
  TempDir dir;
  // Non-square, odd sizes; a square one baked in tiny tiles so seams between tiles and bands show.
  struct Size {
    int w, h, tile, band;
  };
  for (Size s : {Size{37, 23, 0, 0}, Size{64, 64, 13, 700}, Size{130, 70, 0, 2000}}) {
    const HeightField h = test::random_heights(s.w, s.h, unsigned(s.w * 31 + s.h));
    reference::NormalOptions o;
    o.height_scale = 0.02;
    o.filter = c.filter;
    o.wrap = c.wrap;
    o.normal_y = c.y;
    o.encoding = c.encoding;
    for (PixelFormat format : {PixelFormat::float32, PixelFormat::half}) {
      BakeRequest r = request_for(h, dir / "n.exr", o, format);
      r.max_tile_width = s.tile;
      r.max_band_texels = s.band;
      bake_ok(r);
      expect_matches_reference(dir / "n.exr", h, o, format,
                               std::string(to_string(c.filter)) + " " + std::string(to_string(c.wrap)) + " " +
                                   std::to_string(s.w) + "x" + std::to_string(s.h) + " " +
                                   std::string(to_string(format)));
    }
  }
}

std::vector<Case> all_cases() {
  std::vector<Case> cases;
  for (Filter f : {Filter::central, Filter::sobel, Filter::scharr, Filter::prewitt})
    for (Wrap w : {Wrap::repeat, Wrap::clamp, Wrap::mirror}) cases.push_back({f, w, NormalY::up, Encoding::unorm});
  // Green direction and encodings, with two filters and wrap modes.
  cases.push_back({Filter::central, Wrap::repeat, NormalY::down, Encoding::unorm});
  cases.push_back({Filter::sobel, Wrap::clamp, NormalY::down, Encoding::signed_values});
  cases.push_back({Filter::scharr, Wrap::mirror, NormalY::up, Encoding::signed_values});
  return cases;
}

INSTANTIATE_TEST_SUITE_P(AllFilters, MatchesReference, ::testing::ValuesIn(all_cases()),
                         [](const ::testing::TestParamInfo<Case>& param) {
                           return std::string(to_string(param.param.filter)) + "_" +
                                  std::string(to_string(param.param.wrap)) + "_" +
                                  std::string(to_string(param.param.y)) + "_" +
                                  (param.param.encoding == Encoding::unorm ? "unorm" : "signed");
                         });

TEST(HeightNormal, InvertHeightMatchesReference) {
  TempDir dir;
  const HeightField h = test::random_heights(33, 20, 5);
  reference::NormalOptions o;
  o.invert_height = true;
  o.filter = Filter::sobel;
  bake_ok(request_for(h, dir / "n.exr", o, PixelFormat::float32));
  expect_matches_reference(dir / "n.exr", h, o, PixelFormat::float32, "inverted");
}

TEST(HeightNormal, ResampledSizesMatchReference) {
  TempDir dir;
  const HeightField h = test::random_heights(37, 23, 11);
  struct Size {
    int w, h;
  };
  for (Wrap wrap : {Wrap::repeat, Wrap::clamp, Wrap::mirror})
    for (Size s : {Size{50, 31}, Size{20, 12}, Size{111, 9}}) {
      reference::NormalOptions o;
      o.wrap = wrap;
      o.filter = Filter::scharr;
      o.output_width = s.w;
      o.output_height = s.h;
      BakeRequest r = request_for(h, dir / "n.exr", o, PixelFormat::float32);
      r.max_tile_width = 17;  // several tiles, so each tile's source interval is exercised
      r.max_band_texels = 300;
      bake_ok(r);
      expect_matches_reference(dir / "n.exr", h, o, PixelFormat::float32,
                               std::string(to_string(wrap)) + " " + std::to_string(s.w) + "x" + std::to_string(s.h));
    }
}

// h(u, v) = a u + b v at texel centres, clamped at the borders: every filter gives the exact slope
// at interior texels, so the normal is exactly normalize(-s a, s b, 1).
TEST(HeightNormal, LinearRampGivesTheExactSlope) {
  TempDir dir;
  const int W = 96, H = 40;
  const double a = 0.7, b = -0.4, scale = 0.3;
  HeightField h;
  h.width = W;
  h.height = H;
  h.texels.resize(W * H);
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i) h.texels[j * W + i] = float(0.5 + a * (i + 0.5) / W + b * (j + 0.5) / H);
  const double exact[3] = {-scale * a, scale * b, 1.0};
  for (Filter f : {Filter::central, Filter::sobel, Filter::scharr, Filter::prewitt}) {
    reference::NormalOptions o;
    o.filter = f;
    o.wrap = Wrap::clamp;
    o.height_scale = scale;
    bake_ok(request_for(h, dir / "n.exr", o, PixelFormat::float32));
    const test::Image image = test::read_image(dir / "n.exr");
    double worst = 0;
    for (int j = 1; j < H - 1; ++j)
      for (int i = 1; i < W - 1; ++i) {
        const float rgb[3] = {image.at(i, j, 0), image.at(i, j, 1), image.at(i, j, 2)};
        double t[3];
        reference::decode(rgb, o, t);
        worst = std::max(worst, reference::angle_degrees(t, exact));
      }
    EXPECT_LT(worst, 2e-3) << to_string(f);  // float32 heights and arithmetic
  }
}

// A periodic sum of sines with exact derivatives: the error against the truth is bounded and falls
// by about 4x when the resolution doubles (the filters are second-order accurate).
TEST(HeightNormal, SumOfSinesConvergesToAnalyticTruth) {
  TempDir dir;
  const double scale = 0.05;
  auto h_at = [](double u, double v) {
    return 0.5 + 0.2 * std::sin(2 * std::numbers::pi * (u + 2 * v) + 0.3) +
           0.05 * std::sin(2 * std::numbers::pi * (3 * u - 2 * v) + 1.1);
  };
  auto exact_normal = [&](double u, double v, double n[3]) {
    const double c1 = 2 * std::numbers::pi * 0.2 * std::cos(2 * std::numbers::pi * (u + 2 * v) + 0.3);
    const double c2 = 2 * std::numbers::pi * 0.05 * std::cos(2 * std::numbers::pi * (3 * u - 2 * v) + 1.1);
    n[0] = -scale * (c1 * 1 + c2 * 3);
    n[1] = scale * (c1 * 2 + c2 * -2);
    n[2] = 1;
  };
  for (Filter f : {Filter::central, Filter::sobel}) {
    double max_error[2] = {0, 0};
    int index = 0;
    for (int size : {128, 256}) {
      HeightField h;
      h.width = size;
      h.height = size / 2;  // non-square
      h.texels.resize(std::size_t(h.width) * h.height);
      for (int j = 0; j < h.height; ++j)
        for (int i = 0; i < h.width; ++i)
          h.texels[j * h.width + i] = float(h_at((i + 0.5) / h.width, (j + 0.5) / h.height));
      reference::NormalOptions o;
      o.filter = f;
      o.height_scale = scale;
      bake_ok(request_for(h, dir / "n.exr", o, PixelFormat::float32));
      const test::Image image = test::read_image(dir / "n.exr");
      for (int j = 0; j < h.height; ++j)
        for (int i = 0; i < h.width; ++i) {
          const float rgb[3] = {image.at(i, j, 0), image.at(i, j, 1), image.at(i, j, 2)};
          double t[3], n[3];
          reference::decode(rgb, o, t);
          exact_normal((i + 0.5) / h.width, (j + 0.5) / h.height, n);
          max_error[index] = std::max(max_error[index], reference::angle_degrees(t, n));
        }
      ++index;
    }
    EXPECT_LT(max_error[0], 0.6) << to_string(f);
    EXPECT_LT(max_error[1], 0.16) << to_string(f);
    const double ratio = max_error[0] / max_error[1];
    EXPECT_GT(ratio, 3.5) << to_string(f);
    EXPECT_LT(ratio, 4.5) << to_string(f);
  }
}

// The report's file loss is what the file loses: recompute it from the written half file against the
// reference normal (double precision).
TEST(HeightNormal, FileLossFiguresMatchTheWrittenFile) {
  TempDir dir;
  const HeightField h = test::random_heights(200, 150, 3);
  reference::NormalOptions o;
  o.height_scale = 0.01;
  const BakeResult result = bake_ok(request_for(h, dir / "n.exr", o, PixelFormat::half));
  ASSERT_EQ(result.outputs.size(), 1u);
  const AngleStats& loss = result.outputs[0].file_loss;
  EXPECT_EQ(loss.count, 200u * 150u);
  const test::Image image = test::read_image(dir / "n.exr");
  const auto expected = reference::bake_normals(h, o);
  std::vector<double> angles;
  double sum = 0;
  for (std::size_t k = 0; k < expected.size(); ++k) {
    const float rgb[3] = {image.texels[3 * k], image.texels[3 * k + 1], image.texels[3 * k + 2]};
    double t[3];
    reference::decode(rgb, o, t);
    angles.push_back(reference::angle_degrees(t, expected[k].t));
    sum += angles.back();
  }
  std::sort(angles.begin(), angles.end());
  const double mean = sum / double(angles.size());
  const double p99 = angles[std::size_t(std::ceil(0.99 * double(angles.size()))) - 1];
  EXPECT_GT(loss.max_deg, 0.001);  // half floats do lose something
  EXPECT_NEAR(loss.mean_deg, mean, 0.02 * mean);
  EXPECT_NEAR(loss.max_deg, angles.back(), 0.02 * angles.back());
  EXPECT_NEAR(loss.p99_deg, p99, 0.02 * p99);
}

TEST(HeightNormal, SameInputsGiveBitIdenticalFiles) {
  TempDir dir;
  const HeightField h = test::random_heights(300, 200, 9);
  reference::NormalOptions o;
  o.filter = Filter::scharr;
  BakeRequest r = request_for(h, dir / "a.exr", o, PixelFormat::half);
  bake_ok(r);
  r.normal_ts_path = dir / "b.exr";
  bake_ok(r);
  r.normal_ts_path = dir / "c.exr";
  r.max_tile_width = 41;  // another tiling gives the same bytes too
  r.max_band_texels = 5000;
  bake_ok(r);
  const std::string a = test::read_file(dir / "a.exr");
  EXPECT_FALSE(a.empty());
  EXPECT_EQ(a, test::read_file(dir / "b.exr"));
  EXPECT_EQ(a, test::read_file(dir / "c.exr"));
}

TEST(HeightNormal, CancelledBakeLeavesNothing) {
  TempDir dir;
  const HeightField h = test::random_heights(256, 256, 1);
  reference::NormalOptions o;
  BakeRequest r = request_for(h, dir / "n.exr", o, PixelFormat::half);
  r.max_band_texels = 256 * 16;  // many bands, so cancellation lands mid-bake
  int calls = 0;
  auto result = bake(r, [&](std::string_view stage, double) { return !(stage == "height_normal" && ++calls == 3); });
  ASSERT_FALSE(result);
  EXPECT_EQ(result.error().code, ErrorCode::cancelled);
  EXPECT_TRUE(dir.entries().empty());
}

TEST(HeightNormal, HeaderRecordsTheConventions) {
  TempDir dir;
  const HeightField h = test::random_heights(16, 16, 2);
  reference::NormalOptions o;
  o.normal_y = NormalY::down;
  o.filter = Filter::prewitt;
  o.height_scale = 0.25;
  const BakeResult result = bake_ok(request_for(h, dir / "n.exr", o, PixelFormat::half));
  Imf::InputFile file((dir / "n.exr").c_str());
  const Imf::Header& header = file.header();
  auto text = [&](const char* name) {
    const auto* a = header.findTypedAttribute<Imf::StringAttribute>(name);
    return a ? a->value() : std::string("(missing)");
  };
  EXPECT_EQ(text("kiln:version"), "0.1.0");
  EXPECT_EQ(text("kiln:map"), "normal");
  EXPECT_EQ(text("kiln:space"), "tangent");
  EXPECT_EQ(text("kiln:normalY"), "down");
  EXPECT_EQ(text("kiln:encoding"), "unorm");
  EXPECT_EQ(text("kiln:filter"), "prewitt");
  EXPECT_EQ(text("kiln:tangents"), "unit-quad");
  EXPECT_EQ(text("kiln:inputHash"), result.inputs.at(0).hash);
  const auto* scale = header.findTypedAttribute<Imf::FloatAttribute>("kiln:heightScale");
  ASSERT_TRUE(scale);
  EXPECT_FLOAT_EQ(scale->value(), 0.25f);
  EXPECT_EQ(header.channels().findChannel("R")->type, Imf::HALF);
  EXPECT_EQ(header.channels().findChannel("A"), nullptr);
}

TEST(HeightNormal, ReportListsStagesAndSkips) {
  TempDir dir;
  const HeightField h = test::random_heights(16, 16, 2);
  reference::NormalOptions o;
  const BakeResult result = bake_ok(request_for(h, dir / "n.exr", o, PixelFormat::half));
  const std::string json = report_json(result);
  for (const char* needle : {"\"height_normal\"", "\"mesh\"", "\"tangents\"", "\"uv_raster\"", "\"file_loss\"",
                             "\"p99_deg\"", "\"subgroup_size\"", "xxh3-128:"})
    EXPECT_NE(json.find(needle), std::string::npos) << needle;
  bool mesh_skipped = false;
  for (const StageReport& s : result.stages)
    if (s.name == "mesh") mesh_skipped = !s.ran;
  EXPECT_TRUE(mesh_skipped);
  EXPECT_GE(result.tiles, 1);
}

TEST(HeightNormal, OneByOneAndThinImages) {
  TempDir dir;
  for (auto [w, h] : {std::pair{1, 1}, std::pair{1, 40}, std::pair{77, 1}}) {
    const HeightField f = test::random_heights(w, h, 4);
    reference::NormalOptions o;
    o.height_scale = 0.001;
    bake_ok(request_for(f, dir / "n.exr", o, PixelFormat::float32));
    expect_matches_reference(dir / "n.exr", f, o, PixelFormat::float32, std::to_string(w) + "x" + std::to_string(h));
  }
}

}  // namespace
}  // namespace kiln
