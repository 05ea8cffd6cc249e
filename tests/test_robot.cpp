// The platform (rigid-body wheel kinematics, slip, odometry) and the range sensor.
#include <gtest/gtest.h>

#include <cmath>

#include "surfmap/robot/platform.hpp"
#include "surfmap/robot/range_sensor.hpp"
#include "surfmap/scene/scene.hpp"
#include "surfmap/scene/shapes.hpp"

using namespace surfmap;
using namespace surfmap::robot;

namespace {

// Drives a platform about a point 1.9 m ahead (the paper's arc) for `seconds` at 300 Hz, with
// odometry at 20 Hz; returns (true pose, odometry pose).
std::pair<Pose2, Pose2> driveArc(const PlatformConfig& cfg, double seconds, std::uint64_t seed) {
  Platform platform(cfg);
  Odometry odo(cfg);
  const Pose2 start{-1.9, 0.0, 0.0};
  platform.reset(start);
  odo.reset(start, platform.encoders());
  std::mt19937_64 rng(seed);
  const double omega = 0.1;
  const Twist2 twist{0.0, -omega * 1.9, omega};  // turning about (1.9, 0) in the body frame
  platform.command(wheelCommandsFor(twist, cfg));
  const int ticks = static_cast<int>(seconds * 300);
  for (int n = 1; n <= ticks; ++n) {
    platform.step(1.0 / 300, rng);
    if (n % 15 == 0) odo.update(platform.encoders(), 15.0 / 300);
  }
  return {platform.truePose(), odo.pose()};
}

}  // namespace

TEST(Platform, RigidTwistFitIsExactForRigidMotion) {
  const std::array<Eigen::Vector2d, 2> p{Eigen::Vector2d(0.3, 0.4), Eigen::Vector2d(-0.2, -0.5)};
  const Twist2 t{0.2, -0.1, 0.3};
  std::array<Eigen::Vector2d, 2> v;
  for (int i = 0; i < 2; ++i) v[i] = {t.vx - t.omega * p[i].y(), t.vy + t.omega * p[i].x()};
  const Twist2 f = fitRigidTwist(p, v);
  EXPECT_NEAR(f.vx, 0.2, 1e-12);
  EXPECT_NEAR(f.vy, -0.1, 1e-12);
  EXPECT_NEAR(f.omega, 0.3, 1e-12);
}

TEST(Platform, IntegrateTwistFollowsTheCircle) {
  // 1 rad/s with 1 m/s forward: a unit circle about (0, 1); a quarter turn lands at (1, 1).
  const Pose2 p = integrateTwist({0.0, 0.0, 0.0}, {1.0, 0.0, 1.0}, kPi / 2);
  EXPECT_NEAR(p.x, 1.0, 1e-12);
  EXPECT_NEAR(p.y, 1.0, 1e-12);
  EXPECT_NEAR(p.theta, kPi / 2, 1e-12);
}

TEST(Platform, WheelCommandsSteerAboutTheTurningCentre) {
  const PlatformConfig cfg;
  const WheelCommands w = wheelCommandsFor({0.0, -0.19, 0.1}, cfg);
  // Each wheel rolls perpendicular to the line to the centre (1.9, 0), at omega * radius.
  for (int i = 0; i < 2; ++i) {
    const Eigen::Vector2d r = Eigen::Vector2d(1.9, 0.0) - cfg.wheel_positions_m[i];
    const Eigen::Vector2d roll(std::cos(w[i].steer_rad), std::sin(w[i].steer_rad));
    EXPECT_NEAR(roll.dot(r), 0.0, 1e-12);
    EXPECT_NEAR(w[i].speed_mps, 0.1 * r.norm(), 1e-12);
  }
  // The limit scales the whole twist so the motion keeps its shape.
  const WheelCommands fast = wheelCommandsFor({0.0, -1.9, 1.0}, cfg);
  EXPECT_NEAR(std::max(fast[0].speed_mps, fast[1].speed_mps), cfg.max_wheel_speed_mps, 1e-12);
  EXPECT_NEAR(fast[0].speed_mps / fast[1].speed_mps, w[0].speed_mps / w[1].speed_mps, 1e-12);
}

TEST(Platform, WithoutSlipOdometryIsExact) {
  const auto [truth, odo] = driveArc(PlatformConfig{}, 20.0, 1);
  EXPECT_NEAR(std::hypot(truth.x, truth.y), 1.9, 1e-9);  // on the circle
  EXPECT_NEAR(truth.theta, 2.0, 1e-9);
  EXPECT_NEAR(odo.x, truth.x, 1e-9);
  EXPECT_NEAR(odo.y, truth.y, 1e-9);
  EXPECT_NEAR(odo.theta, truth.theta, 1e-9);
}

TEST(Platform, SlipMakesDriftThatOdometryCannotSee) {
  PlatformConfig cfg;
  cfg.contact_wander_m = 0.02;
  cfg.rolling_radius_noise = 0.01;
  const auto [truth, odo] = driveArc(cfg, 20.0, 7);
  const double drift = std::hypot(truth.x - odo.x, truth.y - odo.y);
  EXPECT_GT(drift, 1e-3);  // millimetres to centimetres over 3.8 m of travel
  EXPECT_LT(drift, 0.2);
  // Odometry still believes in the nominal circle.
  EXPECT_NEAR(std::hypot(odo.x, odo.y), 1.9, 1e-9);
  // Same seed, same slip.
  const auto [truth2, odo2] = driveArc(cfg, 20.0, 7);
  EXPECT_EQ(truth.x, truth2.x);
  EXPECT_EQ(truth.theta, truth2.theta);
}

