// compare: two images texel by texel (`kiln compare`, docs/cli.md), for regression tests and CI: the
// per-channel absolute difference, or, for normal maps, the angle between the two decoded normals
// (docs/conventions.md, "Tangent-space normal maps"), each file decoded by its own kiln:* header.
// Thresholds and verdicts follow OpenImageIO's idiff (0 match, 1 warning, 2 failure, 3 different
// sizes, 4 could not read); the figures are mean, p99 and max with the worst texel's location, and an
// optional 8-bit difference picture.
#pragma once

#include <cstdint>
#include <expected>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "kiln/kiln.h"

namespace kiln {

enum class CompareMode {
  channels,  // per texel, the largest |a - b| over the compared channels
  angle,     // per texel, the angle in degrees between the two decoded normals
};

// The verdict, with idiff's exit codes as values.
enum class CompareVerdict { match = 0, warning = 1, failure = 2, different_size = 3, unreadable = 4 };
std::string_view to_string(CompareVerdict v);

struct CompareRequest {
  std::filesystem::path a, b;
  CompareMode mode = CompareMode::channels;
  // A texel fails when its error is above `fail`, warns when above `warn` (value units, or degrees
  // with CompareMode::angle). As in idiff, both default to 1e-6: any difference is a failure.
  double fail = 1e-6;
  double warn = 1e-6;
  // The result is a failure when more than fail_percent % of the compared texels fail, or any texel is
  // above hard_fail; else a warning when more than warn_percent % are above `warn` (failing texels
  // included, so failures within fail_percent still warn); else a match.
  double fail_percent = 0.0;
  double warn_percent = 0.0;
  double hard_fail = std::numeric_limits<double>::infinity();
  // Channels compared, by name, in both files. Empty: every channel (CompareMode::channels; the two files
  // must have as many), or R G B by name, else the first three (CompareMode::angle; exactly three given).
  std::vector<std::string> channels;
  // Decode of a file that has no kiln:encoding / kiln:normalY attribute (CompareMode::angle); a file's own
  // attribute always wins, so a DirectX map and an OpenGL map of the same normals compare as equal.
  std::optional<Encoding> encoding;
  std::optional<NormalY> normal_y;
  std::filesystem::path diff_path;  // empty: none; else an 8-bit RGB PNG (see CompareResult::diff_path)
  int threads = 0;                  // 0: std::thread::hardware_concurrency()
};

// What was read from one file.
struct CompareFile {
  std::string path;
  std::string format, pixel_type;
  int width = 0, height = 0;
  std::vector<std::string> channels;  // all of the file's, in OpenImageIO's order
  std::vector<std::string> compared;  // those compared, in comparison order
  std::string mask_channel;           // "A" or "mask" when the file has one, else empty
  // CompareMode::angle: the decode, and where each setting came from ("file", "option", "default").
  Encoding encoding = Encoding::unorm;
  NormalY normal_y = NormalY::up;
  std::string encoding_from, normal_y_from;
  std::string space, bitangent;  // kiln:space / kiln:bitangent when the file has them
};

struct CompareChannel {
  std::string name;  // "A.name" (B's name too, "R/Y", when they differ)
  double mean = 0.0, max = 0.0;
};

struct CompareResult {
  CompareVerdict verdict = CompareVerdict::match;
  std::string problem;  // different_size / unreadable: what is wrong ("FILE: message")
  CompareMode mode = CompareMode::channels;
  CompareRequest thresholds;  // the request's thresholds, as used
  CompareFile a, b;
  bool identical_bytes = false;    // the files are byte for byte the same: no texel was decoded
  std::uint64_t texels = 0;        // width x height
  std::uint64_t compared = 0;      // texels compared
  std::uint64_t skipped = 0;       // texels with mask 0 in both files, not compared
  std::uint64_t nonfinite = 0;     // compared texels where a value was NaN/Inf (or a normal had zero length)
  double mean = 0.0, p99 = 0.0, max = 0.0;  // of the per-texel error over the compared texels
  int worst_x = -1, worst_y = -1;  // the first texel (row-major) with the largest error; -1 when none
  std::string worst_channel;       // CompareMode::channels: the channel where it is largest
  std::uint64_t over_warn = 0, over_fail = 0;  // texels with error > warn, > fail
  double over_warn_percent = 0.0, over_fail_percent = 0.0;
  std::vector<CompareChannel> per_channel;     // CompareMode::channels
  std::vector<std::string> notes;              // things to know (channel names differ, conventions differ)
  std::string diff_path;                       // the difference picture written, if any
  double seconds = 0.0;                        // wall time, reads included
};

// Compares request.a with request.b. A file that cannot be read, or two files of different sizes, give
// a result (verdict unreadable / different_size, with `problem`), not an error; errors are a bad request
// (ErrorCode::usage) and a difference picture that cannot be written (ErrorCode::output).
// The difference picture: 8-bit RGB PNG of the files' size, value round(255 min(1, e / fail)) per texel,
// so every texel over --fail is full brightness; with CompareMode::channels and at most three channels,
// channel k's |a - b| in red, green, blue, else the texel's error in all three; skipped texels are 0.
std::expected<CompareResult, Error> compare_images(const CompareRequest& request);

// The result as JSON (docs/cli.md, "kiln compare").
std::string compare_json(const CompareResult& result);

}  // namespace kiln
