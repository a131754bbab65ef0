// Helpers shared by kiln's tests: scratch folders, image files in and out, running the CLI.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "kiln/kiln.h"

namespace kiln::test {

// A fresh folder under the system temp folder, removed with everything in it on destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }
  // Names of every entry (hidden ones too), sorted.
  std::vector<std::string> entries() const;

 private:
  std::filesystem::path path_;
};

struct Image {
  int width = 0, height = 0, channels = 0;
  std::vector<float> texels;  // interleaved, row 0 at the top
  float at(int i, int j, int c) const { return texels[(std::size_t(j) * width + i) * channels + c]; }
};

// Reads any image OpenImageIO knows as float, all channels. Fails the test when unreadable.
Image read_image(const std::filesystem::path& path);
// Writes `image` as a float (or half) EXR, or as an 8/16-bit PNG (values scaled by 255 / 65535).
void write_exr(const std::filesystem::path& path, const Image& image, bool half = false);
void write_png(const std::filesystem::path& path, const Image& image, int bits);

// A single-channel image from a height field.
Image to_image(const HeightField& field);
// Deterministic pseudo-random heights in [0, 1].
HeightField random_heights(int width, int height, unsigned seed);

struct CommandResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};
// Runs the kiln executable with `args` (no shell), capturing stdout and stderr.
CommandResult run_kiln(const std::vector<std::string>& args, const std::vector<std::string>& extra_env = {});

std::string read_file(const std::filesystem::path& path);

}  // namespace kiln::test
