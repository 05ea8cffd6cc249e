// Scenario parsing (strict keys, ranges, round trip), CSV format and the atomic run folder.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "scratch.hpp"
#include "surfmap/geometry/temp_names.hpp"
#include "surfmap/io/csv.hpp"
#include "surfmap/io/nearest.hpp"
#include "surfmap/io/plot.hpp"
#include "surfmap/io/run_folder.hpp"
#include "surfmap/io/scenario.hpp"

using namespace surfmap;
namespace fs = std::filesystem;

namespace {

fs::path scratch(const std::string& name) { return surfmap_test::scratchDir(name); }

std::string writeFile(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
  return p.string();
}

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Scenario, ReadsTheCommittedDefault) {
  const auto c = io::loadScenario(SURFMAP_SOURCE_DIR "/datasets/scenarios/paper_barrel.yaml");
  EXPECT_EQ(c.name, "paper_barrel");
  EXPECT_EQ(c.controller.M, 10);
  EXPECT_DOUBLE_EQ(c.controller.mu, 0.1);
  EXPECT_DOUBLE_EQ(c.controller.delta_rad, 0.01);
  EXPECT_DOUBLE_EQ(c.robot.start_world.x, -1.904);
  EXPECT_TRUE(fs::exists(io::resolvePath(c, c.object.mesh)));
  EXPECT_NO_THROW(io::validate(c));
}

TEST(Scenario, UnknownKeyIsNamedWithItsFile) {
  const fs::path d = scratch("unknown");
  const std::string f = writeFile(d / "s.yaml", "controller:\n  mu: 0.2\n  muu: 0.3\n");
  const std::string e = errorOf([&] { io::loadScenario(f); });
  EXPECT_NE(e.find("controller.muu"), std::string::npos) << e;
  EXPECT_NE(e.find(f), std::string::npos) << e;
}

TEST(Scenario, AKeyGivenTwiceIsAnError) {
  // yaml-cpp keeps both, and the second silently won.
  const fs::path d = scratch("twice");
  const std::string twice = writeFile(d / "twice.yaml", "name: a\ncontroller:\n  M: 3\n  M: 4\n");
  EXPECT_NE(
      errorOf([&] { io::loadScenario(twice); }).find("twice.yaml: controller.M is given twice"),
      std::string::npos);
}

// A section given a value is not a misspelt key; a second YAML document would be ignored.
TEST(Scenario, ASectionGivenAValueOrASecondDocumentIsNamed) {
  const fs::path d = scratch("sections");
  const std::string section = writeFile(d / "section.yaml", "controller: 5\n");
  EXPECT_NE(errorOf([&] {
              io::loadScenario(section);
            }).find("section.yaml: controller is a section, not a value: give its keys"),
            std::string::npos);
  const std::string two = writeFile(d / "two.yaml", "seed: 2\n---\nseed: 3\n");
  EXPECT_NE(errorOf([&] {
              io::loadScenario(two);
            }).find("two.yaml: holds 2 YAML documents (separated by ---); a scenario is one"),
            std::string::npos);
  EXPECT_EQ(io::loadScenario(writeFile(d / "one.yaml", "seed: 2\n---\n")).seed, 2u);
}

TEST(Scenario, WrongTypeAndBadYaml) {
  const fs::path d = scratch("types");
  const std::string f1 = writeFile(d / "a.yaml", "controller:\n  M: ten\n");
  EXPECT_NE(errorOf([&] { io::loadScenario(f1); }).find("controller.M"), std::string::npos);
  const std::string f2 = writeFile(d / "b.yaml", "controller: [1, 2\n");
  EXPECT_NE(errorOf([&] { io::loadScenario(f2); }).find("not valid YAML"), std::string::npos);
  EXPECT_NE(
      errorOf([&] { io::loadScenario((d / "missing.yaml").string()); }).find("does not exist"),
      std::string::npos);
}

