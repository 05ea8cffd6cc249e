// The surfmap executable: bad input gets one line naming the problem, a non-zero exit, and no
// run folder; the default run writes everything the README promises.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "run_surfmap.hpp"
#include "scratch.hpp"

namespace fs = std::filesystem;

namespace {

using surfmap_test::Result;
Result surfmap(const std::string& args) { return surfmap_test::runSurfmap(args); }

// A folder of its own per test and call: ctest runs the tests of this file in parallel.
fs::path scratch(const std::string& name) {
  static int calls = 0;
  const std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
  return surfmap_test::scratchDir(test + "_" + name + "_" + std::to_string(++calls));
}

int lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

// Runs surfmap with the arguments and expects a non-zero exit and one line containing `needle`.
Result expectOneLineError(const std::string& args, const std::string& needle) {
  const Result r = surfmap(args);
  EXPECT_NE(r.code, 0) << args;
  EXPECT_EQ(lines(r.output), 1) << args << "\n" << r.output;
  EXPECT_NE(r.output.find(needle), std::string::npos) << args << "\n" << r.output;
  return r;
}

// The same for `surfmap run`, and nothing at the output folder.
void expectRunError(const std::string& args, const std::string& needle) {
  const fs::path out = scratch("err") / "run";
  expectOneLineError("run " + args + " --out '" + out.string() + "'", needle);
  EXPECT_FALSE(fs::exists(out)) << args;
  EXPECT_TRUE(fs::is_empty(out.parent_path())) << "temporary files left by: " << args;
}

}  // namespace

TEST(Cli, DefaultRunWritesTheRunFolder) {
  const fs::path out = scratch("default") / "run";
  const Result r = surfmap("run --out '" + out.string() + "'");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("paper_barrel"), std::string::npos);
  EXPECT_NE(r.output.find("standoff"), std::string::npos);
  for (const char* f :
       {"config.yaml", "log.csv", "metrics.json", "section.csv", "points.ply", "points.pcd",
        "map.bt", "fig3_theta_s.png", "fig5_distance.png", "fig6_yaw.png", "fig7_world_points.png",
        "mesh.ply", "mesh_error.ply", "swept.ply"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  EXPECT_NE(r.output.find("reconstruction (afsr)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("mesh vs truth"), std::string::npos) << r.output;
  {
    std::ifstream m(out / "metrics.json");
    const std::string metrics((std::istreambuf_iterator<char>(m)), {});
    EXPECT_NE(metrics.find("\"reconstruction\""), std::string::npos);
    EXPECT_NE(metrics.find("\"chamfer_l1_m\""), std::string::npos);
    // One scan line sweeps no truth area: no completeness (null), not a perfect 0.
    EXPECT_NE(metrics.find("\"completeness_m\": null"), std::string::npos);
    EXPECT_NE(metrics.find("\"normal_rms_error_deg\": null"), std::string::npos);
  }
  // The effective config runs again and gives the same log, byte for byte.
  const fs::path again = out.parent_path() / "again";
  const Result r2 =
      surfmap("run '" + (out / "config.yaml").string() + "' --out '" + again.string() + "'");
  ASSERT_EQ(r2.code, 0) << r2.output;
  std::ifstream a(out / "log.csv"), b(again / "log.csv");
  const std::string la((std::istreambuf_iterator<char>(a)), {}),
      lb((std::istreambuf_iterator<char>(b)), {});
  EXPECT_GT(la.size(), 1000u);
  EXPECT_EQ(la, lb);
}

TEST(Cli, RunReconstructionOptions) {
  const fs::path d = scratch("recon");
  const Result off = surfmap("run --set duration_s=6 --set reconstruction.enabled=false --out '" +
                             (d / "off").string() + "'");
  ASSERT_EQ(off.code, 0) << off.output;
  EXPECT_TRUE(fs::exists(d / "off" / "points.ply"));
  EXPECT_FALSE(fs::exists(d / "off" / "mesh.ply"));
  EXPECT_FALSE(fs::exists(d / "off" / "mesh_error.ply"));
  EXPECT_EQ(off.output.find("reconstruction"), std::string::npos) << off.output;

  const Result formats =
      surfmap("run --set duration_s=6 --set 'reconstruction.formats=[obj, stl]' --out '" +
              (d / "formats").string() + "'");
  ASSERT_EQ(formats.code, 0) << formats.output;
  EXPECT_TRUE(fs::exists(d / "formats" / "mesh.obj"));
  EXPECT_TRUE(fs::exists(d / "formats" / "mesh.stl"));
  EXPECT_FALSE(fs::exists(d / "formats" / "mesh.ply"));
  EXPECT_TRUE(fs::exists(d / "formats" / "mesh_error.ply"));

  expectRunError("--set 'reconstruction.formats=[ply, fbx]'", "fbx");
  expectRunError("--set reconstruction.method=marching", "reconstruction.method");

  // urdfdom's own messages (three lines and more, on stderr) go into surfmap's one line.
  std::ofstream(d / "empty.urdf") << "";
  std::ofstream(d / "nan.urdf")
      << "<robot name='x'><link name='a'/><joint name='j' type='revolute'><parent link='a'/>"
         "<child link='b'/><limit lower='nan' upper='1' effort='1' velocity='1'/></joint></robot>";
  expectRunError("--set 'robot.urdf=" + (d / "empty.urdf").string() + "'",
                 "could not be parsed (Error document empty)");
  expectRunError("--set 'robot.urdf=" + (d / "nan.urdf").string() + "'",
                 "(lower value (nan) is not a valid float)");
}

// The URDF's arm_mount and the scenario's arm base describe one robot: a mount moved in the URDF
// alone was ignored (the arm stayed where robot.arm_base_* put it).
TEST(Cli, TheUrdfsArmMountMustAgreeWithTheScenario) {
  const fs::path d = scratch("mount");
  std::ifstream in(fs::path(SURFMAP_SOURCE_DIR) / "datasets/robots/hermies3.urdf");
  const std::string urdf((std::istreambuf_iterator<char>(in)), {});
  const auto mounted = [&](const std::string& name, const std::string& origin) {
    std::string text = urdf;
    const std::string from = "<origin xyz=\"0.574 0 0.75\" rpy=\"0 0 3.141592653589793\"/>";
    const std::size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos);
    text.replace(at, from.size(), origin);
    std::ofstream(d / name) << text;
    return (d / name).string();
  };
  const std::string ahead =
      mounted("ahead.urdf", "<origin xyz=\"0.6 0 0.75\" rpy=\"0 0 3.141592653589793\"/>");
  expectRunError("--set 'robot.urdf=" + ahead + "'",
                 "joint 'arm_mount' mounts arm_base 0.6 m ahead at 0.75 m height, where the "
                 "scenario has robot.arm_base_x_m = 0.574");
  expectRunError("--mesh '" + std::string(SURFMAP_SOURCE_DIR) + "/meshes/sphere.ply' --set " +
                     "'robot.urdf=" + ahead + "'",
                 "make the two agree");
  expectRunError("--set 'robot.urdf=" +
                     mounted("aside.urdf", "<origin xyz=\"0.574 0.1 0.75\" rpy=\"0 0 0\"/>") + "'",
                 "mounts arm_base at (0.574, 0.1, 0.75) m, rotated 180 deg from a half turn");
  // pi as a URDF often writes it (3.14159, 2.7e-6 rad short) is the half turn.
  const Result rounded =
      surfmap("run --set 'robot.urdf=" +
              mounted("rounded.urdf", "<origin xyz=\"0.574 0 0.75\" rpy=\"0 0 3.14159\"/>") +
              "' --set duration_s=1 --set reconstruction.enabled=false --out '" +
              (d / "rounded").string() + "'");
  EXPECT_EQ(rounded.code, 0) << rounded.output;
  const Result agreed = surfmap("run --set 'robot.urdf=" + ahead +
                                "' --set robot.arm_base_x_m=0.6 --set duration_s=1 --set "
                                "reconstruction.enabled=false --out '" +
                                (d / "agreed").string() + "'");
  EXPECT_EQ(agreed.code, 0) << agreed.output;
}

std::string readText(const fs::path& p) {
  std::ifstream f(p);
  return std::string((std::istreambuf_iterator<char>(f)), {});
}

// A number in metrics.json after "key": (the first occurrence).
double jsonNumber(const std::string& json, const std::string& key) {
  const std::size_t at = json.find("\"" + key + "\":");
  if (at == std::string::npos) return std::nan("");
  return std::stod(json.substr(at + key.size() + 3));
}

TEST(Cli, ReplayRebuildsTheRunFromItsLog) {
  const fs::path d = scratch("replay");
  // Logged at the clock's rate, faster than the sensor, the log holds every sample the live map
  // got, each once (the beam columns only on the ticks the sensor measured).
  const Result run =
      surfmap("run --set duration_s=8 --set rates.log_hz=300 --out '" + (d / "run").string() + "'");
  ASSERT_EQ(run.code, 0) << run.output;
  const Result r = surfmap("replay '" + (d / "run" / "log.csv").string() + "'");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("reconstruction (afsr)"), std::string::npos) << r.output;
  for (const char* f :
       {"metrics.json", "points.ply", "points.pcd", "map.bt", "mesh.ply", "mesh_error.ply"})
    EXPECT_TRUE(fs::exists(d / "run" / "replay" / f)) << f;
  const std::string live = readText(d / "run" / "metrics.json"),
                    again = readText(d / "run" / "replay" / "metrics.json");
  // The log keeps 10 significant digits, so the figures agree to about that.
  for (const char* key : {"rms_m", "max_abs_m", "mean_error_m", "max_error_m"})
    EXPECT_NEAR(jsonNumber(again, key), jsonNumber(live, key), 1e-8) << key;
  EXPECT_EQ(jsonNumber(again, "points"), jsonNumber(live, "points"));
  EXPECT_GT(jsonNumber(again, "points"), 700);
  // Scored against its config's object, the replay records that object as a run does, for a run
  // that continues its folder to check against.
  const auto object = [](const std::string& json) {
    const std::size_t at = json.find("\"object\":");
    return at == std::string::npos ? std::string() : json.substr(at, json.find('}', at) - at);
  };
  EXPECT_FALSE(object(live).empty());
  EXPECT_EQ(object(again), object(live));
  // Scored against nothing, it still records the object its map is of.
  const Result unscored = surfmap("replay '" + (d / "run" / "log.csv").string() +
                                  "' --no-truth --out '" + (d / "unscored").string() + "'");
  ASSERT_EQ(unscored.code, 0) << unscored.output;
  EXPECT_EQ(object(readText(d / "unscored" / "metrics.json")), object(live));
  // Nor the object of a config the log is not of: a box's log under the drum's config.yaml.
  ASSERT_EQ(surfmap("run datasets/scenarios/box.yaml --set duration_s=2 --set "
                    "reconstruction.enabled=false --out '" +
                    (d / "box").string() + "'")
                .code,
            0);
  const Result other = surfmap("replay '" + (d / "box" / "log.csv").string() + "' --config '" +
                               (d / "run" / "config.yaml").string() + "' --no-truth --out '" +
                               (d / "other").string() + "'");
  ASSERT_EQ(other.code, 0) << other.output;
  EXPECT_NE(object(readText(d / "other" / "metrics.json"))
                .find("\"unknown\": \"the log it was "
                      "replayed from is of another object"),
            std::string::npos)
      << object(readText(d / "other" / "metrics.json"));
  // Its map is of an object its config.yaml does not name: continued, refused (config.yaml's
  // object, the drum, was taken).
  expectRunError("--continue '" + (d / "other").string() + "'", "its object is not known");
  // Scored against the config's object, the same.
  const Result scored =
      surfmap("replay '" + (d / "box" / "log.csv").string() + "' --config '" +
              (d / "run" / "config.yaml").string() + "' --out '" + (d / "scored").string() + "'");
  ASSERT_EQ(scored.code, 0) << scored.output;
  EXPECT_NE(object(readText(d / "scored" / "metrics.json")).find("\"unknown\""), std::string::npos);
  // The rays are integrated in the same batches as live, so the octree is the same, byte for byte.
  EXPECT_EQ(readText(d / "run" / "replay" / "map.bt"), readText(d / "run" / "map.bt"));
  // With registration the log holds each sample as the map got it, in the corrected frame: the
  // replay (which does not register again) rebuilds the same map. Here every step that does not
  // raise the residual is taken (min_improvement 0), so that 40 s hold corrections: the default
  // takes its first later.
  const Result reg = surfmap(
      "run datasets/scenarios/barrel_band.yaml --set duration_s=40 --set rates.log_hz=300 "
      "--set map.register=true --set map.register_min_improvement=0 "
      "--set reconstruction.enabled=false --out '" +
      (d / "registered").string() + "'");
  ASSERT_EQ(reg.code, 0) << reg.output;
  EXPECT_NE(reg.output.find("registration: "), std::string::npos) << reg.output;
  EXPECT_EQ(reg.output.find("registration: 0 corrections"), std::string::npos) << reg.output;
  const Result reg_replay = surfmap("replay '" + (d / "registered" / "log.csv").string() + "'");
  ASSERT_EQ(reg_replay.code, 0) << reg_replay.output;
  EXPECT_EQ(readText(d / "registered" / "replay" / "map.bt"),
            readText(d / "registered" / "map.bt"));
  // Its own folder can be replaced.
  const Result forced = surfmap("replay '" + (d / "run" / "log.csv").string() + "' --out '" +
                                (d / "run" / "replay").string() + "' --force");
  EXPECT_EQ(forced.code, 0) << forced.output;

  // Without a config beside it or given, nothing is scored; a missing column is named.
  fs::create_directories(d / "bare");
  fs::copy_file(d / "run" / "log.csv", d / "bare" / "log.csv");
  const Result bare = surfmap("replay '" + (d / "bare" / "log.csv").string() + "' --out '" +
                              (d / "bare" / "out").string() + "'");
  ASSERT_EQ(bare.code, 0) << bare.output;
  EXPECT_NE(bare.output.find("nothing was scored"), std::string::npos) << bare.output;
  EXPECT_FALSE(fs::exists(d / "bare" / "out" / "mesh_error.ply"));
  EXPECT_TRUE(fs::exists(d / "bare" / "out" / "mesh.ply"));

  std::ofstream(d / "cut.csv") << "t_s,D_m,sensor_x_m\n0,0.1,0\n";
  std::ofstream(d / "semicolons.csv") << "t_s;D_m;sensor_x_m\n0;0.1;0\n";
  // Blanks around the header's names are the CSV reader's to trim, not a log that is not one.
  {
    std::string log = readText(d / "run" / "log.csv");
    std::string spaced;
    const std::size_t eol = log.find('\n');
    for (std::size_t i = 0; i < eol; ++i)
      spaced += log[i] == ',' ? std::string(", ") : std::string(1, log[i]);
    std::ofstream(d / "spaced.csv") << " " << spaced << log.substr(eol);
  }
  const Result spaced = surfmap("replay '" + (d / "spaced.csv").string() + "' --no-truth --out '" +
                                (d / "spaced").string() + "'");
  EXPECT_EQ(spaced.code, 0) << spaced.output;
  for (const auto& [args, needle] : std::vector<std::pair<std::string, std::string>>{
           {"'" + (d / "cut.csv").string() + "'", "beam_"},
           // Another kind of file: named as such (it was "column ply: ... is not a number").
           {"meshes/box.ply", "meshes/box.ply is a mesh, not a log"},
           {"'" + (d / "run" / "config.yaml").string() + "'",
            "config.yaml is a scenario, not a log"},
           {"'" + (d / "semicolons.csv").string() + "'",
            "has no t_s column (its fields are not separated by commas)"},
           {"'" + (d / "run" / "log.csv").string() + "' --config meshes/box.ply",
            "--config meshes/box.ply is a mesh, not a scenario: give it as --truth"},
           {"/nonexistent/log.csv", "does not exist"},
           {"'" + (d / "run" / "log.csv").string() + "' --truth /nonexistent.ply", "nonexistent"},
           {"'" + (d / "run" / "log.csv").string() + "' --set reconstruction.method=x",
            "reconstruction.method"},
           // Keys of what the log already holds: taken, they were written into its config.yaml.
           {"'" + (d / "run" / "log.csv").string() + "' --set controller.mu=0.5",
            "--set controller.mu: a replay rebuilds the map and its products from the log"},
           {"'" + (d / "run" / "log.csv").string() + "' --set map.register=true",
            "--set map.register: a replay"},
           {"'" + (d / "run" / "log.csv").string() + "' --set map.max_age_s=0",
            "--set map.max_age_s: a replay"},
           {"'" + (d / "run" / "log.csv").string() + "' --set foo",
            "--set 'foo': expected key=value"},
           // Taken, it went into a config.yaml that `surfmap run` then refused.
           {"'" + (d / "run" / "log.csv").string() + "' --set controller.rate_hz=7",
            "controller.rate_hz = 7 Hz does not divide the 300 Hz simulation clock"}}) {
    const Result bad = surfmap("replay " + args + " --out '" + (d / "bad").string() + "'");
    EXPECT_NE(bad.code, 0) << args;
    EXPECT_EQ(lines(bad.output), 1) << args << "\n" << bad.output;
    EXPECT_NE(bad.output.find(needle), std::string::npos) << args << "\n" << bad.output;
    EXPECT_FALSE(fs::exists(d / "bad")) << args;
  }
  // Scored against another object than the log's, the replay says so: the log's true hits lie on
  // its own object (the barrel here), not on the sphere.
  const Result wrong =
      surfmap("replay '" + (d / "run" / "log.csv").string() +
              "' --truth meshes/sphere.ply --out '" + (d / "wrong").string() + "'");
  ASSERT_EQ(wrong.code, 0) << wrong.output;
  EXPECT_NE(wrong.output.find("warning: the log's true hits lie "), std::string::npos)
      << wrong.output;
  EXPECT_GT(jsonNumber(readText(d / "wrong" / "metrics.json"), "true_hits_median_off_truth_m"),
            0.01);
  EXPECT_EQ(r.output.find("warning"), std::string::npos) << r.output;
  EXPECT_LT(jsonNumber(again, "true_hits_median_off_truth_m"), 1e-6);
  // The truth given is an input too: --force onto its folder would delete it.
  const std::string truth = (d / "run" / "replay" / "mesh.ply").string();
  ASSERT_TRUE(fs::exists(truth));
  expectOneLineError("replay '" + (d / "run" / "log.csv").string() + "' --truth '" + truth +
                         "' --force --out '" + (d / "run" / "replay").string() + "'",
                     "holds this command's input '" + truth + "'");
  EXPECT_TRUE(fs::exists(truth));
}

TEST(Cli, BadMeshFiles) {
  const fs::path d = scratch("meshes");
  std::ofstream(d / "empty.ply").close();
  std::ofstream(d / "corrupt.ply") << "ply\nformat garbage\n\x01\x02\x03 not a mesh";
  expectRunError("--set object.mesh=" + (d / "missing.ply").string(), "missing.ply");
  expectRunError("--set object.mesh=" + (d / "empty.ply").string(), "empty.ply");
  expectRunError("--set object.mesh=" + (d / "corrupt.ply").string(), "corrupt.ply");
}

TEST(Cli, AFailedRunLeavesNoFolderAboveItsOut) {
  const fs::path d = scratch("parents");
  const Result r = surfmap("run --out '" + (d / "newparent" / "deeper" / "run").string() +
                           "' --set object.mesh=" + (d / "nope.obj").string());
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("nope.obj"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::is_empty(d)) << "newparent/deeper/ left behind";
  // A folder that cannot be made is named as the user gave it, not as its temporary name.
  expectOneLineError("run --out /proc/run1", "cannot create the run folder '/proc/run1'");
}

// --set takes one key=value each time: the scenario or log after it is the positional argument,
// not a --set that is no key=value.
TEST(Cli, ASetTakesOneValueSoTheScenarioMayFollowIt) {
  const fs::path d = scratch("set_then_scenario");
  const Result r = surfmap(
      "run --set duration_s=1 --set reconstruction.enabled=false "
      "datasets/scenarios/box.yaml --out '" +
      (d / "box").string() + "'");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("box (mode paper, seed 1)"), std::string::npos) << r.output;
  const Result replay = surfmap("replay --set seed=5 '" + (d / "box" / "log.csv").string() +
                                "' --out '" + (d / "again").string() + "'");
  EXPECT_EQ(replay.code, 0) << replay.output;
}

