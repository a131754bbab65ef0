// kiln as a build-pipeline step (docs/pipeline.md): depfiles, the kiln:record of each output, incremental
// reruns, and recipes (`kiln bake --recipe`) with their errors, --keep-going, exit codes and report.
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "bake_record.h"
#include "gltf_builder.h"
#include "kiln/recipe.h"
#include "test_support.h"

using namespace kiln::test;
namespace fs = std::filesystem;

namespace {

void write_height(const fs::path& path, unsigned seed) { write_png(path, to_image(random_heights(8, 8, seed)), 16); }

std::string exr_attribute(const fs::path& path, const std::string& name) {
  auto in = OIIO::ImageInput::open(path.string());
  if (!in) return "";
  return in->spec().get_string_attribute(name);
}

nlohmann::json parse_file(const fs::path& path) { return nlohmann::json::parse(read_file(path)); }

TEST(Depfile, EscapesAsMakeAndNinjaRead) {
  EXPECT_EQ(kiln::depfile_escape("plain/file.png"), "plain/file.png");
  EXPECT_EQ(kiln::depfile_escape("my assets/a b.png"), "my\\ assets/a\\ b.png");
  EXPECT_EQ(kiln::depfile_escape("x#1$y"), "x\\#1$$y");
  EXPECT_EQ(kiln::depfile_escape("back\\ slash"), "back\\\\\\ slash");
}

TEST(Depfile, ListsTheMeshItsBufferAndTheHeightMap) {
  TempDir dir;
  fs::create_directories(dir / "my assets");
  GltfBuilder::quad().write_gltf(dir / "my assets/quad.gltf", "quad data.bin");
  write_height(dir / "my assets/h 1.png", 1);
  const fs::path previous = fs::current_path();
  fs::current_path(dir.path());
  const CommandResult r = run_kiln({"bake", "--mesh", "my assets/quad.gltf", "--height", "my assets/h 1.png",
                                    "--normal-ts", "n.png", "--depfile", "n.d"});
  fs::current_path(previous);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string d = read_file(dir / "n.d");
  EXPECT_EQ(d.substr(0, 6), "n.png:") << d;
  EXPECT_NE(d.find(" my\\ assets/quad.gltf "), std::string::npos) << d;
  EXPECT_NE(d.find("my\\ assets/quad\\ data.bin"), std::string::npos) << d;
  EXPECT_NE(d.find(" my\\ assets/h\\ 1.png\n"), std::string::npos) << d;
  EXPECT_EQ(std::count(d.begin(), d.end(), '\n'), 4) << d;  // the target line and three files
}

TEST(Incremental, RerunDoesNothingUntilAnInputOrOptionChanges) {
  TempDir dir;
  write_height(dir / "h.png", 1);
  const std::string h = (dir / "h.png").string(), out = (dir / "out/n.exr").string();
  fs::create_directories(dir / "out");
  const CommandResult first = run_kiln({"bake", "--height", h, "--normal-ts", out, "--height-scale", "0.1"});
  ASSERT_EQ(first.exit_code, 0) << first.err;
  EXPECT_NE(first.out.find("kiln: wrote"), std::string::npos) << first.out;

  // The record: kiln's version, the options' hash, each input relative to the output's folder; no
  // absolute path anywhere in the file.
  const nlohmann::json record = nlohmann::json::parse(exr_attribute(out, "kiln:record"));
  EXPECT_EQ(record["inputs"].size(), 1u);
  EXPECT_EQ(record["inputs"][0][0], "../h.png");
  EXPECT_EQ(record["inputs"][0][1].get<std::string>().substr(0, 9), "xxh3-128:");
  EXPECT_EQ(read_file(out).find(dir.path().string()), std::string::npos);
  const std::string bytes = read_file(out);

  const CommandResult again = run_kiln({"bake", "--height", h, "--normal-ts", out, "--height-scale", "0.1"});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.out.find("kiln: nothing to do: " + out + " up to date"), std::string::npos) << again.out;
  EXPECT_EQ(read_file(out), bytes);