// Found by probing the scenario's parsing: each was taken, or failed late, without a word.
TEST(Scenario, ValuesThatWerePassedOrCutSilentlyAreRefusedByName) {
  const fs::path d = scratch("silent");
  const auto loadError = [&](const std::string& name, const std::string& text) {
    const std::string f = writeFile(d / name, text);
    return errorOf([&] { io::loadScenario(f); });
  };
  const auto setError = [](const std::string& assignment) {
    io::ScenarioConfig c;
    return errorOf([&] { io::applyOverrides(c, {assignment}); });
  };
  // An empty mapping: an unknown key's, a value's; an empty section sets nothing.
  EXPECT_NE(loadError("bogus.yaml", "bogus: {}\n").find("unknown key 'bogus'"), std::string::npos);
  EXPECT_NE(loadError("slip.yaml", "noise:\n  slip: {}\n")
                .find("noise.slip: expected true or false, got a mapping"),
            std::string::npos);
  EXPECT_EQ(loadError("empty.yaml", "noise: {}\nseed: 3\n"), "");
  // An angle of 1e308 degrees was infinite in radians, and the run died of SIGFPE.
  EXPECT_NE(setError("robot.start.heading_deg=1e308")
                .find("expected an angle in degrees from -1e+06 to 1e+06"),
            std::string::npos);
  EXPECT_EQ(setError("robot.start.heading_deg=-720"), "");
  // Text that is not UTF-8 failed after the whole run, writing metrics.json.
  EXPECT_NE(setError("name=caf\xe9").find("is not UTF-8 text"), std::string::npos);
  EXPECT_NE(loadError("latin1.yaml", "name: caf\xe9\n").find("name: 'caf\xe9' is not UTF-8"),
            std::string::npos);
  EXPECT_EQ(setError("name=caf\xc3\xa9"), "");
  // " #" in a --set value began a YAML comment, and the value was cut there.
  EXPECT_NE(setError("name=a #b").find("quote the value to keep it"), std::string::npos);
  io::ScenarioConfig c;
  io::applyOverrides(c, {"name=\"a #b\"", "object.mesh=x#y.ply"});
  EXPECT_EQ(c.name, "a #b");
  EXPECT_NE(c.object.mesh.find("x#y.ply"), std::string::npos);
  // A # kept before it does not let a comment after it pass; the fix offered is single quotes,
  // which take a Windows path's backslashes as they are.
  EXPECT_NE(setError("object.mesh=a#b.ply #c").find("quote the value"), std::string::npos);
  const std::string windows = setError("name=C:\\scans #2\\x.ply");
  EXPECT_NE(windows.find("--set \"name='C:\\scans #2\\x.ply'\""), std::string::npos) << windows;
  io::applyOverrides(c, {"name='C:\\scans #2\\x.ply'"});
  EXPECT_EQ(c.name, "C:\\scans #2\\x.ply");
  // Angles kept in degrees are bounded as those read into radians.
  for (const std::string angle : {"object.rpy_deg=[0, 0, 1e308]", "trajectory.sweep_deg=1e308"}) {
    io::ScenarioConfig a;
    io::applyOverrides(a, {angle});
    EXPECT_NE(errorOf([&] { io::validate(a); }).find("degrees"), std::string::npos) << angle;
  }
  // A whole number beyond the key's type is out of range, not "expected an integer".
  EXPECT_NE(setError("controller.M=99999999999999999999999")
                .find("expected an integer from -2147483648 to 2147483647"),
            std::string::npos);
  EXPECT_NE(setError("seed=18446744073709551616").find("from 0 to 18446744073709551615"),
            std::string::npos);
  // A tab in the indentation is named as such, wherever it is.
  EXPECT_NE(loadError("tab.yaml", "controller:\n\tM: 10\n").find("line 2 is indented with a tab"),
            std::string::npos);
  // A key given without its section is pointed to the keys it ends.
  EXPECT_NE(setError("slip=false").find("unknown key 'slip' (did you mean noise.slip?"),
            std::string::npos)
      << setError("slip=false");
  EXPECT_NE(setError("mu=0.2").find("did you mean controller.mu or map.mu?"), std::string::npos)
      << setError("mu=0.2");
  // The empty value's hint is a whole sentence.
  EXPECT_EQ(setError("mode=").find("..."), std::string::npos);
}

TEST(Scenario, OverridesAreCheckedLikeTheFile) {
  io::ScenarioConfig c;
  io::applyOverrides(c, {"controller.mu=0.25", "noise.slip=false", "trajectory.center_m=[1, 2]"});
  EXPECT_DOUBLE_EQ(c.controller.mu, 0.25);
  EXPECT_FALSE(c.noise.slip);
  EXPECT_DOUBLE_EQ(c.trajectory.center_m.y(), 2.0);
  EXPECT_NE(errorOf([&] { io::applyOverrides(c, {"controler.mu=1"}); }).find("controler.mu"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { io::applyOverrides(c, {"controller.mu"}); }).find("key=value"),
            std::string::npos);
}

