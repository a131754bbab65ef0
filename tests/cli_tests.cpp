// cli: the kiln executable's exit codes, messages and files (docs/cli.md). Every failure must exit with
// its code, print `error: FILE: message`, and leave the output folder exactly as it was.
#include <gtest/gtest.h>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "gltf_builder.h"
#include "image_read.h"
#include "test_support.h"

using namespace kiln::test;
namespace fs = std::filesystem;

namespace {

// Exit codes (docs/cli.md).
constexpr int kOk = 0, kUsage = 2, kInput = 3, kOutput = 5, kCancelled = 130;

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// `kiln bake --height H --normal-ts OUT` followed by `extra`.
std::vector<std::string> bake_args(const fs::path& height, const fs::path& out,
                                   std::initializer_list<std::string> extra = {}) {
  std::vector<std::string> args = {"bake", "--height", height.string(), "--normal-ts", out.string()};
  args.insert(args.end(), extra);
  return args;
}

// Checks exit code, "error: " prefix, the file named and one of the `phrases` (any of them).
void expect_error(const CommandResult& r, int code, const fs::path& file,
                  std::initializer_list<std::string> phrases) {
  EXPECT_EQ(r.exit_code, code) << "stdout: " << r.out << "\nstderr: " << r.err;
  EXPECT_EQ(r.err.rfind("error: ", 0), 0u) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line expected: " << r.err;
  EXPECT_TRUE(contains(r.err, file.string())) << "expected " << file << " in: " << r.err;
  bool any = phrases.size() == 0;
  for (const std::string& p : phrases) any = any || contains(r.err, p);
  EXPECT_TRUE(any) << "expected one of the key phrases in: " << r.err;
}

void write_random_png(const fs::path& path, int width, int height, unsigned seed = 1) {
  write_png(path, to_image(random_heights(width, height, seed)), 16);
}

bool has_temporary(const std::vector<std::string>& names) {
  for (const std::string& n : names)
    if (contains(n, ".tmp") || (!n.empty() && n[0] == '.')) return true;
  return false;
}

// --- Hand-made PNG files -------------------------------------------------------------------------

std::uint32_t crc32(const std::string& bytes) {
  std::uint32_t crc = 0xffffffffu;
  for (unsigned char b : bytes) {
    crc ^= b;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
  }
  return crc ^ 0xffffffffu;
}

std::string be32(std::uint32_t v) {
  return {char(v >> 24), char((v >> 16) & 0xff), char((v >> 8) & 0xff), char(v & 0xff)};
}

std::string png_chunk(const std::string& type, const std::string& data) {
  return be32(std::uint32_t(data.size())) + type + data + be32(crc32(type + data));
}

// A PNG with a header only: signature, IHDR (16-bit grey), an empty IDAT, IEND. No pixel data.
void write_png_header_only(const fs::path& path, std::uint32_t width, std::uint32_t height) {
  const std::string signature = "\x89PNG\r\n\x1a\n";
  const std::string ihdr = be32(width) + be32(height) + std::string{16, 0, 0, 0, 0};  // depth, grey, ...
  std::ofstream(path, std::ios::binary) << signature << png_chunk("IHDR", ihdr) << png_chunk("IDAT", "")
                                        << png_chunk("IEND", "");
}

// --- Running kiln in the background --------------------------------------------------------------

pid_t start_kiln(const std::vector<std::string>& args) {
  pid_t pid = fork();
  if (pid == 0) {
    FILE* null = std::fopen("/dev/null", "w");
    if (null) {
      dup2(fileno(null), 1);
      dup2(fileno(null), 2);
    }
    std::string exe = KILN_EXE;
    std::vector<char*> argv = {exe.data()};
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(exe.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

// Waits for `pid`; returns its exit code, or 128 + signal when killed.
int wait_exit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// Sends SIGTERM to `pid` and waits for it at most 30 s: the seconds it took (its wait status in `status`),
// or -1 when it was still running (then killed).
double terminate_and_wait(pid_t pid, int& status) {
  const auto sent = std::chrono::steady_clock::now();
  kill(pid, SIGTERM);
  while (waitpid(pid, &status, WNOHANG) == 0)
    if (std::chrono::steady_clock::now() - sent < std::chrono::seconds(30)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    } else {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return -1;
    }
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - sent).count();
}

// A string attribute of an image's header, as kiln reads it; empty when absent.
std::string exr_text(const fs::path& path, const std::string& name) {
  const auto in = kiln::open_image(path, "test image");
  const kiln::ImageAttribute* a = in->header().find(name, kiln::ImageAttribute::Kind::string);
  return a ? a->text : std::string();
}

// --- Input errors --------------------------------------------------------------------------------

TEST(Cli, MissingHeightFile) {
  TempDir tmp;
  const auto before = tmp.entries();
  CommandResult r = run_kiln(bake_args(tmp / "nothing.png", tmp / "n.exr"));
  expect_error(r, kInput, tmp / "nothing.png", {"does not exist"});
  EXPECT_EQ(tmp.entries(), before);
}

TEST(Cli, HeightFileNotAnImage) {
  TempDir tmp;
  std::ofstream(tmp / "h.png") << "this is not a PNG\n";
  const auto before = tmp.entries();
  CommandResult r = run_kiln(bake_args(tmp / "h.png", tmp / "n.exr"));
  expect_error(r, kInput, tmp / "h.png", {"is not an image"});
  EXPECT_EQ(tmp.entries(), before);
}

// libpng's own "libpng error: ..." line must not reach stderr before kiln's one-line message.
TEST(Cli, TruncatedPng) {
  TempDir tmp;
  write_random_png(tmp / "h.png", 64, 64);
  fs::resize_file(tmp / "h.png", fs::file_size(tmp / "h.png") / 2);
  const auto before = tmp.entries();
  CommandResult r = run_kiln(bake_args(tmp / "h.png", tmp / "n.exr"));
  expect_error(r, kInput, tmp / "h.png", {"truncated or corrupt", "is not an image"});
  EXPECT_EQ(tmp.entries(), before);
}

TEST(Cli, ZeroSizePng) {
  TempDir tmp;
  write_png_header_only(tmp / "h.png", 0, 16);
  const auto before = tmp.entries();
  CommandResult r = run_kiln(bake_args(tmp / "h.png", tmp / "n.exr"));
  expect_error(r, kInput, tmp / "h.png", {"zero size", "is not an image"});
  EXPECT_EQ(tmp.entries(), before);
}

TEST(Cli, LargerThanMaxSizeOption) {
  TempDir tmp;
  write_random_png(tmp / "h.png", 64, 64);
  const auto before = tmp.entries();
  CommandResult r = run_kiln(bake_args(tmp / "h.png", tmp / "n.exr", {"--max-size", "32"}));
  expect_error(r, kInput, tmp / "h.png", {"larger than --max-size"});
  EXPECT_EQ(tmp.entries(), before);
}

TEST(Cli, HugeHeaderRejectedBeforeDecoding) {
  TempDir tmp;
  write_png_header_only(tmp / "h.png", 100000, 100000);  // 20 GB of texels if decoded; the file holds none
  const auto before = tmp.entries();
  CommandResult r = run_kiln(bake_args(tmp / "h.png", tmp / "n.exr"));
  expect_error(r, kInput, tmp / "h.png", {"larger than --max-size"});
  EXPECT_EQ(tmp.entries(), before);
}

TEST(Cli, NaNTexel) {
  TempDir tmp;
  Image image = to_image(random_heights(8, 8, 3));
  image.texels[5 * 8 + 3] = std::numeric_limits<float>::quiet_NaN();
  write_exr(tmp / "h.exr", image);
  const auto before = tmp.entries();
  CommandResult r = run_kiln(bake_args(tmp / "h.exr", tmp / "n.exr"));
  expect_error(r, kInput, tmp / "h.exr", {"is NaN"});
  EXPECT_TRUE(contains(r.err, "(3, 5)")) << r.err;
  EXPECT_EQ(tmp.entries(), before);
}

TEST(Cli, InfiniteTexel) {
  TempDir tmp;
  Image image = to_image(random_heights(8, 8, 4));
  image.texels[2 * 8 + 6] = std::numeric_limits<float>::infinity();
  write_exr(tmp / "h.exr", image);
  const auto before = tmp.entries();
  CommandResult r = run_kiln(bake_args(tmp / "h.exr", tmp / "n.exr"));
  expect_error(r, kInput, tmp / "h.exr", {"infinite"});
  EXPECT_TRUE(contains(r.err, "(6, 2)")) << r.err;
  EXPECT_EQ(tmp.entries(), before);
}

TEST(Cli, MissingChannel) {
  TempDir tmp;
  write_random_png(tmp / "h.png", 16, 16);
  const auto before = tmp.entries();
  CommandResult r = run_kiln(bake_args(tmp / "h.png", tmp / "n.exr", {"--height-channel", "G"}));
  expect_error(r, kInput, tmp / "h.png", {"has no channel G"});
  EXPECT_EQ(tmp.entries(), before);
}

TEST(Cli, TruncatedExr) {
  TempDir tmp;
  write_exr(tmp / "h.exr", to_image(random_heights(64, 64, 7)));
  fs::resize_file(tmp / "h.exr", fs::file_size(tmp / "h.exr") / 2);
  const auto before = tmp.entries();
  CommandResult r = run_kiln(bake_args(tmp / "h.exr", tmp / "n.exr"));
  expect_error(r, kInput, tmp / "h.exr", {"truncated or corrupt"});
  EXPECT_EQ(tmp.entries(), before);
}

TEST(Cli, EmptyHeightFile) {
  TempDir tmp;
  for (const char* name : {"h.png", "h.exr", "h.tif"}) {
    std::ofstream(tmp / name).flush();
    CommandResult r = run_kiln(bake_args(tmp / name, tmp / "n.exr"));
    expect_error(r, kInput, tmp / name, {"is not an image"});
  }
}

// --- EXR and PNG natively; other formats through the OpenImageIO module ---------------------------

TEST(Cli, TiffHeightMapGoesThroughTheOpenImageIOModule) {
  TempDir tmp;
  const Image heights = to_image(random_heights(32, 32, 8));
  write_png(tmp / "h.png", heights, 16);
  write_png(tmp / "h.tif", heights, 16);  // the same 16-bit values as a TIFF (OpenImageIO picks by extension)
  ASSERT_EQ(read_file(tmp / "h.tif").substr(0, 2), "II");
  CommandResult a = run_kiln(bake_args(tmp / "h.png", tmp / "a.exr", {"--format", "float"}));
  CommandResult b = run_kiln(bake_args(tmp / "h.tif", tmp / "b.exr", {"--format", "float"}));
  ASSERT_EQ(a.exit_code, kOk) << a.err;
  ASSERT_EQ(b.exit_code, kOk) << b.err;
  EXPECT_EQ(read_image(tmp / "a.exr").texels, read_image(tmp / "b.exr").texels);

  // Without the module: a clear error for the TIFF, and EXR and PNG still read.
  const std::vector<std::string> no_module = {"KILN_OIIO_PLUGIN=" + (tmp / "nowhere").string()};
  CommandResult c = run_kiln(bake_args(tmp / "h.tif", tmp / "c.exr"), no_module);
  expect_error(c, kInput, tmp / "h.tif", {"reading .tif needs kiln's OpenImageIO module (libkiln_oiio.so)"});
  CommandResult d = run_kiln(bake_args(tmp / "h.png", tmp / "d.exr"), no_module);
  EXPECT_EQ(d.exit_code, kOk) << d.err;
  CommandResult e = run_kiln(bake_args(tmp / "a.exr", tmp / "e.exr", {"--height-channel", "G"}), no_module);
  EXPECT_EQ(e.exit_code, kOk) << e.err;
  CommandResult v = run_kiln({"--version"}, no_module);
  EXPECT_EQ(v.exit_code, kOk) << v.err;
  EXPECT_TRUE(contains(v.out, "OpenImageIO not available (no libkiln_oiio.so at " + (tmp / "nowhere").string()))
      << v.out;
}

// --zip-level: the same pixels at every level, smaller files at higher levels, 1..9 only.
TEST(Cli, ZipLevelChangesSizeNotPixels) {
  TempDir tmp;
  write_png(tmp / "h.png", to_image(random_heights(8, 8, 64)), 16);
  std::uintmax_t bytes[2] = {};
  for (int k = 0; k < 2; ++k) {  // smooth normals: compressible
    const std::string level = k == 0 ? "1" : "9";
    CommandResult r = run_kiln({"bake", "--height", "analytic:sines", "--size", "256", "--height-scale", "0.1",
                                "--normal-ts", (tmp / ("z" + level + ".exr")).string(), "--zip-level", level, "--quiet"});
    ASSERT_EQ(r.exit_code, kOk) << r.err;
    bytes[k] = fs::file_size(tmp / ("z" + level + ".exr"));
  }
  EXPECT_EQ(read_image(tmp / "z1.exr").texels, read_image(tmp / "z9.exr").texels);
  EXPECT_LT(bytes[1], bytes[0]);
  for (const char* bad : {"0", "10"}) {
    CommandResult r = run_kiln(bake_args(tmp / "h.png", tmp / "bad.exr", {"--zip-level", bad}));
    EXPECT_EQ(r.exit_code, kUsage) << bad;
    EXPECT_TRUE(contains(r.err, "--zip-level")) << r.err;
    EXPECT_FALSE(fs::exists(tmp / "bad.exr"));
  }
}

// The point of the module: the kiln executable itself does not link OpenImageIO (docs/benchmarks.md
// "Process start"): its dynamic section names no libOpenImageIO.
TEST(Cli, ExecutableDoesNotLinkOpenImageIO) {
  const std::string exe = read_file(KILN_EXE);
  ASSERT_FALSE(exe.empty());
  EXPECT_EQ(exe.find("libOpenImageIO"), std::string::npos);
  const std::string module = read_file(fs::path(KILN_EXE).parent_path() / "libkiln_oiio.so");
  EXPECT_NE(module.find("libOpenImageIO"), std::string::npos);
}

// --- Output errors -------------------------------------------------------------------------------

TEST(Cli, OutputFolderMissing) {
  TempDir tmp;
  write_random_png(tmp / "h.png", 16, 16);
  const auto before = tmp.entries();
  const fs::path out = tmp / "missing" / "n.exr";
  CommandResult r = run_kiln(bake_args(tmp / "h.png", out));
  expect_error(r, kOutput, out, {"does not exist"});
  EXPECT_EQ(tmp.entries(), before);
}

TEST(Cli, OutputFolderNotWritable) {
  TempDir tmp;
  write_random_png(tmp / "h.png", 16, 16);
  const auto before = tmp.entries();
  if (geteuid() == 0) {
    // root may write anywhere a permission bit forbids; /proc takes no new files from anyone.
    const fs::path out = "/proc/kiln_test_n.exr";
    CommandResult r = run_kiln(bake_args(tmp / "h.png", out));
    expect_error(r, kOutput, out, {});
    EXPECT_FALSE(fs::exists(out));
  } else {
    fs::create_directory(tmp / "ro");
    fs::permissions(tmp / "ro", fs::perms(0555));
    const fs::path out = tmp / "ro" / "n.exr";
    CommandResult r = run_kiln(bake_args(tmp / "h.png", out));
    expect_error(r, kOutput, out, {"not writable"});
    EXPECT_TRUE(fs::is_empty(tmp / "ro"));
    fs::permissions(tmp / "ro", fs::perms(0755));
    fs::remove(tmp / "ro");
  }
  EXPECT_EQ(tmp.entries(), before);
}

// --- Usage errors --------------------------------------------------------------------------------

TEST(Cli, OutputIsAlsoTheInput) {
  TempDir tmp;
  write_exr(tmp / "h.exr", to_image(random_heights(16, 16, 5)));
  const std::string bytes = read_file(tmp / "h.exr");
  const auto before = tmp.entries();
  CommandResult r = run_kiln(bake_args(tmp / "h.exr", tmp / "h.exr"));
  expect_error(r, kUsage, tmp / "h.exr", {"is also the height map input"});
  EXPECT_EQ(tmp.entries(), before);
  EXPECT_TRUE(read_file(tmp / "h.exr") == bytes) << "the height map was modified";
}

// The report and the depfile are files the bake writes like its outputs: none may be an input or
// another output (they once overwrote the mesh or the map and exited 0), and each is checked before
// any work (a report in a missing folder once failed only after the map was in place).
TEST(Cli, NoWrittenFileIsAnInputOrAnotherOutput) {
  TempDir tmp;
  write_exr(tmp / "h.exr", to_image(random_heights(16, 16, 5)));
  GltfBuilder::quad().write_glb(tmp / "m.glb");
  std::ofstream(tmp / "p.glsl") << "float pattern(vec3 p) { return p.x; }\n";
  write_random_png(tmp / "out_normal.png", 16, 16);  // a height map named like out.gltf's normal texture
  const std::string h = (tmp / "h.exr").string(), m = (tmp / "m.glb").string(), n = (tmp / "n.exr").string();
  const auto before = tmp.entries();
  const std::string bytes[] = {read_file(tmp / "h.exr"), read_file(tmp / "m.glb"), read_file(tmp / "p.glsl")};
  struct Case {
    std::vector<std::string> args;
    std::string named, phrase;
  };
  const Case cases[] = {
      {{"--mesh", m, "--height", h, "--normal-ts", n, "--report", m}, m, "is also the mesh input (--report)"},
      {{"--height", h, "--normal-ts", n, "--report", h}, h, "is also the height map input (--report)"},
      {{"--height", h, "--normal-ts", n, "--depfile", h}, h, "is also the height map input (--depfile)"},
      {{"--volume", n, "--pattern", (tmp / "p.glsl").string(), "--report", (tmp / "p.glsl").string()},
       (tmp / "p.glsl").string(), "is also the pattern input (--report)"},
      {{"--height", h, "--normal-ts", n, "--report", n}, n, "is both the --normal-ts and the --report output"},
      {{"--height", h, "--normal-ts", n, "--depfile", n}, n, "is both the --normal-ts and the --depfile output"},
      {{"--mesh", m, "--height", h, "--normal-ts", n, "--frames", n}, n, "is both the --normal-ts and the --frames output"},
      {{"--mesh", m, "--height", h, "--normal-ts", n, "--solid", n}, n, "is both the --normal-ts and the --solid output"},
      {{"--mesh", m, "--height", (tmp / "out_normal.png").string(), "--normal-ts", n, "--mesh-out",
        (tmp / "out.gltf").string()},
       (tmp / "out_normal.png").string(), "is also the height map input (--mesh-out normal texture)"},
      {{"--height", h, "--normal-ts", n, "--report", (tmp / "nodir" / "r.json").string()},
       (tmp / "nodir" / "r.json").string(), "does not exist"},
      {{"--height", h, "--normal-ts", n, "--report", tmp.path().string() + "/"}, tmp.path().string(), "folder"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = {"bake"};
    args.insert(args.end(), c.args.begin(), c.args.end());
    const CommandResult r = run_kiln(args);
    EXPECT_NE(r.exit_code, 0) << r.err;
    EXPECT_TRUE(contains(r.err, c.named) && contains(r.err, c.phrase)) << r.err;
    EXPECT_EQ(tmp.entries(), before) << r.err;
  }
  EXPECT_TRUE(read_file(tmp / "h.exr") == bytes[0]);
  EXPECT_TRUE(read_file(tmp / "m.glb") == bytes[1]);
  EXPECT_TRUE(read_file(tmp / "p.glsl") == bytes[2]);
}

// Lossy codecs lose what no report measures (b44: up to 6 degrees on a normal map): normal maps and
// frames refuse them, naming the file; pxr24 is lossless for half only; a solid texture may use them.
TEST(Cli, NormalMapsAndFramesRefuseLossyCompression) {
  TempDir tmp;
  write_random_png(tmp / "h.png", 16, 16);
  GltfBuilder::quad().write_glb(tmp / "m.glb");
  const auto before = tmp.entries();
  for (const char* codec : {"b44", "b44a", "dwaa", "dwab"}) {
    const CommandResult r = run_kiln(bake_args(tmp / "h.png", tmp / "n.exr", {"--compression", codec}));
    expect_error(r, kUsage, tmp / "n.exr", {"is lossy"});
  }
  expect_error(run_kiln(bake_args(tmp / "h.png", tmp / "n.exr", {"--compression", "pxr24", "--format", "float"})),
               kUsage, tmp / "n.exr", {"pxr24 is lossy"});
  expect_error(run_kiln({"bake", "--mesh", (tmp / "m.glb").string(), "--frames", (tmp / "f.exr").string(),
                         "--compression", "pxr24"}),
               kUsage, tmp / "f.exr", {"frames file"});
  EXPECT_EQ(tmp.entries(), before);
  EXPECT_EQ(run_kiln(bake_args(tmp / "h.png", tmp / "n.exr", {"--compression", "pxr24", "--quiet"})).exit_code, kOk);
  EXPECT_EQ(run_kiln({"bake", "--volume", (tmp / "v.exr").string(), "--volume-res", "8", "--compression", "dwaa",
                      "--quiet"})
                .exit_code,
            kOk);
}

// A triangle the raster cannot take is named by the mesh's file, its mesh, primitive, node and own
// triangle index (it was "triangle 0 ..." alone).
TEST(Cli, ABadTriangleIsNamedByFileMeshPrimitiveAndIndex) {
  TempDir tmp;
  kiln::test::GltfBuilder b;
  const std::vector<float> p = {0, 1, 0, 1, 1, 0, 1, 0, 0, 0, 0, 0};
  const std::vector<float> uv = {0, 0, 1, 0, 1, 1, -3e6f, 1};  // the second triangle's corner 0 far out
  const std::vector<std::uint16_t> idx = {0, 2, 1, 3, 2, 0};
  const nlohmann::json attributes = {{"POSITION", b.add_accessor(b.add_view(p), 5126, 4, "VEC3")},
                                     {"TEXCOORD_0", b.add_accessor(b.add_view(uv), 5126, 4, "VEC2")}};
  b.json["meshes"] = {{{"primitives", {{{"attributes", attributes}, {"indices", b.add_accessor(b.add_view(idx), 5123, 6, "SCALAR")}}}}}};
  b.json["nodes"] = {{{"mesh", 0}, {"name", "rock"}}};
  b.json["scenes"] = {{{"nodes", {0}}}};
  b.write_glb(tmp / "far.glb");
  const auto before = tmp.entries();
  const CommandResult r = run_kiln({"bake", "--mesh", (tmp / "far.glb").string(), "--frames", (tmp / "f.exr").string(),
                                    "--size", "64"});
  expect_error(r, kInput, tmp / "far.glb", {"mesh 0 primitive 0 (node 'rock') triangle 1 overlaps the texture"});
  EXPECT_EQ(tmp.entries(), before);
}

TEST(Cli, OutputNeitherExrNorPng) {
  TempDir tmp;
  write_random_png(tmp / "h.png", 16, 16);
  const auto before = tmp.entries();
  CommandResult r = run_kiln(bake_args(tmp / "h.png", tmp / "n.tif"));
  expect_error(r, kUsage, tmp / "n.tif", {".exr or .png"});
  EXPECT_EQ(tmp.entries(), before);
  // PNG holds [0, 1] only: signed values are refused before any work.
  r = run_kiln(bake_args(tmp / "h.png", tmp / "n.png", {"--encoding", "signed"}));
  expect_error(r, kUsage, tmp / "n.png", {"PNG stores only values in [0, 1]"});
  EXPECT_EQ(tmp.entries(), before);
}

TEST(Cli, BadOptionValue) {
  TempDir tmp;
  write_random_png(tmp / "h.png", 16, 16);
  const auto before = tmp.entries();
  CommandResult r = run_kiln(bake_args(tmp / "h.png", tmp / "n.exr", {"--filter", "nope"}));
  EXPECT_EQ(r.exit_code, kUsage) << r.err;
  EXPECT_TRUE(contains(r.err, "error:")) << r.err;
  EXPECT_EQ(tmp.entries(), before);
}

// Sides out of range, zero among them (0 is not "the height map's size") and those past the int range
// (which once wrapped round to a 1x1 map), are usage errors that write nothing.
TEST(Cli, SizesOutOfRangeAreRefusedNotWrapped) {
  TempDir tmp;
  write_random_png(tmp / "h.png", 16, 16);
  const auto before = tmp.entries();
  for (const char* size : {"0", "0x5", "-5", "32769", "4294967297", "65x4294967361", "99999999999999999999999"}) {
    const CommandResult r = run_kiln(bake_args(tmp / "h.png", tmp / "n.exr", {"--size", size}));
    EXPECT_EQ(r.exit_code, kUsage) << size << ": " << r.err;
    EXPECT_TRUE(contains(r.err, "within [1, 32768]")) << size << ": " << r.err;
  }
  for (const char* size : {"12x", "x12", "1x2x3", "12 ", "0x10"}) {
    const CommandResult r = run_kiln(bake_args(tmp / "h.png", tmp / "n.exr", {"--size", size}));
    EXPECT_EQ(r.exit_code, kUsage) << size << ": " << r.err;
  }
  for (const char* res : {"4294967297", "8x8x4294967297", "0"}) {
    const CommandResult r = run_kiln({"bake", "--volume", (tmp / "v.exr").string(), "--volume-res", res});
    EXPECT_EQ(r.exit_code, kUsage) << res << ": " << r.err;
    EXPECT_TRUE(contains(r.err, "within [1, 16384]")) << res << ": " << r.err;
  }
  // Each axis within range, but not the whole: refused before any work (4096^3 once ran for 7 minutes).
  for (const char* res : {"4096", "1025x1024x1024", "16384x16384x5"}) {
    const CommandResult r = run_kiln({"bake", "--volume", (tmp / "v.exr").string(), "--volume-res", res});
    EXPECT_EQ(r.exit_code, kUsage) << res << ": " << r.err;
    EXPECT_TRUE(contains(r.err, "voxels; a volume holds at most 1073741824")) << res << ": " << r.err;
  }
  EXPECT_EQ(run_kiln({"analytic", "sines", "--size", "4294967297", "-o", (tmp / "a.exr").string()}).exit_code, kUsage);
  EXPECT_EQ(tmp.entries(), before);
}

// --- Information -----------------------------------------------------------------------------------

// Parse errors in kiln's words, pointing at the subcommand's own --help.
TEST(Cli, ParseErrorsSayWhatIsWrong) {
  TempDir tmp;
  CommandResult r = run_kiln({"bake", "--size", "4", "--size", "5", "--volume", (tmp / "v.exr").string()});
  EXPECT_EQ(r.exit_code, kUsage);
  EXPECT_TRUE(contains(r.err, "error: --size is given 2 times; give it once")) << r.err;
  EXPECT_TRUE(contains(r.err, "run `kiln bake --help` for the options")) << r.err;
  r = run_kiln({"compare", "a.exr", "b.exr", "--fail", "-1"});
  EXPECT_EQ(r.exit_code, kUsage);
  EXPECT_TRUE(contains(r.err, "--fail: expected a number >= 0, got -1")) << r.err;
  EXPECT_TRUE(contains(r.err, "run `kiln compare --help`")) << r.err;
  r = run_kiln({"bake", "--size", "33000", "--volume", (tmp / "v.exr").string()});
  EXPECT_TRUE(contains(r.err, "--size 33000x33000: each side must be within [1, 32768]")) << r.err;
  EXPECT_TRUE(tmp.entries().empty());
}

TEST(Cli, BakeHelpShowsDefaultsAndRanges) {
  CommandResult r = run_kiln({"bake", "--help"});
  EXPECT_EQ(r.exit_code, kOk) << r.err;
  for (const char* part : {"--height-scale", "0.05", "central", "repeat", "[1 - 32768]", "16384"})
    EXPECT_TRUE(contains(r.out, part)) << "missing " << part << " in:\n" << r.out;
}

TEST(Cli, Version) {
  CommandResult r = run_kiln({"--version"});
  EXPECT_EQ(r.exit_code, kOk) << r.err;
  for (const char* part : {"kiln 0.1.0", "OpenImageIO 2.", "(module ", "libkiln_oiio.so)", "OpenEXR", "glslang", "Vulkan"})
    EXPECT_TRUE(contains(r.out, part)) << "missing " << part << " in:\n" << r.out;
}

TEST(Cli, Devices) {
  CommandResult r = run_kiln({"devices"});
  EXPECT_EQ(r.exit_code, kOk) << r.err;
  EXPECT_TRUE(contains(r.out, "usable")) << r.out;
  EXPECT_TRUE(contains(r.out, "subgroup size")) << r.out;
}

// --- Bakes ---------------------------------------------------------------------------------------

TEST(Cli, SuccessfulBakeIsDeterministic) {
  TempDir tmp;
  write_random_png(tmp / "h.png", 40, 24, 7);
  const auto args = bake_args(tmp / "h.png", tmp / "n.exr", {"--report", (tmp / "r.json").string()});
  CommandResult r = run_kiln(args);
  ASSERT_EQ(r.exit_code, kOk) << r.err;
  EXPECT_FALSE(contains(r.err, "validation")) << r.err;
  EXPECT_TRUE(contains(r.out, "wrote")) << r.out;
  EXPECT_TRUE(contains(r.out, "file loss")) << r.out;
  EXPECT_EQ(tmp.entries(), (std::vector<std::string>{"h.png", "n.exr", "r.json"}));

  const std::string report = read_file(tmp / "r.json");
  EXPECT_TRUE(contains(report, "\"status\": \"ok\"")) << report;
  EXPECT_TRUE(contains(report, "height_normal")) << report;
  EXPECT_TRUE(contains(report, "file_loss")) << report;
  // The unit-quad stage's own device: its one pipeline and the driver's time creating it.
  const nlohmann::json j = nlohmann::json::parse(report);
  EXPECT_EQ(j["pipelines"]["created"].get<int>(), 1);
  EXPECT_GT(j["pipelines"]["seconds"].get<double>(), 0.0);

  Image normals = read_image(tmp / "n.exr");
  EXPECT_EQ(normals.channels, 3);
  EXPECT_EQ(normals.width, 40);
  EXPECT_EQ(normals.height, 24);

  const std::string first = read_file(tmp / "n.exr");
  fs::remove(tmp / "n.exr");
  CommandResult again = run_kiln(args);
  ASSERT_EQ(again.exit_code, kOk) << again.err;
  EXPECT_TRUE(read_file(tmp / "n.exr") == first) << "a second identical bake wrote different bytes";
}

TEST(Cli, KilledBakeLeavesNothing) {
  TempDir tmp;
  write_random_png(tmp / "h.png", 2048, 2048, 9);
  pid_t pid = start_kiln(bake_args(tmp / "h.png", tmp / "n.exr"));
  ASSERT_GT(pid, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  kill(pid, SIGKILL);
  const int code = wait_exit(pid);
  const auto after = tmp.entries();
  EXPECT_FALSE(has_temporary(after)) << "a temporary file was left behind";
  EXPECT_TRUE(code == 128 + SIGKILL || code == kOk) << "exit code " << code;
  // Killed before the output was committed: no output; after it (the process still ending, or done):
  // the whole output. Never a part of one.
  if (after != std::vector<std::string>{"h.png"}) {
    EXPECT_EQ(after, (std::vector<std::string>{"h.png", "n.exr"}));
    EXPECT_EQ(read_image(tmp / "n.exr").width, 2048);
  }
  if (code == kOk) {
    EXPECT_EQ(after, (std::vector<std::string>{"h.png", "n.exr"}));
  }
}

TEST(Cli, InterruptedBakeExits130AndLeavesNothing) {
  TempDir tmp;
  write_random_png(tmp / "h.png", 2048, 2048, 11);
  pid_t pid = start_kiln(bake_args(tmp / "h.png", tmp / "n.exr"));
  ASSERT_GT(pid, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  kill(pid, SIGINT);
  const int code = wait_exit(pid);
  const auto after = tmp.entries();
  EXPECT_TRUE(code == kCancelled || code == kOk) << "exit code " << code;
  EXPECT_FALSE(has_temporary(after)) << "a temporary file was left behind";
  // Cancelled: no output; a signal after the output was committed is too late to cancel: exit 0 and the
  // whole output.
  if (code == kCancelled) {
    EXPECT_EQ(after, std::vector<std::string>{"h.png"});
  } else {
    EXPECT_EQ(after, (std::vector<std::string>{"h.png", "n.exr"}));
    EXPECT_EQ(read_image(tmp / "n.exr").width, 2048);
  }
}

// A user pattern that runs for minutes a voxel chunk (20000 noises a voxel): work that reports no progress.
void write_slow_pattern(const fs::path& path) {
  std::ofstream(path) << "float pattern(vec3 p) {\n  float s = 0.0;\n"
                         "  for (int i = 0; i < 20000; ++i) s += noise(p + vec3(float(i)));\n"
                         "  return s;\n}\n";
}

// Work that reports no progress (a dispatch that runs for hours: 20000 noises a voxel over a chunk of 4M
// voxels) does not outlive a SIGTERM: the watchdog stops the process two seconds on (cli/main.cpp), exit
// 130, nothing written. (Before it, SIGTERM did nothing until the device was done.)
TEST(Cli, TerminatedLongDispatchStopsWithinSeconds) {
  TempDir tmp;
  write_slow_pattern(tmp / "slow.glsl");
  const auto before = tmp.entries();
  const pid_t pid = start_kiln({"bake", "--volume", (tmp / "v.exr").string(), "--volume-res", "256", "--pattern",
                                (tmp / "slow.glsl").string()});
  ASSERT_GT(pid, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));  // past the handlers' set-up, even under ASan
  int status = 0;
  const double waited = terminate_and_wait(pid, status);
  if (waited < 0) FAIL() << "still running 30 s after SIGTERM";
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == kCancelled) << status;
  EXPECT_LT(waited, 10.0);  // the grace period is 2 s: generous for a loaded machine
  EXPECT_EQ(tmp.entries(), before);
}

// --time-limit stops the same never-ending dispatch by itself: exit 124 (timeout(1)'s), nothing written, within
// the limit plus the watchdog's two seconds; a bake that finishes in time is not touched.
TEST(Cli, TimeLimitStopsALongDispatch) {
  TempDir tmp;
  write_slow_pattern(tmp / "slow.glsl");
  const auto before = tmp.entries();
  const auto start = std::chrono::steady_clock::now();
  CommandResult r = run_kiln({"bake", "--volume", (tmp / "v.exr").string(), "--volume-res", "256", "--pattern",
                              (tmp / "slow.glsl").string(), "--time-limit", "1"});
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(r.exit_code, 124) << r.err;
  EXPECT_NE(r.err.find("--time-limit reached"), std::string::npos) << r.err;
  EXPECT_GT(took, 1.0);
  EXPECT_LT(took, 15.0);  // 1 s + the 2 s grace, generous for ASan on a loaded machine
  EXPECT_EQ(tmp.entries(), before);
  r = run_kiln({"bake", "--height", "analytic:sines", "--size", "32", "--normal-ts", (tmp / "n.exr").string(),
                "--time-limit", "600"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(tmp / "n.exr"));
  // NaN passes CLI11's ranges (every comparison with it is false): it was no limit at all. Refused, as in
  // kiln check's thresholds.
  r = run_kiln({"bake", "--height", "analytic:sines", "--size", "32", "--normal-ts", (tmp / "m.exr").string(),
                "--time-limit", "nan"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--time-limit: must be finite, not 'nan'"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp / "m.exr"));
  r = run_kiln({"check", "--normal-ts", (tmp / "n.exr").string(), "--height", "analytic:sines", "--max-p99-deg", "nan"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("must be finite, not 'nan'"), std::string::npos) << r.err;
}

// A recipe is cancelled as one bake is: a SIGTERM during its slow second bake (the pattern above) stops
// the process within seconds, exit 130; the first bake's file is whole, the second's absent, and no bake
// after it starts. (Before, a recipe installed no handler: SIGTERM killed it, exit 143.)
TEST(Cli, TerminatedRecipeStopsWithinSecondsAndKeepsFinishedBakes) {
  TempDir tmp;
  write_random_png(tmp / "h.png", 16, 16);
  write_slow_pattern(tmp / "slow.glsl");
  std::ofstream(tmp / "r.toml") << "[[bake]]\nname = \"quick\"\nheight = \"h.png\"\nnormal-ts = \"quick.exr\"\n\n"
                                   "[[bake]]\nname = \"slow\"\nvolume = \"slow.exr\"\nvolume-res = \"256\"\n"
                                   "pattern = \"slow.glsl\"\n\n"
                                   "[[bake]]\nname = \"after\"\nheight = \"h.png\"\nnormal-ts = \"after.exr\"\n";
  const pid_t pid = start_kiln({"bake", "--recipe", (tmp / "r.toml").string()});
  ASSERT_GT(pid, 0);
  // The first bake done (its file appears), then the second well under way.
  for (int k = 0; k < 400 && !fs::exists(tmp / "quick.exr"); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_TRUE(fs::exists(tmp / "quick.exr"));
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  int status = 0;
  const double waited = terminate_and_wait(pid, status);
  if (waited < 0) FAIL() << "still running 30 s after SIGTERM";
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == kCancelled) << status;
  EXPECT_LT(waited, 10.0);
  const auto after = tmp.entries();
  EXPECT_FALSE(has_temporary(after)) << "a temporary file was left behind";
  EXPECT_EQ(after, (std::vector<std::string>{"h.png", "quick.exr", "r.toml", "slow.glsl"}));
  EXPECT_EQ(read_image(tmp / "quick.exr").width, 16);
}

TEST(Cli, ReportOnFailure) {
  TempDir tmp;
  CommandResult r = run_kiln(bake_args(tmp / "nothing.png", tmp / "n.exr", {"--report", (tmp / "bad.json").string()}));
  expect_error(r, kInput, tmp / "nothing.png", {"does not exist"});
  EXPECT_EQ(tmp.entries(), std::vector<std::string>{"bad.json"});
  const std::string report = read_file(tmp / "bad.json");
  EXPECT_TRUE(contains(report, "\"status\": \"error\"")) << report;
  EXPECT_TRUE(contains(report, "does not exist")) << report;
}

// A command line refused before the bake starts (CLI11's unknown option, kiln's own checks of --size and
// --phase) still gives `--report -` its JSON account on stdout, whether --report comes before the bad
// option or after it; no file is written.
TEST(Cli, ReportOnStdoutForParseErrors) {
  TempDir tmp;
  const std::string h = (tmp / "h.png").string(), n = (tmp / "n.exr").string();
  const std::vector<std::vector<std::string>> cases = {
      {"bake", "--report", "-", "--height", h, "--normal-ts", n, "--no-such-option"},
      {"bake", "--height", h, "--normal-ts", n, "--no-such-option", "--report=-"},
      {"bake", "--height", h, "--normal-ts", n, "--size", "0", "--report", "-"},
      {"bake", "--volume", n, "--phase", "1,2", "--report", "-", "--quiet"},
  };
  for (const auto& args : cases) {
    CommandResult r = run_kiln(args);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["status"], "error");
    EXPECT_EQ(j["error"]["kind"], "usage");
    EXPECT_FALSE(j["error"]["message"].get<std::string>().empty()) << r.out;
    EXPECT_TRUE(contains(r.err, j["error"]["message"].get<std::string>())) << r.err;
    EXPECT_TRUE(contains(j["command"].get<std::string>(), args[1] + " " + args[2])) << r.out;
  }
  // Without `--report -` nothing goes to stdout.
  EXPECT_EQ(run_kiln({"bake", "--height", h, "--normal-ts", n, "--no-such-option"}).out, "");
  EXPECT_TRUE(tmp.entries().empty());
}

}  // namespace

// `kiln inspect`: a valid asset is listed; a hostile one is one error line naming the file, exit 3.
TEST(Cli, InspectListsPrimitivesAndRefusesBrokenAssets) {
  TempDir tmp;
  kiln::test::GltfBuilder b = kiln::test::GltfBuilder::quad();
  b.write_glb(tmp / "q.glb");
  CommandResult ok = run_kiln({"inspect", "--mesh", (tmp / "q.glb").string()});
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_TRUE(contains(ok.out, "2 triangles in 1 primitive\n")) << ok.out;
  // The asset as the positional argument, as `kiln inspect rock.glb`.
  EXPECT_EQ(run_kiln({"inspect", (tmp / "q.glb").string()}).out, ok.out);
  CommandResult json = run_kiln({"inspect", "--mesh", (tmp / "q.glb").string(), "--json"});
  EXPECT_TRUE(contains(json.out, "\"has_normals\": true")) << json.out;

  nlohmann::json j = b.json;
  j["buffers"] = {{{"byteLength", b.bin.size()}, {"uri", "../../etc/passwd"}}};
  std::ofstream(tmp / "e.gltf") << j.dump();
  CommandResult bad = run_kiln({"inspect", "--mesh", (tmp / "e.gltf").string()});
  expect_error(bad, 3, tmp / "e.gltf", {"escapes the asset's folder"});
}

// `kiln bake --mesh --mesh-out`: no height map, no device; the report says which stages ran.
TEST(Cli, MeshOutNeedsNoDevice) {
  TempDir tmp;
  kiln::test::GltfBuilder::quad().write_glb(tmp / "q.glb");
  CommandResult r = run_kiln({"bake", "--mesh", (tmp / "q.glb").string(), "--mesh-out", (tmp / "q_t.glb").string(),
                              "--report", (tmp / "r.json").string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "MikkTSpace")) << r.out;
  const std::string report = read_file(tmp / "r.json");
  EXPECT_TRUE(contains(report, "\"name\": \"device\"")) << report;
  EXPECT_TRUE(contains(report, "no output needs the device")) << report;
  CommandResult missing = run_kiln({"bake", "--mesh-out", (tmp / "x.glb").string()});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_TRUE(contains(missing.err, "--mesh")) << missing.err;
}

// `kiln bake --mesh --frames`: the unit quad as a mesh gives P = (u, 1 - v, 0), N = +z, T = (+x, +1).
TEST(Cli, FramesOfTheQuadMeshAreExact) {
  TempDir tmp;
  kiln::test::GltfBuilder::quad().write_glb(tmp / "q.glb");
  CommandResult r = run_kiln({"bake", "--mesh", (tmp / "q.glb").string(), "--frames", (tmp / "f.exr").string(),
                              "--size", "40x24", "--padding", "all", "--report", (tmp / "r.json").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(contains(r.err, "validation")) << r.err;
  const Image f = read_image(tmp / "f.exr");
  ASSERT_EQ(f.channels, 11);
  ASSERT_EQ(f.width, 40);
  // The header names its input with its hash (as every kiln file does).
  const std::string hash = nlohmann::json::parse(read_file(tmp / "r.json"))["inputs"][0]["hash"];
  EXPECT_EQ(exr_text(tmp / "f.exr", "kiln:inputHash"), hash);
  EXPECT_EQ(exr_text(tmp / "f.exr", "kiln:inputs"), "mesh=q.glb " + hash);
  // OpenEXR stores channels sorted by name: mask, N.x, N.y, N.z, P.x, P.y, P.z, T.x, T.y, T.z, T.w.
  for (int j = 0; j < f.height; ++j)
    for (int i = 0; i < f.width; ++i) {
      EXPECT_FLOAT_EQ(f.at(i, j, 0), 1.0f);
      EXPECT_NEAR(f.at(i, j, 3), 1.0, 1e-6);
      EXPECT_NEAR(f.at(i, j, 4), (i + 0.5) / 40, 1e-6);
      EXPECT_NEAR(f.at(i, j, 5), 1 - (j + 0.5) / 24, 1e-6);
      EXPECT_NEAR(f.at(i, j, 7), 1.0, 1e-6);
      EXPECT_FLOAT_EQ(f.at(i, j, 10), 1.0f);
    }
  EXPECT_TRUE(contains(read_file(tmp / "r.json"), "\"name\": \"uv_raster\"")) << read_file(tmp / "r.json");
  CommandResult bad = run_kiln({"bake", "--frames", (tmp / "g.exr").string()});
  EXPECT_EQ(bad.exit_code, 2);
  CommandResult padding = run_kiln({"bake", "--mesh", (tmp / "q.glb").string(), "--frames", (tmp / "g.exr").string(),
                                    "--padding", "lots"});
  EXPECT_EQ(padding.exit_code, 2);
}

// The GLB's JSON chunk (tests read what --mesh-out wrote).
static nlohmann::json glb_json(const fs::path& path) {
  const std::string bytes = read_file(path);
  std::uint32_t length = 0;
  std::memcpy(&length, bytes.data() + 12, 4);
  return nlohmann::json::parse(bytes.substr(20, length));
}

// A normal bake on a mesh: the quad as a glTF mesh gives what the unit-quad stage gives; PNG and EXR
// outputs by extension, object space beside tangent space, the report's figures, and the map recorded
// as the material's normalTexture in --mesh-out.
TEST(Cli, MeshNormalBakeMatchesTheUnitQuadAndRecordsTheNormalTexture) {
  TempDir tmp;
  write_random_png(tmp / "h.png", 48, 32, 3);
  kiln::test::GltfBuilder::quad().write_glb(tmp / "q.glb");
  CommandResult quad = run_kiln(bake_args(tmp / "h.png", tmp / "quad.exr", {"--format", "float", "--height-scale", "0.02"}));
  ASSERT_EQ(quad.exit_code, 0) << quad.err;
  CommandResult mesh = run_kiln({"bake", "--mesh", (tmp / "q.glb").string(), "--height", (tmp / "h.png").string(),
                                 "--height-scale", "0.02", "--format", "float", "--normal-ts", (tmp / "mesh.exr").string(),
                                 "--normal-os", (tmp / "os.png").string(), "--mesh-out", (tmp / "out.glb").string(),
                                 "--report", (tmp / "r.json").string()});
  ASSERT_EQ(mesh.exit_code, 0) << mesh.err;
  EXPECT_TRUE(contains(mesh.out, "filter discretization")) << mesh.out;
  const Image a = read_image(tmp / "quad.exr"), b = read_image(tmp / "mesh.exr"), os = read_image(tmp / "os.png");
  ASSERT_EQ(b.width, 48);
  ASSERT_EQ(os.channels, 3);
  double worst = 0, worst_os = 0;
  for (int j = 0; j < 32; ++j)
    for (int i = 0; i < 48; ++i)
      for (int c = 0; c < 3; ++c) {
        worst = std::max(worst, double(std::fabs(a.at(i, j, c) - b.at(i, j, c))));
        // On the unit quad object space is tangent space: the PNG holds the same values to 1/65535.
        worst_os = std::max(worst_os, double(std::fabs(a.at(i, j, c) - os.at(i, j, c))));
      }
  EXPECT_LT(worst, 2e-6);  // float32 derivatives on the device vs double on the host
  EXPECT_LT(worst_os, 1.0 / 65535 + 2e-6);
  const nlohmann::json report = nlohmann::json::parse(read_file(tmp / "r.json"));
  ASSERT_EQ(report["outputs"].size(), 3u);
  const nlohmann::json& ts = report["outputs"][0];
  EXPECT_EQ(ts["role"], "normal-ts");
  EXPECT_EQ(ts["covered_texels"], 48 * 32);
  EXPECT_EQ(ts["singular_texels"], 0);
  EXPECT_GT(ts["error"]["discretization"]["mean_deg"].get<double>(), 0.0);
  EXPECT_LT(ts["error"]["file_loss"]["max_deg"].get<double>(), 1e-4);  // a float file
  EXPECT_EQ(report["outputs"][1]["pixel_type"], "uint16");
  EXPECT_LT(report["outputs"][1]["error"]["file_loss"]["max_deg"].get<double>(), 0.01);
  EXPECT_FALSE(ts["error"].contains("analytic"));
  const nlohmann::json gltf = glb_json(tmp / "out.glb");
  ASSERT_TRUE(gltf.contains("materials"));
  EXPECT_EQ(gltf["materials"][0]["normalTexture"]["index"], 0);
  EXPECT_EQ(gltf["images"][0]["mimeType"], "image/png");
}

// The normalTexture of a half EXR bake (kiln's default format, whose map holds 16-bit codes, fewer floats
// a texel than the 3 channels: reading them as floats ran past the map's end, which the asan preset
// catches) is the EXR's values as 16-bit unorm, in a PNG beside a .gltf.
TEST(Cli, MeshOutNormalTextureOfAHalfMapIsItsValues) {
  TempDir tmp;
  write_random_png(tmp / "h.png", 40, 24, 5);
  kiln::test::GltfBuilder::quad().write_glb(tmp / "q.glb");
  CommandResult r = run_kiln({"bake", "--mesh", (tmp / "q.glb").string(), "--height", (tmp / "h.png").string(),
                              "--height-scale", "0.05", "--normal-ts", (tmp / "n.exr").string(), "--mesh-out",
                              (tmp / "out.gltf").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json gltf = nlohmann::json::parse(read_file(tmp / "out.gltf"));
  ASSERT_EQ(gltf["materials"][0]["normalTexture"]["index"], 0);
  const std::string uri = gltf["images"][0]["uri"];
  const Image exr = read_image(tmp / "n.exr"), png = read_image(tmp / uri);
  ASSERT_EQ(png.width, 40);
  ASSERT_EQ(png.height, 24);
  ASSERT_EQ(png.channels, 3);
  double worst = 0;
  for (int j = 0; j < 24; ++j)
    for (int i = 0; i < 40; ++i)
      for (int c = 0; c < 3; ++c) {
        const double want = std::lround(std::clamp(double(exr.at(i, j, c)), 0.0, 1.0) * 65535.0) / 65535.0;
        worst = std::max(worst, std::fabs(double(png.at(i, j, c)) - want));
      }
  EXPECT_LT(worst, 1e-7);
}

// World space (--normal-ws): the object-space normal through the node's normal matrix. On the quad in a
// node rotated 90 degrees about z and scaled (2, 1, 1), n_world ~ R S^-1 n_object = (-n.y, n.x / 2, n.z)
// (one sample a texel: the mean of several is normalized after the map). Alone or beside --normal-os (a
// second bake) the texels are the same.
TEST(Cli, WorldSpaceNormalsAreObjectSpaceThroughTheNodesNormalMatrix) {
  TempDir tmp;
  write_random_png(tmp / "h.png", 32, 24, 9);
  kiln::test::GltfBuilder quad = kiln::test::GltfBuilder::quad();
  quad.json["nodes"][0]["rotation"] = {0.0, 0.0, std::sqrt(0.5), std::sqrt(0.5)};
  quad.json["nodes"][0]["scale"] = {2.0, 1.0, 1.0};
  quad.write_glb(tmp / "q.glb");
  const std::vector<std::string> common = {"bake", "--mesh", (tmp / "q.glb").string(), "--height", (tmp / "h.png").string(),
                                           "--height-scale", "0.1", "--format", "float"};
  std::vector<std::string> both = common, alone = common;
  both.insert(both.end(), {"--normal-os", (tmp / "os.exr").string(), "--normal-ws", (tmp / "ws.exr").string(),
                           "--report", (tmp / "r.json").string()});
  alone.insert(alone.end(), {"--normal-ws", (tmp / "ws_alone.exr").string()});
  CommandResult r = run_kiln(both);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run_kiln(alone);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Image os = read_image(tmp / "os.exr"), ws = read_image(tmp / "ws.exr"), ws_alone = read_image(tmp / "ws_alone.exr");
  EXPECT_EQ(ws.texels, ws_alone.texels);
  double worst = 0;
  int tilted = 0;
  for (int j = 0; j < 24; ++j)
    for (int i = 0; i < 32; ++i) {
      const glm::dvec3 n(2 * os.at(i, j, 0) - 1, 2 * os.at(i, j, 1) - 1, 2 * os.at(i, j, 2) - 1);
      const glm::dvec3 expected = glm::normalize(glm::dvec3(-n.y, n.x / 2, n.z));
      const glm::dvec3 got(2 * ws.at(i, j, 0) - 1, 2 * ws.at(i, j, 1) - 1, 2 * ws.at(i, j, 2) - 1);
      worst = std::max(worst, glm::length(got - expected));
      tilted += std::fabs(n.x) > 0.05;
    }
  EXPECT_LT(worst, 1e-5);
  EXPECT_GT(tilted, 100);  // a test of the matrix, not of +z
  // kiln preview draws the object-space map through the same normal matrix: its picture of the world
  // normals is the world-space map's, but for the filtering of a vector against its transform's (the
  // random height's normals change from texel to texel); the same vectors drawn as world-space ones (the
  // file without kiln's attributes) are another picture.
  write_exr(tmp / "os_plain.exr", os);
  auto picture_of = [&](const char* option, const fs::path& map) {
    const fs::path out = tmp / ("pv_" + map.stem().string() + ".exr");
    const CommandResult p = run_kiln({"preview", "--mesh", (tmp / "q.glb").string(), option, map.string(), "--mode",
                                      "normals", "--camera", "0,0,0", "--size", "48x48", "-o", out.string()});
    EXPECT_EQ(p.exit_code, 0) << p.err;
    return read_image(out);
  };
  const Image pv_os = picture_of("--normal-os", tmp / "os.exr"), pv_ws = picture_of("--normal-ws", tmp / "ws.exr");
  const Image pv_plain = picture_of("--normal-ws", tmp / "os_plain.exr");
  double picture = 0, untransformed = 0;  // mean |difference| a drawn pixel against the world-space map's
  int drawn = 0;
  for (std::size_t k = 0; k < pv_ws.texels.size(); k += 4) {
    if (pv_ws.texels[k + 3] == 0.0f) continue;  // background
    ++drawn;
    for (int c = 0; c < 3; ++c) {
      picture += std::fabs(pv_os.texels[k + c] - pv_ws.texels[k + c]);
      untransformed += std::fabs(pv_plain.texels[k + c] - pv_ws.texels[k + c]);
    }
  }
  ASSERT_GT(drawn, 500);
  EXPECT_LT(picture / drawn, 0.02);
  EXPECT_GT(untransformed / drawn, 10 * picture / drawn);
  const nlohmann::json report = nlohmann::json::parse(read_file(tmp / "r.json"));
  ASSERT_EQ(report["outputs"].size(), 2u);
  EXPECT_EQ(report["outputs"][1]["role"], "normal-ws");
  EXPECT_LT(report["outputs"][1]["error"]["file_loss"]["max_deg"].get<double>(), 1e-4);
  EXPECT_EQ(exr_text(tmp / "ws.exr", "kiln:space"), "world");
  EXPECT_EQ(exr_text(tmp / "os.exr", "kiln:space"), "object");
  EXPECT_EQ(exr_text(tmp / "ws.exr", "kiln:heightChannel"), "Y");  // the grey PNG's one channel
}

// `kiln eval` measures a world-space map as it does an object-space one: decoded as the vector itself,
// against the truth in world space (the object-space map's truth taken to its own coordinates). On the
// rotated, scaled quad with an analytic height, float files and the 6th-order filter, both are within
// the filter's small discretization (the angles differ between the two spaces: the scale is not uniform).
TEST(Cli, EvalMeasuresWorldSpaceMaps) {
  TempDir tmp;
  kiln::test::GltfBuilder quad = kiln::test::GltfBuilder::quad();
  quad.json["nodes"][0]["rotation"] = {0.0, 0.0, std::sqrt(0.5), std::sqrt(0.5)};
  quad.json["nodes"][0]["scale"] = {2.0, 1.0, 1.0};
  quad.write_glb(tmp / "q.glb");
  CommandResult r = run_kiln({"bake", "--mesh", (tmp / "q.glb").string(), "--height", "analytic:sines", "--size", "128",
                              "--height-scale", "0.05", "--format", "float", "--filter", "central6", "--normal-os", (tmp / "os.exr").string(), "--normal-ws",
                              (tmp / "ws.exr").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto eval = [&](const char* flag, const fs::path& map) {
    CommandResult e = run_kiln({"eval", "--mesh", (tmp / "q.glb").string(), flag, map.string(), "--json"});
    EXPECT_EQ(e.exit_code, 0) << e.err;
    return nlohmann::json::parse(e.out);
  };
  const nlohmann::json os = eval("--normal-os", tmp / "os.exr"), ws = eval("--normal-ws", tmp / "ws.exr");
  EXPECT_EQ(ws["space"], "world");
  EXPECT_EQ(os["space"], "object");
  EXPECT_GT(ws["count"].get<int>(), 128 * 128 * 9 / 10);
  EXPECT_LT(ws["mean_deg"].get<double>(), 0.01);
  EXPECT_LT(os["mean_deg"].get<double>(), 0.01);
  // The same world-space map read as object space is wrong by the node's rotation.
  const nlohmann::json wrong = eval("--normal-os", tmp / "ws.exr");
  EXPECT_GT(wrong["mean_deg"].get<double>(), 1.0);
}

// Analytic heights: on a linear ramp every filter is exact, so the file's only error is its rounding;
// the report says so. The bake is deterministic, byte for byte.
TEST(Cli, AnalyticRampIsExactAndBakesAreBitIdentical) {
  TempDir tmp;
  std::vector<std::string> args = {"bake", "--height", "analytic:ramp", "--height-scale", "2", "--size", "40x24",
                                   "--format", "float", "--samples", "4", "--normal-ts", (tmp / "a.exr").string(),
                                   "--report", (tmp / "r.json").string()};
  CommandResult r = run_kiln(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json report = nlohmann::json::parse(read_file(tmp / "r.json"));
  const nlohmann::json& e = report["outputs"][0]["error"];
  EXPECT_LT(e["analytic"]["max_deg"].get<double>(), 1e-3) << e.dump();
  EXPECT_EQ(e["analytic"]["texels"], 40 * 24);
  // n' = normalize(-2, 0, 1) everywhere: 63.43 degrees from +z.
  const Image img = read_image(tmp / "a.exr");
  EXPECT_NEAR(img.at(5, 5, 0), 0.5 - 0.5 * 2 / std::sqrt(5.0), 1e-5);
  EXPECT_NEAR(img.at(5, 5, 2), 0.5 + 0.5 / std::sqrt(5.0), 1e-5);
  args[args.size() - 3] = (tmp / "b.exr").string();
  ASSERT_EQ(run_kiln(args).exit_code, 0);
  EXPECT_EQ(read_file(tmp / "a.exr"), read_file(tmp / "b.exr"));

  CommandResult bad = run_kiln({"bake", "--height", "analytic:nope", "--normal-ts", (tmp / "c.exr").string()});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_TRUE(contains(bad.err, "sines, sines-hf, bumps, ramp")) << bad.err;
  EXPECT_FALSE(fs::exists(tmp / "c.exr"));
}

// The bundled samples are what samples/make_samples.py writes, byte for byte, and the README's sample
// bake (scripts/bake-sample.sh) works on them: both maps, the mesh with the map as its normalTexture,
// and a map that `kiln check` passes.
TEST(Cli, SamplesAreReproducibleAndTheSampleBakeWorks) {
  TempDir tmp;
  const fs::path source = KILN_SOURCE_DIR;
  ASSERT_EQ(std::system(("python3 " + (source / "samples/make_samples.py").string() + " " + tmp.path().string() +
                         " > /dev/null")
                            .c_str()),
            0);
  for (const char* name : {"rock_h.png", "rock.glb"})
    EXPECT_EQ(read_file(tmp / name), read_file(source / "samples" / name)) << name << " differs from make_samples.py's";
  CommandResult r = run_kiln({"bake", "--mesh", (source / "samples/rock.glb").string(), "--height",
                              (source / "samples/rock_h.png").string(), "--height-scale", "0.02", "--filter", "central6",
                              "--normal-ts", (tmp / "n.png").string(), "--normal-os", (tmp / "os.exr").string(), "--samples", "4",
                              "--mesh-out", (tmp / "baked.glb").string(), "--report", (tmp / "r.json").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json report = nlohmann::json::parse(read_file(tmp / "r.json"));
  EXPECT_EQ(report["mesh"]["triangles"], 3968);
  EXPECT_GT(report["outputs"][0]["covered_texels"].get<int>(), 512 * 512 * 9 / 10);
  EXPECT_EQ(glb_json(tmp / "baked.glb")["materials"][0]["normalTexture"]["index"], 0);
  // And `kiln check` passes it at its default thresholds (the README's "kiln check" line).
  r = run_kiln({"check", "--mesh", (source / "samples/rock.glb").string(), "--normal-ts", (tmp / "n.png").string(),
                "--height", (source / "samples/rock_h.png").string()});
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
}