// A line end in what an error quotes (a YAML value, a file name) is written escaped: the error
// stays one line.
TEST(Cli, AnErrorQuotingALineEndStaysOneLine) {
  const fs::path d = scratch("line_end");
  std::ofstream(d / "nl.yaml") << "seed: \"x\\ny\"\n";
  expectOneLineError("run '" + (d / "nl.yaml").string() + "' --out '" + (d / "o").string() + "'",
                     "got 'x\\ny'");
}

// --seed takes every seed the scenario's `seed` does (it stopped at 2^63 - 1), and gives the same
// run.
TEST(Cli, TheSeedOptionTakesAnySixtyFourBitSeed) {
  const fs::path d = scratch("seed64");
  const std::string quick = "run --set duration_s=1 --set reconstruction.enabled=false ";
  const Result by_option =
      surfmap_test::runSurfmap(quick + "--seed 18446744073709551615", d.string());
  ASSERT_EQ(by_option.code, 0) << by_option.output;
  const fs::path a = d / "runs" / "paper_barrel-seed18446744073709551615";
  ASSERT_TRUE(fs::is_directory(a)) << by_option.output;
  const Result by_key =
      surfmap(quick + "--set seed=18446744073709551615 --out '" + (d / "by_key").string() + "'");
  ASSERT_EQ(by_key.code, 0) << by_key.output;
  EXPECT_EQ(readText(a / "log.csv"), readText(d / "by_key" / "log.csv"));
  EXPECT_NE(readText(a / "config.yaml").find("seed: 18446744073709551615"), std::string::npos);
  expectOneLineError("run --seed 18446744073709551616",
                     "--seed: must be a whole number from 0 to 18446744073709551615");
}

// --force onto a folder that holds the command's own input would delete it with the old run:
// replay onto the run it replays, a run continued into its own folder, a mesh or a suite kept
// in the output folder. Each is refused, and the folder stays as it was.
TEST(Cli, ForceNeverReplacesAFolderHoldingTheCommandsInput) {
  const fs::path d = scratch("own_input");
  const std::string run = (d / "run").string();
  const std::string quick = " --set duration_s=1 --set reconstruction.enabled=false";
  ASSERT_EQ(surfmap("run" + quick + " --out '" + run + "'").code, 0);
  const std::string before = readText(d / "run" / "log.csv");
  expectOneLineError("replay '" + run + "/log.csv' --out '" + run + "' --force",
                     "holds this command's input '" + run + "/log.csv'");
  expectOneLineError("run --continue '" + run + "' --out '" + run + "' --force" + quick,
                     "holds this command's input");
  fs::copy_file(SURFMAP_SOURCE_DIR "/meshes/bowl.ply", d / "run" / "truth.ply");
  // (The plan goes to stdout first: the error is the one line on stderr.)
  const Result mesh =
      surfmap("run --mesh '" + run + "/truth.ply' --out '" + run + "' --force" + quick);
  EXPECT_NE(mesh.code, 0);
  EXPECT_NE(mesh.output.find("truth.ply'; choose another --out"), std::string::npos) << mesh.output;
  fs::remove(d / "run" / "truth.ply");
  EXPECT_EQ(readText(d / "run" / "log.csv"), before);
  fs::create_directories(d / "suite");
  fs::copy_file(SURFMAP_SOURCE_DIR "/datasets/bench/short.yaml", d / "suite" / "short.yaml");
  std::ofstream(d / "suite" / "bench.md") << "x";
  std::ofstream(d / "suite" / "bench.json") << "{}";
  expectOneLineError("bench '" + (d / "suite" / "short.yaml").string() + "' --out '" +
                         (d / "suite").string() + "' --force",
                     "short.yaml'; choose another --out");
  EXPECT_TRUE(fs::exists(d / "suite" / "short.yaml"));
  // Nor a file that a case's scenario names: here a mesh named as surfmap names its own.
  fs::create_directories(d / "old_bench");
  std::ofstream(d / "old_bench" / "bench.md") << "x";
  std::ofstream(d / "old_bench" / "bench.json") << "{}";
  fs::copy_file(SURFMAP_SOURCE_DIR "/meshes/barrel.ply", d / "old_bench" / "mesh.ply");
  std::ofstream(d / "scenario.yaml") << "object:\n  mesh: old_bench/mesh.ply\n";
  std::ofstream(d / "suite.yaml") << "name: one\ncases:\n  - {name: a, scenario: scenario.yaml, "
                                     "set: [duration_s=1]}\n";
  expectOneLineError("bench '" + (d / "suite.yaml").string() + "' --out '" +
                         (d / "old_bench").string() + "' --force",
                     "mesh.ply'; choose another --out");
  EXPECT_TRUE(fs::exists(d / "old_bench" / "mesh.ply"));
  // A reference saved into the folder would go with it at the next --force: refused before the
  // runs, and no folder made.
  expectOneLineError("bench '" + (d / "suite.yaml").string() + "' --out '" +
                         (d / "new_bench").string() + "' --save-reference '" +
                         (d / "new_bench" / "ref.json").string() + "'",
                     "ref.json' lies inside the output folder");
  EXPECT_FALSE(fs::exists(d / "new_bench"));
}

