#include "surfmap/control/platform_controller.hpp"

#include <cmath>

namespace surfmap::control {

Twist2 trackingTwist(const TrajectoryPoint& ref, const Pose2& odom,
                     const PlatformControllerConfig& c) {
  // Error of the reference seen from the odometry pose; the reference twist is turned into the
  // odometry frame so that feed-forward stays exact when the error is small.
  const Pose2 e = between(odom, ref.pose_world);
  const double ce = std::cos(e.theta), se = std::sin(e.theta);
  Twist2 t;
  t.vx = ce * ref.twist_body.vx - se * ref.twist_body.vy + c.gain_position_per_s * e.x;
  t.vy = se * ref.twist_body.vx + ce * ref.twist_body.vy + c.gain_position_per_s * e.y;
  t.omega = ref.twist_body.omega + c.gain_heading_per_s * e.theta;
  return t;
}

}  // namespace surfmap::control
