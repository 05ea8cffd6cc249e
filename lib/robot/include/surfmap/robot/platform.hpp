// The platform: two independently driven and steerable wheels, true motion with wheel slip,
// and odometry from encoders with nominal geometry (which cannot see the slip).
#pragma once

#include <Eigen/Core>
#include <array>
#include <random>

#include "surfmap/geometry/types.hpp"

namespace surfmap::robot {

struct PlatformConfig {
  // Nominal wheel contact points in the platform frame (m); see datasets/robots/hermies3.urdf.
  std::array<Eigen::Vector2d, 2> wheel_positions_m{Eigen::Vector2d(0.0, 0.38),
                                                   Eigen::Vector2d(0.0, -0.38)};
  double wheel_radius_m = 0.15;  // nominal rolling radius, used by the odometry
  double wheel_width_m = 0.08;   // the contact point wanders across this width
  double max_wheel_speed_mps = 0.45;
  // Slip: a seeded random process per wheel, invisible to the encoders.
  double contact_wander_m = 0.0;      // std of the contact point's offset along the axle
  double rolling_radius_noise = 0.0;  // std of the relative error of the effective radius
  double slip_correlation_s = 1.5;    // correlation time of both processes
};

struct WheelCommand {
  double steer_rad = 0.0;  // rolling direction in the platform frame
  double speed_mps = 0.0;  // signed ground speed along the rolling direction
};
using WheelCommands = std::array<WheelCommand, 2>;

// What the encoders report: accumulated wheel rotation (rad) and the steering angles.
struct EncoderReading {
  std::array<double, 2> wheel_angle_rad{0.0, 0.0};
  std::array<double, 2> steer_rad{0.0, 0.0};
};

// The body twist that best fits (least squares) the velocities of the given contact points.
Twist2 fitRigidTwist(const std::array<Eigen::Vector2d, 2>& points,
                     const std::array<Eigen::Vector2d, 2>& velocities);
// Moves a pose by a body twist held for dt (exact SE(2) exponential).
Pose2 integrateTwist(const Pose2& pose, const Twist2& twist, double dt);

// Steering angles and speeds that realise the twist with the nominal geometry. Wheel speeds
// above the limit scale the whole twist down, so the motion keeps its shape.
WheelCommands wheelCommandsFor(const Twist2& twist, const PlatformConfig& config);

class Platform {
 public:
  explicit Platform(const PlatformConfig& config);
  void reset(const Pose2& pose_world);
  void command(const WheelCommands& commands) { commands_ = commands; }
  // Advances the true motion by dt; draws the slip processes from rng in a fixed order.
  void step(double dt, std::mt19937_64& rng);

  const Pose2& truePose() const { return pose_; }
  const EncoderReading& encoders() const { return encoders_; }
  const PlatformConfig& config() const { return config_; }

 private:
  PlatformConfig config_;
  Pose2 pose_;
  WheelCommands commands_{};
  EncoderReading encoders_;
  std::array<double, 2> wander_{0.0, 0.0};  // unit-variance OU states
  std::array<double, 2> radius_{0.0, 0.0};
  double ou_dt_ = 0.0, ou_a_ = 0.0;  // the OU decay for the last dt, computed once
};

// Dead reckoning from encoder increments with the nominal wheel geometry.
class Odometry {
 public:
  explicit Odometry(const PlatformConfig& config) : config_(config) {}
  void reset(const Pose2& pose_world, const EncoderReading& encoders);
  // Integrates the increments since the last update, taken over dt seconds.
  void update(const EncoderReading& encoders, double dt);
  const Pose2& pose() const { return pose_; }

 private:
  PlatformConfig config_;
  Pose2 pose_;
  EncoderReading last_;
};

}  // namespace surfmap::robot
