#include "surfmap/control/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace surfmap::control {

ArcTrajectory::ArcTrajectory(const ArcTrajectoryConfig& c, const Pose2& start)
    : config_(c), start_(start) {
  radius_ = std::hypot(start.x - c.center_m.x(), start.y - c.center_m.y());
  if (radius_ < 1e-6) throw std::invalid_argument("trajectory.center_m is the start position");
  if (!(c.speed_mps > 0.0)) throw std::invalid_argument("trajectory.speed_mps must be positive");
  if (!(c.accel_mps2 > 0.0)) throw std::invalid_argument("trajectory.accel_mps2 must be positive");
  if (c.start_delay_s < 0.0 || c.end_dwell_s < 0.0)
    throw std::invalid_argument("trajectory delays must not be negative");
  sweep_ = deg2rad(c.sweep_deg);
  rate_max_ = c.speed_mps / radius_;
  accel_ = c.accel_mps2 / radius_;
  const double total = std::abs(sweep_);
  // Trapezoidal rate profile, triangular when the sweep is too short to reach the peak rate.
  t_ramp_ = rate_max_ / accel_;
  if (accel_ * t_ramp_ * t_ramp_ > total) {
    t_ramp_ = std::sqrt(total / accel_);
    rate_max_ = accel_ * t_ramp_;
  }
  const double cruise = total > 0.0 ? (total - accel_ * t_ramp_ * t_ramp_) / rate_max_ : 0.0;
  t_leg_ = total > 0.0 ? 2.0 * t_ramp_ + cruise : 0.0;
  duration_ = c.start_delay_s + t_leg_ * (c.return_to_start ? 2.0 : 1.0) + c.end_dwell_s;
}

void ArcTrajectory::leg(double s, double& angle, double& rate) const {
  const double total = std::abs(sweep_);
  if (s <= 0.0) {
    angle = 0.0, rate = 0.0;
  } else if (s < t_ramp_) {
    angle = 0.5 * accel_ * s * s, rate = accel_ * s;
  } else if (s < t_leg_ - t_ramp_) {
    angle = 0.5 * accel_ * t_ramp_ * t_ramp_ + rate_max_ * (s - t_ramp_), rate = rate_max_;
  } else if (s < t_leg_) {
    const double r = t_leg_ - s;
    angle = total - 0.5 * accel_ * r * r, rate = accel_ * r;
  } else {
    angle = total, rate = 0.0;
  }
}

TrajectoryPoint ArcTrajectory::at(double t) const {
  double angle = 0.0, rate = 0.0;
  const double s = t - config_.start_delay_s;
  if (s < t_leg_ || !config_.return_to_start) {
    leg(s, angle, rate);
  } else {
    leg(s - t_leg_, angle, rate);
    angle = std::abs(sweep_) - angle;
    rate = -rate;
  }
  const double sign = sweep_ < 0.0 ? -1.0 : 1.0;
  angle *= sign;
  rate *= sign;
  // Rigid rotation of the start pose about the centre.
  const double c = std::cos(angle), sn = std::sin(angle);
  const Eigen::Vector2d r0(start_.x - config_.center_m.x(), start_.y - config_.center_m.y());
  const Eigen::Vector2d r(c * r0.x() - sn * r0.y(), sn * r0.x() + c * r0.y());
  TrajectoryPoint p;
  p.pose_world = {config_.center_m.x() + r.x(), config_.center_m.y() + r.y(),
                  wrapAngle(start_.theta + angle)};
  // Velocity of the origin: rate * z x r, in the world; then into the body frame.
  const Eigen::Vector2d v_world(-rate * r.y(), rate * r.x());
  const double ch = std::cos(p.pose_world.theta), sh = std::sin(p.pose_world.theta);
  p.twist_body = {ch * v_world.x() + sh * v_world.y(), -sh * v_world.x() + ch * v_world.y(), rate};
  return p;
}

bool ArcTrajectory::endsAtStart() const {
  if (config_.return_to_start) return true;
  const double turns = std::abs(sweep_) / (2.0 * kPi);
  return std::abs(turns - std::round(turns)) < 1e-9;
}

TrajectoryPoint CoveragePlan::at(double t) const {
  // Each pass started at the arc's start: the reference jumped back 3.3 m from where the last
  // pass ended, and the platform cut across at its full speed.
  if (arc_.endsAtStart() || pass(t) % 2 == 0) return arc_.at(local(t));
  TrajectoryPoint p = arc_.at(arc_.duration() - local(t));
  p.twist_body = {-p.twist_body.vx, -p.twist_body.vy, -p.twist_body.omega};
  return p;
}

CoveragePlan::CoveragePlan(const CoverageConfig& c, const ArcTrajectory& arc)
    : config_(c), arc_(arc) {
  if (c.passes < 1) throw std::invalid_argument("coverage.passes must be at least 1");
  if (!(c.raster_amplitude_m >= 0.0))
    throw std::invalid_argument("coverage.raster_amplitude_m must not be negative");
  if (!(c.raster_period_s > 0.0))
    throw std::invalid_argument("coverage.raster_period_s must be positive");
}

int CoveragePlan::pass(double t) const {
  if (!(arc_.duration() > 0.0)) return 0;  // an arc of no time: everything is the first pass
  const int k = static_cast<int>(std::floor(t / arc_.duration()));
  return std::clamp(k, 0, config_.passes - 1);
}

double CoveragePlan::zOffset(double t) const {
  const double base = pass(t) * config_.z_step_m;
  if (config_.raster_amplitude_m <= 0.0 || !(arc_.peakRate() > 0.0)) return base;
  // The raster scales with the platform's speed, so it fades in and out with the motion and each
  // pass starts and ends at its own height.
  const double speed = std::abs(at(t).twist_body.omega) / arc_.peakRate();
  return base + speed * config_.raster_amplitude_m *
                    std::sin(2.0 * kPi * local(t) / config_.raster_period_s);
}

}  // namespace surfmap::control