  const CommandResult option = run_kiln({"bake", "--height", h, "--normal-ts", out, "--height-scale", "0.2"});
  EXPECT_NE(option.out.find("kiln: wrote"), std::string::npos) << option.out;
  const CommandResult same = run_kiln({"bake", "--height", h, "--normal-ts", out, "--height-scale", "0.2", "--report", "-"});
  EXPECT_EQ(nlohmann::json::parse(same.out)["up_to_date"], true);

  write_height(dir / "h.png", 2);
  const CommandResult changed = run_kiln({"bake", "--height", h, "--normal-ts", out, "--height-scale", "0.2", "--report", "-"});
  const nlohmann::json report = nlohmann::json::parse(changed.out);
  EXPECT_EQ(report["up_to_date"], false);
  EXPECT_EQ(report["incremental"], h + " changed");
  EXPECT_EQ(report["outputs"][0]["record"]["inputs"][0][0], "../h.png");

  const CommandResult forced = run_kiln({"bake", "--height", h, "--normal-ts", out, "--height-scale", "0.2", "--force"});
  EXPECT_NE(forced.out.find("kiln: wrote"), std::string::npos) << forced.out;
}

// A recipe of three tiny bakes: defaults, a group, paths relative to the recipe.
void write_recipe(const TempDir& dir, const std::string& extra = "") {
  fs::create_directories(dir / "assets");
  write_height(dir / "assets/a.png", 1);
  write_height(dir / "assets/b.png", 2);
  GltfBuilder::quad().write_glb(dir / "assets/quad.glb");
  std::ofstream(dir / "assets/recipe.toml") << "[defaults]\n"
                                               "height-scale = 0.1\n"
                                               "\n"
                                               "[group.sharp]\n"
                                               "filter = \"sobel\"\n"
                                               "\n"
                                               "[[bake]]\n"
                                               "name = \"a\"\n"
                                               "height = \"a.png\"\n"
                                               "normal-ts = \"out/a_n.exr\"\n"
                                               "\n"
                                               "[[bake]]\n"
                                               "name = \"b\"\n"
                                               "group = \"sharp\"\n"
                                               "height = \"b.png\"\n"
                                               "normal-ts = \"out/b_n.exr\"\n"
                                               "\n"
                                               "[[bake]]\n"
                                               "name = \"quad\"\n"
                                               "mesh = \"quad.glb\"\n"
                                               "height = \"b.png\"\n"
                                               "samples = 4\n"
                                               "normal-ts = \"out/quad_n.png\"\n"
                                               "normal-os = \"out/quad_nos.exr\"\n"
                                            << extra;
  fs::create_directories(dir / "assets/out");
}

std::map<std::string, std::string> statuses(const nlohmann::json& report) {
  std::map<std::string, std::string> s;
  for (const nlohmann::json& b : report["bakes"]) s[b["name"]] = b["status"];
  return s;
}

TEST(Recipe, BakesEveryEntryOnceThenOnlyWhatChanged) {
  TempDir dir;
  write_recipe(dir);
  const std::string recipe = (dir / "assets/recipe.toml").string(), report = (dir / "r.json").string();
  const CommandResult r = run_kiln({"bake", "--recipe", recipe, "--jobs", "2", "--report", report});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("kiln: 3 bakes: 3 baked, 0 up to date, 0 failed, 0 not run"), std::string::npos) << r.out;
  nlohmann::json j = parse_file(report);
  EXPECT_EQ(j["status"], "ok");
  EXPECT_EQ(statuses(j), (std::map<std::string, std::string>{{"a", "baked"}, {"b", "baked"}, {"quad", "baked"}}));
  EXPECT_EQ(j["bakes"][1]["line"], 12);
  // Options: the defaults and the group applied, the CLI's defaults elsewhere.
  EXPECT_EQ(exr_attribute(dir / "assets/out/a_n.exr", "kiln:filter"), "central");
  EXPECT_EQ(exr_attribute(dir / "assets/out/b_n.exr", "kiln:filter"), "sobel");
  EXPECT_EQ(j["bakes"][0]["report"]["options"]["height_scale"].get<double>(), 0.1f);
  EXPECT_EQ(j["bakes"][2]["report"]["options"]["samples"], 4);
  // One device for the three bakes, each pipeline compiled once: the two unit-quad bakes share one.
  EXPECT_GT(j["pipelines_compiled"].get<int>(), 0);
  EXPECT_GT(j["pipeline_seconds"].get<double>(), 0.0);
  EXPECT_FALSE(j["bakes"][0]["report"].contains("pipelines"));  // the recipe's device's, reported once above

  const CommandResult again = run_kiln({"bake", "--recipe", recipe, "--report", report});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.out.find("kiln: nothing to do: all 3 bakes are up to date"), std::string::npos) << again.out;
  EXPECT_EQ(parse_file(report)["device"], "");  // no Vulkan device was created

  write_height(dir / "assets/b.png", 3);  // b and quad read it
  const CommandResult changed = run_kiln({"bake", "--recipe", recipe, "--report", report});
  ASSERT_EQ(changed.exit_code, 0) << changed.err;
  EXPECT_EQ(statuses(parse_file(report)),
            (std::map<std::string, std::string>{{"a", "up to date"}, {"b", "baked"}, {"quad", "baked"}}));
  const CommandResult forced = run_kiln({"bake", "--recipe", recipe, "--force", "--report", report});
  EXPECT_EQ(statuses(parse_file(report)),
            (std::map<std::string, std::string>{{"a", "baked"}, {"b", "baked"}, {"quad", "baked"}}));
}