TEST(Scenario, ValuesOutOfRangeNameTheirKey) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"controller.M=1", "controller.M"},
      {"controller.mu=0", "controller.mu"},
      {"controller.mu=1.5", "controller.mu"},
      {"controller.delta_rad=0", "controller.delta_rad"},
      {"controller.delta_rad=-0.1", "controller.delta_rad"},
      {"sensor.rate_hz=0", "sensor.rate_hz"},
      {"rates.fk_hz=-5", "rates.fk_hz"},
      {"controller.D_g_m=-0.1", "controller.D_g_m"},
      {"sensor.min_range_m=-1", "sensor.min_range_m"},
      {"trajectory.speed_mps=-1", "trajectory.speed_mps"},
      {"mode=magic", "mode"},
      {"reconstruction.method=marching", "reconstruction.method"},
      {"reconstruction.formats=[ply, fbx]", "reconstruction.formats"},
      {"reconstruction.formats=[ply, ply]", "reconstruction.formats"},
      {"reconstruction.error_scale_m=0", "reconstruction.error_scale_m"},
      {"reconstruction.time_limit_s=0", "reconstruction.time_limit_s"},
      {"reconstruction.poisson_angle_deg=45", "reconstruction.poisson_angle_deg"},
      {"evaluation.sample_density_per_m2=0", "evaluation.sample_density_per_m2"},
      {"evaluation.thresholds_mm=[]", "evaluation.thresholds_mm"},
      {"evaluation.thresholds_mm=[1, -2]", "evaluation.thresholds_mm"},
      {"evaluation.swept_radius_m=-0.01", "evaluation.swept_radius_m"},
      {"evaluation.min_samples=0", "evaluation.min_samples"},
      {"evaluation.threads=2000", "evaluation.threads"},
      {"evaluation.swept_min_spread_m=0", "evaluation.swept_min_spread_m"},
      {"evaluation.swept_min_spread_m=0.003", "evaluation.swept_min_spread_m"},
      {"evaluation.sample_density_per_m2=1e30", "evaluation.sample_density_per_m2"},
      {"reconstruction.merge_distance_m=1e-30", "reconstruction.merge_distance_m"},
      {"reconstruction.time_limit_s=1e12", "reconstruction.time_limit_s"},
      {"map.register_every_s=0", "map.register_every_s"},
      {"map.register_window_s=-1", "map.register_window_s"},
      {"map.register_min_age_s=0.5", "map.register_min_age_s"},
      {"map.register_max_residual_m=0", "map.register_max_residual_m"},
      {"map.register_gain=0", "map.register_gain"},
      {"map.register_gain=1.5", "map.register_gain"},
      {"map.search_after_s=0", "map.search_after_s"},
      {"map.search_depth_m=-0.01", "map.search_depth_m"},
      {"map.search_sweep_m=-0.01", "map.search_sweep_m"},
      {"map.search_sweep_m=2", "map.search_sweep_m"},
      {"map.edge_turn_rad=-0.1", "map.edge_turn_rad"},
      {"map.edge_turn_rad=2", "map.edge_turn_rad"},
      {"map.max_age_s=-1", "map.max_age_s"},
      {"object.scale=1e300", "object.scale"},
      {"evaluation.thresholds_mm=[2, 1, 2]", "evaluation.thresholds_mm"},
      {"evaluation.min_samples=999999999999", "evaluation.min_samples"},
      {"reconstruction.trim_distance_m=-1", "reconstruction.trim_distance_m"},
      {"object.position_m=[0, 1e300, 0]", "object.position_m"},
      {"map.range_gain=-0.1", "map.range_gain"},
      {"map.range_gain=1.5", "map.range_gain"},
      {"map.register_min_improvement=1", "map.register_min_improvement"},
      {"map.register_min_improvement=-0.1", "map.register_min_improvement"},
      // Upper bounds: an exponent's slip is refused instead of run (or overflowing later).
      {"platform.wheel_radius_m=1e300", "platform.wheel_radius_m = 1e+300: must be at most 10 m"},
      {"platform.contact_wander_m=0.5", "platform.contact_wander_m"},
      {"robot.arm_base_height_m=1e300", "robot.arm_base_height_m"},
      {"arm.servo_delay_s=1e300", "arm.servo_delay_s"},
      {"sensor.max_range_m=1e300", "sensor.max_range_m"},
      {"coverage.z_step_m=-1e300", "coverage.z_step_m"},
      {"map.resolution_m=1e300", "map.resolution_m"},
      {"map.max_age_s=1e9", "map.max_age_s"},
      {"map.delta_rad=4", "map.delta_rad"},
      {"controller.delta_rad=4", "controller.delta_rad"},
      {"controller.min_spread_m=1e300", "controller.min_spread_m"},
      {"ik.damping=1e300", "ik.damping"},
      {"platform_control.gain_position_per_s=1e300", "platform_control.gain_position_per_s"},
      {"evaluation.swept_radius_m=1e300", "evaluation.swept_radius_m"},
      {"reconstruction.trim_distance_m=1e300", "reconstruction.trim_distance_m"},
      {"reconstruction.poisson_spacing_factor=1e300", "reconstruction.poisson_spacing_factor"},
      {"reconstruction.afsr_max_edge_factor=1e300", "reconstruction.afsr_max_edge_factor"},
      // The value as given, not rounded to 6 digits beside its bound.
      {"sensor.max_range_m=1000.0000001", "sensor.max_range_m = 1000.0000001: must be at most"},
      {"platform.contact_wander_m=0.5", "wheel_width_m = 0.08"},
      // Each found by a probe of every key's extremes: PCL's octree aborted the program, a map
      // refused every sample, a 5 s run took 3 GB, a rate of 3.3e-7 Hz passed the clock's test.
      {"map.normal_radius_m=1e-8", "map.normal_radius_m = 1e-08: must be at least 1e-4 m"},
      {"map.max_range_m=0.05", "map.max_range_m = 0.05: must exceed controller.D_g_m = 0.102"},
      {"evaluation.min_samples=25000000",
       "evaluation.min_samples = 25000000: must be from 1 to 2e6"},
      {"sensor.rate_hz=3.3e-7", "sensor.rate_hz = 3.3e-07: must be at least 1/36000 Hz"},
      {"rates.log_hz=1e-9", "rates.log_hz"},
      {"name=''", "name: empty"},
      {"reconstruction.scale_space_neighbors=2147483647",
       "reconstruction.scale_space_neighbors = 2147483647: must be from 3 to 1e6"},
      // The key the user set and the window, named (it named sensor.max_range_m alone).
      {"sensor.min_range_m=1e9",
       "sensor.min_range_m = 1000000000 must be below sensor.max_range_m = 0.25"},
      {"sensor.max_range_m=0.1", "sensor.min_range_m = 0.03 to sensor.max_range_m = 0.1"},
      {"evaluation.swept_radius_m=1e-9", "below half evaluation.swept_radius_m = 1e-09"},
      {"mode=map", "map.max_z_shift_m = 0: holds the hit at one height"}};
  for (const auto& [set, key] : cases) {
    io::ScenarioConfig c;
    io::applyOverrides(c, {set});
    // The map controller held at one height with a raster to follow.
    if (set == "mode=map")
      io::applyOverrides(c, {"map.max_z_shift_m=0", "coverage.raster_amplitude_m=0.01"});
    const std::string e = errorOf([&] { io::validate(c); });
    EXPECT_NE(e.find(key), std::string::npos) << set << " -> '" << e << "'";
  }
}

