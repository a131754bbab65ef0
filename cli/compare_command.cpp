// kiln compare: options into a CompareRequest, the figures on stdout, diagnostics on stderr, the verdict
// as the exit code (docs/cli.md, "kiln compare").
#include "compare_command.h"
#include "validators.h"

#include <cstdio>

namespace kiln::cli {
namespace {

std::string number(double v) {
  char text[64];
  std::snprintf(text, sizeof text, "%.6g", v);
  return text;
}

// A number >= 0 (inf allowed), said so in its error (CLI::NonNegativeNumber prints DBL_MAX in full).
const CLI::Validator kNonNegative(
    [](std::string& text) {
      double v = 0.0;
      return CLI::detail::lexical_cast(text, v) && v >= 0.0 ? std::string() : "expected a number >= 0, got " + text;
    },
    "NUMBER >= 0");

}  // namespace

CompareCommand::CompareCommand(CLI::App& app) {
  app_ = app.add_subcommand("compare", "Compare two images texel by texel: per-channel difference, or --angle for "
                                       "normal maps; exit 0 match, 1 warning, 2 failure, 3 different sizes, 4 could "
                                       "not read (docs/cli.md)");
  CompareRequest& r = request_;
  app_->add_option("A", r.a, "First image (EXR, PNG; other formats through libkiln_oiio.so)")->required();
  app_->add_option("B", r.b, "Second image, e.g. the golden reference")->required();
  app_->add_flag("--angle", angle_,
                 "Normal maps: the angle in degrees between the decoded normals (each file decoded by its kiln:encoding "
                 "and kiln:normalY, else --encoding and --normal-y)");
  app_->add_option("--fail", r.fail, "A texel fails when its error is above this (value units; degrees with --angle)")
      ->check(kNonNegative)
      ->capture_default_str()
      ->group("Thresholds");
  app_->add_option("--warn", r.warn, "A texel warns when its error is above this; at most --fail")
      ->check(kNonNegative)
      ->capture_default_str()
      ->group("Thresholds");
  app_->add_option("--fail-percent", r.fail_percent,
                   "Failure when more than this percentage of the compared texels fail, 0..100")
      ->check(kiln::cli::finite_number())->check(CLI::Range(0.0, 100.0))
      ->capture_default_str()
      ->group("Thresholds");
  app_->add_option("--warn-percent", r.warn_percent,
                   "Warning when more than this percentage of the compared texels are above --warn, 0..100")
      ->check(kiln::cli::finite_number())->check(CLI::Range(0.0, 100.0))
      ->capture_default_str()
      ->group("Thresholds");
  app_->add_option("--hard-fail", r.hard_fail, "Failure when any texel's error is above this, whatever --fail-percent")
      ->check(kNonNegative)
      ->default_str("inf")
      ->group("Thresholds");
  app_->add_option("--channels", r.channels,
                   "Channels to compare, by name, comma-separated (e.g. R,G,B); default: all (--angle: R G B, else the "
                   "first three)")
      ->delimiter(',');
  app_->add_option("--encoding", encoding_text_, "--angle, for a file without kiln:encoding: unorm (t = 2 rgb - 1) or signed (t = rgb)")
      ->check(CLI::IsMember({"unorm", "signed"}))
      ->default_str("unorm")
      ->group("Decode");
  app_->add_option("--normal-y", normal_y_text_, "--angle, for a file without kiln:normalY: up, or down (the file stores -y)")
      ->check(CLI::IsMember({"up", "down"}))
      ->default_str("up")
      ->group("Decode");
  app_->add_option("--diff", r.diff_path,
                   "Write a difference picture: 8-bit RGB PNG, round(255 min(1, error / --fail)), channel k in R, G, B "
                   "(--angle, or more than three channels: the texel's error in all three)")
      ->group("Outputs");
  app_->add_option("--report", report_path_, "Write the figures as JSON (- for stdout)")->group("Outputs");
  app_->add_flag("--quiet", quiet_, "Print nothing but the result line and errors");
}

int CompareCommand::run() {
  CompareRequest& r = request_;
  r.mode = angle_ ? CompareMode::angle : CompareMode::channels;
  if (!encoding_text_.empty()) r.encoding = encoding_text_ == "signed" ? Encoding::signed_values : Encoding::unorm;
  if (!normal_y_text_.empty()) r.normal_y = normal_y_text_ == "down" ? NormalY::down : NormalY::up;

  auto compared = compare_images(r);
  if (!compared) {
    std::fprintf(stderr, "error: %s\n", compared.error().describe().c_str());
    return compared.error().code == ErrorCode::output ? 5 : compared.error().code == ErrorCode::usage ? 2 : 4;
  }
  const CompareResult& c = *compared;
  const int code = int(c.verdict);
  const bool to_stdout = report_path_ == "-";
  if (!report_path_.empty()) {
    const std::string json = compare_json(c);
    if (to_stdout) {
      std::printf("%s", json.c_str());
    } else if (auto written = write_file_atomically(report_path_, json); !written) {
      std::fprintf(stderr, "error: %s\n", written.error().describe().c_str());
      return 5;
    }
  }
  if (c.verdict == CompareVerdict::unreadable || c.verdict == CompareVerdict::different_size) {
    std::fprintf(stderr, "error: %s%s\n", c.problem.c_str(),
                 c.verdict == CompareVerdict::different_size ? ": different sizes" : "");
    return code;
  }
  for (const std::string& n : c.notes) std::fprintf(stderr, "warning: %s\n", n.c_str());
  if (to_stdout) return code;

  const char* unit = c.mode == CompareMode::angle ? " deg" : "";
  if (!quiet_) {
    std::printf("%s vs %s: %dx%d, %s, %llu texels compared", c.a.path.c_str(), c.b.path.c_str(), c.a.width, c.a.height,
                c.mode == CompareMode::angle ? "angle between decoded normals" : "per-channel absolute difference",
                static_cast<unsigned long long>(c.compared));
    if (c.skipped) std::printf(", %llu skipped (mask 0 in both)", static_cast<unsigned long long>(c.skipped));
    std::printf("\n");
    if (c.mode == CompareMode::angle) {
      auto decode = [](const CompareFile& f) {
        return "encoding " + std::string(to_string(f.encoding)) + " (" + f.encoding_from + "), normal-y " +
               std::string(to_string(f.normal_y)) + " (" + f.normal_y_from + ")";
      };
      std::printf("decode: A %s; B %s\n", decode(c.a).c_str(), decode(c.b).c_str());
    }
    if (c.identical_bytes) {
      std::printf("identical files (byte for byte): no difference\n");
    } else {
      std::printf("difference: mean %s%s, p99 %s%s, max %s%s", number(c.mean).c_str(), unit, number(c.p99).c_str(), unit,
                  number(c.max).c_str(), unit);
      if (c.worst_x >= 0 && c.max > 0.0)
        std::printf(" at texel (%d, %d)%s%s", c.worst_x, c.worst_y, c.worst_channel.empty() ? "" : " channel ",
                    c.worst_channel.c_str());
      std::printf("\n");
      if (c.nonfinite)
        std::printf("non-finite: %llu texels (NaN/Inf values, or zero-length normals)\n",
                    static_cast<unsigned long long>(c.nonfinite));
      std::printf("over --warn %s: %llu texels (%.4f %%); over --fail %s: %llu texels (%.4f %%, allowed %s %%)\n",
                  number(r.warn).c_str(), static_cast<unsigned long long>(c.over_warn), c.over_warn_percent,
                  number(r.fail).c_str(), static_cast<unsigned long long>(c.over_fail), c.over_fail_percent,
                  number(r.fail_percent).c_str());
    }
    if (!c.diff_path.empty()) std::printf("wrote %s\n", c.diff_path.c_str());
  }
  std::printf("result: %s\n", std::string(to_string(c.verdict)).c_str());
  return code;
}

}  // namespace kiln::cli
