// End to end: the paper's barrel experiment and what each error source does.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "scratch.hpp"
#include "surfmap/io/scenario.hpp"
#include "surfmap/mapping/surface_map.hpp"
#include "surfmap/reconstruction/reconstruction.hpp"
#include "surfmap/scene/mesh.hpp"
#include "surfmap/scene/scene.hpp"
#include "surfmap/scene/shapes.hpp"
#include "surfmap/session/planner.hpp"
#include "surfmap/session/products.hpp"
#include "surfmap/session/replay.hpp"
#include "surfmap/session/session.hpp"

using namespace surfmap;

namespace {

io::ScenarioConfig paperBarrel(const std::vector<std::string>& overrides = {}) {
  auto c = io::loadScenario(SURFMAP_SOURCE_DIR "/datasets/scenarios/paper_barrel.yaml");
  io::applyOverrides(c, overrides);
  return c;
}

const std::vector<std::string> kAllOff = {"noise.sensor=false", "noise.slip=false",
                                          "noise.backlash=false", "noise.compliance=false",
                                          "noise.servo=false"};

// Runs are deterministic, so each configuration is simulated once per test binary.
const session::Metrics& metricsFor(const std::vector<std::string>& overrides) {
  static std::map<std::vector<std::string>, session::Metrics> cache;
  auto it = cache.find(overrides);
  if (it == cache.end())
    it = cache.emplace(overrides, session::simulate(paperBarrel(overrides)).metrics).first;
  return it->second;
}

}  // namespace

// The paper's four observations with the default noise (tolerances in each assertion).
TEST(PaperBarrel, RawNormalFarNoisierThanTheFilteredTarget) {
  const auto& m = metricsFor({});
  // Fig. 3: "several degrees or more" of high-frequency scatter in theta_s ...
  EXPECT_GE(m.theta_s_highfreq_std_deg, 3.0);
  // ... which the mu/delta filters remove from theta_c (at least 10x less).
  EXPECT_LE(m.theta_c_highfreq_std_deg, m.theta_s_highfreq_std_deg / 10.0);
}

TEST(PaperBarrel, YawLagsItsTargetByOneToTwoCycles) {
  const auto& m = metricsFor({});
  EXPECT_GE(m.yaw_lag_cycles, 1.0);
  EXPECT_LE(m.yaw_lag_cycles, 2.0);
}

TEST(PaperBarrel, TheYawLagDoesNotDependOnTheLogRate) {
  // Measured on the instants the log shares with the controller, so a finer log (as for replay)
  // reports the same lag; searched on its own rows, a 100 Hz log said 0.50 cycles (its search
  // stopped at 5 rows), and with a longer search 0.95 (each target held for ten rows). A 25 Hz
  // log shares every other controller instant, a 5 Hz one is slower than the controller.
  const double at10 = metricsFor({}).yaw_lag_cycles;
  for (const char* rate :
       {"rates.log_hz=100", "rates.log_hz=30", "rates.log_hz=25", "rates.log_hz=5"})
    EXPECT_EQ(metricsFor({rate}).yaw_lag_cycles, at10) << rate;
}

// The paper's proposal, `decoupled`: the distance loop on each raw D in the arm frame, without
// odometry, at the sensor's rate. Measured: stand-off RMS 0.31 vs 0.36 mm, low-frequency peak
// 0.29 vs 0.50 mm; the normal (the same line fit) and the world points are unchanged.
TEST(PaperBarrel, DecoupledDistanceLoopHalvesTheSlowStandoffError) {
  const auto& paper = metricsFor({});
  const auto& decoupled = metricsFor({"mode=decoupled"});
  EXPECT_LT(decoupled.standoff_lowfreq_peak_m, 0.7 * paper.standoff_lowfreq_peak_m);
  EXPECT_LT(decoupled.standoff_rms_m, paper.standoff_rms_m);
  EXPECT_NEAR(decoupled.orientation_rms_deg, paper.orientation_rms_deg, 0.2);
  EXPECT_NEAR(decoupled.world_error_mean_m, paper.world_error_mean_m, 2e-4);
  // With every error source off it holds the distance as tightly as the paper's loop.
  std::vector<std::string> off = kAllOff;
  off.push_back("mode=decoupled");
  EXPECT_LT(metricsFor(off).standoff_max_abs_m, 1e-4);
}

TEST(PaperBarrel, TheGoalLoopKeepsSlipOutOfTheStandoff) {
  // Fig. 5 shows +/-20 % of D_g; the simulator does NOT reproduce it (README, "Calibration"):
  // eqs. (11)-(12) place the hand from the current measurement, so the centimetres of slip
  // drift reach the world points but only millimetres reach D. Asserted here so that a change
  // which lets drift into the distance loop is seen.
  const auto& m = metricsFor({});
  EXPECT_GE(m.drift_max_m, 0.02);
  EXPECT_LE(m.standoff_max_abs_m, 0.05 * 0.102);
  EXPECT_GE(m.standoff_within_20pct, 0.999);
}

TEST(PaperBarrel, WorldPointsCarryLowAndHighFrequencyError) {
  const auto& m = metricsFor({});
  // Fig. 7: a slow drift of millimetres to centimetres and a fast scatter on top.
  EXPECT_GE(m.world_error_lowfreq_rms_m, 2e-3);
  EXPECT_GE(m.world_error_highfreq_std_m, 1e-4);
}

// Each source off in turn: the error it causes shrinks, and only that one.
TEST(PaperBarrel, WristAndCablesMakeTheNormalNoise) {
  const auto& all = metricsFor({});
  const auto& quiet = metricsFor({"noise.backlash=false", "noise.compliance=false"});
  EXPECT_LE(quiet.theta_s_highfreq_std_deg, all.theta_s_highfreq_std_deg / 3.0);
  EXPECT_LE(quiet.world_error_highfreq_std_m, all.world_error_highfreq_std_m / 2.0);
}

TEST(PaperBarrel, SlipMakesTheWorldDrift) {
  const auto& all = metricsFor({});
  const auto& noslip = metricsFor({"noise.slip=false"});
  EXPECT_LE(noslip.drift_max_m, 1e-6);
  EXPECT_LE(noslip.world_error_lowfreq_rms_m, all.world_error_lowfreq_rms_m / 3.0);
  EXPECT_GE(all.drift_max_m, 0.02);
}

TEST(PaperBarrel, ServoLagMakesTheYawLag) {
  // With ideal servos only the 10 Hz sample-and-hold remains: the arm takes each goal one
  // cycle after it is logged. Servo lag and delay add the rest (0.3-0.5 cycles).
  const auto& ideal = metricsFor({"noise.servo=false"});
  const auto& all = metricsFor({});
  EXPECT_NEAR(ideal.yaw_lag_cycles, 1.0, 0.1);
  EXPECT_GE(all.yaw_lag_cycles, ideal.yaw_lag_cycles + 0.2);
}