TEST(Cli, TheDefaultRunFolderIsVisibleWhateverTheName) {
  // Run from a folder of its own, so that the default runs/ is made there.
  const fs::path d = scratch("names");
  const auto runIn = [&d](const std::string& name) {
    const Result r = surfmap_test::runSurfmap(
        "run --set duration_s=1 --set reconstruction.enabled=false --set 'name=" + name + "'",
        d.string());
    return std::make_pair(r.code, r.output);
  };
  const auto [code, out] = runIn("../../etc");
  ASSERT_EQ(code, 0) << out;
  EXPECT_TRUE(fs::is_directory(d / "runs" / "etc-seed1")) << out;
  // Named as the user will find it from where they are, not by its absolute path, and as given:
  // after a link, "lnk/../r" is not "r".
  EXPECT_NE(out.find("\nwrote runs/etc-seed1/: config.yaml"), std::string::npos) << out;
  fs::create_directories(d / "deep" / "a");
  fs::create_directory_symlink(fs::path("deep") / "a", d / "lnk");
  const Result linked = surfmap_test::runSurfmap(
      "run --set duration_s=1 --set reconstruction.enabled=false --out lnk/../r", d.string());
  ASSERT_EQ(linked.code, 0) << linked.output;
  EXPECT_TRUE(fs::is_directory(d / "deep" / "r"));
  EXPECT_NE(linked.output.find("\nwrote lnk/../r/: config.yaml"), std::string::npos)
      << linked.output;
  const auto [code2, out2] = runIn("./.");
  ASSERT_EQ(code2, 0) << out2;
  EXPECT_TRUE(fs::is_directory(d / "runs" / "run-seed1")) << out2;
  for (const auto& e : fs::directory_iterator(d / "runs"))
    EXPECT_NE(e.path().filename().string()[0], '.') << "hidden: " << e.path();

  // A suite's name likewise: "x/../../escaped" wrote the bench folder two levels above runs/.
  std::ofstream(d / "suite.yaml") << "name: x/../../escaped\ncases:\n  - name: drum\n    scenario: "
                                  << SURFMAP_SOURCE_DIR "/datasets/scenarios/paper_barrel.yaml\n"
                                  << "    set: [duration_s=1, reconstruction.enabled=false]\n";
  const Result bench = surfmap_test::runSurfmap("bench suite.yaml", d.string());
  ASSERT_EQ(bench.code, 0) << bench.output;
  EXPECT_TRUE(fs::is_directory(d / "runs" / "bench-x_.._.._escaped")) << bench.output;
  EXPECT_FALSE(fs::exists(d / "escaped")) << bench.output;
}

TEST(Cli, APathInSetIsRelativeToWhereTheUserIs) {
  // It was taken relative to the scenario's folder (datasets/scenarios/box.ply, not there).
  const fs::path d = scratch("relative");
  fs::copy_file(fs::path(SURFMAP_SOURCE_DIR) / "meshes" / "box.ply", d / "box.ply");
  const Result r = surfmap_test::runSurfmap(
      "run --set object.mesh=box.ply --set duration_s=1 --set reconstruction.enabled=false "
      "--out run",
      d.string());
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string config = readText(d / "run" / "config.yaml");
  EXPECT_NE(config.find("mesh: " + (d / "box.ply").string() + "\n"), std::string::npos) << config;
}

TEST(Cli, UnknownScenarioKeyIsNamedWithItsFile) {
  const fs::path d = scratch("keys");
  std::ofstream(d / "typo.yaml") << "name: typo\ncontroller:\n  deltaa: 0.01\n";
  expectRunError((d / "typo.yaml").string(), "controller.deltaa");
  expectRunError((d / "typo.yaml").string(), "typo.yaml");
  expectRunError("--set controller.MM=3", "controller.MM");
  // A typo of a key is answered with the nearest keys; one like no key, with the list only.
  expectRunError("--set controller.deltaa=0.1",
                 "unknown key 'controller.deltaa' (did you mean controller.delta_rad? see");
  expectRunError("--set foo=1", "unknown key 'foo' (see `surfmap run --list-keys`)");
}

TEST(Cli, AMeshGivenAsTheScenarioOrSuiteSaysHowToMapIt) {
  expectRunError("meshes/sphere.ply",
                 "meshes/sphere.ply is a mesh, not a scenario: map it with --mesh "
                 "meshes/sphere.ply");
  // One that is not there is named as missing first.
  expectRunError("scan.OBJ",
                 "mesh file 'scan.OBJ' does not exist (and a mesh is mapped with --mesh");
  expectOneLineError("bench meshes/sphere.ply", "meshes/sphere.ply is a mesh, not a suite");
}

// An empty path silently meant the option's default (`run --out ''` wrote runs/paper_barrel-...).
TEST(Cli, AnEmptyPathIsRefusedNotTakenForTheDefault) {
  const fs::path d = scratch("empty");
  for (const auto& [args, option] : std::vector<std::pair<std::string, std::string>>{
           {"run --out ''", "--out"},
           {"run ''", "scenario"},
           {"run --mesh ''", "--mesh"},
           {"mesh box -o ''", "--output"},
           {"reconstruct ''", "points"},
           {"evaluate meshes/box.ply --truth meshes/box.ply --json ''", "--json"},
           {"bench --out ''", "--out"},
           {"replay ''", "log"},
           {"evaluate meshes/box.ply --truth meshes/box.ply --swept ''", "--swept"}}) {
    const Result r = surfmap_test::runSurfmap(args, d.string());
    EXPECT_NE(r.code, 0) << args;
    EXPECT_EQ(lines(r.output), 1) << r.output;
    EXPECT_NE(r.output.find(option + ": must not be empty"), std::string::npos) << r.output;
  }
  EXPECT_TRUE(fs::is_empty(d));
  // A value YAML reads as empty says so, not just what was expected.
  expectRunError("--set name=...", "name: expected a string, got no value");
}

// A mistyped option is named with the options it is nearest to (within two letters).
TEST(Cli, AMistypedOptionIsAnsweredWithTheNearestOnes) {
  expectOneLineError(
      "run --sed 3",
      "The following argument was not expected: --sed (did you mean --set or --seed?)");
  expectOneLineError("mesh barrel --segmnts 8", "(did you mean --segments?)");
  expectOneLineError("evaluate a.ply --truth b.ply --jsn=x.json", "(did you mean --json?)");
  const Result far = expectOneLineError("run --zzzzzz", "not expected: --zzzzzz");
  EXPECT_EQ(far.output.find("did you mean"), std::string::npos) << far.output;
  // The long option of another command, a dash missing, the wrong case.
  expectOneLineError("mesh box --out x.ply", "(did you mean --output?)");
  expectOneLineError("run -seed 3", "not expected: -seed (did you mean --seed?)");
  // CLI11 names only the option the typo left missing; the typo is named too.
  expectOneLineError("evaluate t.ply --truh t.ply",
                     "--truth is required ('--truh' is not an option of evaluate; did you mean "
                     "--truth?)");
  expectOneLineError("rec p.ply", "unknown command 'rec' (did you mean reconstruct? commands:");
  // A negative value is not taken for an option, and an error about something else gets no hint.
  const Result value =
      expectOneLineError("evaluate meshes/box.ply --truth meshes/box.ply --thresholds -1,2 --zz",
                         "--thresholds: must be a number > 0, got -1");
  EXPECT_EQ(value.output.find("not an option"), std::string::npos) << value.output;
}

TEST(Cli, ValuesOutOfRange) {
  expectRunError("--set controller.M=1", "controller.M");
  expectRunError("--set controller.mu=0", "controller.mu");
  expectRunError("--set controller.mu=1.2", "controller.mu");
  expectRunError("--set controller.delta_rad=0", "controller.delta_rad");
  expectRunError("--set sensor.rate_hz=0", "sensor.rate_hz");
  expectRunError("--set ik.rate_hz=-50", "ik.rate_hz");
  expectRunError("--set controller.D_g_m=-0.1", "controller.D_g_m");
  expectRunError("--set sensor.max_range_m=-1", "sensor.max_range_m");
  expectRunError("--set trajectory.speed_mps=0.6", "platform.max_wheel_speed_mps");
  // duration_s is bounded at 36000 s, and so is the path that sets it when it is 0.
  expectRunError("--set trajectory.sweep_deg=1e6", "trajectory.sweep_deg");
  // A path made long by its start delay names the delay, not only the sweep ("3.6e+04 s").
  expectRunError("--set trajectory.start_delay_s=36000",
                 "the path takes 36030 s (trajectory.sweep_deg = 120 at 0.3 m/s and 0.3 m/s², 1 "
                 "pass(es), trajectory.start_delay_s = 36000,");
  expectRunError("--seed -3", "seed");
}

