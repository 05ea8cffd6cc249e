#include "surfmap/geometry/paper.hpp"

#include <algorithm>
#include <cmath>

namespace surfmap::paper {

Pose2 handInPlatform(const Pose2& hand_arm, double base_x_m) {
  return {-hand_arm.x + base_x_m,                  // eq. (1)
          -hand_arm.y,                             // eq. (2)
          wrapAngle(hand_arm.theta - kPi / 2.0)};  // eq. (3)
}

Pose2 handInArm(const Pose2& hand_platform, double base_x_m) {
  return {base_x_m - hand_platform.x, -hand_platform.y, wrapAngle(hand_platform.theta + kPi / 2.0)};
}

Eigen::Vector2d surfaceInPlatform(const Pose2& h, double D_m, double L_m) {
  return {h.x + (D_m + L_m) * std::cos(h.theta),   // eq. (4)
          h.y + (D_m + L_m) * std::sin(h.theta)};  // eq. (5)
}

Eigen::Vector2d platformToWorld(const Pose2& p, const Eigen::Vector2d& d) {
  const double c = std::cos(p.theta), s = std::sin(p.theta);
  return {p.x + d.x() * c - d.y() * s,   // eq. (6), with x_d for the paper's misprinted s_d
          p.y + d.x() * s + d.y() * c};  // eq. (7)
}

double normalInPlatform(double psi, double phi_p) { return wrapAngle(psi - phi_p); }  // eq. (8)

double runningAverage(double theta_g, double theta_s, double mu) {
  return wrapAngle(theta_g + mu * wrapAngle(theta_s - theta_g));  // eq. (9)
}

double rateLimit(double theta_c, double theta_g, double delta) {
  const double eps = std::clamp(wrapAngle(theta_g - theta_c), -delta, delta);
  return wrapAngle(theta_c + eps);  // eq. (10)
}

Eigen::Vector2d handGoal(const Eigen::Vector2d& p_d, double theta_c, double D_g_m, double L_m) {
  return {p_d.x() - (D_g_m + L_m) * std::cos(theta_c),   // eq. (11)
          p_d.y() - (D_g_m + L_m) * std::sin(theta_c)};  // eq. (12)
}

}  // namespace surfmap::paper