TEST(PaperBarrel, AllSourcesOffKeepsTheStandoffWithinOneMillimetre) {
  const auto& m = metricsFor(kAllOff);
  EXPECT_LT(m.standoff_max_abs_m, 1e-3);
  EXPECT_LT(m.world_error_max_m, 1e-3);
}

// A run whose beam missed the object most of the time says so: the figures then describe a small
// part of the path (a box 0.21 m tall, below the plan's passes: 392 valid samples of 13158).
TEST(Session, TheSummaryWarnsWhenMostSamplesSawNoSurface) {
  const io::ScenarioConfig cfg;
  session::Metrics m;
  m.samples = 100;
  m.dropouts = 300;
  EXPECT_NE(session::summary(cfg, m).find("warning: 75 % of the samples saw no surface"),
            std::string::npos)
      << session::summary(cfg, m);
  // A third lost still warns, of the figures being of the others; a tenth does not.
  m.samples = 200;
  m.dropouts = 100;
  EXPECT_NE(session::summary(cfg, m).find("warning: 33 % of the samples saw no surface: the "
                                          "figures above are of the others"),
            std::string::npos)
      << session::summary(cfg, m);
  m.samples = 900;
  m.dropouts = 100;
  EXPECT_EQ(session::summary(cfg, m).find("warning"), std::string::npos)
      << session::summary(cfg, m);
}

// A mesh file far out, placed back at the origin: its 32-bit coordinates were read coarse (a
// 0.4 m box exported 500 km out, 0.375 m wide), and the run said nothing, its map's points lying
// near the origin. The run records the file's farthest coordinate and the summary says so.
TEST(Session, TheSummaryWarnsOfAMeshFileReadCoarse) {
  scene::TriangleMesh box = scene::makeBox(0.4, 0.4, 0.6);
  for (Eigen::Vector3d& v : box.vertices) v += Eigen::Vector3d(1e5, 0.0, 0.0);
  const std::string path = (surfmap_test::scratchDir("far_file") / "far.ply").string();
  scene::saveMesh(box, path);
  io::ScenarioConfig cfg = paperBarrel({"duration_s=0.5"});
  cfg.object.mesh = path;
  cfg.object.position_m = Eigen::Vector3d(-1e5, 0.0, 0.0);
  const session::Metrics m = session::simulate(cfg).metrics;
  EXPECT_NEAR(m.mesh_file_farthest_m, 1e5 + 0.2, 0.01);
  const std::string text = session::summary(cfg, m);
  EXPECT_NE(text.find("warning: the mesh file's coordinates reach 100000 m, where the reader's "
                      "32-bit floats are 7.81 mm apart"),
            std::string::npos)
      << text;
  // The committed drum: none.
  EXPECT_EQ(session::summary(paperBarrel(), metricsFor({})).find("mesh file's coordinates"),
            std::string::npos);
}

// The map controller counts its search and trims its stand-off in the scenario's controller
// cycles: at 300 Hz the sweep's second is 300 cycles and the trim's gain a thirtieth a cycle.
TEST(Session, TheMapControllerWorksInTheControllersCycles) {
  io::ScenarioConfig cfg;
  cfg.controller.rate_hz = 300.0;
  const control::MapControllerConfig fast = session::mapControllerConfig(cfg);
  EXPECT_DOUBLE_EQ(fast.cycle_s, 1.0 / 300.0);
  EXPECT_DOUBLE_EQ(fast.range_gain, cfg.map_control.range_gain / 30.0);
  EXPECT_DOUBLE_EQ(fast.D_g_m, cfg.controller.D_g_m);
  cfg.controller.rate_hz = 10.0;
  EXPECT_DOUBLE_EQ(session::mapControllerConfig(cfg).cycle_s, 0.1);
  EXPECT_DOUBLE_EQ(session::mapControllerConfig(cfg).range_gain, cfg.map_control.range_gain);
}

// A run folder's metrics.json records its object, and a continuing run's object is compared with
// it: the same mesh agrees, a copy scaled by 1 % (same counts) is told by its area and bounds, one
// moved by its bounds alone, a folder without the record (an older version's) has no answer, and a
// file that is not JSON is named.
TEST(Session, TheRecordedObjectTellsAnotherMeshAtTheSamePath) {
  io::ScenarioConfig cfg = paperBarrel();
  const scene::TriangleMesh placed = session::truthMesh(cfg);
  const std::string metrics = "{\"object\": " + session::objectJson(cfg, placed) + "}";
  EXPECT_EQ(session::objectDifference(metrics, placed), std::string());
  const scene::TriangleMesh larger =
      scene::transformed(placed, 1.01, Eigen::Isometry3d::Identity());
  const std::string why = session::objectDifference(metrics, larger).value_or("none");
  EXPECT_NE(why.find(" m² from ("), std::string::npos) << why;
  EXPECT_NE(why.find("then, "), std::string::npos) << why;
  // Moved, not changed: said as such.
  Eigen::Isometry3d moved = Eigen::Isometry3d::Identity();
  moved.translation() = Eigen::Vector3d(0.1, 0.0, 0.0);
  const std::string where =
      session::objectDifference(metrics, scene::transformed(placed, 1.0, moved)).value_or("none");
  EXPECT_EQ(where.rfind("placed differently: from (", 0), 0u) << where;
  EXPECT_FALSE(session::objectDifference("{\"seed\": 1}", larger).has_value());
  EXPECT_THROW(session::objectDifference("garbage", placed), std::runtime_error);
  EXPECT_NE(session::objectJson(cfg, placed).find(io::resolvePath(cfg, cfg.object.mesh)),
            std::string::npos);
}

// The map's 32-bit points are 0.12 mm apart past 1024 m: a surface that far out is said to carry
// that rounding (a run there had no word of it; evaluate warned of the same files).
TEST(Session, TheSummaryWarnsOfAFarSurfacesRounding) {
  const io::ScenarioConfig cfg;
  session::Metrics m;
  m.samples = 100;
  m.farthest_hit_m = 1000.0;  // 0.06 mm apart: said nothing
  EXPECT_EQ(session::summary(cfg, m).find("warning"), std::string::npos)
      << session::summary(cfg, m);
  m.farthest_hit_m = 2000.0;
  EXPECT_NE(session::summary(cfg, m).find("warning: the surface lies 2000 m from the world origin, "
                                          "where the map's 32-bit points are 0.12 mm apart"),
            std::string::npos)
      << session::summary(cfg, m);
}