// Ctrl-C (or SIGTERM) while a run is writing: its half-built folder goes before the process ends,
// and the process ends by the signal, as without surfmap's handler.
TEST(Cli, AnInterruptedRunLeavesNothing) {
  // Interrupted as soon as the temporary folder exists (simulating), and once the log is in it
  // (writing the products; the reconstruction runs in a child process of its own).
  for (const std::string stage : {"", "log.csv"}) {
    // SIGABRT as a failed assertion ends the process (PCL's octree did, for a normal radius of
    // 1e-8 m, and left the hidden folder behind).
    for (const int sig : {SIGINT, SIGTERM, SIGABRT}) {
      SCOPED_TRACE(stage + " " + strsignal(sig));
      // --out two folders deep that do not exist yet: those go too.
      const fs::path parent = scratch("interrupt");
      const fs::path out = parent / "new" / "deeper" / "band";
      const pid_t pid = ::fork();
      ASSERT_GE(pid, 0);
      if (pid == 0) {
        if (::chdir(SURFMAP_SOURCE_DIR) != 0) _exit(126);
        std::freopen("/dev/null", "w", stdout);
        std::freopen("/dev/null", "w", stderr);
        const rlimit no_core{0, 0};  // an abort dumps no core into the source tree
        ::setrlimit(RLIMIT_CORE, &no_core);
        ::execl(SURFMAP_EXE, SURFMAP_EXE, "run", "datasets/scenarios/barrel_band.yaml", "--out",
                out.c_str(), static_cast<char*>(nullptr));
        _exit(127);
      }
      // Wait for the stage: the temporary folder (and the file in it) appearing beside --out.
      bool reached = false;
      const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
      std::error_code ec;
      while (!reached && std::chrono::steady_clock::now() < give_up) {
        for (const auto& e : fs::directory_iterator(out.parent_path(), ec))
          reached = reached || stage.empty() || fs::exists(e.path() / stage);
        if (!reached) std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
      ASSERT_TRUE(reached) << "the run never reached the stage";
      ::kill(pid, sig);
      int status = 0;
      ASSERT_EQ(::waitpid(pid, &status, 0), pid);
      // A run that finished first would exit 0 with its folder complete: not what is tested.
      ASSERT_TRUE(WIFSIGNALED(status)) << "exit status " << status;
      EXPECT_EQ(WTERMSIG(status), sig);
      EXPECT_TRUE(fs::is_empty(parent)) << fs::directory_iterator(parent)->path();
    }
  }
}

// The same for a mesh file while it is written: its scratch folder and the folders made for it go
// (an empty scratch folder was left beside the target, one per interrupted write).
TEST(Cli, AnInterruptedMeshWriteLeavesNothing) {
  const fs::path parent = scratch("interrupt-mesh");
  const fs::path out = parent / "new" / "deeper" / "big.ply";
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::freopen("/dev/null", "w", stdout);
    std::freopen("/dev/null", "w", stderr);
    // 4e6 vertices: seconds of writing.
    ::execl(SURFMAP_EXE, SURFMAP_EXE, "mesh", "barrel", "--segments", "4000", "--rings", "999",
            "-o", out.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  bool writing = false;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  std::error_code ec;
  while (!writing && std::chrono::steady_clock::now() < give_up) {
    for (const auto& e : fs::directory_iterator(out.parent_path(), ec))
      writing = writing || e.path().filename().string().rfind("big.ply.tmp-", 0) == 0;
    if (!writing) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_TRUE(writing) << "the mesh was never staged";
  ::kill(pid, SIGTERM);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status)) << "exit status " << status;
  EXPECT_TRUE(fs::is_empty(parent)) << fs::directory_iterator(parent)->path();
}

// A failed write removes the folders it made, and only those: a dangling link in the path was
// taken for a folder not there and deleted, by mesh, a run and evaluate's histogram.
TEST(Cli, AFailedWriteLeavesADanglingLinkInItsPath) {
  const fs::path d = scratch("write-link");
  fs::create_symlink(d / "nowhere", d / "link");
  const std::string in = (d / "link").string();
  for (const std::string& args :
       {"mesh box -o '" + in + "/x.ply'", "run --set duration_s=1 --out '" + in + "/run'",
        "evaluate meshes/box.ply --truth meshes/box.ply --density 1e3 --histogram '" + in +
            "/h.png'"}) {
    const Result r = surfmap(args);
    EXPECT_NE(r.code, 0) << args << "\n" << r.output;
    EXPECT_TRUE(fs::is_symlink(d / "link")) << args;
    // Said as such, not as the system's "File exists".
    EXPECT_NE(r.output.find("'" + in + "' is a link to '" + (d / "nowhere").string() +
                            "', which does not exist"),
              std::string::npos)
        << args << "\n"
        << r.output;
    EXPECT_EQ(lines(r.output), 1) << r.output;
  }
}

// --list-keys gives each key with its value in the scenario and --set: what there is to tune and
// where it stands, each line a `--set` that gives it back.
TEST(Cli, ListKeysGivesEachKeyWithItsValue) {
  const Result def = surfmap("run --list-keys");
  ASSERT_EQ(def.code, 0) << def.output;
  EXPECT_EQ(def.output.rfind("name = paper_barrel\n", 0), 0u) << def.output;
  EXPECT_NE(def.output.find("\ncontroller.mu = 0.1\n"), std::string::npos) << def.output;
  EXPECT_NE(def.output.find("\nobject.position_m = [0, 0, 0]\n"), std::string::npos);
  EXPECT_NE(def.output.find("\nobject.mesh = " SURFMAP_SOURCE_DIR "/meshes/barrel.ply\n"),
            std::string::npos)
      << def.output;
  EXPECT_GT(lines(def.output), 100);
  const Result box = surfmap(
      "run datasets/scenarios/box.yaml --set controller.mu=0.25 --set 'object.position_m=[0, 0, "
      "0.35]' --list-keys");
  ASSERT_EQ(box.code, 0) << box.output;
  EXPECT_NE(box.output.find("\ncontroller.mu = 0.25\n"), std::string::npos) << box.output;
  EXPECT_NE(box.output.find("\nobject.position_m = [0, 0, 0.35]\n"), std::string::npos);
  EXPECT_NE(box.output.find("\nobject.mesh = " SURFMAP_SOURCE_DIR "/meshes/box.ply\n"),
            std::string::npos);
  expectOneLineError("run --list-keys --set foo=1", "unknown key 'foo'");
  // As the run takes them: with --seed, and after --continue (a folder not there is an error).
  const Result seeded = surfmap("run --list-keys --seed 7");
  ASSERT_EQ(seeded.code, 0) << seeded.output;
  EXPECT_NE(seeded.output.find("\nseed = 7\n"), std::string::npos);
  expectOneLineError("run --list-keys --continue /nonexistent-run", "no such run folder");
  // Every line given back as a --set gives the same listing, over another scenario's values.
  std::string back = "run datasets/scenarios/concave.yaml --list-keys";
  std::istringstream listed(box.output);
  for (std::string line; std::getline(listed, line);) {
    const std::size_t eq = line.find(" = ");
    ASSERT_NE(eq, std::string::npos) << line;
    back += " --set '" + line.substr(0, eq) + "=" + line.substr(eq + 3) + "'";
  }
  const Result again = surfmap(back);
  ASSERT_EQ(again.code, 0) << again.output;
  EXPECT_EQ(again.output, box.output);
}

// Options that were taken without effect: --force without --out (a new folder replaces nothing),
// --continue with a --set of another starting map (the two runs' files were mixed).
TEST(Cli, OptionsWithoutEffectAreRefused) {
  for (const std::string command : {"run", "replay runs/x/log.csv", "bench"})
    expectOneLineError(command + " --force", "--force requires --out");
  const std::string dir = surfmap_test::scratchDir("continue_mix").string();
  expectOneLineError("run --continue " + dir + " --set map.initial_points=" + dir + "/points.pcd",
                     "--continue and --set 'map.initial_points=" + dir +
                         "/points.pcd' both name the starting map");
}

TEST(Cli, UnknownCommandListsTheCommandsAndVersionPrintsIt) {
  expectOneLineError("runn",
                     "surfmap: error: unknown command 'runn' (did you mean run? commands: mesh, "
                     "run, reconstruct, evaluate, bench, replay");
  expectOneLineError("xyzzy", "unknown command 'xyzzy' (commands: mesh");
  const Result none = surfmap("");
  EXPECT_NE(none.code, 0);
  EXPECT_NE(none.output.find("no command given (commands: mesh, run"), std::string::npos)
      << none.output;
  // An option before the command: a typo of --version, or a command's option put first.
  for (const std::string args : {"--versio", "--seed 3 run"})
    expectOneLineError(args, "unknown option '" + args.substr(0, args.find(' ')) +
                                 "' before the command (commands: mesh");
  const Result version = surfmap("--version");
  EXPECT_EQ(version.code, 0) << version.output;
  EXPECT_EQ(lines(version.output), 1) << version.output;
  EXPECT_EQ(version.output.rfind("surfmap ", 0), 0u) << version.output;
  EXPECT_TRUE(version.output.size() > 8 &&
              std::isdigit(static_cast<unsigned char>(version.output[8])))
      << version.output;
}

// 2 for a command line that cannot be parsed, whatever CLI11's own status for the kind; 1 for an
// error in the input or the work (bench's 3 is in test_bench.cpp).
TEST(Cli, ExitStatusesSayWhatKindOfFailure) {
  for (const std::string args : {"", "runn", "--versio", "run --sed 3", "run --seed -3",
                                 "evaluate t.ply", "mesh", "reconstruct p.pcd --method POISSON"}) {
    const Result r = surfmap(args);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.output;
  }
  const fs::path out = scratch("status") / "run";
  for (const std::string set : {"object.mesh=missing.ply", "controller.M=1", "controler.M=3"}) {
    const Result r = surfmap("run --set " + set + " --out '" + out.string() + "'");
    EXPECT_EQ(r.code, 1) << set << "\n" << r.output;
  }
}

TEST(Cli, NumericOptionsSayTheRuleInOneShortLine) {
  // Checked as the options are read: no input file is opened, so none needs to exist.
  for (const auto& [args, message] : std::vector<std::pair<std::string, std::string>>{
           {"run --seed -3", "--seed: must be a whole number >= 0, got -3"},
           {"run --seed abc", "--seed: 'abc' is not a number"},
           {"run --seed 1.5", "--seed: must be a whole number >= 0, got 1.5"},
           // CLI11 read it as octal: seed 8.
           {"run --seed 010", "--seed: write it without a leading 0 (it would read as octal)"},
           {"run --seed 99999999999999999999", "--seed: must be a whole number from 0 to "},
           {"reconstruct p.pcd --time-limit 0", "--time-limit: must be a number > 0, got 0"},
           {"reconstruct p.pcd --time-limit abc", "--time-limit: 'abc' is not a number"},
           {"reconstruct p.pcd --method POISSON",
            "--method: unknown reconstruction method 'POISSON': use afsr, poisson or scale-space"},
           {"reconstruct p.pcd --time-limit 2e6", "--time-limit: must be at most 1e+06, got 2e6"},
           {"evaluate r.ply --truth t.ply --seed -1", "--seed: must be a whole number >= 0"},
           {"evaluate r.ply --truth t.ply --density nan", "--density: must be a number > 0"},
           {"evaluate r.ply --truth t.ply --thresholds 1,x", "--thresholds: 'x' is not a number"},
           // CLI11's list options drop an empty item: 1,,2 was taken as 1,2.
           {"evaluate r.ply --truth t.ply --thresholds 1,,2",
            "--thresholds: '1,,2' has an empty item"},
           {"evaluate r.ply --truth t.ply --thresholds 1,", "--thresholds: '1,' has an empty item"},
           // Given twice, the lists are one (each checked as given).
           {"evaluate r.ply --truth t.ply --thresholds 2 --thresholds 2",
            "--thresholds: 2.00 mm is listed twice"},
           {"mesh sphere --segments 2", "--segments: must be a whole number from 3 to 1048576"},
           {"mesh sphere --rings abc", "--rings: 'abc' is not a number"},
           {"reconstruct p.pcd --time-limit 0x10", "--time-limit: '0x10' is not a number"},
           {"reconstruct p.pcd --time-limit 1e999",
            "--time-limit: must be at most 1e+06, got 1e999"},
           {"reconstruct p.pcd --time-limit ' 5'", "--time-limit: ' 5' is not a number"}}) {
    const Result r = expectOneLineError(args, message);
    EXPECT_LT(r.output.size(), 120u) << args << "\n" << r.output;
  }
  // A sign is taken, as a scenario's `seed: +3` is: the seed is 3 (--list-keys shows it).
  const Result plus = surfmap("run --seed +3 --list-keys");
  ASSERT_EQ(plus.code, 0) << plus.output;
  EXPECT_NE(plus.output.find("\nseed = 3\n"), std::string::npos) << plus.output;
  expectOneLineError("run --seed +-3", "--seed: '+-3' is not a number");
}

TEST(Cli, ReconstructAndEvaluateOptionsAreCheckedBeforeTheWork) {
  // Refused before the input is read (p.pcd does not exist), each with its own line.
  for (const auto& [args, message] : std::vector<std::pair<std::string, std::string>>{
           {"reconstruct p.pcd --method poisson --trim-distance -1",
            "--trim-distance: must be a number > 0, got -1"},
           {"reconstruct p.pcd --method poisson --trim-distance nan",
            "--trim-distance: must be a number > 0, got nan"},
           {"reconstruct p.pcd --method poisson --trim-distance 0",
            "--trim-distance: must be a number > 0, got 0"},
           {"reconstruct p.pcd --max-edge-factor nan",
            "--max-edge-factor: must be a finite number, got nan"},
           // A slipped exponent, refused as a bad option (exit 2) rather than after the points
           // load.
           {"reconstruct p.pcd --max-edge-factor 1e300",
            "--max-edge-factor: must be at most 1000, got 1e300"},
           {"reconstruct p.pcd --method poisson --trim-distance 1e300",
            "--trim-distance: must be at most 10, got 1e300"},
           {"evaluate r.ply --truth t.ply --thresholds 1,1e300",
            "--thresholds: must be at most 10000, got 1e300"},
           {"reconstruct p.pcd --trim-distance 0.001",
            "--trim-distance applies to --method poisson"},
           {"reconstruct p.pcd --method poisson --max-edge-factor 5",
            "--max-edge-factor applies to --method afsr and scale-space"},
           {"evaluate r.ply --truth t.ply --swept-radius 3", "--swept-radius needs --swept"},
           {"evaluate r.ply --truth t.ply --swept-ball", "--swept-ball needs --swept"},
           {"evaluate r.ply --truth t.ply --swept-min-spread 0.5",
            "--swept-min-spread needs --swept"},
           {"evaluate r.ply --truth t.ply --threads 5000", "--threads"},
           {"evaluate r.ply --truth t.ply --swept meshes/box.ply --swept-ball --swept-min-spread "
            "0.5",
            "--swept-min-spread applies to the local hull, not --swept-ball"},
           {"evaluate r.ply --truth t.ply --swept meshes/box.ply --swept-radius 2",
            "--swept-min-spread 1.00 mm must be below half --swept-radius (2.00 mm)"}})
    expectOneLineError(args, message);
}

TEST(Cli, ObjectOutOfReachAndSurfaceNeverSeen) {
  expectRunError("--set 'object.position_m=[6, 6, 0]'", "out of the arm's reach");
  // A coverage pass the arm cannot hold, refused before the run rather than found after it.
  expectRunError("--set coverage.passes=4 --set coverage.z_step_m=0.5",
                 "coverage pass 4 of 4 puts the hand at z 1.200 m (arm frame; robot.home z_b_m "
                 "-0.3 + 3 x coverage.z_step_m 0.5), where the arm cannot hold the home pose: "
                 "use fewer coverage.passes or a coverage.z_step_m nearer 0");
  expectRunError(
      "--set coverage.passes=2 --set coverage.z_step_m=0.1 "
      "--set coverage.raster_amplitude_m=0.8",
      "coverage pass 1 of 2 puts the hand at z -1.100 m (arm frame; robot.home z_b_m "
      "-0.3 + 0 x coverage.z_step_m 0.1 - coverage.raster_amplitude_m 0.8), where the arm "
      "cannot hold the home pose: use a smaller coverage.raster_amplitude_m");
  // With --mesh too, in one line: the plan is said only as the run starts.
  expectRunError("--mesh meshes/box.ply --set coverage.passes=1000",
                 "coverage pass 18 of 1000 puts the hand at z 0.990 m");
  expectRunError("--set 'object.position_m=[-1.33, 0.95, 0]' --set duration_s=3",
                 "never saw the surface");
  // A mesh scaled a thousandfold: refused before planning, with the fix (the scale given, not a
  // mesh in millimetres: Planner.AMeshInMillimetresPlansAsInMetres has that one).
  expectRunError("--mesh meshes/barrel.ply --set object.scale=1000",
                 "at object.scale = 1000 reaches 851 m from the world origin");
  // The path planned for --mesh while another object.mesh was simulated (and scored), silently.
  expectRunError("--mesh meshes/box.ply --set object.mesh=meshes/sphere.ply",
                 "--mesh and --set 'object.mesh=meshes/sphere.ply' both name the object");
  // A robot working beyond the map's octree (+-65.5 m at 2 mm) would have every sample refused.
  expectRunError("--set 'object.position_m=[100, 0, 0]' --set robot.start.x_m=98.096",
                 "beyond the map's +-65.54 m");
  // The beam's own range reaching out is named as such, not as a mesh in millimetres.
  expectRunError("--set sensor.max_range_m=1000",
                 "(sensor.max_range_m = 1000 m reaches that far: lower it, or coarsen");
  // Coarser voxels reach farther, but not past the 10 km a map's cloud may be reloaded from.
  expectRunError(
      "--set map.resolution_m=0.5 --set 'object.position_m=[12000, 0, 0]' "
      "--set robot.start.x_m=11998.096",
      "beyond the map's +-1e+04 m");
}

TEST(Cli, MeshCommand) {
  const fs::path d = scratch("mesh");
  const Result ok = surfmap("mesh sphere -o '" + (d / "s.obj").string() + "'");
  EXPECT_EQ(ok.code, 0) << ok.output;
  EXPECT_TRUE(fs::exists(d / "s.obj"));
  // What the writer puts beside the mesh is a file it replaces too: an OBJ's .mtl, a glTF's .bin.
  std::ofstream(d / "side.mtl") << "mine";
  std::ofstream(d / "side.bin") << "mine";
  expectOneLineError("mesh box -o '" + (d / "side.obj").string() + "'",
                     "-o's material file '" + (d / "side.mtl").string() + "' already exists");
  expectOneLineError("mesh box -o '" + (d / "side.gltf").string() + "'",
                     "-o's buffer file '" + (d / "side.bin").string() + "' already exists");
  EXPECT_EQ(readText(d / "side.mtl"), "mine");
  EXPECT_EQ(readText(d / "side.bin"), "mine");
  EXPECT_FALSE(fs::exists(d / "side.obj"));
  const Result bad = surfmap("mesh teapot");
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.output.find("teapot"), std::string::npos) << bad.output;
  // Each count within its bound, together far too many: refused before any memory is taken (it
  // was std::bad_alloc), and no file written.
  expectOneLineError(
      "mesh sphere --segments 1048576 --rings 1048576 -o '" + (d / "h.ply").string() + "'",
      "more than 4 million vertices");
  // Within each bound and under 20 million, 4000 x 4999 took 7.4 GB: refused too.
  expectOneLineError("mesh sphere --segments 4000 --rings 4999 -o '" + (d / "h.ply").string() + "'",
                     "more than 4 million vertices");
  EXPECT_FALSE(fs::exists(d / "h.ply"));
  // A count the shape does not use is refused, not ignored; one too coarse for a solid is refused
  // up front with the least there is, not as a mesh without triangles.
  const std::string out = " -o '" + (d / "x.ply").string() + "'";
  expectOneLineError("mesh box --segments 100 --rings 50" + out,
                     "--segments and --rings do not apply to the box");
  expectOneLineError("mesh box --rings 5" + out, "--rings does not apply to the box");
  expectOneLineError("mesh sphere --rings 1" + out, "--rings 1: the sphere needs at least 2 rings");
  EXPECT_FALSE(fs::exists(d / "x.ply"));
  EXPECT_EQ(surfmap("mesh sphere --rings 2" + out).code, 0);
  // An existing file is replaced only when asked, and is kept whole when not.
  const std::string sphere = readText(d / "x.ply");
  expectOneLineError("mesh bowl --segments 3 --rings 1" + out,
                     "-o '" + (d / "x.ply").string() + "' already exists; pass --force");
  EXPECT_EQ(readText(d / "x.ply"), sphere);
  EXPECT_EQ(surfmap("mesh bowl --segments 3 --rings 1 --force" + out).code, 0);
  EXPECT_NE(readText(d / "x.ply"), sphere);
  // A name it cannot write is refused as such, before --force is asked for.
  std::ofstream(d / "notes.txt") << "mine";
  expectOneLineError("mesh box -o '" + (d / "notes.txt").string() + "'",
                     "notes.txt': use a .ply, .obj, .stl, .glb, .gltf or .off name");
  EXPECT_EQ(readText(d / "notes.txt"), "mine");
}