TEST(RangeSensor, DistanceToAPlane) {
  // A box face at x = 0.3 (0.6 m box centred on the z axis); sensor at x = 0 pointing +x... from
  // outside: hand at x = 0.5 looking -x, detector L ahead at x = 0.438 -> D = 0.138.
  const scene::Scene s(scene::makeBox(0.6, 0.6, 0.8));
  RangeSensorConfig cfg;
  cfg.noise_sigma_m = 0.0;
  const RangeSensor sensor(cfg);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.5, 0.05, 0.4);
  std::mt19937_64 rng(1);
  const RangeReading r = sensor.measure(s, T, rng);
  ASSERT_TRUE(r.distance_m.has_value());
  EXPECT_NEAR(*r.distance_m, 0.5 - 0.3 - 0.062, 1e-9);
  EXPECT_NEAR(r.incidence_rad, 0.0, 1e-9);
  // Tilted 30 degrees: D = 0.138 / cos 30.
  T.linear() = Eigen::AngleAxisd(kPi + kPi / 6, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() =
      Eigen::Vector3d(0.5 + 0.062 * std::cos(kPi / 6), 0.062 * std::sin(kPi / 6), 0.4);
  const RangeReading tilted = sensor.measure(s, T, rng);
  ASSERT_TRUE(tilted.distance_m.has_value());
  EXPECT_NEAR(*tilted.distance_m, (0.5 - 0.3) / std::cos(kPi / 6), 1e-9);
  EXPECT_NEAR(tilted.incidence_rad, kPi / 6, 1e-9);
}

TEST(RangeSensor, DistanceToACylinderAndTheNoise) {
  const scene::Scene s(scene::makeBarrel(0.286, 0.851));
  RangeSensorConfig cfg;
  cfg.noise_sigma_m = 0.0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(-0.45, 0.0, 0.4);  // beam +x towards the axis
  std::mt19937_64 rng(3);
  const RangeReading r = RangeSensor(cfg).measure(s, T, rng);
  ASSERT_TRUE(r.distance_m.has_value());
  // 0.45 - 0.286 - 0.062 = 0.102, within the mesh's chordal error.
  EXPECT_NEAR(*r.distance_m, 0.102, 2e-5);
  // Offset sideways by 0.1 m the beam meets the circle at x = -sqrt(r^2 - 0.1^2).
  T.translation().y() = 0.1;
  const RangeReading side = RangeSensor(cfg).measure(s, T, rng);
  ASSERT_TRUE(side.distance_m.has_value());
  EXPECT_NEAR(*side.distance_m, -std::sqrt(0.286 * 0.286 - 0.01) + 0.45 - 0.062, 5e-5);
  EXPECT_NEAR(side.incidence_rad, std::asin(0.1 / 0.286), 0.01);
  // Noise: sigma 0.02 mm over many readings.
  cfg.noise_sigma_m = 2e-5;
  T.translation().y() = 0.0;
  const RangeSensor noisy(cfg);
  double sum = 0, sq = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const double d = *noisy.measure(s, T, rng).distance_m - *r.distance_m;
    sum += d;
    sq += d * d;
  }
  EXPECT_NEAR(std::sqrt(sq / n - (sum / n) * (sum / n)), 2e-5, 2e-6);
}

TEST(RangeSensor, WindowAndGrazingDropouts) {
  const scene::Scene s(scene::makeBox(0.6, 0.6, 0.8));
  RangeSensorConfig cfg;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::mt19937_64 rng(1);
  T.translation() = Eigen::Vector3d(0.9, 0.0, 0.4);  // D = 0.538 > max_range 0.25
  EXPECT_FALSE(RangeSensor(cfg).measure(s, T, rng).distance_m.has_value());
  T.translation() = Eigen::Vector3d(0.37, 0.0, 0.4);  // D = 0.008 < min_range 0.03
  EXPECT_FALSE(RangeSensor(cfg).measure(s, T, rng).distance_m.has_value());
  // 80 degrees off the normal: beyond max_incidence_deg = 75.
  T.linear() = Eigen::AngleAxisd(kPi - 80 * kPi / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.32, -0.2, 0.4);
  const RangeReading r = RangeSensor(cfg).measure(s, T, rng);
  ASSERT_TRUE(r.true_hit.has_value());  // the beam does reach the face ...
  EXPECT_NEAR(r.incidence_rad, 80 * kPi / 180, 1e-9);
  EXPECT_FALSE(r.distance_m.has_value());  // ... but too obliquely to return
  // A reading the noise takes out of the window is none either (sigma 1 m kept -1.2 and 3 m).
  cfg.noise_sigma_m = 1.0;
  T.linear() = Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.5, 0.0, 0.4);  // D = 0.138 before the noise
  const RangeSensor wild(cfg);
  int returns = 0;
  for (int i = 0; i < 2000; ++i)
    if (const auto d = wild.measure(s, T, rng).distance_m) {
      ++returns;
      EXPECT_GE(*d, cfg.min_range_m);
      EXPECT_LE(*d, cfg.max_range_m);
    }
  EXPECT_GT(returns, 0);
  EXPECT_LT(returns, 400);  // P(0.03 <= 0.138 + N(0, 1) <= 0.25) = 8.6 %
}