// A map that refused every sample: said as such in the map's line (not "one scan line"), and its
// reconstruction as one that could not be made (it was left out of the summary and metrics.json).
TEST(Session, AnEmptyMapIsSaidAsSuch) {
  const io::ScenarioConfig cfg;
  const mapping::SurfaceMap map(cfg.map);
  const session::SurfaceProducts p = session::makeSurfaceProducts(map, cfg, nullptr, nullptr);
  EXPECT_TRUE(p.attempted);
  EXPECT_FALSE(p.ok);
  EXPECT_NE(session::surfaceProductsSummary(p).find(
                "reconstruction (afsr) failed: the map has no points"),
            std::string::npos)
      << session::surfaceProductsSummary(p);
  session::Metrics m;
  m.samples = 100;
  m.map_refused = 100;
  EXPECT_NE(session::summary(cfg, m).find("map: no points (100 refused: beyond map.max_range_m"),
            std::string::npos)
      << session::summary(cfg, m);
}

// Passes a metre apart, beyond the arm's reach, were clamped while the plan echoed them: the
// summary says which heights the beam met against those asked for.
TEST(Session, TheSummarySaysWhereTheCoverageWasNotReached) {
  const auto r = session::simulate(
      paperBarrel({"coverage.passes=2", "coverage.z_step_m=1", "reconstruction.enabled=false"}));
  EXPECT_NEAR(r.metrics.z_asked_hi_m - r.metrics.z_asked_lo_m, 1.0, 1e-9);
  EXPECT_LT(r.metrics.z_hit_hi_m - r.metrics.z_hit_lo_m, 0.5);
  const io::ScenarioConfig cfg;
  const std::string s = session::summary(cfg, r.metrics);
  EXPECT_NE(s.find("warning: the coverage asked for the beam at z "), std::string::npos) << s;
  // Reached: no word.
  session::Metrics m = r.metrics;
  m.z_hit_lo_m = m.z_asked_lo_m;
  m.z_hit_hi_m = m.z_asked_hi_m - 0.1;
  EXPECT_EQ(session::summary(cfg, m).find("the coverage asked"), std::string::npos);
}

// A share near 100 % is not rounded up to it: 3 samples of 10000 outside the band read "100 %".
TEST(Session, TheSummarysShareWithinTheBandIsNotRoundedToAll) {
  const io::ScenarioConfig cfg;
  session::Metrics m;
  const auto within = [&](double share) {
    m.standoff_within_20pct = share;
    const std::string s = session::summary(cfg, m);
    const std::size_t at = s.find(" % within");
    return at == std::string::npos
               ? s
               : s.substr(s.rfind(' ', at - 1) + 1, at - s.rfind(' ', at - 1) - 1);
  };
  EXPECT_EQ(within(1.0), "100");
  EXPECT_EQ(within(0.9997), "99.97");
  EXPECT_EQ(within(0.999999), "99.99");
  EXPECT_EQ(within(0.5), "50");
  EXPECT_EQ(within(0.00004), "0.01");
  EXPECT_EQ(within(0.005), "0.50");  // one sample in 200: fmt rounds 0.5 half to even, to "0"
  EXPECT_EQ(within(0.995), "99.50");
  EXPECT_EQ(within(0.0), "0");
}

// What was not measured is not printed as a value: a theta_s never fitted read "0.00 deg", and a
// lag searched only to 5 cycles read "5.00" at 300 Hz, where the servo's 100 ms is 30 cycles.
TEST(Session, TheSummarySaysWhatWasNotMeasured) {
  const io::ScenarioConfig cfg;
  session::Metrics m;
  m.normals_fitted = 0;
  m.yaw_lag_measured = false;
  std::string s = session::summary(cfg, m);
  EXPECT_NE(s.find("no line fit (theta_s never measured)"), std::string::npos) << s;
  EXPECT_NE(s.find("yaw lag not measured (the target never turned)"), std::string::npos) << s;
  m.normals_fitted = 10;
  m.yaw_lag_measured = true;
  m.yaw_lag_at_limit = true;
  m.yaw_lag_cycles = 5.0;
  s = session::summary(cfg, m);
  EXPECT_NE(s.find("theta_s high-frequency 0.00 deg"), std::string::npos) << s;
  EXPECT_NE(s.find("yaw lag at least 5.00 cycles of 10 Hz"), std::string::npos) << s;

  const auto fast = session::simulate(
      paperBarrel({"duration_s=12", "controller.rate_hz=300", "reconstruction.enabled=false"}));
  EXPECT_GT(fast.metrics.yaw_lag_cycles, 20.0);  // ~0.14 s of 300 Hz cycles
  EXPECT_FALSE(fast.metrics.yaw_lag_at_limit);
  EXPECT_TRUE(fast.metrics.yaw_lag_measured);
  EXPECT_TRUE(fast.metrics.yaw_followed);
  // An arm held still by its joint speed limit has no lag behind a target it never followed (it
  // read "4.60 cycles").
  const auto held = session::simulate(paperBarrel(
      {"duration_s=5", "ik.max_joint_speed_rad_s=1e-9", "reconstruction.enabled=false"}));
  EXPECT_FALSE(held.metrics.yaw_followed);
  EXPECT_FALSE(held.metrics.yaw_lag_measured);
  m.yaw_lag_measured = false;
  m.yaw_followed = false;
  s = session::summary(cfg, m);
  EXPECT_NE(s.find("yaw lag not measured (the arm's yaw did not follow its target)"),
            std::string::npos)
      << s;
  EXPECT_EQ(nlohmann::json::parse(session::metricsJson(cfg, held.metrics))["yaw_followed"], false);
  m.yaw_followed = true;  // a target that never turned: nothing to have followed
  EXPECT_TRUE(nlohmann::json::parse(session::metricsJson(cfg, m))["yaw_followed"].is_null());
  // A lag found on few shared instants (a 12 Hz log shares 2 Hz with the 10 Hz controller) says so.
  m.yaw_lag_measured = true;
  m.yaw_lag_at_limit = false;
  m.yaw_lag_cycles = 1.7;
  io::ScenarioConfig twelve = cfg;
  twelve.rates.log_hz = 12.0;
  EXPECT_NE(session::summary(twelve, m).find(
                "yaw lag 1.70 cycles of 10 Hz (found on the 2 Hz of instants the 12 Hz log shares"),
            std::string::npos)
      << session::summary(twelve, m);
  EXPECT_EQ(session::summary(cfg, m).find("instants the"), std::string::npos);
}

TEST(Session, EveryRateRunsAsOftenAsItShould) {
  const auto cfg = paperBarrel({"duration_s=5"});
  const auto r = session::simulate(cfg);
  EXPECT_EQ(r.log.rows(), 51u);                            // 10 Hz over 5 s, both ends
  EXPECT_EQ(r.metrics.samples + r.metrics.dropouts, 501);  // 100 Hz
  EXPECT_EQ(r.metrics.cycles, 51);
}