// A file that is being written and cannot be: a non-zero exit, one line with the file and the
// cause, and the file that was there before kept. Writes past `ulimit -f` fail with EFBIG (SIGXFSZ
// ignored) as they do on a full disk with ENOSPC, and also for root.
TEST(Cli, AMeshThatCannotBeWrittenLeavesTheOldFile) {
  const fs::path d = scratch("limit");
  for (const std::string name : {"b.ply", "b.obj", "b.stl"}) {
    const std::string path = (d / name).string();
    ASSERT_EQ(surfmap("mesh box -o '" + path + "'").code, 0);
    std::ifstream f(path, std::ios::binary);
    const std::string old((std::istreambuf_iterator<char>(f)), {});
    const Result r =
        surfmap_test::runSurfmap("mesh barrel --force -o '" + path + "'", SURFMAP_SOURCE_DIR,
                                 "trap '' XFSZ && ulimit -f 64");  // 32 kB, barrel 240
    EXPECT_NE(r.code, 0) << name;
    EXPECT_EQ(lines(r.output), 1) << r.output;
    EXPECT_NE(r.output.find("cannot write mesh '" + path + "': File too large"), std::string::npos)
        << r.output;
    std::ifstream g(path, std::ios::binary);
    EXPECT_TRUE(std::string((std::istreambuf_iterator<char>(g)), {}) == old) << name << " changed";
  }
  // Only the old files (and the old .mtl): no temporary, no new side file.
  std::vector<std::string> left;
  for (const fs::directory_entry& e : fs::directory_iterator(d))
    left.push_back(e.path().filename().string());
  std::sort(left.begin(), left.end());
  EXPECT_EQ(left, (std::vector<std::string>{"b.mtl", "b.obj", "b.ply", "b.stl"}));
}

