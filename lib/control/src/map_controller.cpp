#include "surfmap/control/map_controller.hpp"

#include <Eigen/Eigenvalues>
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
  if (!(c.track_min_chord_m > 0.0 && c.track_max_chord_m > c.track_min_chord_m))
    bad("track_max_chord_m", c.track_max_chord_m, "must exceed track_min_chord_m > 0");
  if (!(c.track_memory >= 0.0 && c.track_memory < 1.0))
    bad("track_memory", c.track_memory, "must lie in [0, 1)");
  if (!(c.track_prior > 0.0)) bad("track_prior", c.track_prior, "must be positive");
}

void MapController::reset(const Eigen::Vector3d& beam) {
  beam_g_ = beam_c_ = beam.normalized();
  normal_ = -beam_c_;
  track_count_ = 0;
  chords_.setZero();
}

bool MapController::addTrackPoint(const Eigen::Vector3d& p) {
  if (track_count_ > 0 && (p - track_[0]).squaredNorm() == 0.0) return false;  // no new hit
  chords_ *= config_.track_memory;
  bool added = false;
  for (int k = 0; k < track_count_; ++k) {
    const Eigen::Vector3d c = p - track_[k];
    const double len = c.norm();
    if (len < config_.track_min_chord_m || len > config_.track_max_chord_m) continue;
    chords_ += (c / len) * (c / len).transpose();
    added = true;
  }
  for (int k = std::min(track_count_, kTrackPoints - 1); k > 0; --k) track_[k] = track_[k - 1];
  track_[0] = p;
  track_count_ = std::min(track_count_ + 1, kTrackPoints);
  return added;
}

MapGoal MapController::fallBack(const Eigen::Vector3d& p, double yaw, double z_target) {
  addTrackPoint(p);
  Eigen::Vector3d beam;
  if (chords_.trace() < 0.5) {
    // No track yet (the platform has not moved the hit): the paper's yaw, the elevation held.
    const double elevation = std::asin(std::clamp(beam_c_.z(), -1.0, 1.0));
    beam = {std::cos(elevation) * std::cos(yaw), std::cos(elevation) * std::sin(yaw),
            std::sin(elevation)};
    normal_ = -beam;
  } else {
    // The unit normal n that minimises sum_k w_k (n . c_k)^2 + prior * (1 - (n . n_last)^2): the
    // smallest eigenvector of the chords' scatter plus a prior that is zero along n_last. Chords
    // in two directions fix n; chords in one direction leave a circle of normals, of which the
    // one nearest n_last wins. A 3x3 solve per cycle; no map or library call fits a plane here,
    // since the points are a curve the map rejects by design.
    const Eigen::Matrix3d A = chords_ + config_.track_prior * (Eigen::Matrix3d::Identity() -
                                                               normal_ * normal_.transpose());
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(A);
    Eigen::Vector3d n = eig.eigenvectors().col(0);  // eigenvalues ascending
    if (n.dot(normal_) < 0.0) n = -n;               // towards the sensor, as the last one was
    normal_ = n.normalized();
    beam = -normal_;
  }
  beam_g_ = beam_c_ = rotateTowards(beam_c_, beam, config_.delta_rad);
  return goalFrom(p, normal_, z_target);
}

MapGoal MapController::update(const SurfaceEstimate& e, double z_target) {
  addTrackPoint(e.point_world);
  normal_ = e.normal_world.normalized();
  const Eigen::Vector3d beam_s = -normal_;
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