// log.csv's range_trim_m: the map controller's stand-off trim, moving within its bound in map
// mode, and 0 where nothing trims (the paper's controller, or map.range_gain=0).
TEST(Session, TheLogRecordsTheMapControllersStandoffTrim) {
  auto trims = [](const std::vector<std::string>& overrides) {
    const auto r = session::simulate(paperBarrel(overrides));
    const int col = r.log.columnIndex("range_trim_m");
    EXPECT_GE(col, 0);
    std::vector<double> v;
    for (size_t i = 0; col >= 0 && i < r.log.rows(); ++i) v.push_back(r.log.row(i)[col]);
    return v;
  };
  const auto map = trims({"duration_s=6", "mode=map"});
  ASSERT_FALSE(map.empty());
  EXPECT_TRUE(std::any_of(map.begin(), map.end(), [](double t) { return t != 0.0; }));
  EXPECT_TRUE(std::all_of(map.begin(), map.end(), [](double t) { return std::abs(t) <= 0.02; }));
  for (const auto& v :
       {trims({"duration_s=6"}), trims({"duration_s=6", "mode=map", "map.range_gain=0"})}) {
    EXPECT_TRUE(std::all_of(v.begin(), v.end(), [](double t) { return t == 0.0; }));
  }
}

TEST(Session, SameSeedSameBytesOtherSeedOtherBytes) {
  const auto a = session::simulate(paperBarrel({"duration_s=6"})).log.str();
  const auto b = session::simulate(paperBarrel({"duration_s=6"})).log.str();
  const auto c = session::simulate(paperBarrel({"duration_s=6", "seed=2"})).log.str();
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

TEST(Session, ObjectOutOfReachIsAnError) {
  try {
    session::simulate(paperBarrel({"object.position_m=[6, 6, 0]"}));
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("out of the arm's reach"), std::string::npos) << e.what();
  }
}

TEST(Session, SurfaceNeverSeenIsAnError) {
  try {
    session::simulate(paperBarrel({"object.position_m=[-1.33, 0.95, 0]", "duration_s=4"}));
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("never saw the surface"), std::string::npos) << e.what();
  }
}

TEST(Session, AnyMeshFormatWithScaleAndPose) {
  // The drum at half size as binary glTF, scaled back up by 2 and moved 0.5 m along x with the
  // robot and its arc: the run must see the same surface as the committed PLY at the origin.
  const std::string glb = (surfmap_test::scratchRoot() / "half_barrel.glb").string();
  scene::saveMesh(scene::makeBarrel(0.143, 0.4255), glb);
  const auto moved = session::simulate(
      paperBarrel({"object.mesh=" + glb, "object.scale=2", "object.position_m=[0.5, 0, 0]",
                   "robot.start.x_m=-1.404", "trajectory.center_m=[0.5, 0]", "noise.slip=false",
                   "duration_s=8"}));
  const auto plain = session::simulate(paperBarrel({"noise.slip=false", "duration_s=8"}));
  EXPECT_EQ(moved.metrics.samples, plain.metrics.samples);
  EXPECT_NEAR(moved.metrics.standoff_rms_m, plain.metrics.standoff_rms_m, 5e-5);
  EXPECT_LT(moved.metrics.world_error_mean_m, 1e-3);
  // And rotated: a drum lying on its side is another surface entirely; 90 degrees about z is not.
  const auto turned = session::simulate(
      paperBarrel({"object.rpy_deg=[0, 0, 90]", "noise.slip=false", "duration_s=8"}));
  EXPECT_NEAR(turned.metrics.standoff_rms_m, plain.metrics.standoff_rms_m, 5e-5);
}

namespace {

io::ScenarioConfig scenario(const std::string& name, const std::vector<std::string>& overrides) {
  auto c = io::loadScenario(SURFMAP_SOURCE_DIR "/datasets/scenarios/" + name + ".yaml");
  io::applyOverrides(c, overrides);
  return c;
}

// As metricsFor, for any committed scenario.
const session::Metrics& scenarioMetrics(const std::string& name,
                                        const std::vector<std::string>& overrides = {}) {
  static std::map<std::pair<std::string, std::vector<std::string>>, session::Metrics> cache;
  const auto key = std::make_pair(name, overrides);
  auto it = cache.find(key);
  if (it == cache.end())
    it = cache.emplace(key, session::simulate(scenario(name, overrides)).metrics).first;
  return it->second;
}

double validShare(const session::Metrics& m) {
  return static_cast<double>(m.samples) / static_cast<double>(m.samples + m.dropouts);
}

}  // namespace

// concave.yaml: the inside of the r 0.6 m wall, the platform turning about its axis. The
// normal does not turn in the platform frame there, so the paper's loop holds D as on the drum.
TEST(ConcaveWall, FollowsTheInsideOfTheArcWithTheDefaultNoise) {
  const auto& m = scenarioMetrics("concave");
  // Measured: 1405 valid, 0 dropouts over 14 s. A start or sweep off the wall loses returns.
  EXPECT_GE(validShare(m), 0.9);
  // Measured RMS 0.34 mm, peak 1.1 mm: bounds about 3x and 3x.
  EXPECT_LT(m.standoff_rms_m, 1.0e-3);
  EXPECT_LT(m.standoff_max_abs_m, 3.0e-3);
  // World points vs the mesh: measured mean 3.1 mm, max 8.2 mm, nearly all from the 53 mm of
  // undetected slip drift; 2.5x and 2x. A wrong radius (e.g. the points on the 0.62 m back face
  // or the wall misplaced) would put them centimetres off.
  EXPECT_LT(m.world_error_mean_m, 8.0e-3);
  EXPECT_LT(m.world_error_max_m, 16.0e-3);
}

TEST(ConcaveWall, AllSourcesOffKeepsTheStandoffWithinOneMillimetre) {
  const auto& m = scenarioMetrics("concave", kAllOff);
  // Measured: standoff peak 0.11 mm, world points at most 0.046 mm off the r 0.6 m face, so
  // the start pose and the arc centre put the surface at D_g and the points on the radius.
  EXPECT_GE(validShare(m), 0.9);
  EXPECT_LT(m.standoff_max_abs_m, 1e-3);
  EXPECT_LT(m.world_error_max_m, 1e-3);
  // Measured 1.1 deg: only the lag of the 10-point chord behind the newest point remains
  // (half the 17 mm it spans at 0.6 m is 0.8 deg). 3 deg: a beam not radial would exceed it.
  EXPECT_LT(m.orientation_max_deg, 3.0);
}

