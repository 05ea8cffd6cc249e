// Small shared geometric vocabulary: planar poses and angle helpers (Eigen only).
#pragma once

#include <Eigen/Geometry>
#include <cmath>

namespace surfmap {

// A planar pose: position in metres, heading in radians (counter-clockwise from +x).
struct Pose2 {
  double x = 0.0;
  double y = 0.0;
  double theta = 0.0;
};

// A planar velocity of a rigid body in its own frame: forward, left (m/s) and yaw rate (rad/s).
struct Twist2 {
  double vx = 0.0;
  double vy = 0.0;
  double omega = 0.0;
};

constexpr double kPi = 3.14159265358979323846;

// Wraps an angle to (-pi, pi].
double wrapAngle(double a);

// Composition a ∘ b of planar poses (b expressed in a's frame).
Pose2 compose(const Pose2& a, const Pose2& b);
// The pose b such that compose(a, b) == c.
Pose2 between(const Pose2& a, const Pose2& c);
// A point given in frame `pose` expressed in the parent frame, and the reverse.
Eigen::Vector2d transformPoint(const Pose2& pose, const Eigen::Vector2d& p_local);
Eigen::Vector2d inverseTransformPoint(const Pose2& pose, const Eigen::Vector2d& p_parent);

// Planar pose lifted to SE(3): rotation about z, translation (x, y, z).
Eigen::Isometry3d toIsometry(const Pose2& pose, double z = 0.0);

inline double deg2rad(double d) { return d * kPi / 180.0; }
// The gap between neighbouring 32-bit floats at a coordinate of this magnitude (0 at 0): what
// assimp's meshes, PCL's clouds and most mesh files round to (0.12 mm past 1024 m).
inline double float32Spacing(double magnitude) {
  return magnitude > 0.0 ? std::ldexp(1.0, std::ilogb(magnitude) - 23) : 0.0;
}
inline double rad2deg(double r) { return r * 180.0 / kPi; }

}  // namespace surfmap