// A value out of range is said with where its key was set: the file it was read from, a --set, a
// bench case's set, or the plan --mesh made; one left at its default, with nothing.
TEST(Scenario, AnErrorSaysWhereItsKeyWasSet) {
  const std::string path = (fs::temp_directory_path() / "surfmap_origin.yaml").string();
  std::ofstream(path) << "name: origin\ncontroller:\n  mu: 3\n";
  io::ScenarioConfig c = io::loadScenario(path);
  EXPECT_EQ(errorOf([&] { io::validate(c); }),
            "controller.mu = 3: must lie in (0, 1] (in " + path + ")");
  io::applyOverrides(c, {"controller.mu=4"});
  EXPECT_EQ(errorOf([&] { io::validate(c); }),
            "controller.mu = 4: must lie in (0, 1] (from --set)");
  io::applyOverrides(c, {"controller.mu=5"}, "", "set");
  EXPECT_EQ(errorOf([&] { io::validate(c); }),
            "controller.mu = 5: must lie in (0, 1] (from its set)");
  // A rule on two keys says where each it names was set, the one the user changed included.
  io::ScenarioConfig two = io::loadScenario(path);
  io::applyOverrides(two, {"controller.mu=0.5", "sensor.max_range_m=0.05"});
  EXPECT_NE(errorOf([&] {
              io::validate(two);
            }).find("sensor.max_range_m = 0.05 (sensor.max_range_m from --set)"),
            std::string::npos)
      << errorOf([&] { io::validate(two); });
  // A rule on two keys is said where the key it names was set.
  io::ScenarioConfig d = io::loadScenario(path);
  io::applyOverrides(d, {"controller.mu=0.5", "mode=map", "coverage.raster_amplitude_m=0.01"});
  io::ScenarioConfig planned = d;
  planned.map_control.max_z_shift_m = 0.0;
  io::noteChanges(d, planned, "planned for it");
  EXPECT_NE(errorOf([&] { io::validate(planned); }).find("(map.max_z_shift_m planned for it; "),
            std::string::npos)
      << errorOf([&] { io::validate(planned); });
  // Left at its default: nothing to point to.
  io::ScenarioConfig e;
  e.controller.mu = 2.0;
  EXPECT_EQ(errorOf([&] { io::validate(e); }), "controller.mu = 2: must lie in (0, 1]");
  fs::remove(path);
}

// A replay runs no controller: a rule on how the controller's keys go together is not its to
// judge (an older map-mode run's config.yaml with max_z_shift 0 and a raster could not be
// replayed).
TEST(Scenario, AReplayIsNotHeldToTheControllersRules) {
  io::ScenarioConfig c;
  io::applyOverrides(c, {"mode=map", "map.max_z_shift_m=0", "coverage.raster_amplitude_m=0.01"});
  EXPECT_NE(errorOf([&] { io::validate(c); }).find("map.max_z_shift_m"), std::string::npos);
  EXPECT_EQ(errorOf([&] { io::validate(c, io::Use::Replay); }), "");
  // Its ranges still hold.
  io::applyOverrides(c, {"map.normal_radius_m=1e-8"});
  EXPECT_NE(errorOf([&] { io::validate(c, io::Use::Replay); }).find("map.normal_radius_m"),
            std::string::npos);
}

TEST(Scenario, EffectiveConfigReadsBackToTheSameValues) {
  auto c = io::loadScenario(SURFMAP_SOURCE_DIR "/datasets/scenarios/paper_barrel.yaml");
  io::applyOverrides(c, {"controller.mu=0.3", "robot.start.heading_deg=12.5", "seed=77"});
  const fs::path d = scratch("roundtrip");
  const std::string f = writeFile(d / "effective.yaml", io::toYaml(c));
  const auto back = io::loadScenario(f);
  EXPECT_EQ(io::toYaml(back), io::toYaml(c));
  EXPECT_DOUBLE_EQ(back.controller.mu, 0.3);
  EXPECT_EQ(back.seed, 77u);
  EXPECT_NEAR(back.robot.start_world.theta, 12.5 * surfmap::kPi / 180.0, 1e-12);
  EXPECT_TRUE(fs::path(back.object.mesh).is_absolute());
  EXPECT_TRUE(fs::exists(back.object.mesh));
}

TEST(Scenario, ReconstructionAndEvaluationKeys) {
  io::ScenarioConfig c;
  EXPECT_TRUE(c.reconstruction.enabled);
  EXPECT_EQ(c.reconstruction.method, "afsr");
  io::applyOverrides(c, {"reconstruction.method=poisson", "reconstruction.formats=[obj, glb]",
                         "evaluation.thresholds_mm=[0.5, 3]", "reconstruction.enabled=false",
                         "evaluation.threads=3"});
  io::validate(c);
  EXPECT_EQ(c.evaluation.threads, 3u);
  EXPECT_EQ(c.reconstruction.formats, (std::vector<std::string>{"obj", "glb"}));
  ASSERT_EQ(c.evaluation.thresholds_m.size(), 2u);
  EXPECT_DOUBLE_EQ(c.evaluation.thresholds_m[0], 0.0005);
  EXPECT_DOUBLE_EQ(c.evaluation.thresholds_m[1], 0.003);
  // Lists are checked for their shape where they are read.
  EXPECT_NE(errorOf([&] {
              io::applyOverrides(c, {"reconstruction.formats=ply"});
            }).find("expected a list"),
            std::string::npos);
  // And written back as they were read.
  const fs::path d = scratch("recon_keys");
  const io::ScenarioConfig back = io::loadScenario(writeFile(d / "e.yaml", io::toYaml(c)));
  EXPECT_EQ(back.reconstruction.formats, c.reconstruction.formats);
  EXPECT_EQ(back.evaluation.thresholds_m, c.evaluation.thresholds_m);
  EXPECT_EQ(back.evaluation.threads, 3u);
  EXPECT_FALSE(back.reconstruction.enabled);
  EXPECT_EQ(back.reconstruction.method, "poisson");
}