// box.yaml: past the edge at (-0.3, -0.2) the normal jumps 90 deg, and theta_c may turn only
// delta = 0.01 rad per cycle (5.7 deg/s), so the beam reaches the next face far off its normal.
TEST(Box, TheBeamLagsTheNinetyDegreeTurnAtTheEdge) {
  // The first 5 s: the hit has not passed the edge yet (it does at 5.4-5.5 s; at 5.0 s it is
  // at y = -0.177 m, 23 mm before it). Measured: max 16.7 deg, mean 7.0 deg, from the mu filter
  // and the delta bound while the platform turns at 8.8 deg/s.
  const auto& face = scenarioMetrics("box", {"duration_s=5.0"});
  EXPECT_EQ(face.dropouts, 0);
  EXPECT_LT(face.orientation_max_deg, 25.0);
  EXPECT_LT(face.orientation_mean_deg, 10.0);
  // The whole run. Measured max 72.1 deg, right after the edge, i.e. 90 deg less the 17 deg
  // the beam had lagged towards the next face; > 45 deg is well above anything on the face.
  const auto& all = scenarioMetrics("box");
  EXPECT_GT(all.orientation_max_deg, 45.0);
  // It stays below the sensor's 75 deg grazing limit, so the surface is not lost at the edge:
  // measured 2063 valid, 0 dropouts. At speed 0.22 m/s the beam lags less, meets the next face
  // beyond 75 deg and loses 2 s (9 %) of returns, which 98 % catches.
  EXPECT_GE(validShare(all), 0.98);
  // The jump reaches the standoff too: measured peak 27.5 mm (27 % of D_g) against 5.0 mm on
  // the face (duration 5 s).
  EXPECT_GT(all.standoff_max_abs_m, 2.0 * face.standoff_max_abs_m);
}

namespace {

io::ScenarioConfig sphereByMesh(const std::vector<std::string>& overrides = {}) {
  auto c = session::planForMesh(SURFMAP_SOURCE_DIR "/meshes/sphere.ply", paperBarrel());
  io::applyOverrides(c, overrides);
  return c;
}

}  // namespace

// `surfmap run --mesh meshes/sphere.ply`: the planned session maps and follows the sphere.
TEST(MapMode, FollowsTheSphereThatThePaperModeCannot) {
  const auto map = session::simulate(sphereByMesh()).metrics;
  const auto paper = session::simulate(sphereByMesh({"mode=paper"})).metrics;
  // The map drives the arm most of the time (measured 984 of 1316 cycles, seed 1).
  EXPECT_GE(map.map_cycles_used, map.cycles / 2);
  // Off the equator the paper's level beam meets the sphere obliquely (measured 21.5 deg RMS);
  // the map's 3-D normal keeps the beam near the normal (measured 3.8 deg).
  EXPECT_GE(paper.orientation_rms_deg, 15.0);
  EXPECT_LE(map.orientation_rms_deg, 8.0);
  // Stand-off with default noise: measured 0.54 mm RMS (paper mode 5.9 mm).
  EXPECT_LT(map.standoff_rms_m, 2e-3);
  EXPECT_LT(map.standoff_rms_m, paper.standoff_rms_m / 2.0);
}

TEST(MapMode, TheSweptRegionIsWhereTheBeamTrulyHit) {
  // The reconstruction is scored on the truth the beam scanned: the true hit of every sample the
  // map took, which lies on the mesh, not the map's own points, which carry the odometry's drift
  // (5 cm by the end here). Marked by those, the region shrank to where the drifted points
  // happened to cross the truth, and the sphere's 4 mm accuracy came with 0.86 mm completeness.
  const io::ScenarioConfig c = sphereByMesh({"duration_s=15"});
  const auto r = session::simulate(c);
  ASSERT_EQ(r.swept_world.size(), r.map->size());
  const scene::Scene truth(r.truth_world);
  double farthest = 0.0;
  for (const Eigen::Vector3d& p : r.swept_world) farthest = std::max(farthest, truth.distance(p));
  EXPECT_LT(farthest, 1e-9);
  r.map->estimateNormals();
  const session::SurfaceProducts p =
      session::makeSurfaceProducts(*r.map, c, &r.truth_world, &r.swept_world);
  ASSERT_TRUE(p.evaluation && p.evaluation->swept && p.evaluation->swept->hasTruthSide());
  // The mesh lies as far from the scanned truth as the truth from it (measured 3.9 and 5.6 mm).
  EXPECT_GT(p.evaluation->swept->completeness_m, 0.5 * p.evaluation->swept->accuracy_m);
  EXPECT_NE(session::surfaceProductsJson(p, c).find("\"swept_by\": \"true_hits\""),
            std::string::npos);
  // Marked by the map's own points instead, the summary says so.
  const session::SurfaceProducts own = session::makeSurfaceProducts(*r.map, c, &r.truth_world);
  EXPECT_NE(session::surfaceProductsSummary(own).find("marked by the map's points"),
            std::string::npos);
  EXPECT_NE(session::surfaceProductsJson(own, c).find("\"swept_by\": \"map_points\""),
            std::string::npos);

  // A truth too large for its samples is sampled more coarsely, and said so: the sphere's 1.13 m²
  // held in 20000 samples instead of 1e5 per m²; the mesh is sampled as before.
  EXPECT_FALSE(p.sample_density_lowered);
  EXPECT_DOUBLE_EQ(p.sample_density_per_m2, c.evaluation.sample_density_per_m2);
  const session::SurfaceProducts coarse =
      session::makeSurfaceProducts(*r.map, c, &r.truth_world, &r.swept_world, 0, 2e4);
  ASSERT_TRUE(coarse.evaluation);
  EXPECT_TRUE(coarse.sample_density_lowered);
  EXPECT_NEAR(coarse.sample_density_per_m2 * coarse.evaluation->truth_area_m2, 2e4, 1e-6);
  EXPECT_NEAR(static_cast<double>(coarse.evaluation->unrestricted.truth_samples), 2e4, 1.0);
  EXPECT_NE(session::surfaceProductsSummary(coarse).find("lowered from "
                                                         "evaluation.sample_density_per_m2"),
            std::string::npos);
  // The mesh keeps its density: as many samples as unlowered.
  EXPECT_EQ(coarse.evaluation->unrestricted.reconstruction_samples,
            p.evaluation->unrestricted.reconstruction_samples);
  const auto json = nlohmann::json::parse(session::surfaceProductsJson(coarse, c));
  EXPECT_DOUBLE_EQ(json["metrics"]["config"]["truth_sample_density_per_m2"].get<double>(),
                   coarse.sample_density_per_m2);
  EXPECT_DOUBLE_EQ(json["metrics"]["config"]["sample_density_per_m2"].get<double>(),
                   c.evaluation.sample_density_per_m2);
  EXPECT_TRUE(json["sample_density_lowered"].get<bool>());
}

TEST(MapMode, SphereWithNoiseOffStaysWithinTwoMillimetres) {
  const auto m = session::simulate(sphereByMesh(kAllOff)).metrics;
  EXPECT_LT(m.standoff_rms_m, 2e-3);     // measured 0.49 mm
  EXPECT_LT(m.map_normal_rms_deg, 4.0);  // measured 2.1 deg against the mesh's normals
  EXPECT_EQ(m.map_refused, 0);
}

