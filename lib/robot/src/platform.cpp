#include "surfmap/robot/platform.hpp"

#include <algorithm>
#include <cmath>

namespace surfmap::robot {
namespace {

Eigen::Vector2d unit(double angle) { return {std::cos(angle), std::sin(angle)}; }

// One step of a unit-variance Ornstein-Uhlenbeck process: x' = a x + sqrt(1 - a^2) n, with
// a = exp(-dt / tau) for correlation time tau.
double ouStep(double x, double a, std::normal_distribution<double>& n, std::mt19937_64& rng) {
  return a * x + std::sqrt(1.0 - a * a) * n(rng);
}

}  // namespace

Twist2 fitRigidTwist(const std::array<Eigen::Vector2d, 2>& p,
                     const std::array<Eigen::Vector2d, 2>& v) {
  // v_i = v + omega * perp(p_i); least squares about the centroid decouples omega from v.
  const Eigen::Vector2d pc = 0.5 * (p[0] + p[1]);
  const Eigen::Vector2d vc = 0.5 * (v[0] + v[1]);
  double num = 0.0, den = 0.0;
  for (int i = 0; i < 2; ++i) {
    const Eigen::Vector2d r = p[i] - pc, dv = v[i] - vc;
    num += r.x() * dv.y() - r.y() * dv.x();
    den += r.squaredNorm();
  }
  const double omega = den > 0.0 ? num / den : 0.0;
  return {vc.x() + omega * pc.y(), vc.y() - omega * pc.x(), omega};
}

Pose2 integrateTwist(const Pose2& pose, const Twist2& t, double dt) {
  const double dth = t.omega * dt;
  double a, b;  // sin(dth)/dth and (1 - cos(dth))/dth, with their series near zero
  if (std::abs(dth) < 1e-9) {
    a = 1.0 - dth * dth / 6.0;
    b = dth / 2.0;
  } else {
    a = std::sin(dth) / dth;
    b = (1.0 - std::cos(dth)) / dth;
  }
  const Pose2 delta{(a * t.vx - b * t.vy) * dt, (b * t.vx + a * t.vy) * dt, dth};
  return compose(pose, delta);
}

WheelCommands wheelCommandsFor(const Twist2& t, const PlatformConfig& c) {
  WheelCommands out;
  double fastest = 0.0;
  std::array<Eigen::Vector2d, 2> vel;
  for (int i = 0; i < 2; ++i) {
    const Eigen::Vector2d& p = c.wheel_positions_m[i];
    vel[i] = Eigen::Vector2d(t.vx - t.omega * p.y(), t.vy + t.omega * p.x());
    fastest = std::max(fastest, vel[i].norm());
  }
  const double scale = fastest > c.max_wheel_speed_mps ? c.max_wheel_speed_mps / fastest : 1.0;
  for (int i = 0; i < 2; ++i) {
    const double speed = vel[i].norm() * scale;
    // A wheel at rest keeps its steering angle of zero; there is no direction to follow.
    out[i].steer_rad = speed > 1e-12 ? std::atan2(vel[i].y(), vel[i].x()) : 0.0;
    out[i].speed_mps = speed;
  }
  return out;
}

Platform::Platform(const PlatformConfig& config) : config_(config) {}

void Platform::reset(const Pose2& pose_world) {
  pose_ = pose_world;
  encoders_ = {};
  commands_ = {};
  wander_ = {0.0, 0.0};
  radius_ = {0.0, 0.0};
}

void Platform::step(double dt, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  if (dt != ou_dt_) {
    ou_dt_ = dt;
    ou_a_ = std::exp(-dt / config_.slip_correlation_s);
  }
  std::array<Eigen::Vector2d, 2> contact, vel;
  for (int i = 0; i < 2; ++i) {
    wander_[i] = ouStep(wander_[i], ou_a_, n, rng);
    radius_[i] = ouStep(radius_[i], ou_a_, n, rng);
    const WheelCommand& cmd = commands_[i];
    const Eigen::Vector2d roll = unit(cmd.steer_rad), axle(-roll.y(), roll.x());
    // The wide rubber wheel touches the floor somewhere across its width, not at its centre.
    const double half = 0.5 * config_.wheel_width_m;
    const double offset = std::clamp(config_.contact_wander_m * wander_[i], -half, half);
    contact[i] = config_.wheel_positions_m[i] + offset * axle;
    const double rotation_rate = cmd.speed_mps / config_.wheel_radius_m;
    const double effective_radius =
        config_.wheel_radius_m * (1.0 + config_.rolling_radius_noise * radius_[i]);
    vel[i] = rotation_rate * effective_radius * roll;
    encoders_.wheel_angle_rad[i] += rotation_rate * dt;
    encoders_.steer_rad[i] = cmd.steer_rad;
  }
  // The body moves as the rigid motion that best fits what the wheels actually do; the misfit
  // between wheels is slip, and the encoders never see it.
  pose_ = integrateTwist(pose_, fitRigidTwist(contact, vel), dt);
}

void Odometry::reset(const Pose2& pose_world, const EncoderReading& encoders) {
  pose_ = pose_world;
  last_ = encoders;
}

void Odometry::update(const EncoderReading& enc, double dt) {
  if (dt <= 0.0) return;
  std::array<Eigen::Vector2d, 2> vel;
  for (int i = 0; i < 2; ++i) {
    const double dist =
        (enc.wheel_angle_rad[i] - last_.wheel_angle_rad[i]) * config_.wheel_radius_m;
    vel[i] = (dist / dt) * unit(enc.steer_rad[i]);
  }
  pose_ = integrateTwist(pose_, fitRigidTwist(config_.wheel_positions_m, vel), dt);
  last_ = enc;
}

}  // namespace surfmap::robot