TEST(Cli, MeshRunMapsTheSphereAndContinues) {
  const fs::path d = scratch("sphere");
  const Result r = surfmap("run --mesh meshes/sphere.ply --out '" + (d / "a").string() + "'");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("planned: a full circle about (0.000, 0.000)"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("mode map"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("map vs paper"), std::string::npos) << r.output;
  for (const char* f : {"points.ply", "points.pcd", "map.bt", "metrics.json"})
    EXPECT_GT(fs::file_size(d / "a" / f), 1000u) << f;
  // A second session starts from the first one's map and adds to it; the object may come from
  // a copy of the mesh file.
  fs::copy_file(fs::path(SURFMAP_SOURCE_DIR) / "meshes" / "sphere.ply", d / "copy.ply");
  const std::string a = " --continue '" + (d / "a").string() + "'";
  const Result r2 = surfmap("run --mesh '" + (d / "copy.ply").string() + "'" + a +
                            " --set duration_s=5 --out '" + (d / "b").string() + "'");
  ASSERT_EQ(r2.code, 0) << r2.output;
  EXPECT_GT(fs::file_size(d / "b" / "points.pcd"), fs::file_size(d / "a" / "points.pcd"));
  // The same seed would repeat the first session's samples point for point (every point twice):
  // the seed moved on, said, and recorded; a --seed that repeats it is warned of.
  EXPECT_NE(r2.output.find("seed 2: the continued map was made with seed 1, which would repeat"),
            std::string::npos)
      << r2.output;
  EXPECT_NE(readText(d / "b" / "config.yaml").find("\nseed: 2\n"), std::string::npos);
  const Result listed = surfmap("run --mesh meshes/sphere.ply" + a + " --list-keys");
  EXPECT_NE(listed.output.find("\nseed = 2\n"), std::string::npos) << listed.output;
  const Result same = surfmap("run --mesh meshes/sphere.ply" + a +
                              " --seed 1 --set duration_s=1 --out '" + (d / "same").string() + "'");
  ASSERT_EQ(same.code, 0) << same.output;
  EXPECT_NE(same.output.find("warning: --seed 1 is the seed the continued map was made with"),
            std::string::npos)
      << same.output;
  // Another object's octree beside this map's points is checked as the points are.
  expectOneLineError("run datasets/scenarios/box.yaml --set map.initial_octree='" +
                         (d / "a" / "map.bt").string() + "'",
                     "map.initial_octree");
  // The swept region is marked by true hits throughout: the first run's own, and the second's
  // after the first's, from its swept.ply (one per map point).
  EXPECT_NE(readText(d / "a" / "metrics.json").find("\"swept_by\": \"true_hits\""),
            std::string::npos);
  EXPECT_NE(readText(d / "b" / "metrics.json").find("\"swept_by\": \"true_hits\""),
            std::string::npos);
  const auto vertices = [](const fs::path& ply) {  // the count its header declares
    std::ifstream in(ply, std::ios::binary);
    for (std::string line; std::getline(in, line) && line != "end_header";)
      if (line.rfind("element vertex ", 0) == 0) return std::stol(line.substr(15));
    return -1L;
  };
  EXPECT_GT(vertices(d / "b" / "swept.ply"), 1000);
  EXPECT_EQ(vertices(d / "b" / "swept.ply"), vertices(d / "b" / "points.ply"));
  // A folder without swept.ply (from before it was written) lends its measured points as the
  // marks of its part, and the run says so; it writes no swept.ply of its own then.
  fs::create_directories(d / "old");
  for (const char* f : {"points.pcd", "map.bt", "config.yaml"})
    fs::copy_file(d / "a" / f, d / "old" / f);
  const Result r3 = surfmap("run --mesh meshes/sphere.ply --continue '" + (d / "old").string() +
                            "' --set duration_s=3 --out '" + (d / "c").string() + "'");
  ASSERT_EQ(r3.code, 0) << r3.output;
  EXPECT_NE(readText(d / "c" / "metrics.json").find("\"swept_by\": \"true_hits_and_map_points\""),
            std::string::npos);
  EXPECT_NE(r3.output.find("partly marked by the continued map's points"), std::string::npos)
      << r3.output;
  EXPECT_FALSE(fs::exists(d / "c" / "swept.ply"));
  // Another run's swept.ply does not match this map's points: refused, naming it (after the
  // plan's line), and no folder is left.
  fs::copy_file(d / "b" / "swept.ply", d / "old" / "swept.ply");
  const Result mixed = surfmap("run --mesh meshes/sphere.ply --continue '" + (d / "old").string() +
                               "' --out '" + (d / "e").string() + "'");
  EXPECT_EQ(mixed.code, 1) << mixed.output;
  EXPECT_NE(mixed.output.find("error: map.initial_swept '"), std::string::npos) << mixed.output;
  EXPECT_NE(mixed.output.find("they are not of one run"), std::string::npos) << mixed.output;
  EXPECT_FALSE(fs::exists(d / "e"));
  // Another object's map, or this one's placed elsewhere, is refused: its points would be scored
  // against the wrong truth.
  expectRunError(a, "its map is of");
  expectRunError("--mesh meshes/sphere.ply" + a + " --set 'object.position_m=[0.1, 0, 0]'",
                 "placed differently");
  // Turned a quarter about its axis, the sphere keeps its counts, area and bounds: its
  // config.yaml's placement tells.
  expectRunError("--mesh meshes/sphere.ply" + a + " --set 'object.rpy_deg=[0, 0, 90]'",
                 "its object was scaled or placed differently (object.scale, object.position_m, "
                 "object.rpy_deg in its config.yaml)");
  // So is the same path holding another mesh by now: its metrics.json records the mesh it was.
  fs::copy_file(fs::path(SURFMAP_SOURCE_DIR) / "meshes" / "bowl.ply", d / "copy.ply",
                fs::copy_options::overwrite_existing);
  expectRunError(
      "--mesh '" + (d / "copy.ply").string() + "' --continue '" + (d / "b").string() + "'",
      "its map is of another object than this run's " + (d / "copy.ply").string() +
          " as placed (18242 vertices and 36480 faces then, 18434 and 36864 now)");
  // The record, not the path, tells the object: a copy of the sphere under another name continues
  // b, whose config.yaml names copy.ply (a bowl by now), as a folder moved to another machine does.
  fs::copy_file(fs::path(SURFMAP_SOURCE_DIR) / "meshes" / "sphere.ply", d / "moved.ply");
  const Result moved =
      surfmap("run --mesh '" + (d / "moved.ply").string() + "' --continue '" + (d / "b").string() +
              "' --set duration_s=1 --set "
              "reconstruction.enabled=false --out '" +
              (d / "f").string() + "'");
  EXPECT_EQ(moved.code, 0) << moved.output;
  // Nor is the check passed by the map's files without their config.yaml, or named by keys.
  fs::create_directories(d / "bare");
  for (const char* f : {"points.pcd", "map.bt", "swept.ply", "metrics.json"})
    fs::copy_file(d / "b" / f, d / "bare" / f);
  expectRunError("--continue '" + (d / "bare").string() + "'", "its map is of another object");
  expectRunError("--set map.initial_points='" + (d / "bare" / "points.pcd").string() + "'",
                 "map.initial_points " + (d / "bare" / "points.pcd").string() +
                     ": its map is of another object");
  // A map that does not exist, or is corrupt, is an error naming it, and leaves no folder.
  expectRunError("--continue /nonexistent/run", "--continue /nonexistent/run: no such run folder");
  expectRunError("--continue " SURFMAP_SOURCE_DIR "/README.md", "README.md: not a folder");
  std::ofstream(d / "a" / "points.pcd") << "garbage";
  const std::string sphere = "--set object.mesh=" SURFMAP_SOURCE_DIR "/meshes/sphere.ply";
  expectRunError(sphere + a, "points.pcd");
  // A folder from another checkout or an older version (no object record in its metrics.json):
  // its mesh path not on this machine, a key this version does not know. Only its object is
  // read; a mesh it cannot open is known by name.
  fs::remove(d / "a" / "metrics.json");
  const auto recorded = [&](const std::string& mesh) {
    std::ifstream in(d / "a" / "config.yaml");
    std::string yaml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::size_t at = yaml.find("  mesh: ");
    yaml.replace(at, yaml.find('\n', at) - at, "  mesh: " + mesh);
    std::ofstream(d / "a" / "config.yaml") << yaml << "legacy_key: 1\n";
  };
  recorded("/elsewhere/meshes/sphere.ply");
  expectRunError(sphere + a, "points.pcd");  // accepted: the next error is the corrupt map
  recorded("/elsewhere/meshes/bowl.ply");
  expectRunError(sphere + a, "(not on this machine)");
}

TEST(Cli, MeshRunSaysWhatItPlanned) {
  // An open wall: an arc along its face, out and back, slowed for its waves.
  const fs::path d = scratch("wavy");
  const Result r = surfmap(
      "run --mesh meshes/wavy_wall.ply --set duration_s=2 "
      "--set reconstruction.enabled=false --out '" +
      (d / "run").string() + "'");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("planned: an arc of 6.5 deg and back about (10.000, "), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find(") at 0.04 m/s; 3 passes"), std::string::npos) << r.output;

  // What is printed is what runs: the user's --set has the last word over the plan, and the line
  // said the planner's 360 degrees and 3 passes before.
  const Result set = surfmap(
      "run --mesh meshes/sphere.ply --set trajectory.sweep_deg=90 --set coverage.passes=1 "
      "--set coverage.raster_amplitude_m=0 --set duration_s=1 --set reconstruction.enabled=false "
      "--out '" +
      (d / "set").string() + "'");
  ASSERT_EQ(set.code, 0) << set.output;
  EXPECT_NE(set.output.find("planned: an arc of 90.0 deg about (0.000, 0.000) at 0.30 m/s; 1 pass "
                            "at z 0.300 m\n"),
            std::string::npos)
      << set.output;
}

TEST(Cli, MeshRunNamesABadValueBeforePlanning) {
  // Planned with, these said "scene mesh has no triangles" and "beyond the map's +--32768.0 m".
  expectRunError("--mesh meshes/sphere.ply --set object.scale=0",
                 "object.scale = 0: must be positive");
  expectRunError("--mesh meshes/sphere.ply --set map.resolution_m=-1",
                 "map.resolution_m = -1: must be positive");
  // Voxels so fine that the octree spans centimetres: said so ("beyond the map's +-0.0 m ... a
  // mesh in millimetres?").
  expectRunError("--mesh meshes/sphere.ply --set map.resolution_m=1e-6",
                 "beyond the map's +-0.0328 m at map.resolution_m = 1e-06: raise map.resolution_m");
}

TEST(Cli, MeshRunPlansForTheObjectAsPlaced) {
  // --set object.* reaches the planner: the bowl on a 0.35 m stand is met where it now is.
  const fs::path d = scratch("placed");
  const Result r = surfmap(
      "run --mesh meshes/bowl.ply --set 'object.position_m=[0, 0, 0.35]' --set duration_s=10 "
      "--set reconstruction.enabled=false --out '" +
      (d / "run").string() + "'");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find(" 0 without a return"), std::string::npos) << r.output;
  const std::string config = readText(d / "run" / "config.yaml");
  EXPECT_NE(config.find("position_m: [0, 0, 0.35]"), std::string::npos) << config;
}

// A mesh 2 km from the origin, read as 32-bit floats, is 0.12 mm coarse: said, not left in the
// figures silently (a mesh in UTM coordinates, 5e5 m out, scored 14.7 mm off itself).
TEST(Cli, EvaluateWarnsOfCoordinatesTooFarForTheirFloats) {
  const fs::path d = scratch("far");
  std::ofstream(d / "far.obj") << "v 2000 0 0\nv 2001 0 0\nv 2000 1 0\nf 1 2 3\n";
  const std::string far = (d / "far.obj").string();
  const Result r = surfmap("evaluate '" + far + "' --truth '" + far + "' --density 1e4");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("surfmap: warning: '" + far +
                          "' reaches 2001 m from the origin, where 32-bit coordinates are 0.122"),
            std::string::npos)
      << r.output;
}

// A swept region smaller than one disc of the radius is no region: said, with the way out (it
// read "0.0000 m²" and no completeness, without a reason, for a radius as large as the patch).
TEST(Cli, EvaluateSaysWhyTheSweptRegionIsEmpty) {
  const fs::path d = scratch("evaluate-swept");
  {
    std::ofstream f(d / "patch.ply");  // 4 x 4 cm of the box's +x face, 2 mm apart
    f << "ply\nformat ascii 1.0\nelement vertex 441\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n";
    for (int i = 0; i <= 20; ++i)
      for (int j = 0; j <= 20; ++j)
        f << "0.3 " << -0.02 + 0.002 * i << " " << 0.38 + 0.002 * j << "\n";
  }
  const std::string base =
      "evaluate meshes/box.ply --truth meshes/box.ply --density 2e4 --swept '" +
      (d / "patch.ply").string() + "'";
  const Result fits = surfmap(base);
  ASSERT_EQ(fits.code, 0) << fits.output;
  EXPECT_NE(fits.output.find(", 0.0016 m²\n"), std::string::npos) << fits.output;
  EXPECT_EQ(fits.output.find("note: the swept points"), std::string::npos) << fits.output;
  const Result wide = surfmap(base + " --swept-radius 50");
  ASSERT_EQ(wide.code, 0) << wide.output;
  EXPECT_NE(wide.output.find("note: the swept points reach 0.0016 m² of the truth, less than one "
                             "disc of the radius (0.0079 m²)"),
            std::string::npos)
      << wide.output;
  EXPECT_NE(wide.output.find("a smaller --swept-radius gives one"), std::string::npos)
      << wide.output;
}

// A file in millimetres against one in metres scored as distances the size of the object, without
// a word: warned of.
TEST(Cli, EvaluateWarnsOfFilesInOtherUnits) {
  const fs::path d = scratch("evaluate-units");
  const auto square = [&](const std::string& name, double side, double z = 0.0) {
    std::ofstream(d / name) << "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n"
                               "property float y\nproperty float z\nelement face 2\nproperty list "
                               "uchar int vertex_indices\nend_header\n0 0 "
                            << z << "\n"
                            << side << " 0 " << z << "\n"
                            << side << " " << side << " " << z << "\n0 " << side << " " << z
                            << "\n3 0 1 2\n3 0 2 3\n";
  };
  square("m.ply", 0.1);
  square("mm.ply", 100.0);
  square("half.ply", 0.05);
  square("m_up.ply", 0.1, 0.1);       // 10 cm up, in metres
  square("mm_up.ply", 100.0, 100.0);  // the same place, in millimetres
  square("speck.ply", 0.0001);        // a short scan of a large object: far smaller than its truth
  const Result mm = surfmap("evaluate '" + (d / "mm.ply").string() + "' --truth '" +
                            (d / "m.ply").string() + "' --density 1");
  ASSERT_EQ(mm.code, 0) << mm.output;
  EXPECT_NE(mm.output.find("mm.ply' is 1000 times the size of its truth '" +
                           (d / "m.ply").string() + "': in millimetres?"),
            std::string::npos)
      << mm.output;
  // The truth in millimetres: far larger, and the reconstruction far from it.
  const Result truth_mm = surfmap("evaluate '" + (d / "m_up.ply").string() + "' --truth '" +
                                  (d / "mm_up.ply").string() + "' --density 1");
  ASSERT_EQ(truth_mm.code, 0) << truth_mm.output;
  EXPECT_NE(truth_mm.output.find("warning: the truth '" + (d / "mm_up.ply").string() +
                                 "' is 1000 times the size of"),
            std::string::npos)
      << truth_mm.output;
  EXPECT_NE(truth_mm.output.find(": the truth in millimetres?"), std::string::npos)
      << truth_mm.output;
  // Part of the object, in its units, however small a part: no warning.
  for (const char* name : {"half.ply", "speck.ply"}) {
    const Result part = surfmap("evaluate '" + (d / name).string() + "' --truth '" +
                                (d / "m.ply").string() + "' --density 1e4");
    ASSERT_EQ(part.code, 0) << part.output;
    EXPECT_EQ(part.output.find("warning"), std::string::npos) << part.output;
  }
  // An OBJ without faces (one cut short in its vertex list) is scored as a cloud, and said to be.
  std::ofstream(d / "cut.obj") << "mtllib cut.mtl\nv 0 0 0\nv 0.1 0 0\nv 0 0.1 0\n";
  const Result cut = surfmap("evaluate '" + (d / "cut.obj").string() + "' --truth '" +
                             (d / "m.ply").string() + "' --density 1e4");
  ASSERT_EQ(cut.code, 0) << cut.output;
  EXPECT_NE(cut.output.find("cut.obj' holds no faces: it is scored as a cloud of its 3 vertices; "
                            "if it is a mesh, it is truncated or corrupt"),
            std::string::npos)
      << cut.output;
}

