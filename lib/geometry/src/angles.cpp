#include <cmath>

#include "surfmap/geometry/types.hpp"

namespace surfmap {

double wrapAngle(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a <= 0.0) a += 2.0 * kPi;
  return a - kPi;
}

Pose2 compose(const Pose2& a, const Pose2& b) {
  const double c = std::cos(a.theta), s = std::sin(a.theta);
  return {a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, wrapAngle(a.theta + b.theta)};
}

Pose2 between(const Pose2& a, const Pose2& c) {
  const double co = std::cos(a.theta), s = std::sin(a.theta);
  const double dx = c.x - a.x, dy = c.y - a.y;
  return {co * dx + s * dy, -s * dx + co * dy, wrapAngle(c.theta - a.theta)};
}

Eigen::Vector2d transformPoint(const Pose2& pose, const Eigen::Vector2d& p) {
  const double c = std::cos(pose.theta), s = std::sin(pose.theta);
  return {pose.x + c * p.x() - s * p.y(), pose.y + s * p.x() + c * p.y()};
}

Eigen::Vector2d inverseTransformPoint(const Pose2& pose, const Eigen::Vector2d& p) {
  const double c = std::cos(pose.theta), s = std::sin(pose.theta);
  const double dx = p.x() - pose.x, dy = p.y() - pose.y;
  return {c * dx + s * dy, -s * dx + c * dy};
}

Eigen::Isometry3d toIsometry(const Pose2& pose, double z) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(pose.theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(pose.x, pose.y, z);
  return T;
}

}  // namespace surfmap