TEST(Recipe, ErrorsNameTheRecipeLineAndKey) {
  TempDir dir;
  write_recipe(dir, "\n[[bake]]\nheight = \"a.png\"\nnormal-ts = \"out/x.exr\"\nheigth-scale = 2\n");
  const std::string recipe = (dir / "assets/recipe.toml").string();
  CommandResult r = run_kiln({"bake", "--recipe", recipe});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err, "error: " + recipe +
                       ":29: heigth-scale: is not an option of kiln bake; did you mean 'height-scale'? "
                       "(docs/pipeline.md lists the keys)\n");
  EXPECT_FALSE(fs::exists(dir / "assets/out/a_n.exr"));  // checked whole before any work

  write_recipe(dir, "\n[[bake]]\nheight = \"a.png\"\nnormal-ts = \"out/x.exr\"\nfilter = \"sobl\"\n");
  r = run_kiln({"bake", "--recipe", recipe});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err, "error: " + recipe + ":29: filter: 'sobl' is not one of central, sobel, scharr, prewitt, central4, "
                                        "central6\n");
  write_recipe(dir, "\n[[bake]]\nheight = \"a.png\"\nnormal-ts = \"out/a_n.exr\"\n");
  r = run_kiln({"bake", "--recipe", recipe});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":26: " + (dir / "assets/out/a_n.exr").string() + " is also written by the bake at line 7"),
            std::string::npos) << r.err;
  write_recipe(dir, "\n[[bake]]\nheight = \"a.png\"\nnormal-ts = \"out/x.exr\"\ndevice = \"0\"\n");
  r = run_kiln({"bake", "--recipe", recipe});
  EXPECT_NE(r.err.find(":29: device: is an option of the whole run; pass --device on the command line"),
            std::string::npos) << r.err;
  write_recipe(dir, "\n[[bake\n");
  r = run_kiln({"bake", "--recipe", recipe});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(recipe + ":26: is not valid TOML"), std::string::npos) << r.err;
  // A table header of 50,000 dotted parts (toml++ recursed once a part: a stack overflow) is refused
  // before the TOML parser sees it.
  std::string header = "[x";
  for (int k = 0; k < 50000; ++k) header += ".x";
  write_recipe(dir, "\n" + header + "]\n");
  r = run_kiln({"bake", "--recipe", recipe});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(recipe + ":26: is not valid TOML for a recipe: more than 64 dots outside quotes"),
            std::string::npos) << r.err;
  // Numbers in messages as they read (std::to_string wrote 1e300's 300 digits), a float as a float.
  write_recipe(dir, "\n[[bake]]\nvolume = \"v.exr\"\nvolume-res = 4.0\n");
  r = run_kiln({"bake", "--recipe", recipe});
  EXPECT_NE(r.err.find(":28: volume-res: 4.0 is not a string"), std::string::npos) << r.err;
  write_recipe(dir, "\n[[bake]]\nvolume = \"v.exr\"\nbounds = [0, 0, 0, 1, 1, 1e301]\n");
  r = run_kiln({"bake", "--recipe", recipe});
  EXPECT_NE(r.err.find(":28: bounds: 1e+301 is outside [-1e+300, 1e+300]"), std::string::npos) << r.err;
  r = run_kiln({"bake", "--recipe", recipe, "--filter", "sobel"});
  EXPECT_EQ(r.err, "error: --filter: with --recipe, bake options go into the recipe (docs/pipeline.md)\n");
}