// A CSV's rows without a point are left out, and the count said (they were dropped silently).
TEST(Cli, EvaluateSaysHowManyRowsHeldNoPoint) {
  const fs::path d = scratch("evaluate-rows");
  std::ofstream(d / "points.csv") << "xs_m,ys_m,zs_m\n0.3,0,0.4\nnan,nan,nan\n0.3,0.1,0.4\n"
                                     "nan,0,0\n";
  const Result r = surfmap("evaluate '" + (d / "points.csv").string() +
                           "' --truth meshes/box.ply --density 1e3");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("reconstruction samples                  2\n"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("note: 2 rows of '" + (d / "points.csv").string() + "' hold no point"),
            std::string::npos)
      << r.output;
}

TEST(Cli, EvaluateIdenticalMeshesScoresOne) {
  const fs::path d = scratch("evaluate");
  const std::string json = (d / "m.json").string();
  const Result r = surfmap(
      "evaluate meshes/barrel.ply --truth meshes/barrel.ply --density 2e4 "
      "--json '" +
      json + "' --histogram '" + (d / "h.png").string() + "'");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.output.find("warning"), std::string::npos) << r.output;
  // Both F-score rows at 1 and 5 mm read 1.0000; the options are printed with the result.
  EXPECT_NE(r.output.find("F-score @ 1.00 mm"), std::string::npos) << r.output;
  const auto f1 = r.output.find("F-score @ 1.00 mm");
  EXPECT_NE(r.output.substr(f1, 60).find("1.0000"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("20000 points/m²"), std::string::npos) << r.output;
  // A cloud given as the truth is named as one (assimp: "Mesh contains no faces (truncated or
  // corrupt?)").
  const fs::path cloud = d / "cloud.ply";
  std::ofstream(cloud) << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty "
                          "float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
  expectOneLineError("evaluate meshes/box.ply --truth '" + cloud.string() + "'",
                     "is a point cloud (3 points, no faces): the truth is a mesh");
  // Thresholds apart by less than the labels' two decimals keep labels apart ("@ 1.00 mm" twice).
  const Result close =
      surfmap("evaluate meshes/box.ply --truth meshes/box.ply --density 2e3 --thresholds 1,1.001");
  ASSERT_EQ(close.code, 0) << close.output;
  EXPECT_NE(close.output.find("thresholds 1, 1.001 mm"), std::string::npos) << close.output;
  EXPECT_NE(close.output.find("precision @ 1.00 mm"), std::string::npos) << close.output;
  EXPECT_NE(close.output.find("precision @ 1.001 mm"), std::string::npos) << close.output;
  // Given twice, the option's lists are one.
  const Result twice = surfmap(
      "evaluate meshes/box.ply --truth meshes/box.ply --density 2e3 --thresholds 1 --thresholds 2");
  ASSERT_EQ(twice.code, 0) << twice.output;
  EXPECT_NE(twice.output.find("thresholds 1, 2 mm"), std::string::npos) << twice.output;
  // Held in metres, 0.9 mm is 0.9000000000000001 mm: shown as given.
  const Result tenths = surfmap(
      "evaluate meshes/box.ply --truth meshes/box.ply --density 2e3 --thresholds 0.9,1.3,2");
  ASSERT_EQ(tenths.code, 0) << tenths.output;
  EXPECT_NE(tenths.output.find("thresholds 0.9, 1.3, 2 mm"), std::string::npos) << tenths.output;
  EXPECT_NE(tenths.output.find("precision @ 0.90 mm"), std::string::npos) << tenths.output;
  EXPECT_NE(tenths.output.find("precision @ 1.30 mm"), std::string::npos) << tenths.output;
  EXPECT_TRUE(fs::exists(json));
  std::ifstream j(json);
  const std::string text((std::istreambuf_iterator<char>(j)), {});
  EXPECT_NE(text.find("\"fscore\": 1.0"), std::string::npos) << text;
  // Asked again, the files are kept unless --force is given.
  const std::string again = "evaluate meshes/box.ply --truth meshes/barrel.ply --density 2e4 ";
  expectOneLineError(again + "--json '" + json + "'",
                     "--json '" + json + "' already exists; pass --force to replace it");
  expectOneLineError(again + "--histogram '" + (d / "h.png").string() + "'",
                     "--histogram '" + (d / "h.png").string() + "' already exists");
  EXPECT_EQ(readText(json), text);
  ASSERT_EQ(surfmap(again + "--force --json '" + json + "'").code, 0);
  EXPECT_NE(readText(json), text);
  // No two outputs the same file: the histogram's data would replace the JSON.
  const std::string k = (d / "k.png").string(), data = (d / "plots" / "k.csv").string();
  expectOneLineError(again + "--json '" + data + "' --histogram '" + k + "'",
                     "--histogram's data '" + data + "' is also --json; give each its own file");
  expectOneLineError(again + "--json '" + k + "' --histogram '" + k + "'", "is also --json");
  EXPECT_FALSE(fs::exists(k));
  // A gnuplot that fails leaves an earlier --force run's histogram as it was.
  {
    const std::string h = (d / "h.png").string();
    const std::string png = readText(h), csv = readText(d / "plots" / "h.csv");
    const fs::path bin = d / "failing_gnuplot";
    fs::create_directories(bin);
    std::ofstream(bin / "gnuplot") << "#!/bin/sh\nexit 1\n";
    fs::permissions(bin / "gnuplot", fs::perms::owner_all);
    const std::string path = std::getenv("PATH") ? std::getenv("PATH") : "/usr/bin:/bin";
    setenv("PATH", (bin.string() + ":" + path).c_str(), 1);
    const Result failed = surfmap(again + "--force --histogram '" + h + "'");
    setenv("PATH", path.c_str(), 1);
    EXPECT_NE(failed.code, 0) << failed.output;
    EXPECT_EQ(readText(h), png);
    EXPECT_EQ(readText(d / "plots" / "h.csv"), csv);
    for (const auto& entry : fs::directory_iterator(d))
      EXPECT_EQ(entry.path().filename().string().rfind(".histogram", 0), std::string::npos)
          << entry.path();
  }
  // A quote in the name is part of the name: it ended gnuplot's string, and what followed ran.
  const std::string odd = (d / "x'; system('touch pwned'); y='.png").string();
  const Result quoted = surfmap(again + "--histogram \"" + odd + "\"");
  EXPECT_EQ(quoted.code, 0) << quoted.output;
  EXPECT_TRUE(fs::exists(odd));
  EXPECT_FALSE(fs::exists(d / "pwned"));
  EXPECT_FALSE(fs::exists("pwned"));

  // Bad input: one line, non-zero exit.
  for (const std::string& args :
       {std::string("evaluate meshes/barrel.ply --truth /nonexistent/gt.ply"),
        std::string("evaluate /nonexistent/r.ply --truth meshes/barrel.ply"),
        std::string("evaluate meshes/barrel.ply --truth meshes/barrel.ply --density -1"),
        std::string("evaluate meshes/barrel.ply --truth meshes/barrel.ply --thresholds 1,x"),
        std::string("evaluate meshes/barrel.ply --truth meshes/barrel.ply --thresholds 2,1,2"),
        std::string("evaluate meshes/barrel.ply --truth meshes/barrel.ply --seed -3"),
        std::string("evaluate meshes/barrel.ply --truth meshes/barrel.ply --histogram h.jpg"),
        std::string("evaluate meshes/barrel.ply")}) {
    const Result bad = surfmap(args);
    EXPECT_NE(bad.code, 0) << args;
    EXPECT_EQ(lines(bad.output), 1) << args << "\n" << bad.output;
  }
  // An output that cannot be written is refused before the work, not after the table; a folder
  // that can be made is made only when the command gets that far.
  for (const auto& [args, message] : std::vector<std::pair<std::string, std::string>>{
           {"--json /proc/x/e.json", "--json '/proc/x/e.json': cannot create the folder '/proc/x'"},
           {"--histogram /proc/x/h.png",
            "--histogram '/proc/x/h.png': cannot create the folder '/proc/x'"},
           {"--json /proc/e.json", "--json '/proc/e.json': cannot write in the folder '/proc'"},
           {"--json '" + d.string() + "'", "is a folder"}}) {
    expectOneLineError("evaluate meshes/barrel.ply --truth meshes/barrel.ply " + args, message);
  }
  const fs::path later = scratch("later");
  const Result missing_truth =
      surfmap("evaluate meshes/barrel.ply --truth /nonexistent.ply --json '" +
              (later / "new" / "e.json").string() + "'");
  EXPECT_NE(missing_truth.code, 0);
  EXPECT_TRUE(fs::is_empty(later)) << "left behind by the output check";

  // A corrupt OFF is refused as a corrupt OBJ is, with the index at fault, not scored.
  std::ofstream(d / "bad.off") << "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n";
  for (const std::string& args :
       {"evaluate '" + (d / "bad.off").string() + "' --truth meshes/box.ply",
        "evaluate meshes/box.ply --truth '" + (d / "bad.off").string() + "'"})
    expectOneLineError(args,
                       (d / "bad.off").string() + "': OFF: line 6: vertex index 7 is out of range");

  std::ofstream(d / "empty.csv") << "xs_m,ys_m,zs_m\n";
  const Result empty =
      surfmap("evaluate '" + (d / "empty.csv").string() + "' --truth meshes/barrel.ply");
  EXPECT_NE(empty.code, 0);
  EXPECT_NE(empty.output.find("no points"), std::string::npos) << empty.output;
}

// One scan line is a curve: Poisson took 38 s on it to give a ribbon. It is refused up front, in
// a run (whose other outputs stand) and by `reconstruct`; afsr still meshes the ribbon.
TEST(Cli, PoissonRefusesOneScanLineUpFront) {
  const fs::path d = scratch("curve");
  const Result run = surfmap("run --set duration_s=4 --set reconstruction.method=poisson --out '" +
                             (d / "run").string() + "'");
  ASSERT_EQ(run.code, 0) << run.output;
  EXPECT_NE(run.output.find("reconstruction (poisson) failed: the points are one curve"),
            std::string::npos)
      << run.output;
  EXPECT_FALSE(fs::exists(d / "run" / "mesh.ply"));
  EXPECT_TRUE(fs::exists(d / "run" / "points.ply"));
  const std::string points = (d / "run" / "points.ply").string();
  expectOneLineError(
      "reconstruct '" + points + "' --method poisson -o '" + (d / "p.ply").string() + "'",
      points + "': the points are one curve");
  EXPECT_FALSE(fs::exists(d / "p.ply"));
  const Result afsr = surfmap("reconstruct '" + points + "' -o '" + (d / "a.ply").string() + "'");
  EXPECT_EQ(afsr.code, 0) << afsr.output;
  EXPECT_TRUE(fs::exists(d / "a.ply"));
  // Few positions, each many times (a robot parked): that count is the reason, not a curve.
  for (const int distinct : {1, 5}) {
    const fs::path cloud = d / ("repeated" + std::to_string(distinct) + ".ply");
    std::ofstream f(cloud);
    f << "ply\nformat ascii 1.0\nelement vertex " << 100 * distinct
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty "
         "float ny\nproperty float nz\nproperty float origin_x\nproperty float origin_y\n"
         "property float origin_z\nend_header\n";
    for (int copy = 0; copy < 100; ++copy)
      for (int k = 0; k < distinct; ++k)
        f << 0.01 * k << " 0 " << 0.003 * k * k << " 0 0 1 0 0 1\n";
    f.close();
    expectOneLineError(
        "reconstruct '" + cloud.string() + "' --method poisson -o '" + (d / "r.ply").string() + "'",
        "poisson needs at least 10 distinct points, got " + std::to_string(distinct));
  }
}

