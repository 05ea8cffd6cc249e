// The clock, the platform trajectory and tracking, and the paper controller's cycle.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <vector>

#include "surfmap/control/clock.hpp"
#include "surfmap/control/map_controller.hpp"
#include "surfmap/control/paper_controller.hpp"
#include "surfmap/control/platform_controller.hpp"
#include "surfmap/control/trajectory.hpp"

using namespace surfmap;
using namespace surfmap::control;

namespace {

// The map's answer at the point (1, 0, 0.5), where the map controller tests meet their surface.
SurfaceEstimate faceAt(const Eigen::Vector3d& normal) {
  SurfaceEstimate e;
  e.valid = true;
  e.point_world = {1.0, 0.0, 0.5};
  e.normal_world = normal;
  return e;
}

}  // namespace

TEST(Clock, EveryRateTicksExactlyAsOftenAsItShould) {
  const Clock clock(300.0);
  const std::map<double, int> expected = {{150, 150}, {100, 100}, {50, 50}, {20, 20}, {10, 10}};
  for (const auto& [rate, per_second] : expected) {
    const int d = clock.divisor(rate, "rate");
    int count = 0;
    for (std::int64_t n = 0; n < 3000; ++n) count += Clock::due(n, d);
    EXPECT_EQ(count, 10 * per_second) << rate << " Hz over 10 s";
  }
  EXPECT_DOUBLE_EQ(clock.time(300), 1.0);
}