TEST(MapMode, MapNormalIsQuieterThanTheLineFitOnTheBarrel) {
  // paper_barrel under the map controller, with a z raster so the map sees patches. The line
  // fit's scatter is the paper's Fig. 3; the map, fed by every pass, at least halves it.
  const std::vector<std::string> raster = {"mode=map", "map.normal_radius_m=0.02",
                                           "coverage.raster_amplitude_m=0.02",
                                           "coverage.raster_period_s=0.6", "duration_s=15"};
  const auto m = metricsFor(raster);
  EXPECT_GE(m.map_cycles_used, m.cycles / 2);
  EXPECT_LE(m.map_normal_highfreq_std_deg, m.theta_s_highfreq_std_deg / 2.0);
}

namespace {

// barrel_band.yaml with the overrides: 8 stacked passes of the paper's arc, 248 s simulated.
session::Metrics band(const std::vector<std::string>& overrides) {
  auto c = io::loadScenario(SURFMAP_SOURCE_DIR "/datasets/scenarios/barrel_band.yaml");
  io::applyOverrides(c, overrides);
  io::validate(c);
  return session::simulate(c).metrics;
}

}  // namespace

// barrel_band: 8 stacked passes 3 mm apart over 248 s, with 11 cm of slip drift. Each pass lies
// off the earlier ones by the drift in between, and a plane fitted across them tilts. Measured,
// seed 1, fitted to every point (map.max_age_s = 0): the map's normal 36.0 deg off the drum's,
// the beam 25.0 deg, the stand-off 1.79 mm RMS against the paper mode's 0.45 mm. Fitted to the
// last 5 s (the default): 2.0 deg, 8.3 deg and 0.31 mm; the map's plane answers where the recent
// track is a patch (the turns) and its scan line's normal steers most of the rest.
TEST(MapMode, RecentPointsOnlyKeepTheDriftFromTiltingTheBandsNormal) {
  const auto recent = band({});
  const auto all = band({"map.max_age_s=0"});
  const auto paper = band({"mode=paper"});
  EXPECT_GT(recent.map_cycles_used, 0);
  EXPECT_LT(recent.map_normal_rms_deg, 8.0);
  EXPECT_GT(all.map_normal_rms_deg, 20.0);
  EXPECT_LT(recent.orientation_rms_deg, all.orientation_rms_deg / 2.0);
  EXPECT_LT(recent.standoff_rms_m, paper.standoff_rms_m);
  EXPECT_GT(all.standoff_rms_m, paper.standoff_rms_m);
}

// Issue 3 asks the map mode to halve paper_barrel's normal noise and stand-off RMS. On one level
// pass the map has no plane, but it has the scan line's normal across the track from its
// neighbours within 2 cm (LocalSurface::line_normal_world), which replaces the line fit of the
// last M samples and runs through the paper's filters: measured, seed 1, the normal's
// high-frequency scatter 1.28 against the paper's 4.03 deg (seeds 2-4: 0.32-0.37 of it), the beam
// 0.97 against 1.24 deg off the normal. The goal aims at the cycle's mean hit along the normal,
// which averages the arm's compliance at each hit: 0.28 against the paper's 0.36 mm (0.32 when it
// aimed at the last hit alone). Halving the stand-off is out of reach: with the true surface
// point as the aim it is still 0.25 mm (README, "The map controller, measured").
TEST(MapMode, TheScanLinesNormalHalvesTheBarrelsNormalNoise) {
  const auto& map = metricsFor({"mode=map"});
  const auto& paper = metricsFor({});
  EXPECT_EQ(map.map_cycles_used, map.map_line_cycles);  // no plane on one level pass
  EXPECT_GE(map.map_line_cycles, map.cycles * 8 / 10);
  EXPECT_LE(map.map_normal_highfreq_std_deg, paper.theta_s_highfreq_std_deg / 2.0);
  EXPECT_LT(map.map_normal_rms_deg, paper.normal_theta_s_rms_deg / 2.0);
  EXPECT_LT(map.orientation_rms_deg, paper.orientation_rms_deg);
  EXPECT_LT(map.standoff_rms_m, 0.85 * paper.standoff_rms_m);
}

// A 0.4 m box 2 km out was told "a mesh in millimetres? --set object.scale=0.001", which would
// make it 0.4 mm: an object of a size the map holds is to be moved, not shrunk.
TEST(Planner, AnObjectFarOutIsToldToBeMovedNotShrunk) {
  scene::TriangleMesh box = scene::makeBox(0.4, 0.4, 0.6);
  for (Eigen::Vector3d& v : box.vertices) v += Eigen::Vector3d(2000.0, 0.0, 0.0);
  const std::string path = (surfmap_test::scratchDir("far_box") / "far.ply").string();
  scene::saveMesh(box, path);
  try {
    session::planForMesh(path, paperBarrel());
    FAIL() << "planned";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("place it near the origin with object.position_m"), std::string::npos) << m;
    EXPECT_EQ(m.find("object.scale=0.001"), std::string::npos) << m;
  }
}

TEST(Planner, PutsTheSensorAtTheDesiredDistanceAndKeepsTheWheelsWithinTheirLimit) {
  const auto c = sphereByMesh();
  EXPECT_EQ(c.mode, "map");
  EXPECT_EQ(c.name, "sphere");
  EXPECT_DOUBLE_EQ(c.trajectory.sweep_deg, 360.0);
  EXPECT_EQ(c.coverage.passes, 3);
  // The first 0.5 s: the platform still at its start, the sensor at D_g from the sphere.
  const auto r = session::simulate(sphereByMesh(
      {"duration_s=0.5", "noise.sensor=false", "noise.compliance=false", "noise.backlash=false"}));
  EXPECT_NEAR(r.metrics.standoff_mean_m, 0.0, 1e-3);
  EXPECT_EQ(r.metrics.dropouts, 0);
  // No wheel above 80 % of its limit at the planned speed.
  for (const auto& w : c.platform.wheel_positions_m) {
    const Eigen::Vector2d p = transformPoint(c.robot.start_world, w);
    const double r_start = std::hypot(c.robot.start_world.x - c.trajectory.center_m.x(),
                                      c.robot.start_world.y - c.trajectory.center_m.y());
    EXPECT_LE(c.trajectory.speed_mps * (p - c.trajectory.center_m).norm() / r_start,
              0.8 * c.platform.max_wheel_speed_mps + 1e-9);
  }
  EXPECT_THROW(session::planForMesh("/nonexistent.ply", paperBarrel()), std::runtime_error);
}

