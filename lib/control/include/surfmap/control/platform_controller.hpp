// Platform trajectory tracking at 20 Hz: reference twist plus feedback on the odometry error.
#pragma once

#include "surfmap/control/trajectory.hpp"
#include "surfmap/geometry/types.hpp"

namespace surfmap::control {

struct PlatformControllerConfig {
  double rate_hz = 20.0;
  double gain_position_per_s = 1.0;  // position error (m) -> velocity (m/s)
  double gain_heading_per_s = 1.0;   // heading error (rad) -> yaw rate (rad/s)
};

// The body twist that follows `reference` from `odometry` (both world poses): the platform only
// knows its odometry, so errors the odometry cannot see are never corrected.
Twist2 trackingTwist(const TrajectoryPoint& reference, const Pose2& odometry,
                     const PlatformControllerConfig& config);

}  // namespace surfmap::control