TEST(Clock, RejectsRatesThatDoNotDivideOrAreNotPositive) {
  const Clock clock(300.0);
  EXPECT_THROW(clock.divisor(7.0, "sensor.rate_hz"), std::invalid_argument);
  EXPECT_THROW(clock.divisor(0.0, "sensor.rate_hz"), std::invalid_argument);
  EXPECT_THROW(clock.divisor(-10.0, "sensor.rate_hz"), std::invalid_argument);
  EXPECT_THROW(clock.divisor(600.0, "sensor.rate_hz"), std::invalid_argument);
  // The message names the key and the nearest whole rates that divide the clock.
  const auto message = [&](double rate) {
    try {
      clock.divisor(rate, "sensor.rate_hz");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(7.0).find("sensor.rate_hz"), std::string::npos);
  EXPECT_NE(message(7.0).find("use 6 or 10 Hz"), std::string::npos) << message(7.0);
  EXPECT_NE(message(299.0).find("use 150 or 300 Hz"), std::string::npos) << message(299.0);
  EXPECT_NE(message(600.0).find("use 300 Hz"), std::string::npos) << message(600.0);
  EXPECT_THROW(Clock(0.0), std::invalid_argument);
}

TEST(ArcTrajectory, OutAndBackAboutTheCentre) {
  ArcTrajectoryConfig c;
  c.center_m = {0.0, 0.0};
  c.sweep_deg = 90.0;
  c.speed_mps = 0.2;
  c.accel_mps2 = 0.2;
  c.start_delay_s = 1.0;
  c.end_dwell_s = 1.0;
  const Pose2 start{-2.0, 0.0, 0.0};
  const ArcTrajectory traj(c, start);
  EXPECT_DOUBLE_EQ(traj.radius(), 2.0);
  // Ramp 1 s each end, cruise (pi/2 * 2 - 0.2) / 0.2 = 14.708 s; two legs plus 2 s.
  const double leg = 2.0 + (kPi / 2 * 2.0 - 0.2) / 0.2;
  EXPECT_NEAR(traj.duration(), 2.0 + 2.0 * leg, 1e-9);
  // Halfway out the platform has turned 45 degrees about the centre and faces it still.
  const TrajectoryPoint mid = traj.at(1.0 + leg / 2);
  EXPECT_NEAR(std::hypot(mid.pose_world.x, mid.pose_world.y), 2.0, 1e-12);
  EXPECT_NEAR(std::atan2(mid.pose_world.y, mid.pose_world.x), -kPi + kPi / 4, 1e-9);
  EXPECT_NEAR(mid.pose_world.theta, kPi / 4, 1e-9);
  // At cruise the origin moves at 0.2 m/s, sideways in the body frame (to the right).
  EXPECT_NEAR(mid.twist_body.vx, 0.0, 1e-12);
  EXPECT_NEAR(mid.twist_body.vy, -0.2, 1e-12);
  EXPECT_NEAR(mid.twist_body.omega, 0.1, 1e-12);
  // Back at the start at the end, at rest.
  const TrajectoryPoint end = traj.at(traj.duration());
  EXPECT_NEAR(end.pose_world.x, -2.0, 1e-9);
  EXPECT_NEAR(end.pose_world.y, 0.0, 1e-9);
  EXPECT_NEAR(end.twist_body.omega, 0.0, 1e-12);
  // Turned the full sweep at the end of the first leg.
  EXPECT_NEAR(traj.at(1.0 + leg).pose_world.theta, kPi / 2, 1e-9);
}

TEST(ArcTrajectory, RejectsBadInput) {
  ArcTrajectoryConfig c;
  EXPECT_THROW(ArcTrajectory(c, {0.0, 0.0, 0.0}), std::invalid_argument);
  c.speed_mps = 0.0;
  EXPECT_THROW(ArcTrajectory(c, {1.0, 0.0, 0.0}), std::invalid_argument);
}

TEST(PlatformTracking, FeedForwardAndCorrection) {
  const PlatformControllerConfig cfg;
  TrajectoryPoint ref;
  ref.pose_world = {1.0, 2.0, 0.5};
  ref.twist_body = {0.1, -0.2, 0.05};
  const Twist2 same = trackingTwist(ref, ref.pose_world, cfg);
  EXPECT_NEAR(same.vx, 0.1, 1e-12);
  EXPECT_NEAR(same.vy, -0.2, 1e-12);
  EXPECT_NEAR(same.omega, 0.05, 1e-12);
  // 1 cm behind along the body x axis, at rest: drive forward at gain * error.
  TrajectoryPoint still;
  still.pose_world = {1.0, 0.0, 0.0};
  const Twist2 t = trackingTwist(still, {0.99, 0.0, 0.0}, cfg);
  EXPECT_NEAR(t.vx, 0.01 * cfg.gain_position_per_s, 1e-12);
  EXPECT_NEAR(t.vy, 0.0, 1e-12);
}

TEST(PaperController, ValidatesItsParameters) {
  PaperControllerConfig c;
  c.M = 1;
  EXPECT_THROW(PaperController{c}, std::invalid_argument);
  c = {};
  c.mu = 0.0;
  EXPECT_THROW(PaperController{c}, std::invalid_argument);
  c.mu = 1.5;
  EXPECT_THROW(PaperController{c}, std::invalid_argument);
  c = {};
  c.delta_rad = 0.0;
  EXPECT_THROW(PaperController{c}, std::invalid_argument);
  c = {};
  c.D_g_m = -0.1;
  EXPECT_THROW(PaperController{c}, std::invalid_argument);
}

TEST(PaperController, OneCycleOnAFlatWall) {
  // A wall at world x = 2 turned 10 degrees; the platform at the origin, heading 0.
  PaperController ctl({});
  ctl.reset(0.0);
  const double tilt = 10.0 * kPi / 180.0;
  const Eigen::Vector2d n(std::cos(tilt), std::sin(tilt)), along(-n.y(), n.x());
  for (int i = 0; i < 10; ++i)
    ctl.addSample({0.01 * i, Eigen::Vector2d(2.0, 0.0) + 0.0005 * i * along, {1.0, 0.0}, 0.102});
  const PaperControllerOutput o = ctl.update({0.0, 0.0, 0.0});
  ASSERT_TRUE(o.normal_updated);
  EXPECT_NEAR(o.theta_s, tilt, 1e-9);        // eq. (8)
  EXPECT_NEAR(o.theta_g, 0.1 * tilt, 1e-9);  // eq. (9), mu = 0.1
  EXPECT_NEAR(o.theta_c, 0.0, 1e-12);        // eq. (10) uses theta_g(t) = 0
  const PaperControllerOutput o2 = ctl.update({0.0, 0.0, 0.0});
  EXPECT_NEAR(o2.theta_c, std::min(0.01, 0.1 * tilt), 1e-9);  // bounded by delta
  // eqs. (11)-(12): the hand goal sits D_g + L behind the latest point along theta_c.
  const Eigen::Vector2d last = Eigen::Vector2d(2.0, 0.0) + 0.0045 * along;
  EXPECT_NEAR(o2.goal_platform.x, last.x() - 0.164 * std::cos(o2.theta_c), 1e-9);
  EXPECT_NEAR(o2.goal_platform.y, last.y() - 0.164 * std::sin(o2.theta_c), 1e-9);
}

TEST(PaperController, HoldsTheNormalWhenThePointsDoNotSpread) {
  PaperController ctl({});
  ctl.reset(0.2);
  for (int i = 0; i < 10; ++i) ctl.addSample({0.01 * i, {2.0, 0.0002 * i}, {1.0, 0.0}, 0.1});
  const PaperControllerOutput o = ctl.update({0.0, 0.0, 0.0});
  EXPECT_FALSE(o.normal_updated);
  EXPECT_NEAR(o.theta_s, 0.2, 1e-12);
}

// The map mode's fall-back hands the paper's controller a normal from the map's scan line: it
// replaces the line fit of the last M points for that cycle (eq. 8 in the platform frame), even
// where those points would not spread, and the filters and the goal run on it as on the fit's.
TEST(PaperController, ANormalGivenReplacesTheLineFitForThatCycle) {
  PaperController ctl({});
  ctl.reset(0.2);
  for (int i = 0; i < 10; ++i) ctl.addSample({0.01 * i, {2.0, 0.0002 * i}, {1.0, 0.0}, 0.1});
  const PaperControllerOutput o = ctl.update({0.0, 0.0, 0.5}, 0.75);  // psi 0.75, heading 0.5
  EXPECT_TRUE(o.normal_updated);
  EXPECT_NEAR(o.theta_s, 0.25, 1e-12);                    // eq. (8): psi - phi_p
  EXPECT_NEAR(o.theta_g, 0.9 * 0.2 + 0.1 * 0.25, 1e-12);  // eq. (9)
  EXPECT_NEAR(o.theta_c, 0.2, 1e-12);                     // eq. (10) on theta_g(t) = 0.2
  // None the next cycle: the points still do not spread, so theta_s holds, and theta_c turns
  // towards the theta_g that the given normal moved (by delta at most).
  const PaperControllerOutput o2 = ctl.update({0.0, 0.0, 0.5});
  EXPECT_FALSE(o2.normal_updated);
  EXPECT_NEAR(o2.theta_s, 0.25, 1e-12);
  EXPECT_NEAR(o2.theta_c, 0.205, 1e-12);  // theta_g(t) = 0.205, within delta of 0.2
  // A non-finite one is no normal.
  EXPECT_FALSE(ctl.update({0.0, 0.0, 0.5}, std::nan("")).normal_updated);
}

// The map mode passes its own rate bound with the map's normal (map.delta_rad): eq. (10) turns
// theta_c by that bound for the cycle, and by the paper's delta on the next without one.
TEST(PaperController, ARateBoundGivenReplacesDeltaForThatCycle) {
  PaperControllerConfig c;
  c.mu = 1.0;  // theta_g = theta_s: the bound alone is seen
  PaperController ctl(c);
  ctl.reset(0.0);
  for (int i = 0; i < 10; ++i) ctl.addSample({0.01 * i, {2.0, 0.0002 * i}, {1.0, 0.0}, 0.1});
  ctl.update({0.0, 0.0, 0.0}, 0.5, 0.05);  // theta_g 0.5; theta_c follows the previous theta_g
  EXPECT_NEAR(ctl.update({0.0, 0.0, 0.0}, 0.5, 0.05).theta_c, 0.05, 1e-12);
  EXPECT_NEAR(ctl.update({0.0, 0.0, 0.0}, 0.5, 0.05).theta_c, 0.10, 1e-12);
  EXPECT_NEAR(ctl.update({0.0, 0.0, 0.0}, 0.5).theta_c, 0.11, 1e-12);  // the paper's 0.01
  EXPECT_THROW(ctl.update({0.0, 0.0, 0.0}, 0.5, 0.0), std::invalid_argument);
}

// align() moves the filters to where the map mode's beam points, keeping the window and theta_s:
// the next line fit still sees the last M points, and theta_c turns from the aligned heading.
TEST(PaperController, AlignedFiltersTurnFromTheGivenHeading) {
  PaperController ctl({});
  ctl.reset(0.0);
  // A wall along y at x = 2: psi = 0 (along the beam), so theta_s = -phi_p.
  for (int i = 0; i < 10; ++i) ctl.addSample({0.01 * i, {2.0, 0.01 * i}, {1.0, 0.0}, 0.1});
  EXPECT_NEAR(ctl.update({0.0, 0.0, 0.0}).theta_s, 0.0, 1e-9);
  ctl.align(0.3);
  const PaperControllerOutput o = ctl.update({0.0, 0.0, 0.0});
  EXPECT_TRUE(o.normal_updated);  // the window was kept
  EXPECT_NEAR(o.theta_s, 0.0, 1e-9);
  EXPECT_NEAR(o.theta_g, 0.9 * 0.3, 1e-9);  // eq. (9) from the aligned 0.3
  EXPECT_NEAR(o.theta_c, 0.3, 1e-9);        // eq. (10) on the previous theta_g, the aligned 0.3
  EXPECT_NEAR(ctl.update({0.0, 0.0, 0.0}).theta_c, 0.29, 1e-9);  // then one delta towards 0.27
  EXPECT_EQ(ctl.window().size(), 10u);
}

TEST(MapController, AimsAlongTheMapNormalIn3D) {
  MapControllerConfig c;  // mu = 1: no averaging; delta 0.05 rad per cycle
  c.delta_rad = 1.0;      // unbounded here: the goal geometry is what is checked
  MapController ctl(c);
  ctl.reset({1.0, 0.0, 0.0});
  // A surface tilted 30 degrees upwards, normal towards the sensor (-x, +z side).
  const double a = 30.0 * kPi / 180.0;
  SurfaceEstimate e = faceAt(Eigen::Vector3d(-std::cos(a), 0.0, std::sin(a)));
  e.support = 20;
  const MapGoal g = ctl.update(e, 0.5);  // already at the wanted height
  EXPECT_NEAR((g.beam_world + e.normal_world).norm(), 0.0, 1e-12);
  // The hand sits D_g + L out along the normal.
  EXPECT_NEAR((g.hand_world - (e.point_world + 0.164 * e.normal_world)).norm(), 0.0, 1e-12);
}

TEST(MapController, BoundsTheTurnAndSlidesTowardsTheHeight) {
  MapControllerConfig c;
  c.delta_rad = 0.05;
  c.max_z_shift_m = 0.02;
  MapController ctl(c);
  ctl.reset({1.0, 0.0, 0.0});
  // 90 degrees away from the current beam.
  SurfaceEstimate e = faceAt(Eigen::Vector3d(0.0, -1.0, 0.0));
  const MapGoal g = ctl.update(e, 0.6);
  EXPECT_NEAR(std::acos(g.beam_world.dot(Eigen::Vector3d(1, 0, 0))), 0.05, 1e-9);
  // A vertical face: the aim rises by the bounded 2 cm, not the asked 10 cm.
  EXPECT_NEAR(g.hand_world.z(), 0.52, 1e-9);
  EXPECT_THROW(MapController(MapControllerConfig{0.0}), std::invalid_argument);
}

// A search that finds nothing for search_sweep_after_s sweeps: the aim circles the search's point
// across the beam, a turn per period, out to the radius in whole turns at most the pitch apart and
// back in along them. Without a sweep (radius 0) the beam stays on the point.
namespace {

// The offsets from the search's point, across the beam, where search() aims in cycles 0..cycles
// (the hand held still; the search starts in cycle 0).
std::vector<Eigen::Vector3d> sweepOffsets(const MapControllerConfig& c, int cycles) {
  MapController ctl(c);
  ctl.reset({1.0, 0.0, 0.0});
  ctl.update(faceAt(Eigen::Vector3d(-1.0, 0.0, 0.0)), 0.5);
  const Eigen::Vector3d behind(1.03, 0.0, 0.5);  // the last hit (1, 0, 0.5), 3 cm deeper
  const Eigen::Vector3d hand(0.8, 0.0, 0.5);
  std::vector<Eigen::Vector3d> out;
  for (int k = 0; k <= cycles; ++k) {
    const Eigen::Vector3d beam = ctl.search(hand).beam_world;
    const Eigen::Vector3d to = behind - hand;
    out.push_back(hand + (to.squaredNorm() / beam.dot(to)) * beam - behind);
  }
  return out;
}

}  // namespace

TEST(MapController, ALongSearchSpiralsAboutItsPoint) {
  MapControllerConfig c;
  c.search_depth_m = 0.03;
  c.search_sweep_after_s = 1.0;
  c.search_sweep_period_s = 2.0;
  c.search_sweep_pitch_m = 0.01;
  c.search_sweep_m = 0.05;
  c.cycle_s = 0.1;
  const std::vector<Eigen::Vector3d> o = sweepOffsets(c, 220);
  for (int k = 0; k <= 10; ++k) EXPECT_NEAR(o[k].norm(), 0.0, 1e-12) << k;  // the first second
  for (const Eigen::Vector3d& d : o) EXPECT_NEAR(d.x(), 0.0, 1e-12);        // across the beam
  // The beam along +x: the spiral's axes are +y and +z. Cycle 10 + 10 s x (turns / 2).
  const auto expect = [&](int k, double y, double z) {
    EXPECT_NEAR(o[k].y(), y, 1e-9) << k;
    EXPECT_NEAR(o[k].z(), z, 1e-9) << k;
  };
  expect(15, 0.0, 0.0025);  // a quarter turn: up, 2.5 mm out
  expect(20, -0.005, 0.0);  // half a turn: the other side
  expect(30, 0.01, 0.0);    // one turn: one pitch out
  expect(90, 0.04, 0.0);    // four turns
  expect(110, 0.05, 0.0);   // five: at the radius
  expect(111, 0.0495 * std::cos(0.1 * M_PI), 0.0495 * std::sin(0.1 * M_PI));  // coming back in
  expect(210, 0.0, 0.0);  // ten turns: back in the middle, and out again
  for (const Eigen::Vector3d& d : o) EXPECT_LE(d.norm(), 0.05 + 1e-9);
  // No jump: neighbouring cycles at most a turn's tenth of the outer circle apart.
  for (std::size_t k = 1; k < o.size(); ++k)
    EXPECT_LE((o[k] - o[k - 1]).norm(), 2.0 * M_PI * 0.05 / 20.0 + 0.01 / 20.0 + 1e-9) << k;

  // A radius of half a pitch is one turn out and one back, so it reaches every side, at least half
  // way out (a fraction of a turn left one side unswept: its lowest z was 0).
  MapControllerConfig half = c;
  half.search_sweep_m = 0.005;
  double lo_y = 0.0, hi_y = 0.0, lo_z = 0.0, hi_z = 0.0;
  for (const Eigen::Vector3d& d : sweepOffsets(half, 60)) {
    EXPECT_LE(d.norm(), 0.005 + 1e-9);
    lo_y = std::min(lo_y, d.y()), hi_y = std::max(hi_y, d.y());
    lo_z = std::min(lo_z, d.z()), hi_z = std::max(hi_z, d.z());
  }
  EXPECT_LT(lo_y, -0.002);
  EXPECT_GT(hi_y, 0.002);
  EXPECT_LT(lo_z, -0.002);
  EXPECT_GT(hi_z, 0.002);

  // At 300 Hz the same seconds are thirty times the cycles.
  MapControllerConfig fast = c;
  fast.cycle_s = 1.0 / 300.0;
  const std::vector<Eigen::Vector3d> f = sweepOffsets(fast, 900);
  EXPECT_NEAR(f[300].norm(), 0.0, 1e-12);
  EXPECT_NEAR(f[900].y(), 0.01, 1e-9);  // 3 s: one turn out

  MapControllerConfig still = c;
  still.search_sweep_m = 0.0;
  for (const Eigen::Vector3d& d : sweepOffsets(still, 60)) EXPECT_NEAR(d.norm(), 0.0, 1e-12);
  EXPECT_THROW(
      [] {
        MapControllerConfig bad;
        bad.search_sweep_m = -0.01;
        MapController{bad};
      }(),
      std::invalid_argument);
}

// The search for a lost surface aims from the hand at the point search_depth_m behind the last hit,
// fixed when the search starts; the next update turns from the search's beam, not the old one.
TEST(MapController, SearchAimsBehindTheLastHitAndTheFiltersRestartFromIt) {
  MapControllerConfig c;
  c.delta_rad = 0.05;
  c.search_depth_m = 0.03;
  MapController ctl(c);
  ctl.reset({1.0, 0.0, 0.0});
  SurfaceEstimate e = faceAt(Eigen::Vector3d(-1.0, 0.0, 0.0));
  ctl.update(e, 0.5);
  const Eigen::Vector3d behind(1.03, 0.0, 0.5);
  const Eigen::Vector3d hand(0.8, 0.2, 0.5);
  const MapGoal g = ctl.search(hand);
  EXPECT_NEAR((g.hand_world - hand).norm(), 0.0, 1e-12);
  EXPECT_NEAR((g.beam_world - (behind - hand).normalized()).norm(), 0.0, 1e-12);
  // Carried on by the platform, the hand keeps aiming at the same point; a registration moves it
  // with the frame.
  const Eigen::Vector3d later(0.85, 0.3, 0.5);
  EXPECT_NEAR((ctl.search(later).beam_world - (behind - later).normalized()).norm(), 0.0, 1e-12);
  const Eigen::Isometry3d shift(Eigen::Translation3d(0.0, 0.01, 0.0));
  ctl.correctFrame(shift);
  EXPECT_NEAR((ctl.search(later).beam_world - (shift * behind - later).normalized()).norm(), 0.0,
              1e-12);
  ctl.correctFrame(shift.inverse());
  // Found again: a face whose normal is the search beam's opposite needs no turn at all.
  e.point_world = {1.0, 0.1, 0.5};
  e.normal_world = -(behind - later).normalized();
  EXPECT_NEAR((ctl.update(e, 0.5).beam_world + e.normal_world).norm(), 0.0, 1e-12);
  EXPECT_THROW(
      [] {
        MapControllerConfig bad;
        bad.search_depth_m = 0.0;
        MapController{bad};
      }(),
      std::invalid_argument);
  EXPECT_THROW(
      [] {
        MapControllerConfig bad;
        bad.max_age_s = -1.0;
        MapController{bad};
      }(),
      std::invalid_argument);
}

// The turn about an edge. A track along +y on the face x = 1 (normal -x) whose beam ran off at
// (1, 0, 0.5): the beam turns by edge_turn_rad a cycle about the point edge_depth_m behind the last
// hit, towards -y (to look back at the face beyond), from where the measured hand sees that point,
// with the hand D_g + L out from it and edge_depth_m more along the face left's normal.
namespace {

MapController trackedToAnEdge(const MapControllerConfig& c) {
  MapController ctl(c);
  ctl.reset({1.0, 0.0, 0.0});
  for (int k = 2; k >= 0; --k) {
    SurfaceEstimate e = faceAt(Eigen::Vector3d(-1.0, 0.0, 0.0));
    e.point_world.y() = -0.03 * k;  // the hit moves along +y, 3 cm a cycle, up to (1, 0, 0.5)
    ctl.update(e, 0.5);
  }
  return ctl;
}

const Eigen::Vector3d kAlongTheNormal(1.0, 0.0, 0.0);  // the last measured beam, on the normal

}  // namespace

TEST(MapController, TurnsTheBeamAboutAnEdgeItRanOff) {
  MapControllerConfig c;
  MapController ctl = trackedToAnEdge(c);
  ASSERT_TRUE(ctl.startEdgeTurn(kAlongTheNormal));
  const Eigen::Vector3d aim(1.01, 0.0, 0.5);  // 1 cm behind the last hit
  const double reach = c.D_g_m + c.L_m;
  // The hand where the last goal put it: the beam turns 0.1 rad from -normal towards -y, the hand
  // D_g + L + 1 cm x cos(0.1) out.
  Eigen::Vector3d hand = aim - (reach + c.edge_depth_m) * Eigen::Vector3d::UnitX();
  MapGoal g = ctl.edgeTurn(hand);
  EXPECT_NEAR(g.beam_world.x(), std::cos(0.1), 1e-9);
  EXPECT_NEAR(g.beam_world.y(), -std::sin(0.1), 1e-9);
  EXPECT_NEAR(g.beam_world.z(), 0.0, 1e-12);
  EXPECT_NEAR(
      (g.hand_world - (aim - (reach + c.edge_depth_m * std::cos(0.1)) * g.beam_world)).norm(), 0.0,
      1e-12);
  EXPECT_FALSE(ctl.edgeTurned());
  // The arm lags: the hand measured still where it was, so the next turn starts from its view of
  // the aim again, not from the goal's beam.
  g = ctl.edgeTurn(hand);
  EXPECT_NEAR(std::atan2(-g.beam_world.y(), g.beam_world.x()), 0.1, 1e-9);
  // Served, turn after turn: at most a right angle, then it holds, looking back along the track,
  // the hand D_g + L from the aim.
  for (int k = 0; k < 20; ++k) g = ctl.edgeTurn(g.hand_world);
  EXPECT_NEAR((g.beam_world - Eigen::Vector3d(0.0, -1.0, 0.0)).norm(), 0.0, 1e-9);
  EXPECT_NEAR((g.hand_world - (aim - reach * g.beam_world)).norm(), 0.0, 1e-9);
  EXPECT_TRUE(ctl.edgeTurned());

  // No turn where edge_turn_rad is 0, before the track has a direction, or with the last measured
  // beam far off the normal (a grazing dropout, not an edge).
  MapControllerConfig off = c;
  off.edge_turn_rad = 0.0;
  EXPECT_FALSE(trackedToAnEdge(off).startEdgeTurn(kAlongTheNormal));
  MapController fresh(c);
  fresh.reset({1.0, 0.0, 0.0});
  fresh.update(faceAt(Eigen::Vector3d(-1.0, 0.0, 0.0)), 0.5);
  EXPECT_FALSE(fresh.startEdgeTurn(kAlongTheNormal));
  MapController grazing = trackedToAnEdge(c);
  EXPECT_FALSE(grazing.startEdgeTurn(Eigen::Vector3d(1.0, 1.0, 0.0).normalized()));  // 45 deg
  EXPECT_TRUE(grazing.startEdgeTurn(Eigen::Vector3d(1.0, 0.3, 0.0).normalized()));   // 17 deg
  EXPECT_THROW(
      [] {
        MapControllerConfig bad;
        bad.edge_turn_rad = -0.1;
        MapController{bad};
      }(),
      std::invalid_argument);
}

// The turn ends at a return from the face beyond once the map sees that face (or the beam has
// turned all the way), the track and the trim then restarting; and at returns that show there was
// no edge, the beam, its normal, the track and the trim then as before the turn.
TEST(MapController, AnEdgeTurnEndsOnTheFaceBeyondOrWhereThereWasNoEdge) {
  MapControllerConfig c;
  const Eigen::Vector3d beyond(1.02, 0.002, 0.5);     // 2 cm behind the face left: the next face
  const Eigen::Vector3d near_edge(1.0, -0.005, 0.5);  // on the face left, 5 mm before the edge
  const Eigen::Vector3d next_normal(0.0, 1.0, 0.0);
  const Eigen::Vector3d old_normal(-1.0, 0.0, 0.0);
  const Eigen::Vector3d hand(0.836, 0.0, 0.5);
  const auto turning = [&] {
    MapController ctl = trackedToAnEdge(c);
    ctl.observeStandoff(0.002);  // a trim of 0.2 mm
    EXPECT_TRUE(ctl.startEdgeTurn(kAlongTheNormal));
    ctl.edgeTurn(hand);
    return ctl;
  };
  {
    MapController ctl = turning();
    EXPECT_EQ(ctl.finishEdgeTurn({}, &next_normal, nullptr), EdgeTurnEnd::Turning);   // no return
    EXPECT_EQ(ctl.finishEdgeTurn({beyond}, nullptr, nullptr), EdgeTurnEnd::Turning);  // no answer
    EXPECT_EQ(ctl.finishEdgeTurn({beyond}, &old_normal, nullptr), EdgeTurnEnd::Turning);
    // A return near the edge on the face left beside one beyond: the arm lags the turn.
    EXPECT_EQ(ctl.finishEdgeTurn({near_edge, beyond}, &old_normal, nullptr), EdgeTurnEnd::Turning);
    EXPECT_NEAR(ctl.rangeTrim(), 0.0002, 1e-12);  // kept while it turns
    EXPECT_EQ(ctl.finishEdgeTurn({near_edge, beyond}, &next_normal, nullptr),
              EdgeTurnEnd::FaceBeyond);
    EXPECT_EQ(ctl.rangeTrim(), 0.0);  // the old face's trim is gone
  }
  {
    // The scan line's level normal is compared in plan: level on the next face sees it, and on the
    // face left tilted up by 30 deg (its plan part the same) it does not.
    MapController ctl = turning();
    const Eigen::Vector3d tilted(-std::cos(0.52), 0.0, std::sin(0.52));
    EXPECT_EQ(ctl.finishEdgeTurn({beyond}, nullptr, &old_normal), EdgeTurnEnd::Turning);
    EXPECT_EQ(ctl.finishEdgeTurn({beyond}, nullptr, &next_normal), EdgeTurnEnd::FaceBeyond);
    MapControllerConfig c2 = c;
    MapController up(c2);
    up.reset(-tilted);
    for (int k = 2; k >= 0; --k) {
      SurfaceEstimate e = faceAt(tilted);
      e.point_world.y() = -0.03 * k;
      up.update(e, 0.5);
    }
    ASSERT_TRUE(up.startEdgeTurn(-tilted));
    up.edgeTurn(Eigen::Vector3d(0.85, 0.0, 0.58));
    const Eigen::Vector3d behind_tilted = Eigen::Vector3d(1.0, 0.002, 0.5) - 0.02 * tilted;
    EXPECT_EQ(up.finishEdgeTurn({behind_tilted}, nullptr, &old_normal), EdgeTurnEnd::Turning);
  }
  {
    // Turned all the way, a return beyond ends it without the map's word.
    MapController ctl = turning();
    MapGoal g = ctl.edgeTurn(hand);
    for (int k = 0; k < 20; ++k) g = ctl.edgeTurn(g.hand_world);
    ASSERT_TRUE(ctl.edgeTurned());
    EXPECT_EQ(ctl.finishEdgeTurn({beyond}, nullptr, nullptr), EdgeTurnEnd::FaceBeyond);
  }
  for (const std::vector<Eigen::Vector3d>& no_edge :
       {std::vector<Eigen::Vector3d>{Eigen::Vector3d(1.0, 0.01, 0.5)},   // the face goes on
        std::vector<Eigen::Vector3d>{Eigen::Vector3d(1.0, -0.02, 0.5)},  // back along it
        std::vector<Eigen::Vector3d>{near_edge},                         // nothing beyond
        std::vector<Eigen::Vector3d>{beyond, Eigen::Vector3d(1.0, 0.01, 0.5)}}) {
    MapController ctl = turning();
    EXPECT_EQ(ctl.finishEdgeTurn(no_edge, &next_normal, nullptr), EdgeTurnEnd::NoEdge)
        << no_edge[0].transpose();
    EXPECT_NEAR(ctl.rangeTrim(), 0.0002, 1e-12);
    EXPECT_NEAR((ctl.normalEstimate() - old_normal).norm(), 0.0, 1e-12);
    EXPECT_NEAR((ctl.beamTarget() - Eigen::Vector3d(1.0, 0.0, 0.0)).norm(), 0.0, 1e-12);
  }
  // Given up for the search, which aims along the face's normal, not the turned beam.
  MapController ctl = turning();
  ctl.abandonEdgeTurn();
  EXPECT_NEAR((ctl.normalEstimate() - old_normal).norm(), 0.0, 1e-12);
  EXPECT_NEAR(
      (ctl.search(hand).beam_world - (Eigen::Vector3d(1.03, 0.0, 0.5) - hand).normalized()).norm(),
      0.0, 1e-12);
}

// The stand-off trim: each cycle adds range_gain times the measured D - D_g, bounded, and the goal
// puts the hand that much nearer along the beam; an error beyond range_skip_m is left out, and a
// search starts the next surface from none.
TEST(MapController, StandoffTrimIntegratesTheMeasuredErrorAndTheSearchClearsIt) {
  MapControllerConfig c;
  c.delta_rad = 1.0;  // the beam goes straight to the normal
  c.range_gain = 0.1;
  c.range_trim_max_m = 0.02;
  MapController ctl(c);
  ctl.reset({1.0, 0.0, 0.0});
  SurfaceEstimate e = faceAt(Eigen::Vector3d(-1.0, 0.0, 0.0));
  const double reach = c.D_g_m + c.L_m;
  EXPECT_NEAR(ctl.update(e, 0.5).hand_world.x(), 1.0 - reach, 1e-12);
  ctl.observeStandoff(0.004);  // 4 mm too far, twice: 0.8 mm nearer
  ctl.observeStandoff(0.004);
  EXPECT_NEAR(ctl.rangeTrim(), 0.0008, 1e-12);
  EXPECT_NEAR(ctl.update(e, 0.5).hand_world.x(), 1.0 - (reach - 0.0008), 1e-12);
  ctl.observeStandoff(-0.002);  // too near: back by 0.2 mm
  EXPECT_NEAR(ctl.rangeTrim(), 0.0006, 1e-12);
  // A surface found again 10 cm out after a search is a transient, not a bias: left out.
  ctl.search({0.8, 0.0, 0.5});
  EXPECT_EQ(ctl.rangeTrim(), 0.0);
  ctl.observeStandoff(0.1);
  ctl.observeStandoff(-0.012);
  EXPECT_EQ(ctl.rangeTrim(), 0.0);
  ctl.observeStandoff(0.004);
  ctl.reset({1.0, 0.0, 0.0});
  EXPECT_EQ(ctl.rangeTrim(), 0.0);
  // However long a steady error lasts, the trim stops at its bound.
  MapControllerConfig tight = c;
  tight.range_trim_max_m = 0.001;
  MapController bounded(tight);
  for (int k = 0; k < 10; ++k) bounded.observeStandoff(0.004);
  EXPECT_NEAR(bounded.rangeTrim(), 0.001, 1e-12);

  MapControllerConfig off = c;
  off.range_gain = 0.0;
  MapController untrimmed(off);
  untrimmed.observeStandoff(0.004);
  EXPECT_EQ(untrimmed.rangeTrim(), 0.0);
  for (const double gain : {-0.1, 1.5}) {
    MapControllerConfig bad;
    bad.range_gain = gain;
    EXPECT_THROW(MapController{bad}, std::invalid_argument) << gain;
  }
}

TEST(MapController, FallBackFindsThePitchFromARasteringTrack) {
  // A plane facing -x and tilted 20 degrees down (a bowl's outside); the beam starts level. The
  // hit rasters in z while moving along y, as a pass with coverage.raster does.
  MapControllerConfig c;
  c.delta_rad = 1.0;
  MapController ctl(c);
  ctl.reset({1.0, 0.0, 0.0});
  const double a = 20.0 * kPi / 180.0;
  const Eigen::Vector3d n(-std::cos(a), 0.0, -std::sin(a));         // towards the sensor
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ() - n.z() * n;  // in the plane
  for (int k = 0; k < 20; ++k) {
    const Eigen::Vector3d p = Eigen::Vector3d(1.0, 0.0, 0.5) + 0.03 * k * Eigen::Vector3d::UnitY() +
                              0.02 * std::sin(k * kPi / 3.0) * up.normalized();
    ctl.fallBack(p, 0.0, p.z());
  }
  EXPECT_LT(std::acos(std::min(1.0, ctl.normalEstimate().dot(n))), 1e-6);
  EXPECT_LT((ctl.beamTarget() + n).norm(), 1e-6);
}

TEST(MapController, FallBackOnALevelTrackKeepsTheLastPitch) {
  MapControllerConfig c;
  c.delta_rad = 1.0;
  MapController ctl(c);
  ctl.reset({1.0, 0.0, 0.0});
  // The map said: tilted 15 degrees down. Then only a level line along y: the pitch is kept.
  const double a = 15.0 * kPi / 180.0;
  SurfaceEstimate e = faceAt(Eigen::Vector3d(-std::cos(a), 0.0, -std::sin(a)));
  ctl.update(e, 0.5);
  for (int k = 1; k < 6; ++k) ctl.fallBack({1.0, 0.03 * k, 0.5}, 0.0, 0.5);
  EXPECT_NEAR(ctl.normalEstimate().z(), -std::sin(a), 1e-9);
  EXPECT_NEAR(ctl.normalEstimate().y(), 0.0, 1e-9);
  // A repeated point (no new measurement) adds no chord and changes nothing.
  const Eigen::Vector3d before = ctl.normalEstimate();
  ctl.fallBack({1.0, 0.15, 0.5}, 1.0, 0.5);
  EXPECT_LT((ctl.normalEstimate() - before).norm(), 1e-12);
}

TEST(MapController, FallBackOnACurvedNoisyLevelTrackStaysLevel) {
  // The paper's drum seen along one level pass: the hits bend round the drum and scatter 0.5 mm
  // across the track, none in z. The heading follows the line fit's yaw and the beam stays level
  // (a normal taken as the direction most orthogonal to these chords would be vertical).
  MapControllerConfig c;
  c.delta_rad = 1.0;
  MapController ctl(c);
  ctl.reset({1.0, 0.0, 0.0});
  const double r = 0.286;
  for (int k = 0; k < 40; ++k) {
    const double a = kPi + 0.015 * k;  // the hit walks round the drum, 4.3 mm per cycle
    const double wobble = 0.0005 * ((k % 3) - 1);
    const Eigen::Vector3d p((r + wobble) * std::cos(a), (r + wobble) * std::sin(a), 0.45);
    ctl.fallBack(p, a - kPi, 0.45);  // the beam's heading: towards the axis
  }
  const double a = kPi + 0.015 * 39;
  EXPECT_NEAR(ctl.normalEstimate().z(), 0.0, 1e-9);
  EXPECT_NEAR(ctl.normalEstimate().x(), std::cos(a), 1e-9);
  EXPECT_NEAR(ctl.normalEstimate().y(), std::sin(a), 1e-9);
}

TEST(MapController, FallBackAimsAtTheCyclesMeanDistanceAlongTheNormal) {
  // A wall facing -x at x = 1: the cycle's hits scatter along the normal as the arm's compliance
  // puts them. The goal moves by their mean offset; a hit 5 mm off the plane (another face) and
  // one 2 cm along the track (a sweep) are not scatter and are left out.
  MapControllerConfig c;
  c.delta_rad = 1.0;
  const Eigen::Vector3d p(1.0, 0.0, 0.5), n(-1.0, 0.0, 0.0);
  const std::vector<Eigen::Vector3d> hits = {
      p + Eigen::Vector3d(0.0003, 0.001, 0.0),  p + Eigen::Vector3d(-0.0005, 0.002, 0.0),
      p + Eigen::Vector3d(0.0008, -0.003, 0.0), p,
      p + Eigen::Vector3d(-0.005, 0.004, 0.0),  p + Eigen::Vector3d(0.0001, 0.02, 0.0)};
  MapGoal goal[2];
  for (int k = 0; k < 2; ++k) {
    MapController ctl(c);
    ctl.reset({1.0, 0.0, 0.0});
    goal[k] = ctl.fallBack(p, 0.0, p.z(), k == 0 ? std::vector<Eigen::Vector3d>{} : hits);
  }
  // Mean offset of the four kept hits along n: -(0.3 - 0.5 + 0.8 + 0) / 4 mm.
  const Eigen::Vector3d moved = goal[1].hand_world - goal[0].hand_world;
  EXPECT_NEAR(moved.dot(n), -0.00015, 1e-12);
  EXPECT_NEAR((moved - moved.dot(n) * n).norm(), 0.0, 1e-12);
  EXPECT_LT((goal[1].beam_world - goal[0].beam_world).norm(), 1e-12);
}

// An arc that does not come back (return_to_start false) is driven back on every other pass: each
// pass used to start at the arc's start, and the reference jumped there from the last one's end.
TEST(Coverage, AnArcThatDoesNotReturnIsDrivenBackOnTheNextPass) {
  ArcTrajectoryConfig a;
  a.sweep_deg = 60.0;
  a.speed_mps = 0.2;
  a.return_to_start = false;
  const ArcTrajectory arc(a, {-2.0, 0.0, 0.0});
  EXPECT_FALSE(arc.endsAtStart());
  CoverageConfig c;
  c.passes = 3;
  const CoveragePlan plan(c, arc);
  const double T = arc.duration();
  for (double edge : {T, 2.0 * T}) {
    const TrajectoryPoint before = plan.at(edge - 1e-6), after = plan.at(edge + 1e-6);
    EXPECT_NEAR(before.pose_world.x, after.pose_world.x, 1e-6) << edge;
    EXPECT_NEAR(before.pose_world.y, after.pose_world.y, 1e-6) << edge;
  }
  // The second pass runs the first backwards, its velocity reversed; the third as the first.
  const TrajectoryPoint out = plan.at(0.3 * T), back = plan.at(T + 0.7 * T);
  EXPECT_NEAR(out.pose_world.x, back.pose_world.x, 1e-9);
  EXPECT_NEAR(out.pose_world.y, back.pose_world.y, 1e-9);
  EXPECT_NEAR(out.twist_body.omega, -back.twist_body.omega, 1e-9);
  EXPECT_NEAR(plan.at(2.3 * T).pose_world.x, out.pose_world.x, 1e-12);
  // A whole turn ends where it starts: every pass runs forwards.
  a.sweep_deg = 360.0;
  const ArcTrajectory circle(a, {-2.0, 0.0, 0.0});
  EXPECT_TRUE(circle.endsAtStart());
  const CoveragePlan round(c, circle);
  EXPECT_NEAR(round.at(1.3 * circle.duration()).twist_body.omega,
              round.at(0.3 * circle.duration()).twist_body.omega, 1e-12);
}

TEST(Coverage, PassesAtSeveralHeightsAndARaster) {
  ArcTrajectoryConfig a;
  a.sweep_deg = 30.0;
  a.speed_mps = 0.2;
  const ArcTrajectory arc(a, {-2.0, 0.0, 0.0});
  CoverageConfig c;
  c.passes = 3;
  c.z_step_m = 0.02;
  const CoveragePlan plan(c, arc);
  EXPECT_NEAR(plan.duration(), 3.0 * arc.duration(), 1e-12);
  EXPECT_EQ(plan.pass(0.5 * arc.duration()), 0);
  EXPECT_EQ(plan.pass(1.5 * arc.duration()), 1);
  EXPECT_EQ(plan.pass(10.0 * arc.duration()), 2);
  EXPECT_NEAR(plan.zOffset(2.5 * arc.duration()), 0.04, 1e-12);
  // Each pass drives the same arc: the same pose at the same time into the pass.
  const TrajectoryPoint p0 = plan.at(0.3 * arc.duration());
  const TrajectoryPoint p2 = plan.at(2.3 * arc.duration());
  EXPECT_NEAR(p0.pose_world.x, p2.pose_world.x, 1e-12);
  // The raster swings the height while moving and vanishes at rest.
  c.passes = 1;
  c.z_step_m = 0.0;
  c.raster_amplitude_m = 0.01;
  c.raster_period_s = 2.0;
  const CoveragePlan raster(c, arc);
  double lo = 0, hi = 0;
  for (double t = 0; t < arc.duration(); t += 0.01) {
    lo = std::min(lo, raster.zOffset(t));
    hi = std::max(hi, raster.zOffset(t));
  }
  EXPECT_NEAR(hi, 0.01, 1e-3);
  EXPECT_NEAR(lo, -0.01, 1e-3);
  EXPECT_DOUBLE_EQ(raster.zOffset(0.0), 0.0);
  c.passes = 0;
  EXPECT_THROW(CoveragePlan(c, arc), std::invalid_argument);
}