TEST(Replay, ASimulatedLogsTrueHitsMarkTheSweptRegionAsTheLiveRunDid) {
  // Logged at the clock's rate, the log holds each sample the map took once, with its true hit.
  const io::ScenarioConfig c = paperBarrel({"duration_s=3", "rates.log_hz=300"});
  const session::RunResult live = session::simulate(c);
  const session::ReplayResult again = session::replayLog(live.log, "log.csv", c, nullptr);
  ASSERT_EQ(again.swept_world.size(), live.swept_world.size());
  ASSERT_GT(live.swept_world.size(), 200u);
  double worst = 0.0;
  for (std::size_t i = 0; i < live.swept_world.size(); ++i)
    worst = std::max(worst, (again.swept_world[i] - live.swept_world[i]).norm());
  EXPECT_LT(worst, 1e-8);  // the log's 10 significant digits
  // A row whose true hit is nan (edited by hand) loses that sample's mark only.
  io::CsvTable edited(live.log.columns());
  const int col = live.log.columnIndex("true_xs_m");
  bool done = false;
  for (std::size_t i = 0; i < live.log.rows(); ++i) {
    std::vector<double> row = live.log.row(i);
    if (!done && i > live.log.rows() / 2 && std::isfinite(row[static_cast<std::size_t>(col)]) &&
        std::isfinite(row[static_cast<std::size_t>(live.log.columnIndex("beam_x"))])) {
      row[static_cast<std::size_t>(col)] = std::nan("");
      done = true;
    }
    edited.addRow(row);
  }
  ASSERT_TRUE(done);
  EXPECT_EQ(session::replayLog(edited, "log.csv", c, nullptr).swept_world.size(),
            live.swept_world.size() - 1);
}

