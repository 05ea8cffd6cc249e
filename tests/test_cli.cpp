// The surfmap executable: bad input gets one line naming the problem, a non-zero exit, and no
// run folder; the default run writes everything the README promises.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

namespace fs = std::filesystem;

namespace {

struct Result {
  int code = 0;
  std::string output;  // stdout and stderr together
};

Result surfmap(const std::string& args) {
  const std::string cmd =
      std::string("cd '") + SURFMAP_SOURCE_DIR + "' && '" + SURFMAP_EXE + "' " + args + " 2>&1";
  Result r;
  FILE* p = popen(cmd.c_str(), "r");
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), buf.size(), p)) r.output += buf.data();
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// A folder of its own per test and call: ctest runs the tests of this file in parallel.
fs::path scratch(const std::string& name) {
  static int calls = 0;
  const std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
  const fs::path p = fs::temp_directory_path() /
                     ("surfmap_test_cli_" + test + "_" + name + "_" + std::to_string(++calls));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

int lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

// Runs `surfmap run` with the arguments and expects one error line containing `needle`, a
// non-zero exit and nothing at the output folder.
void expectRunError(const std::string& args, const std::string& needle) {
  const fs::path out = scratch("err") / "run";
  const Result r = surfmap("run " + args + " --out '" + out.string() + "'");
  EXPECT_NE(r.code, 0) << args;
  EXPECT_EQ(lines(r.output), 1) << args << "\n" << r.output;
  EXPECT_NE(r.output.find(needle), std::string::npos) << args << "\n" << r.output;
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
        "map.bt", "fig3_theta_s.png", "fig5_distance.png", "fig6_yaw.png", "fig7_world_points.png"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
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

TEST(Cli, BadMeshFiles) {
  const fs::path d = scratch("meshes");
  std::ofstream(d / "empty.ply").close();
  std::ofstream(d / "corrupt.ply") << "ply\nformat garbage\n\x01\x02\x03 not a mesh";
  expectRunError("--set object.mesh=" + (d / "missing.ply").string(), "missing.ply");
  expectRunError("--set object.mesh=" + (d / "empty.ply").string(), "empty.ply");
  expectRunError("--set object.mesh=" + (d / "corrupt.ply").string(), "corrupt.ply");
}

TEST(Cli, UnknownScenarioKeyIsNamedWithItsFile) {
  const fs::path d = scratch("keys");
  std::ofstream(d / "typo.yaml") << "name: typo\ncontroller:\n  deltaa: 0.01\n";
  expectRunError((d / "typo.yaml").string(), "controller.deltaa");
  expectRunError((d / "typo.yaml").string(), "typo.yaml");
  expectRunError("--set controller.MM=3", "controller.MM");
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
  expectRunError("--seed -3", "seed");
}

TEST(Cli, ObjectOutOfReachAndSurfaceNeverSeen) {
  expectRunError("--set 'object.position_m=[6, 6, 0]'", "out of the arm's reach");
  expectRunError("--set 'object.position_m=[-1.33, 0.95, 0]' --set duration_s=3",
                 "never saw the surface");
}

TEST(Cli, MeshCommand) {
  const fs::path d = scratch("mesh");
  const Result ok = surfmap("mesh sphere -o '" + (d / "s.obj").string() + "'");
  EXPECT_EQ(ok.code, 0) << ok.output;
  EXPECT_TRUE(fs::exists(d / "s.obj"));
  const Result bad = surfmap("mesh teapot");
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.output.find("teapot"), std::string::npos) << bad.output;
}

TEST(Cli, MeshRunMapsTheSphereAndContinues) {
  const fs::path d = scratch("sphere");
  const Result r = surfmap("run --mesh meshes/sphere.ply --out '" + (d / "a").string() + "'");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("mode map"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("map vs paper"), std::string::npos) << r.output;
  for (const char* f : {"points.ply", "points.pcd", "map.bt", "metrics.json"})
    EXPECT_GT(fs::file_size(d / "a" / f), 1000u) << f;
  // A second session starts from the first one's map and adds to it.
  const Result r2 = surfmap("run --mesh meshes/sphere.ply --continue '" + (d / "a").string() +
                            "' --set duration_s=5 --out '" + (d / "b").string() + "'");
  ASSERT_EQ(r2.code, 0) << r2.output;
  EXPECT_GT(fs::file_size(d / "b" / "points.pcd"), fs::file_size(d / "a" / "points.pcd"));
  // A map that does not exist, or is corrupt, is an error naming it, and leaves no folder.
  expectRunError("--continue /nonexistent/run", "/nonexistent/run");
  std::ofstream(d / "a" / "points.pcd") << "garbage";
  expectRunError("--continue '" + (d / "a").string() + "'", "points.pcd");
}

TEST(Cli, EvaluateIdenticalMeshesScoresOne) {
  const fs::path d = scratch("evaluate");
  const std::string json = (d / "m.json").string();
  const Result r = surfmap(
      "evaluate meshes/barrel.ply --truth meshes/barrel.ply --density 2e4 "
      "--json '" +
      json + "' --histogram '" + (d / "h.png").string() + "'");
  ASSERT_EQ(r.code, 0) << r.output;
  // Both F-score rows at 1 and 5 mm read 1.0000; the options are printed with the result.
  EXPECT_NE(r.output.find("F-score @ 1.00 mm"), std::string::npos) << r.output;
  const auto f1 = r.output.find("F-score @ 1.00 mm");
  EXPECT_NE(r.output.substr(f1, 60).find("1.0000"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("20000 points/m²"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(json));
  std::ifstream j(json);
  const std::string text((std::istreambuf_iterator<char>(j)), {});
  EXPECT_NE(text.find("\"fscore\": 1.0"), std::string::npos) << text;

  // Bad input: one line, non-zero exit.
  for (const std::string& args :
       {std::string("evaluate meshes/barrel.ply --truth /nonexistent/gt.ply"),
        std::string("evaluate /nonexistent/r.ply --truth meshes/barrel.ply"),
        std::string("evaluate meshes/barrel.ply --truth meshes/barrel.ply --density -1"),
        std::string("evaluate meshes/barrel.ply --truth meshes/barrel.ply --thresholds 1,x"),
        std::string("evaluate meshes/barrel.ply --truth meshes/barrel.ply --seed -3"),
        std::string("evaluate meshes/barrel.ply --truth meshes/barrel.ply --histogram h.jpg"),
        std::string("evaluate meshes/barrel.ply")}) {
    const Result bad = surfmap(args);
    EXPECT_NE(bad.code, 0) << args;
    EXPECT_EQ(lines(bad.output), 1) << args << "\n" << bad.output;
  }
  std::ofstream(d / "empty.csv") << "xs_m,ys_m,zs_m\n";
  const Result empty =
      surfmap("evaluate '" + (d / "empty.csv").string() + "' --truth meshes/barrel.ply");
  EXPECT_NE(empty.code, 0);
  EXPECT_NE(empty.output.find("no points"), std::string::npos) << empty.output;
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
}
