// Helpers shared by kiln's tests.
#include "test_support.h"

#include <OpenImageIO/imageio.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <random>
#include <sstream>

extern char** environ;

namespace kiln::test {
namespace fs = std::filesystem;

TempDir::TempDir() {
  std::string pattern = (fs::temp_directory_path() / "kiln-test-XXXXXX").string();
  std::vector<char> buffer(pattern.begin(), pattern.end());
  buffer.push_back('\0');
  if (!mkdtemp(buffer.data())) throw std::runtime_error("mkdtemp failed");
  path_ = buffer.data();
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

std::vector<std::string> TempDir::entries() const {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(path_)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

Image read_image(const fs::path& path) {
  Image image;
  auto in = OIIO::ImageInput::open(path.string());
  EXPECT_TRUE(in) << path << ": " << OIIO::geterror();
  if (!in) return image;
  image.width = in->spec().width;
  image.height = in->spec().height;
  image.channels = in->spec().nchannels;
  image.texels.resize(std::size_t(image.width) * image.height * image.channels);
  EXPECT_TRUE(in->read_image(0, 0, 0, image.channels, OIIO::TypeDesc::FLOAT, image.texels.data()))
      << path << ": " << in->geterror();
  return image;
}

void write_exr(const fs::path& path, const Image& image, bool half) {
  OIIO::ImageSpec spec(image.width, image.height, image.channels, half ? OIIO::TypeDesc::HALF : OIIO::TypeDesc::FLOAT);
  if (image.channels == 1) spec.channelnames = {"Y"};
  auto out = OIIO::ImageOutput::create(path.string());
  ASSERT_TRUE(out && out->open(path.string(), spec));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, image.texels.data()));
  ASSERT_TRUE(out->close());
}

void write_png(const fs::path& path, const Image& image, int bits) {
  const double scale = bits == 16 ? 65535.0 : 255.0;
  std::vector<std::uint16_t> values(image.texels.size());
  for (std::size_t k = 0; k < values.size(); ++k)
    values[k] = std::uint16_t(std::lround(std::clamp(double(image.texels[k]), 0.0, 1.0) * scale));
  OIIO::ImageSpec spec(image.width, image.height, image.channels,
                       bits == 16 ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::UINT8);
  auto out = OIIO::ImageOutput::create(path.string());
  ASSERT_TRUE(out && out->open(path.string(), spec));
  if (bits == 16) {
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT16, values.data()));
  } else {
    std::vector<std::uint8_t> bytes(values.begin(), values.end());
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, bytes.data()));
  }
  ASSERT_TRUE(out->close());
}

Image to_image(const HeightField& field) {
  Image image;
  image.width = field.width;
  image.height = field.height;
  image.channels = 1;
  image.texels = field.texels;
  return image;
}

HeightField random_heights(int width, int height, unsigned seed) {
  HeightField f;
  f.width = width;
  f.height = height;
  f.name = "random";
  std::mt19937 random(seed);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  f.texels.resize(std::size_t(width) * height);
  for (float& t : f.texels) t = uniform(random);
  return f;
}

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

CommandResult run_kiln(const std::vector<std::string>& args, const std::vector<std::string>& extra_env) {
  TempDir capture;
  const fs::path out = capture / "stdout", err = capture / "stderr";
  pid_t pid = fork();
  if (pid == 0) {
    int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(o, 1);
    dup2(e, 2);
    for (const std::string& kv : extra_env) putenv(const_cast<char*>(kv.c_str()));
    std::vector<char*> argv;
    std::string exe = KILN_EXE;
    argv.push_back(exe.data());
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(exe.c_str(), argv.data());
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  CommandResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = read_file(out);
  r.err = read_file(err);
  return r;
}

}  // namespace kiln::test