// A sphere 1 mm in radius, its normals of length 1e-20 (or of 1, or 0): poisson meshes it (it was
// "one curve", the map's millimetre thresholds judging it), a normal of any length is a direction
// (one of 1e-20 was refused as zero), and a zero one is left out, said.
TEST(Cli, ReconstructTakesATinyObjectAndNormalsOfAnyLength) {
  const fs::path d = scratch("reconstruct-tiny");
  const auto cloud = [&](const std::string& name, double normal_length, bool one_zero) {
    std::ofstream f(d / name);
    f << "ply\nformat ascii 1.0\nelement vertex 2000\nproperty float x\nproperty float y\n"
         "property float z\nproperty float normal_x\nproperty float normal_y\nproperty float "
         "normal_z\nproperty float origin_x\nproperty float origin_y\nproperty float "
         "origin_z\nend_header\n";
    for (int i = 0; i < 2000; ++i) {
      const double z = -1.0 + (i + 0.5) / 1000.0, a = 2.399963 * i;
      const double u[3] = {std::sqrt(1.0 - z * z) * std::cos(a),
                           std::sqrt(1.0 - z * z) * std::sin(a), z};
      const double n = one_zero && i == 0 ? 0.0 : normal_length;
      f << 0.001 * u[0] << ' ' << 0.001 * u[1] << ' ' << 0.001 * u[2] << ' ' << n * u[0] << ' '
        << n * u[1] << ' ' << n * u[2] << ' ' << 0.1 * u[0] << ' ' << 0.1 * u[1] << ' '
        << 0.1 * u[2] << '\n';
    }
  };
  cloud("unit.ply", 1.0, false);
  cloud("tiny.ply", 1e-20, true);
  const Result unit = surfmap("reconstruct '" + (d / "unit.ply").string() + "' --method poisson");
  ASSERT_EQ(unit.code, 0) << unit.output;
  EXPECT_NE(unit.output.find("with poisson: "), std::string::npos) << unit.output;
  const Result tiny = surfmap("reconstruct '" + (d / "tiny.ply").string() + "' --method poisson");
  ASSERT_EQ(tiny.code, 0) << tiny.output;
  EXPECT_NE(tiny.output.find("(1 without a normal left out)"), std::string::npos) << tiny.output;
  // The same directions: the same surface, but for the point left out.
  const Result same = surfmap("evaluate '" + (d / "tiny_mesh.ply").string() + "' --truth '" +
                              (d / "unit_mesh.ply").string() + "' --density 1e8 --json '" +
                              (d / "same.json").string() + "'");
  ASSERT_EQ(same.code, 0) << same.output;
  EXPECT_LT(jsonNumber(readText(d / "same.json"), "chamfer_l1_m"), 1e-5);
}

// A cloud from elsewhere: MeshLab's and CloudCompare's x y z nx ny nz, without the ray origins a
// session writes, and an organised PCD whose placeholders for no return are NaN. reconstruct
// meshes them from their normals and says what it left out; a cloud with neither normals nor
// origins, one of placeholders alone, and a foreign cloud as a session's starting map are refused.
TEST(Cli, ReconstructTakesACloudFromElsewhere) {
  const fs::path d = scratch("reconstruct-foreign");
  // A cap of a 0.2 m sphere, with its normals outwards (`with` "normals"), or its ray origins 0.3 m
  // out ("origins"), or neither (""); a PCD takes normals, and NaN rows as placeholders after it.
  const auto write = [&](const std::string& name, const std::string& with, int placeholders) {
    std::ofstream f(d / name);
    const int n = 2000;
    const bool pcd = name.size() > 4 && name.substr(name.size() - 4) == ".pcd";
    if (pcd) {
      f << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z normal_x normal_y normal_z\nSIZE 4 4 4 4 4 4\n"
           "TYPE F F F F F F\nCOUNT 1 1 1 1 1 1\nWIDTH "
        << n + placeholders << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n + placeholders
        << "\nDATA ascii\n";
    } else {
      f << "ply\nformat ascii 1.0\nelement vertex " << n
        << "\nproperty float x\nproperty float y\nproperty float z\n"
        << (with == "normals"   ? "property float nx\nproperty float ny\nproperty float nz\n"
            : with == "origins" ? "property float origin_x\nproperty float origin_y\n"
                                  "property float origin_z\n"
                                : "")
        << "end_header\n";
    }
    const double extra = with == "normals" ? 1.0 : with == "origins" ? 0.3 : 0.0;
    for (int i = 0; i < n; ++i) {
      const double z = 1.0 - 0.3 * (i + 0.5) / n, a = 2.399963 * i;
      const double u[3] = {std::sqrt(1.0 - z * z) * std::cos(a),
                           std::sqrt(1.0 - z * z) * std::sin(a), z};
      f << 0.2 * u[0] << ' ' << 0.2 * u[1] << ' ' << 0.2 * u[2];
      if (extra > 0.0) f << ' ' << extra * u[0] << ' ' << extra * u[1] << ' ' << extra * u[2];
      f << '\n';
    }
    for (int i = 0; i < placeholders; ++i) f << "nan nan nan nan nan nan\n";
  };
  write("meshlab.ply", "normals", 0);
  write("organised.pcd", "normals", 300);
  write("bare.ply", "", 0);
  const Result meshlab = surfmap("reconstruct '" + (d / "meshlab.ply").string() + "'");
  ASSERT_EQ(meshlab.code, 0) << meshlab.output;
  EXPECT_NE(meshlab.output.find("reconstructed 2000 points with afsr"), std::string::npos)
      << meshlab.output;
  const Result organised = surfmap("reconstruct '" + (d / "organised.pcd").string() + "'");
  ASSERT_EQ(organised.code, 0) << organised.output;
  EXPECT_NE(organised.output.find("reconstructed 2000 points with afsr (300 not finite, "
                                  "placeholders, left out)"),
            std::string::npos)
      << organised.output;
  // The same points and normals: the same mesh, whichever file they came in.
  EXPECT_EQ(readText(d / "meshlab_mesh.ply"), readText(d / "organised_mesh.ply"));
  // Poisson too, which first asks whether the points span a surface, a test that faces each
  // neighbourhood's plane towards the points' ray origins: here the ones the normals stand in for.
  const Result poisson = surfmap("reconstruct '" + (d / "meshlab.ply").string() +
                                 "' --method poisson -o '" + (d / "poisson.ply").string() + "'");
  ASSERT_EQ(poisson.code, 0) << poisson.output;
  expectOneLineError("reconstruct '" + (d / "bare.ply").string() + "'",
                     "has neither normals (nx ny nz, or normal_x normal_y normal_z) nor ray "
                     "origins");
  {
    std::ofstream f(d / "void.pcd");
    f << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z normal_x normal_y normal_z\nSIZE 4 4 4 4 4 4\n"
         "TYPE F F F F F F\nCOUNT 1 1 1 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
         "POINTS 3\nDATA ascii\nnan nan nan nan nan nan\nnan nan nan nan nan nan\n"
         "nan nan nan nan nan nan\n";
  }
  expectOneLineError("reconstruct '" + (d / "void.pcd").string() + "'",
                     "holds no finite point (3 placeholders, not a number)");
  // A cell that is not a number is a corrupt file, not a placeholder; nor is an infinite point.
  {
    std::string text = readText(d / "meshlab.ply");
    const std::size_t at = text.find('\n', text.find("end_header") + 11);
    text.insert(text.find(' ', at + 1) + 1, "abc");
    std::ofstream(d / "word.ply") << text;
    std::ofstream(d / "inf.pcd")
        << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z normal_x normal_y normal_z\nSIZE 4 4 4 4 4 4\n"
           "TYPE F F F F F F\nCOUNT 1 1 1 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
           "POINTS 2\nDATA ascii\n0 0 0 0 0 1\ninf 0 0 0 0 1\n";
  }
  expectOneLineError("reconstruct '" + (d / "word.ply").string() + "'", "row 2 of the data: '");
  expectOneLineError("reconstruct '" + (d / "inf.pcd").string() + "'",
                     "point 1 is infinite (a coordinate beyond the map's 32-bit floats)");
  // A run's kind of cloud without its normals (the origins kept): estimated, as a run does.
  write("origins.ply", "origins", 0);
  const Result origins = surfmap("reconstruct '" + (d / "origins.ply").string() + "'");
  ASSERT_EQ(origins.code, 0) << origins.output;
  EXPECT_NE(origins.output.find("reconstructed 2000 points with afsr (normals estimated: the file "
                                "has none)"),
            std::string::npos)
      << origins.output;
  expectOneLineError("run --set 'map.initial_points=" + (d / "meshlab.ply").string() + "' --out '" +
                         (d / "run").string() + "'",
                     "no 'origin_x' field: not a surfmap cloud (a session's map needs each "
                     "point's ray)");
  EXPECT_FALSE(fs::exists(d / "run"));
}

TEST(Cli, ReconstructARunsPoints) {
  const fs::path d = scratch("reconstruct");
  // A raster in z makes the scan a band, not one line that no surface could be fitted to.
  const Result run = surfmap("run --out '" + (d / "run").string() +
                             "' --set duration_s=4 --set coverage.raster_amplitude_m=0.02"
                             " --set coverage.raster_period_s=0.6");
  ASSERT_EQ(run.code, 0) << run.output;
  const Result r = surfmap("reconstruct '" + (d / "run" / "points.pcd").string() + "' -o '" +
                           (d / "mesh.obj").string() + "'");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("faces"), std::string::npos) << r.output;
  EXPECT_GT(fs::file_size(d / "mesh.obj"), 1000u);
  // Made again, the mesh is replaced only with --force: refused before the reconstruction.
  const std::string again = "reconstruct '" + (d / "run" / "points.pcd").string() +
                            "' --method scale-space -o '" + (d / "mesh.obj").string() + "'";
  const std::string afsr = readText(d / "mesh.obj");
  expectOneLineError(again, "-o '" + (d / "mesh.obj").string() + "' already exists; pass --force");
  EXPECT_EQ(readText(d / "mesh.obj"), afsr);
  ASSERT_EQ(surfmap(again + " --force").code, 0);
  EXPECT_NE(readText(d / "mesh.obj"), afsr);
  // Without -o the mesh goes beside the points, named after them.
  const Result def =
      surfmap("reconstruct '" + (d / "run" / "points.ply").string() + "' --method scale-space");
  ASSERT_EQ(def.code, 0) << def.output;
  EXPECT_TRUE(fs::exists(d / "run" / "points_mesh.ply"));
  // Bad input: one line naming the problem and a non-zero exit.
  const Result bad = surfmap("reconstruct '" + (d / "run" / "points.pcd").string() +
                             "' --method marching-cubes -o '" + (d / "x.ply").string() + "'");
  EXPECT_NE(bad.code, 0);
  EXPECT_EQ(lines(bad.output), 1) << bad.output;
  EXPECT_NE(bad.output.find("afsr, poisson or scale-space"), std::string::npos) << bad.output;
  const Result missing = surfmap("reconstruct /nonexistent/points.pcd");
  EXPECT_NE(missing.code, 0);
  EXPECT_NE(missing.output.find("/nonexistent/points.pcd"), std::string::npos) << missing.output;
  const Result ext = surfmap("reconstruct '" + (d / "run" / "points.pcd").string() + "' -o '" +
                             (d / "mesh.xyz").string() + "'");
  EXPECT_NE(ext.code, 0);
  EXPECT_NE(ext.output.find("mesh.xyz"), std::string::npos) << ext.output;
  EXPECT_FALSE(fs::exists(d / "x.ply"));
  // An output folder that cannot be made is refused before Poisson's seconds, not after.
  expectOneLineError(
      "reconstruct '" + (d / "run" / "points.pcd").string() + "' --method poisson -o /proc/x/p.ply",
      "-o '/proc/x/p.ply': cannot create the folder '/proc/x'");
  // The input by any name is not an output: it replaced the cloud with the mesh.
  const std::string points = (d / "run" / "points.ply").string();
  const auto size = fs::file_size(points);
  expectOneLineError(
      "reconstruct '" + points + "' -o '" + (d / "run" / "." / "points.ply").string() + "'",
      "is this command's input '" + points + "'");
  expectOneLineError("evaluate meshes/sphere.ply --truth '" + points + "' --json '" + points + "'",
                     "--json '" + points + "' is this command's input");
  EXPECT_EQ(fs::file_size(points), size);
}