TEST(Scenario, AnglesAndNumbersReadBackBitForBit) {
  // 150 and 69 degrees are among those whose rad2deg(deg2rad(x)) is not x.
  const fs::path d = scratch("bits");
  for (const char* deg : {"150", "69", "-137.25", "0.1"}) {
    io::ScenarioConfig c;
    io::applyOverrides(c, {std::string("robot.start.heading_deg=") + deg, "controller.mu=0.3",
                           "robot.start.x_m=-1.9039999999999999"});
    const auto back = io::loadScenario(writeFile(d / "e.yaml", io::toYaml(c)));
    EXPECT_EQ(back.robot.start_world.theta, c.robot.start_world.theta) << deg;
    EXPECT_EQ(back.controller.mu, c.controller.mu);
    EXPECT_EQ(back.robot.start_world.x, c.robot.start_world.x);
  }
  io::ScenarioConfig c;
  EXPECT_NE(errorOf([&] { io::applyOverrides(c, {"object.scale=.inf"}); }).find("finite"),
            std::string::npos);
  // A whole number beyond an int is out of range, not "not an integer".
  EXPECT_NE(errorOf([&] {
              io::applyOverrides(c, {"controller.M=2147483648"});
            }).find("expected an integer from -2147483648 to 2147483647, got '2147483648'"),
            std::string::npos);
  EXPECT_NE(errorOf([&] {
              io::applyOverrides(c, {"controller.M=2.5"});
            }).find("expected an integer, got '2.5'"),
            std::string::npos);
  EXPECT_NE(errorOf([&] {
              io::applyOverrides(c, {"object.position_m=[0, .nan, 0]"});
            }).find("object.position_m"),
            std::string::npos);
  // yaml-cpp read an integer's 010 as octal 8.
  EXPECT_NE(errorOf([&] {
              io::applyOverrides(c, {"controller.M=010"});
            }).find("got '010' (a leading 0 reads as octal"),
            std::string::npos);
  io::applyOverrides(c, {"controller.M=0"});  // a lone 0 is zero
  // A key that is a list names nothing ("bad conversion" from yaml-cpp, without the file).
  const fs::path keys = scratch("keys");
  std::ofstream(keys / "list_key.yaml") << "? [a, b]\n: 1\n";
  EXPECT_NE(errorOf([&] {
              io::loadScenario((keys / "list_key.yaml").string());
            }).find("list_key.yaml: a key at the top is a list or a mapping, not a name"),
            std::string::npos);
}

// What a spreadsheet or a hand writes: a byte order mark, spaces around the names. A name given
// twice is refused: the later column would be read under the earlier one's name.
TEST(Csv, ReadsASpreadsheetsHeaderAndRefusesANameTwice) {
  const fs::path d = scratch("csv");
  std::ofstream(d / "bom.csv") << "\xEF\xBB\xBFt_s, D_m\n0,0.1\n";
  const io::CsvTable t = io::readCsv((d / "bom.csv").string());
  EXPECT_EQ(t.columnIndex("t_s"), 0);
  EXPECT_EQ(t.columnIndex("D_m"), 1);
  EXPECT_DOUBLE_EQ(t.row(0)[1], 0.1);
  std::ofstream(d / "twice.csv") << "t_s,beam_x,beam_x\n0,1,0\n";
  EXPECT_NE(errorOf([&] {
              io::readCsv((d / "twice.csv").string());
            }).find("names column 'beam_x' twice (columns 2 and 3)"),
            std::string::npos);
}

// A cell is a decimal number, blanks around it allowed: strtod read "0x10" as 16 and "1.5e" as 1.5.
TEST(Csv, ACellIsADecimalNumberOrRefused) {
  const fs::path d = scratch("csv_cells");
  std::ofstream(d / "blanks.csv") << "t_s,D_m,x\n0, 0.1 ,+2\n";
  const io::CsvTable t = io::readCsv((d / "blanks.csv").string());
  EXPECT_DOUBLE_EQ(t.row(0)[1], 0.1);
  EXPECT_DOUBLE_EQ(t.row(0)[2], 2.0);
  // Beyond a double's range is still a number, rounded as strtod rounds it.
  std::ofstream(d / "huge.csv") << "t_s,D_m\n0,1e999\n1,1e-400\n";
  const io::CsvTable huge = io::readCsv((d / "huge.csv").string());
  EXPECT_TRUE(std::isinf(huge.row(0)[1]));
  EXPECT_EQ(huge.row(1)[1], 0.0);
  for (const std::string cell : {"0x10", "1.5m", "1e", "--1", "+-1"}) {
    std::ofstream(d / "bad.csv") << "t_s,D_m\n0," << cell << "\n";
    EXPECT_NE(errorOf([&] {
                io::readCsv((d / "bad.csv").string());
              }).find("line 2: column D_m: '" + cell + "' is not a number"),
              std::string::npos)
        << cell;
  }
}