// Replay puts each logged sample at origin + D * beam and scores what it rebuilt.
TEST(Replay, PointsComeFromOriginBeamAndDistance) {
  io::CsvTable log(session::replayColumns());
  const double nan = std::nan("");
  // Three samples 1 mm apart along a wall at x = 0.1, and one row without a return.
  log.addRow({0.00, 0.10, 0.0, 0.000, 0.5, 1.0, 0.0, 0.0});
  log.addRow({0.01, 0.10, 0.0, 0.001, 0.5, 1.0, 0.0, 0.0});
  log.addRow({0.02, nan, nan, nan, nan, nan, nan, nan});
  log.addRow({0.03, 0.11, -0.01, 0.002, 0.5, 1.0, 0.0, 0.0});
  io::ScenarioConfig cfg;
  cfg.controller.D_g_m = 0.1;
  const session::ReplayResult r = session::replayLog(log, "hand.csv", cfg, nullptr);
  EXPECT_EQ(r.metrics.rows, 4);
  EXPECT_EQ(r.metrics.samples, 3);
  EXPECT_EQ(r.metrics.dropouts, 1);
  EXPECT_FALSE(r.metrics.scored);
  EXPECT_TRUE(r.swept_world.empty());  // no true_* columns: scored on the map's points
  EXPECT_NEAR(r.metrics.standoff_max_abs_m, 0.01, 1e-12);
  EXPECT_NEAR(r.metrics.standoff_rms_m, 0.01 / std::sqrt(3.0), 1e-12);
  const std::vector<Eigen::Vector3d> points = r.map->points();
  ASSERT_EQ(points.size(), 3u);
  for (const Eigen::Vector3d& p : points) EXPECT_NEAR(p.x(), 0.1, 1e-7);
  EXPECT_NEAR(points[1].y(), 0.001, 1e-7);

  // Scored against a wall at x = 0.1 + 1 mm: every point is 1 mm off.
  scene::TriangleMesh wall;
  wall.vertices = {{0.101, -1, -1}, {0.101, 1, -1}, {0.101, 1, 2}, {0.101, -1, 2}};
  wall.faces = {{0, 2, 1}, {0, 3, 2}};
  const session::ReplayResult s = session::replayLog(log, "hand.csv", cfg, &wall);
  EXPECT_TRUE(s.metrics.scored);
  EXPECT_NEAR(s.metrics.world_error_mean_m, 0.001, 1e-6);

  // A robot's "no return" distance beyond the map's range (5000, 1e300) is refused by the map and
  // left out of the stand-off (it made the RMS inf); a distance held from an earlier row (a nan
  // beam, whatever the sensor columns hold) is no new sample.
  io::CsvTable odd = log;
  odd.addRow({0.04, 5000.0, 0.0, 0.002, 0.5, 1.0, 0.0, 0.0});
  odd.addRow({0.05, 1e300, 0.0, 0.002, 0.5, 1.0, 0.0, 0.0});
  odd.addRow({0.06, 0.1, 0.0, 0.002, 0.5, nan, nan, nan});
  const session::ReplayResult o = session::replayLog(odd, "odd.csv", cfg, nullptr);
  EXPECT_EQ(o.metrics.samples, 5);
  EXPECT_EQ(o.metrics.map_refused, 2);
  EXPECT_EQ(o.metrics.map_points, 3);
  EXPECT_NEAR(o.metrics.standoff_rms_m, 0.01 / std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(o.metrics.standoff_max_abs_m, 0.01, 1e-12);

  // Every beam empty: the beams are what is missing, not the distances.
  io::CsvTable beamless(session::replayColumns());
  beamless.addRow({0.00, 0.10, 0.0, 0.0, 0.5, nan, nan, nan});
  beamless.addRow({0.01, 0.10, 0.0, 0.0, 0.5, nan, nan, nan});
  try {
    session::replayLog(beamless, "beamless.csv", cfg, nullptr);
    ADD_FAILURE() << "a log without beams was replayed";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("none of its 2 rows with a distance has a beam"),
              std::string::npos)
        << e.what();
  }

  // A column missing or a beam that is not unit length is named.
  io::CsvTable cut({"t_s", "D_m"});
  cut.addRow({0.0, 0.1});
  EXPECT_THROW(session::replayLog(cut, "cut.csv", cfg, nullptr), std::runtime_error);
  io::CsvTable bent(session::replayColumns());
  bent.addRow({0.0, 0.1, 0.0, 0.0, 0.5, 2.0, 0.0, 0.0});
  try {
    session::replayLog(bent, "bent.csv", cfg, nullptr);
    ADD_FAILURE() << "a beam of length 2 was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("unit vector"), std::string::npos) << e.what();
  }
  // Rows out of time order, and a pass that is not a whole number, are not one session's log.
  std::vector<std::string> with_pass = session::replayColumns();
  with_pass.push_back("pass");
  io::CsvTable back(with_pass), half(with_pass), none(with_pass), endless(with_pass),
      far(with_pass), blank(with_pass);
  back.addRow({0.1, 0.1, 0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0});
  back.addRow({0.0, 0.1, 0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0});
  half.addRow({0.0, 0.1, 0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 1.5});
  // A robot's "no return" as -1, and a time that is not one, are named as what they are.
  none.addRow({0.0, -1.0, 0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0});
  endless.addRow({std::numeric_limits<double>::infinity(), 0.1, 0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0});
  far.addRow({0.0, 0.1, 0.0, 0.0, 0.5, 1.0, 0.0, 0.0, std::numeric_limits<double>::infinity()});
  // An empty pass cell is the pass of the row before (0 before any): a cell lost from passes 1 and
  // 2 made a third pass 0.
  blank.addRow({0.0, 0.1, 0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 1.0});
  blank.addRow({0.01, 0.1, 0.0, 0.001, 0.5, 1.0, 0.0, 0.0, nan});
  blank.addRow({0.02, 0.1, 0.0, 0.002, 0.5, 1.0, 0.0, 0.0, 2.0});
  EXPECT_EQ(session::replayLog(blank, "log.csv", cfg, nullptr).metrics.passes, 2);
  // A pass that is not one is refused on a dropout's row too.
  io::CsvTable dropped(with_pass);
  dropped.addRow({0.0, nan, nan, nan, nan, nan, nan, nan, -3.0});
  for (const auto& [table, why] :
       {std::pair{&back, "row 2: t_s goes back in time"},
        {&half, "row 1: pass must be a whole"},
        {&far, "row 1: pass must be a whole number in [0, 1e6], got inf"},
        {&dropped, "row 1: pass must be a whole number in [0, 1e6], got -3"},
        {&none, "holds no range sample (every D_m is nan, zero or negative"},
        {&endless, "row 1: t_s is infinite"}}) {
    try {
      session::replayLog(*table, "log.csv", cfg, nullptr);
      ADD_FAILURE() << why;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
  }
}

// map.register on barrel_band: 8 passes of the same 120 deg arc, 11 cm of slip drift over 248 s.
// Each pass is aligned to the ones before it, so it lands on them instead of beside them.
TEST(Registration, PassesLandOnTheMapInsteadOfBesideIt) {
  const auto off = band({});
  const auto on = band({"map.register=true"});
  // Measured, seed 1: world points 15.42 mm off the drum on average without, 12.46 mm with; 71
  // corrections taken of 160 tried, the taken ones' point-to-plane RMS 2.52 -> 0.77 mm on
  // average. Seeds 3, 4 and 6 gain, 2 and 5 barely move (README, Registration).
  EXPECT_EQ(off.registration_updates, 0);
  EXPECT_GT(on.registration_updates, 50);
  // Some steps are refused: they would not lower the residual by map.register_min_improvement.
  EXPECT_GT(on.registration_attempts, on.registration_updates);
  EXPECT_EQ(off.registration_attempts, 0);
  EXPECT_LT(on.world_error_mean_m, 0.9 * off.world_error_mean_m);
  EXPECT_LT(on.registration_rms_after_m, 1.5e-3);
  // The odometry is what it was: registration moves the map, not the robot's estimate of itself.
  EXPECT_DOUBLE_EQ(on.drift_final_m, off.drift_final_m);
}

// The advancing front breaks some ties by handle address, and its forked worker inherits the
// parent's heap: without a heap of its own, 30 s of the sphere meshed into 5168 or 5170 faces
// depending on what the process had allocated before. Now the same points give the same bytes.
TEST(Reconstruction, TheSpheresMeshDoesNotDependOnThePrecedingHeap) {
  const auto r = session::simulate(sphereByMesh({"duration_s=30"}));
  r.map->estimateNormals();
  std::size_t dropped = 0;
  const reconstruction::OrientedPoints points = session::orientedPoints(*r.map, dropped);
  const auto first =
      reconstruction::reconstruct(points, reconstruction::Method::AdvancingFront, {});
  ASSERT_TRUE(first.ok) << first.message;
  std::vector<std::vector<char>> kept;
  for (int round = 0; round < 4; ++round) {
    std::mt19937 rng(round);  // fragment the heap: blocks of many sizes, every other one kept
    for (int i = 0; i < 20000; ++i) {
      std::vector<char> block(16 + rng() % 4000);
      if (i % 2) kept.push_back(std::move(block));
    }
    const auto again =
        reconstruction::reconstruct(points, reconstruction::Method::AdvancingFront, {});
    EXPECT_EQ(again.mesh.faces, first.mesh.faces) << "round " << round;
    EXPECT_EQ(again.mesh.vertices, first.mesh.vertices) << "round " << round;
  }
}

// The paper's "systematic experiments for the optimum" of M, mu and delta
// (datasets/bench/controller_params.yaml): on the box's edge, where the normal jumps by 90 deg,
// the paper's rate bound delta = 0.01 rad a cycle holds the beam ~30 deg off the normal; 0.02
// lets it follow the edge, and costs the drum nothing. Measured, seeds 1 and 2: box 31.2 / 30.4
// deg with 0.01, 7.2 / 10.3 with 0.02; drum 1.23 / 1.47 and 1.24 / 1.48.
TEST(ControllerParams, ALooserRateBoundFollowsTheBoxEdge) {
  auto orientation = [](const std::string& scenario, const std::string& delta, int seed) {
    auto c = io::loadScenario(SURFMAP_SOURCE_DIR "/datasets/scenarios/" + scenario + ".yaml");
    io::applyOverrides(c, {"controller.delta_rad=" + delta, "seed=" + std::to_string(seed)});
    return session::simulate(c).metrics.orientation_rms_deg;
  };
  for (int seed : {1, 2}) {
    SCOPED_TRACE(seed);
    EXPECT_LT(orientation("box", "0.02", seed), orientation("box", "0.01", seed) / 2.0);
    EXPECT_LT(orientation("paper_barrel", "0.02", seed),
              orientation("paper_barrel", "0.01", seed) + 0.1);
  }
}

TEST(Session, RunSaysEachStepAfterTheSimulation) {
  // What the terminal shows once the progress bar is full: the comparison run only for a mode
  // other than the paper's, the reconstruction only when it is on.
  const auto stages = [](const std::vector<std::string>& overrides) {
    std::vector<std::string> said;
    const std::string out = (surfmap_test::scratchRoot() / "stages").string();
    session::run(paperBarrel(overrides), out, true, {},
                 [&said](const std::string& what) { said.push_back(what); });
    return said;
  };
  const std::vector<std::string> paper = stages({"duration_s=3"});
  ASSERT_EQ(paper.size(), 3u);
  EXPECT_EQ(paper[0].rfind("the map's normals, ", 0), 0u) << paper[0];
  EXPECT_EQ(paper[1], "reconstructing (afsr) and scoring against the truth");
  EXPECT_EQ(paper[2], "writing the run folder and figures");
  const std::vector<std::string> map =
      stages({"duration_s=3", "mode=map", "reconstruction.enabled=false"});
  ASSERT_EQ(map.size(), 3u);
  EXPECT_EQ(map[0], "the same run under the paper's controller, to compare");
  EXPECT_EQ(map[2], "writing the run folder and figures");
}