TEST(Recipe, KeepGoingBakesTheRestAndTheExitCodeTellsTheFailure) {
  TempDir dir;
  write_recipe(dir);
  std::ofstream(dir / "assets/recipe.toml", std::ios::app) << "\n[[bake]]\nname = \"missing\"\nheight = \"nope.png\"\n"
                                                              "normal-ts = \"out/m.exr\"\n";
  // Recipe order: a, b, quad, missing; with one job, stopping at the failure leaves nothing after it,
  // so the failing bake goes first.
  const std::string text = read_file(dir / "assets/recipe.toml");
  const std::string recipe = (dir / "assets/recipe.toml").string(), report = (dir / "r.json").string();
  const std::size_t at = text.find("[[bake]]");
  const std::size_t last = text.rfind("[[bake]]");
  std::ofstream(dir / "assets/recipe.toml") << text.substr(0, at) << text.substr(last) << "\n" << text.substr(at, last - at);
  CommandResult r = run_kiln({"bake", "--recipe", recipe, "--report", report});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("(bake 'missing'): " + (dir / "assets/nope.png").string() + ": does not exist"),
            std::string::npos) << r.err;
  EXPECT_EQ(statuses(parse_file(report)),
            (std::map<std::string, std::string>{{"a", "not run"}, {"b", "not run"}, {"quad", "not run"}, {"missing", "failed"}}));
  EXPECT_EQ(parse_file(report)["status"], "error");
  r = run_kiln({"bake", "--recipe", recipe, "--keep-going", "--report", report});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_EQ(statuses(parse_file(report)),
            (std::map<std::string, std::string>{{"a", "baked"}, {"b", "baked"}, {"quad", "baked"}, {"missing", "failed"}}));
  EXPECT_TRUE(fs::exists(dir / "assets/out/quad_nos.exr"));
}

// An asset build whose meshes each have their own pattern parameters: solid atlases at four frequencies,
// amplitudes and phases compile the pipelines of one (the atlas pushes its parameters), as the recipe's
// report counts them.
TEST(Recipe, SolidAtlasesWithOtherParametersCompileNoMorePipelines) {
  TempDir dir;
  GltfBuilder::quad().write_glb(dir / "quad.glb");
  const auto pipelines = [&](int bakes) {
    std::ofstream recipe(dir / "recipe.toml");
    recipe << "[defaults]\nmesh = \"quad.glb\"\npattern = \"marble\"\noctaves = 4\nsize = 32\n";
    for (int i = 0; i < bakes; ++i)
      recipe << "\n[[bake]]\nname = \"m" << i << "\"\nsolid = \"out/m" << i << ".exr\"\nfrequency = " << 2 + i
             << "\namplitude = " << 1 + 0.5 * i << "\nphase = \"" << 0.25 + i << ",0.5,0.75\"\n";
    recipe.close();
    fs::remove_all(dir / "out");
    fs::create_directories(dir / "out");
    const std::string report = (dir / "r.json").string();
    const CommandResult r = run_kiln({"bake", "--recipe", (dir / "recipe.toml").string(), "--report", report});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json j = parse_file(report);
    EXPECT_EQ(j["bakes"].size(), std::size_t(bakes));
    return j["pipelines_compiled"].get<int>();
  };
  const int one = pipelines(1);
  EXPECT_GT(one, 0);
  EXPECT_EQ(pipelines(4), one);
}

TEST(Recipe, EveryKeyIsAnOptionOfKilnBake) {
  const CommandResult r = run_kiln({"bake", "--help"});
  ASSERT_EQ(r.exit_code, 0);
  for (const std::string& key : kiln::recipe_keys())
    EXPECT_NE(r.out.find("--" + key + " "), std::string::npos) << key;
}

}  // namespace