TEST(Csv, FixedFormat) {
  io::CsvTable t({"a", "b"});
  t.addRow({0.1, std::nan("")});
  t.addRow({1234567.123456789, -2e-7});
  EXPECT_EQ(t.str(), "a,b\n0.1,nan\n1234567.123,-2e-07\n");
}

// A name a file system takes is taken: a 250-character folder got a temporary name past 255 bytes,
// and a 10,000-character scenario name a folder name no file system takes.
TEST(RunFolder, LongNamesStayWithinAFileName) {
  const fs::path d = scratch("long");
  const std::string name(250, 'x');
  {
    io::RunFolder folder((d / name).string(), false);
    folder.write("a.txt", "a");
    folder.commit();
  }
  EXPECT_TRUE(fs::exists(d / name / "a.txt"));
  EXPECT_EQ(io::folderName(std::string(10000, 'n'), "run"), std::string(100, 'n'));
  // The same for the single files written through a temporary one (evaluate --json, the meshes,
  // the point files): 251 characters failed with "File name too long" after the work was done.
  const std::string file = (d / (std::string(246, 'f') + ".json")).string();
  io::writeFileAtomic(file, "{}");
  EXPECT_TRUE(fs::exists(file));
  EXPECT_EQ(fs::path(tempBeside(file, ".histogram-")).filename().string().size(), 255u);
  EXPECT_EQ(fs::path(tempBeside(file, ".histogram-")).parent_path(), d);
  EXPECT_EQ(fs::path(tempBeside((d / "short.ply").string()))
                .filename()
                .string()
                .rfind("short.ply.tmp-", 0),
            0u);
  // Cut between characters, not inside one: 200 two-byte characters keep 116 whole ones.
  std::string accents;
  for (int i = 0; i < 200; ++i) accents += "\xC3\xA9";
  const std::string cut = fs::path(tempBeside((d / accents).string(), ".")).filename().string();
  EXPECT_LE(cut.size(), 255u);
  const std::string kept = cut.substr(1, cut.find(".tmp-") - 1);
  EXPECT_EQ(kept.size() % 2, 0u) << kept.size();
  EXPECT_EQ(kept.substr(0, 4), "\xC3\xA9\xC3\xA9");
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(d)) ++entries;
  EXPECT_EQ(entries, 2u);  // the folder and the file: no temporary left
}

TEST(RunFolder, NothingIsLeftUnlessCommitted) {
  const fs::path d = scratch("folder");
  {
    io::RunFolder f((d / "run").string(), false);
    f.write("log.csv", "x\n");
  }
  EXPECT_FALSE(fs::exists(d / "run"));
  EXPECT_TRUE(fs::is_empty(d));
  {
    io::RunFolder f((d / "run").string(), false);
    f.write("log.csv", "x\n");
    f.commit();
  }
  EXPECT_TRUE(fs::exists(d / "run" / "log.csv"));
  EXPECT_THROW(io::RunFolder((d / "run").string(), false), std::runtime_error);
  // --force replaces a run folder, also when named with a trailing slash ...
  std::ofstream(d / "run" / "config.yaml") << "x";
  std::ofstream(d / "run" / "metrics.json") << "{}";
  {
    io::RunFolder f((d / "run").string() + "/", true);
    f.write("log.csv", "y\n");
    f.commit();
  }
  EXPECT_FALSE(fs::exists(d / "run" / "config.yaml"));
  std::ifstream in(d / "run" / "log.csv");
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "y");
  // ... but never a folder it did not write, the working folder or one above it.
  fs::create_directories(d / "mine");
  std::ofstream(d / "mine" / "thesis.tex") << "precious";
  EXPECT_THROW(io::RunFolder((d / "mine").string(), true), std::runtime_error);
  EXPECT_TRUE(fs::exists(d / "mine" / "thesis.tex"));
  EXPECT_THROW(io::RunFolder(".", true), std::runtime_error);
  EXPECT_THROW(io::RunFolder("..", true), std::runtime_error);
  EXPECT_THROW(io::RunFolder("/", true), std::runtime_error);
  EXPECT_EQ(io::uniqueFolder((d / "run").string()), (d / "run-2").string());
}

