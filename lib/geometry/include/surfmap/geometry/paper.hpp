// The seed paper's surface-following equations (1)-(12), one function each.
//
// Symbols follow the paper (Reister et al., ORNL 1993). Errata applied: eq. (6) uses x_d (the
// paper prints s_d); the home y_h is 0.356 (eq. 2), not the printed 0.365.
// Angle convention: theta_h, theta_c and theta_s are the direction of the beam, from the hand
// into the surface (the inward surface normal), in the platform frame.
#pragma once

#include <Eigen/Core>

#include "surfmap/geometry/types.hpp"

namespace surfmap::paper {

// eqs. (1)-(3): hand configuration in the arm frame (x_b, y_b, theta_b) -> platform frame
// (x_h, y_h, theta_h). The arm base sits at x = base_x_m on the platform x axis, turned 180°.
Pose2 handInPlatform(const Pose2& hand_arm, double base_x_m);
// The inverse of eqs. (1)-(3): used to send a platform-frame goal to the arm.
Pose2 handInArm(const Pose2& hand_platform, double base_x_m);

// eqs. (4)-(5): the surface point (x_d, y_d) in the platform frame from the hand pose, the
// measured distance D and the sensor length L.
Eigen::Vector2d surfaceInPlatform(const Pose2& hand_platform, double D_m, double L_m);

// eqs. (6)-(7): a platform-frame point in the world frame, given the platform pose
// (x_p, y_p, phi_p).
Eigen::Vector2d platformToWorld(const Pose2& platform_world, const Eigen::Vector2d& p_platform);

// eq. (8): the surface normal in the platform frame from the world-frame normal psi.
double normalInPlatform(double psi, double phi_p);

// eq. (9): running average theta_g(t+1) = (1 - mu) theta_g(t) + mu theta_s(t). Computed on the
// wrapped difference so that angles either side of ±pi average correctly.
double runningAverage(double theta_g, double theta_s, double mu);

// eq. (10): theta_c(t+1) = theta_c(t) + clamp(theta_g - theta_c, -delta, delta).
double rateLimit(double theta_c, double theta_g, double delta);

// eqs. (11)-(12): hand goal (x_c, y_c) in the platform frame, placed D_g + L behind the surface
// point along the target orientation theta_c.
Eigen::Vector2d handGoal(const Eigen::Vector2d& p_d, double theta_c, double D_g_m, double L_m);

}  // namespace surfmap::paper
