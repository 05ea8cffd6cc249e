// Platform reference paths: an arc about a centre and back to the start.
#pragma once

#include <Eigen/Core>

#include "surfmap/geometry/types.hpp"

namespace surfmap::control {

struct ArcTrajectoryConfig {
  Eigen::Vector2d center_m{0.0, 0.0};  // world point the platform turns about
  double sweep_deg = 120.0;            // signed: positive is counter-clockwise
  double speed_mps = 0.3;              // peak speed of the platform origin
  double accel_mps2 = 0.3;             // of the platform origin
  double start_delay_s = 1.0;          // still at the start while the arm locks on
  double end_dwell_s = 1.0;            // still at the end
  bool return_to_start = true;         // out along the arc and back
};

struct TrajectoryPoint {
  Pose2 pose_world;
  Twist2 twist_body;  // reference velocity in the reference pose's own frame
};

// The platform turns rigidly about the centre, so it keeps facing what it faces at the start.
class ArcTrajectory {
 public:
  // Throws std::invalid_argument for a start on the centre or non-positive speed/acceleration.
  ArcTrajectory(const ArcTrajectoryConfig& config, const Pose2& start_world);
  TrajectoryPoint at(double t) const;
  double duration() const { return duration_; }
  double radius() const { return radius_; }
  // Peak yaw rate about the centre (rad/s).
  double peakRate() const { return rate_max_; }
  // Whether it ends where it started: it returns, or sweeps whole turns.
  bool endsAtStart() const;

 private:
  // Angle swept and its rate at time s into one leg.
  void leg(double s, double& angle, double& rate) const;
  ArcTrajectoryConfig config_;
  Pose2 start_;
  double radius_ = 0.0, sweep_ = 0.0, rate_max_ = 0.0, accel_ = 0.0;
  double t_ramp_ = 0.0, t_leg_ = 0.0, duration_ = 0.0;
};

// Coverage: map a surface, not one curve. The arc is driven `passes` times, each pass at a beam
// height z_step_m above the previous one, optionally with a z raster while the platform moves.
struct CoverageConfig {
  int passes = 1;
  double z_step_m = 0.0;            // height change between passes (signed)
  double raster_amplitude_m = 0.0;  // z raster about the pass height
  double raster_period_s = 4.0;
};

class CoveragePlan {
 public:
  // Throws std::invalid_argument for passes < 1, a negative amplitude or a non-positive period.
  CoveragePlan(const CoverageConfig& config, const ArcTrajectory& arc);
  // An arc that ends elsewhere than it starts (return_to_start false, not whole turns) is driven
  // back on every other pass, so that a pass starts where the last one ended.
  TrajectoryPoint at(double t) const;
  // Offset of the beam height from the start height at time t (m).
  double zOffset(double t) const;
  int pass(double t) const;
  double duration() const { return arc_.duration() * config_.passes; }

 private:
  double local(double t) const { return t - pass(t) * arc_.duration(); }
  CoverageConfig config_;
  ArcTrajectory arc_;
};

}  // namespace surfmap::control