// --force replaces a folder only when all of it is surfmap's own, and never one that holds the
// command's input: the replacement would delete it with the rest.
TEST(RunFolder, ForceSparesForeignFilesAndTheCommandsInputs) {
  const fs::path d = scratch("spare");
  auto message = [](const std::string& path, bool force, const std::vector<std::string>& inputs) {
    try {
      io::RunFolder f(path, force, inputs);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  // A project folder with a config.yaml and a metrics.json of its own.
  fs::create_directories(d / "proj");
  for (const char* f : {"config.yaml", "metrics.json", "main.py"})
    std::ofstream(d / "proj" / f) << "x";
  EXPECT_NE(message((d / "proj").string(), true, {}).find("it holds 'main.py'"), std::string::npos);
  EXPECT_TRUE(fs::exists(d / "proj" / "main.py"));
  // A run folder with its figures' scripts and a replay inside is surfmap's ...
  fs::create_directories(d / "run" / "plots");
  fs::create_directories(d / "run" / "replay-2");
  fs::create_directories(d / "run" / ".replay-3.tmp-4242");  // left by a killed replay
  for (const char* f : {"config.yaml", "metrics.json", "log.csv", "fig5_distance.png", "mesh.obj",
                        "mesh.mtl", "points_mesh.ply", "plots/fig5_distance.gp",
                        "replay-2/config.yaml", "replay-2/metrics.json", "replay-2/map.bt"})
    std::ofstream(d / "run" / f) << "x";
  EXPECT_EQ(message((d / "run").string(), true, {}), "");
  // ... unless something else is in there, even in the replay.
  std::ofstream(d / "run" / "replay-2" / "notes.txt") << "x";
  EXPECT_NE(message((d / "run").string(), true, {}).find("replay-2/: it holds 'notes.txt'"),
            std::string::npos);
  fs::remove(d / "run" / "replay-2" / "notes.txt");
  // Its own log as the input: refused with or without --force, and nothing is touched.
  const std::string log = (d / "run" / "log.csv").string();
  for (const bool force : {true, false})
    EXPECT_NE(message((d / "run").string(), force, {"", log}).find("holds this command's input"),
              std::string::npos);
  EXPECT_NE(message((d / "run" / "replay-2").string(), true,
                    {(d / "run" / "replay-2" / "map.bt").string()})
                .find("input"),
            std::string::npos);
  EXPECT_TRUE(fs::exists(log));
  // An input beside the folder, or in a folder whose name merely starts the same, is no input.
  EXPECT_EQ(message((d / "run").string(), true, {(d / "run-notes.txt").string()}), "");
}

// --force is offered only where it would help: a file, or a folder of other files, it never
// replaces (the user was sent to a second refusal).
TEST(RunFolder, ForceIsOfferedOnlyWhereItWouldReplace) {
  const fs::path d = scratch("offer");
  auto message = [](const fs::path& path, bool force) {
    try {
      io::RunFolder f(path.string(), force, {});
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  std::ofstream(d / "afile") << "x";
  fs::create_directories(d / "proj");
  std::ofstream(d / "proj" / "main.py") << "x";
  fs::create_directories(d / "run");
  for (const char* f : {"config.yaml", "metrics.json"}) std::ofstream(d / "run" / f) << "x";
  for (const bool force : {false, true}) {
    EXPECT_NE(message(d / "afile", force).find("is a file, not a folder; choose another --out"),
              std::string::npos);
    const std::string proj = message(d / "proj", force);
    EXPECT_NE(proj.find("it holds 'main.py'"), std::string::npos) << proj;
    EXPECT_EQ(proj.find("pass --force"), std::string::npos) << proj;
  }
  EXPECT_NE(message(d / "run", false).find("already exists; choose another --out or pass --force"),
            std::string::npos);
  EXPECT_EQ(message(d / "run", true), "");
}

TEST(RunFolder, FoldersItMadeAboveGoUnlessCommitted) {
  const fs::path d = scratch("parents");
  { io::RunFolder f((d / "new" / "deeper" / "run").string(), false); }
  EXPECT_TRUE(fs::is_empty(d)) << "new/deeper/ left behind";
  // One that was there already stays, and so does anything another process put in a new one.
  fs::create_directories(d / "kept");
  {
    io::RunFolder f((d / "kept" / "a" / "b" / "run").string(), false);
    std::ofstream(d / "kept" / "a" / "theirs.txt") << "x";
  }
  EXPECT_FALSE(fs::exists(d / "kept" / "a" / "b"));
  EXPECT_TRUE(fs::exists(d / "kept" / "a" / "theirs.txt"));
  {
    io::RunFolder f((d / "made" / "run").string(), false);
    f.commit();
  }
  EXPECT_TRUE(fs::is_directory(d / "made" / "run"));
}

TEST(RunFolder, AFolderThatCannotBeMadeIsNamedAsGiven) {
  // /proc takes no new folders, not even for root.
  const std::string e = errorOf([] { io::RunFolder f("/proc/run1", false); });
  EXPECT_NE(e.find("cannot create the run folder '/proc/run1': "), std::string::npos) << e;
  EXPECT_EQ(e.find(".tmp-"), std::string::npos) << e;
  const std::string deep = errorOf([] { io::RunFolder f("/proc/new/run1", false); });
  EXPECT_NE(deep.find("cannot create the run folder '/proc/new/run1': "), std::string::npos)
      << deep;
}

// gnuplot exits 0 when it cannot write its figure: a script that moves its output elsewhere leaves
// the figure's PNG at 0 bytes, as a full disk did. Such a PNG is no figure: not listed, removed.
TEST(Plot, AnEmptyFigureIsNotWrittenButNamed) {
  const fs::path d = scratch("plot");
  const io::PlotResult r =
      io::renderFigures(d.string(), {io::Figure{"empty", "set output 'elsewhere.png'\nplot x\n"},
                                     io::Figure{"drawn", "plot x\n"}});
  if (r.warning.find("gnuplot not found") != std::string::npos) GTEST_SKIP() << r.warning;
  EXPECT_EQ(r.written, std::vector<std::string>{"drawn.png"});
  EXPECT_NE(r.warning.find("did not write empty.png"), std::string::npos) << r.warning;
  EXPECT_FALSE(fs::exists(d / "empty.png"));
  EXPECT_GT(fs::file_size(d / "drawn.png"), 1000u);
}

// The paper's time figures span the whole run, and a stretch without a return (nan) breaks their
// lines: flagged as gnuplot's "missing", it was drawn as a straight ramp between its ends, and the
// time axis ended at the last valid value.
TEST(Plot, TheTimeFiguresSpanTheRunAndBreakAtNan) {
  const fs::path d = scratch("plot_gaps");
  io::renderFigures(d.string(), io::paperFigures(0.102, 45.9));
  for (const char* name : {"fig3_theta_s", "fig5_distance", "fig6_yaw"}) {
    std::ifstream in(d / "plots" / (std::string(name) + ".gp"));
    const std::string gp((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(gp.find("set xrange [0:45.9]"), std::string::npos) << name << ":\n" << gp;
    EXPECT_EQ(gp.find("missing"), std::string::npos) << name << ":\n" << gp;
  }
  // Drawn from a log whose D has a gap: the nan rows are read as invalid (gnuplot's table marks
  // them "u", undefined), not skipped as missing, which is what breaks the line.
  if (!io::gnuplotAvailable()) GTEST_SKIP() << "gnuplot not found";
  std::ofstream(d / "gap.csv") << "t_s,D_m\n0,0.1\n1,nan\n2,0.1\n";
  std::ofstream(d / "table.gp") << "set datafile separator comma\nset table '"
                                << (d / "table.txt").string() << "'\nplot '"
                                << (d / "gap.csv").string() << "' using 't_s':'D_m' with lines\n";
  ASSERT_EQ(std::system(("gnuplot '" + (d / "table.gp").string() + "' 2>/dev/null").c_str()), 0);
  std::ifstream table(d / "table.txt");
  const std::string rows((std::istreambuf_iterator<char>(table)), std::istreambuf_iterator<char>());
  EXPECT_NE(rows.find(" u"), std::string::npos) << rows;
}

// A full disk, where the machine lets the test mount a small tmpfs (root, outside most
// containers): the write fails with the system's reason, the file there before is kept intact,
// and no temporary is left.
TEST(RunFolder, AFullDiskFailsTheWriteAndKeepsTheFileBefore) {
  const fs::path d = scratch("full");
  if (std::system(("mount -t tmpfs -o size=64k tmpfs '" + d.string() + "' 2>/dev/null").c_str()) !=
      0)
    GTEST_SKIP() << "cannot mount a tmpfs here";
  struct Unmount {
    fs::path at;
    ~Unmount() { std::system(("umount '" + at.string() + "'").c_str()); }
  } unmount{d};
  const std::string target = (d / "e.json").string();
  io::writeFileAtomic(target, "before\n");
  const std::string error = errorOf([&] { io::writeFileAtomic(target, std::string(200000, 'x')); });
  EXPECT_NE(error.find("cannot write '" + target + "': No space left on device"), std::string::npos)
      << error;
  std::ifstream in(target);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), "before\n");
  EXPECT_EQ(std::distance(fs::directory_iterator(d), fs::directory_iterator()), 1);
  // A run folder's file: named where the user will look for it, with the reason; nothing left.
  fs::remove(target);
  {
    io::RunFolder folder((d / "run").string(), false);
    const std::string run_error =
        errorOf([&] { folder.write("log.csv", std::string(200000, 'x')); });
    EXPECT_NE(run_error.find("cannot write '" + (d / "run" / "log.csv").string() +
                             "': No space left on device"),
              std::string::npos)
        << run_error;
  }
  EXPECT_TRUE(fs::is_empty(d));
}

TEST(Nearest, NamesTheClosestWithinTheDistanceAndTiesTogether) {
  using surfmap::io::editDistance;
  using surfmap::io::nearestNames;
  EXPECT_EQ(editDistance("kitten", "sitting"), 3u);
  EXPECT_EQ(editDistance("", "abc"), 3u);
  EXPECT_EQ(editDistance("same", "same"), 0u);
  const std::vector<std::string> options = {"--set", "--seed", "--out", "--force"};
  EXPECT_EQ(nearestNames("--sed", options, 2), "--set or --seed");
  EXPECT_EQ(nearestNames("--forse", options, 2), "--force");
  // Nothing within the distance: no name, and no stray " or " from ties beyond it.
  EXPECT_EQ(nearestNames("--zzzzzz", options, 2), "");
  EXPECT_EQ(nearestNames("foo", {"mode", "name", "seed"}, 2), "");
  // A beginning, or a name the word begins with, comes first; case is ignored.
  const std::vector<std::string> commands = {"mesh", "run", "reconstruct", "evaluate", "replay"};
  EXPECT_EQ(nearestNames("re", commands, 2), "reconstruct or replay");
  EXPECT_EQ(nearestNames("eval", commands, 2), "evaluate");
  EXPECT_EQ(nearestNames("--output", {"--out", "--seed"}, 2), "--out");
  EXPECT_EQ(nearestNames("--SEED", {"--out", "--seed"}, 2), "--seed");
  // The same name in other case wins over the names it begins.
  EXPECT_EQ(nearestNames("controller.m", {"controller.M", "controller.mu"}, 2), "controller.M");
  // A whole section's keys are not all named.
  EXPECT_EQ(nearestNames("map", {"map.a", "map.b", "map.c", "map.d", "map.e", "map.f"}, 2),
            "map.a or map.b or map.c or map.d (and 2 more)");
}
