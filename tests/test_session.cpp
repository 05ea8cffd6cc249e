// End to end: the paper's barrel experiment and what each error source does.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "surfmap/io/scenario.hpp"
#include "surfmap/scene/mesh.hpp"
#include "surfmap/scene/shapes.hpp"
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

TEST(Session, EveryRateRunsAsOftenAsItShould) {
  const auto cfg = paperBarrel({"duration_s=5"});
  const auto r = session::simulate(cfg);
  EXPECT_EQ(r.log.rows(), 51u);                             // 10 Hz over 5 s, both ends
  EXPECT_EQ(r.metrics.samples + r.metrics.dropouts, 501);   // 100 Hz
  EXPECT_EQ(r.metrics.cycles, 51);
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
  const std::string glb = (std::filesystem::temp_directory_path() / "surfmap_half_barrel.glb").string();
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
  const auto turned = session::simulate(paperBarrel({"object.rpy_deg=[0, 0, 90]", "noise.slip=false",
                                                     "duration_s=8"}));
  EXPECT_NEAR(turned.metrics.standoff_rms_m, plain.metrics.standoff_rms_m, 5e-5);
}
