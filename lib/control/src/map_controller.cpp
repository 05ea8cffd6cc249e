#include "surfmap/control/map_controller.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace surfmap::control {

Eigen::Vector3d rotateTowards(const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                              double max_angle_rad) {
  const double angle = std::atan2(from.cross(to).norm(), from.dot(to));
  if (angle <= max_angle_rad) return to.normalized();
  Eigen::Vector3d axis = from.cross(to);
  if (axis.norm() < 1e-12) {
    // Opposite vectors: any axis perpendicular to `from` turns it the right way.
    axis = from.unitOrthogonal();
  }
  return (Eigen::AngleAxisd(max_angle_rad, axis.normalized()) * from).normalized();
}

MapController::MapController(const MapControllerConfig& c) : config_(c) {
  auto bad = [](const char* key, double v, const char* rule) {
    std::ostringstream m;
    m << "map." << key << " = " << v << ": " << rule;
    throw std::invalid_argument(m.str());
  };
  if (!(c.mu > 0.0 && c.mu <= 1.0)) bad("mu", c.mu, "must lie in (0, 1]");
  if (!(c.delta_rad > 0.0)) bad("delta_rad", c.delta_rad, "must be positive");
  if (!(c.max_z_shift_m >= 0.0)) bad("max_z_shift_m", c.max_z_shift_m, "must not be negative");
}

void MapController::reset(const Eigen::Vector3d& beam) { beam_g_ = beam_c_ = beam.normalized(); }

MapGoal MapController::fallBack(const Eigen::Vector3d& p, double yaw, double z_target) {
  const double elevation = std::asin(std::clamp(beam_c_.z(), -1.0, 1.0));
  const Eigen::Vector3d beam(std::cos(elevation) * std::cos(yaw),
                             std::cos(elevation) * std::sin(yaw), std::sin(elevation));
  beam_g_ = beam_c_ = rotateTowards(beam_c_, beam, config_.delta_rad);
  return goalFrom(p, -beam_c_, z_target);
}

MapGoal MapController::update(const SurfaceEstimate& e, double z_target) {
  const Eigen::Vector3d beam_s = -e.normal_world.normalized();
  // The paper's filters, on the 3-D beam direction: eq. (9) as a normalised blend, eq. (10) as a
  // bounded turn. Updated in the paper's order: theta_c follows the previous theta_g.
  const Eigen::Vector3d beam_g_prev = beam_g_;
  beam_g_ = ((1.0 - config_.mu) * beam_g_ + config_.mu * beam_s).normalized();
  beam_c_ = rotateTowards(beam_c_, config_.mu >= 1.0 ? beam_g_ : beam_g_prev, config_.delta_rad);

  return goalFrom(e.point_world, e.normal_world, z_target);
}

MapGoal MapController::goalFrom(Eigen::Vector3d aim, const Eigen::Vector3d& n,
                                double z_target) const {
  // Slide the aim point along the surface towards the wanted height: the up direction in the
  // tangent plane, scaled to rise one metre per metre of z.
  const Eigen::Vector3d up_tangent = Eigen::Vector3d::UnitZ() - n.z() * n;
  if (up_tangent.z() > 0.05) {  // not on a horizontal face, where z cannot change along it
    const double dz = std::clamp(z_target - aim.z(), -config_.max_z_shift_m, config_.max_z_shift_m);
    aim += (dz / up_tangent.z()) * up_tangent;
  }
  return {aim - (config_.D_g_m + config_.L_m) * beam_c_, beam_c_};
}

}  // namespace surfmap::control
