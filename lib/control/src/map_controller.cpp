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
  if (!(c.search_after_s > 0.0)) bad("search_after_s", c.search_after_s, "must be positive");
  if (!(c.search_depth_m > 0.0)) bad("search_depth_m", c.search_depth_m, "must be positive");
  if (!(c.search_sweep_m >= 0.0))
    bad("search_sweep_m", c.search_sweep_m, "must not be negative (0: no sweep)");
  if (!(c.search_sweep_after_s >= 0.0))
    bad("search_sweep_after_s", c.search_sweep_after_s, "must not be negative");
  if (!(c.search_sweep_period_s > 0.0))
    bad("search_sweep_period_s", c.search_sweep_period_s, "must be positive");
  if (!(c.edge_turn_rad >= 0.0 && std::isfinite(c.edge_turn_rad)))
    bad("edge_turn_rad", c.edge_turn_rad, "must not be negative (0: no turn at edges)");
  if (!(c.search_sweep_pitch_m > 0.0))
    bad("search_sweep_pitch_m", c.search_sweep_pitch_m, "must be positive");
  if (!(c.cycle_s > 0.0)) bad("cycle_s", c.cycle_s, "must be positive");
  if (!(c.max_age_s >= 0.0)) bad("max_age_s", c.max_age_s, "must not be negative (0: all points)");
  if (!(c.range_gain >= 0.0 && c.range_gain <= 1.0))
    bad("range_gain", c.range_gain, "must lie in [0, 1]");
  if (!(c.range_trim_max_m >= 0.0))
    bad("range_trim_max_m", c.range_trim_max_m, "must not be negative");
  if (!(c.range_skip_m > 0.0)) bad("range_skip_m", c.range_skip_m, "must be positive");
  if (!(c.track_min_chord_m > 0.0 && c.track_max_chord_m > c.track_min_chord_m))
    bad("track_max_chord_m", c.track_max_chord_m, "must exceed track_min_chord_m > 0");
  if (!(c.track_memory >= 0.0 && c.track_memory < 1.0))
    bad("track_memory", c.track_memory, "must lie in [0, 1)");
  if (!(c.track_prior > 0.0)) bad("track_prior", c.track_prior, "must be positive");
  if (!(c.track_min_rise >= 0.0 && c.track_min_rise < 1.0))
    bad("track_min_rise", c.track_min_rise, "must lie in [0, 1)");
}

void MapController::reset(const Eigen::Vector3d& beam) {
  beam_g_ = beam_c_ = beam.normalized();
  normal_ = -beam_c_;
  track_count_ = 0;
  chords_.setZero();
  searching_ = false;
  range_trim_m_ = 0.0;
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

MapGoal MapController::fallBack(const Eigen::Vector3d& p, double yaw, double z_target,
                                const std::vector<Eigen::Vector3d>& cycle_points) {
  searching_ = false;
  // No new hit since the last cycle: nothing new is known, so the last normal stands.
  const bool repeated = track_count_ > 0 && (p - track_[0]).squaredNorm() == 0.0;
  addTrackPoint(p);
  Eigen::Vector3d beam;
  if (repeated) {
    beam = -normal_;
  } else if (chords_.trace() < 0.5) {
    // No track yet (the platform has not moved the hit): the paper's yaw, the elevation held.
    const double elevation = std::asin(std::clamp(beam_c_.z(), -1.0, 1.0));
    beam = {std::cos(elevation) * std::cos(yaw), std::cos(elevation) * std::sin(yaw),
            std::sin(elevation)};
    normal_ = -beam;
  } else {
    // The normal's heading is the paper's line fit of the last M points, which averages the
    // scatter of single hits; only its slope s (n ~ h + s z) comes from the track. A chord c
    // is a tangent, n . c = 0, i.e. (h . c) + s c_z = 0: the least-squares s over the decayed
    // chords, with the last slope as a prior of weight track_prior, so a level track (no c_z)
    // keeps the last pitch and a rastering one pins it. The chords are not asked for the heading:
    // on a level track their scatter across it is the hits' horizontal noise, and the direction
    // most orthogonal to them would then be vertical. A 1-D solve per cycle; no map or library
    // call fits a plane here, since the points are a curve the map rejects by design.
    const Eigen::Vector3d h(-std::cos(yaw), -std::sin(yaw), 0.0);
    const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
    const double horizontal = std::hypot(normal_.x(), normal_.y());
    const double s_last = horizontal > 1e-9 ? normal_.z() / horizontal : 0.0;
    // The chords must rise or fall for the slope to be seen at all: on a level track c_z is
    // the hits' noise, and the regression would follow it.
    const bool rising = chords_(2, 2) >= config_.track_min_rise * chords_.trace();
    const double s = rising ? (-h.dot(chords_ * z) + config_.track_prior * s_last) /
                                  (chords_(2, 2) + config_.track_prior)
                            : s_last;
    normal_ = (h + s * z).normalized();
    beam = -normal_;
  }
  beam_g_ = beam_c_ = rotateTowards(beam_c_, beam, config_.delta_rad);
  // The cycle's hits lie within a few mm of one another along the track, where the surface is as
  // good as its tangent plane: their mean offset along the normal averages the arm's deflection
  // at each hit (paper_barrel in map mode: stand-off RMS 0.32 -> 0.28 mm; 0.25 with the true
  // surface point as the aim, the deflection while the goal is served being the rest). Hits
  // farther than kNear from this one, or off its tangent plane by more than kOff (4 x the
  // deflection's 0.5 mm RMS), belong to a sweep across an edge or to another face, not to the
  // scatter; averaged in they pulled the box's goals off its faces. A repeated point brought no
  // hit to average.
  constexpr double kNear = 0.01, kOff = 0.002;
  Eigen::Vector3d aim = p;
  if (!repeated) {
    double offset = 0.0;
    int used = 0;
    for (const Eigen::Vector3d& q : cycle_points) {
      const double o = (q - p).dot(normal_);
      if (std::abs(o) > kOff || (q - p).norm() > kNear) continue;
      offset += o;
      ++used;
    }
    if (used > 0) aim += (offset / used) * normal_;
  }
  return goalFrom(aim, normal_, z_target);
}

MapGoal MapController::update(const SurfaceEstimate& e, double z_target) {
  searching_ = false;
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

MapGoal MapController::search(const Eigen::Vector3d& hand) {
  if (!searching_) {
    searching_ = true;
    search_target_ = track_[0] - config_.search_depth_m * normal_;
    // The surface found next is not the one the track ran along: its chords would span the edge.
    track_count_ = 0;
    chords_.setZero();
    range_trim_m_ = 0.0;
    search_cycles_ = 0;
    search_u_ = (search_target_ - hand).unitOrthogonal();
  }
  Eigen::Vector3d to = search_target_ - hand;
  const double swept_s = search_cycles_++ * config_.cycle_s - config_.search_sweep_after_s;
  if (config_.search_sweep_m > 0.0 && swept_s > 0.0 && to.norm() > 1e-9) {
    // An Archimedean spiral across the beam, out to the radius in whole turns (at most
    // search_sweep_pitch_m apart, so an object wider than that is crossed wherever it lies within
    // the radius; a part of a turn would leave a side unswept) and back in along the same turns,
    // then out again (a drift that grows brings the object back inside): no jump of the aim.
    const double turns_out =
        std::max(1.0, std::ceil(config_.search_sweep_m / config_.search_sweep_pitch_m - 1e-9));
    const double pitch = config_.search_sweep_m / turns_out;
    const double t = std::fmod(swept_s / config_.search_sweep_period_s, 2.0 * turns_out);
    const double radius = pitch * (t <= turns_out ? t : 2.0 * turns_out - t);
    const double phase = 2.0 * M_PI * t;
    // The spiral's axes are carried from cycle to cycle, kept across the beam as the hand moves:
    // taken afresh from the beam's direction alone (unitOrthogonal), they spin half a turn within
    // two cycles of a nearly vertical beam (a search over a top face).
    const Eigen::Vector3d d = to.normalized();
    Eigen::Vector3d u = search_u_ - search_u_.dot(d) * d;
    if (u.norm() < 0.1) u = d.unitOrthogonal();
    search_u_ = u.normalized();
    const Eigen::Vector3d v = d.cross(search_u_);
    to += radius * (std::cos(phase) * search_u_ + std::sin(phase) * v);
  }
  if (to.norm() > 1e-9) beam_g_ = beam_c_ = to.normalized();
  return {hand, beam_c_};
}

bool MapController::startEdgeTurn(const Eigen::Vector3d& measured_beam) {
  if (!(config_.edge_turn_rad > 0.0) || track_count_ < 2) return false;
  const Eigen::Vector3d n = normal_.normalized();
  if (measured_beam.dot(-n) < std::cos(config_.edge_max_off_rad) * measured_beam.norm())
    return false;
  Eigen::Vector3d dir = track_[0] - track_[track_count_ - 1];
  dir -= dir.dot(n) * n;
  if (dir.norm() < config_.track_min_chord_m) return false;
  // Level where the track is mostly level: its rise is the z raster's, and a turn towards it would
  // tilt the beam by the raster's slope (24 deg on the box) instead of turning it about the edge.
  Eigen::Vector3d level(dir.x(), dir.y(), 0.0);
  level -= level.dot(n) * n;
  if (level.norm() > 0.5 * dir.norm()) dir = level;
  edge_point_ = track_[0];
  edge_normal_ = n;
  edge_dir_ = -dir.normalized();
  edge_beam_ = beam_c_;
  return true;
}

MapGoal MapController::edgeTurn(const Eigen::Vector3d& hand) {
  // The beam turns on from where the measured hand sees the point behind the edge, not from the
  // last goal's beam: the arm lags its goals by a few centimetres while the platform drives on,
  // and a turn counted from the goals ran ahead of the hand (box, seeds 1-12: stand-off RMS
  // 11.0 -> 10.3 mm).
  const Eigen::Vector3d aim = edge_point_ - config_.edge_depth_m * edge_normal_;
  const Eigen::Vector3d from =
      (aim - hand).norm() > 1e-6 ? Eigen::Vector3d((aim - hand).normalized()) : beam_c_;
  beam_g_ = beam_c_ = rotateTowards(from, edge_dir_, config_.edge_turn_rad);
  normal_ = -beam_c_;
  const double depth = config_.edge_depth_m * std::max(0.0, -beam_c_.dot(edge_normal_));
  return {aim - (config_.D_g_m + config_.L_m + depth) * beam_c_, beam_c_};
}

EdgeTurnEnd MapController::finishEdgeTurn(const std::vector<Eigen::Vector3d>& points,
                                          const Eigen::Vector3d* plane_normal,
                                          const Eigen::Vector3d* line_normal) {
  if (points.empty()) return EdgeTurnEnd::Turning;
  const auto noEdge = [&] {
    // The controller goes on as before the turn, its track and trim kept.
    beam_g_ = beam_c_ = edge_beam_;
    normal_ = edge_normal_;
    return EdgeTurnEnd::NoEdge;
  };
  bool past = false;
  for (const Eigen::Vector3d& q : points) {
    const double behind = -(q - edge_point_).dot(edge_normal_);
    // On the face, farther along the track than the last hit before the edge (the face goes on),
    // or back from it (the platform turned back): a beam turning about the edge meets the face
    // beyond it, not this one.
    const double along = (q - edge_point_).dot(-edge_dir_);
    if (behind < config_.edge_past_m &&
        (along > config_.edge_past_m || along < -config_.edge_back_m))
      return noEdge();
    past = past || behind >= config_.edge_past_m;
  }
  // Every return on the face left, near the edge: there was none (a dropout on the face; on the
  // concave wall, turning on at such returns left it at 0.71 mm RMS against 0.42).
  if (!past) return noEdge();
  // On the face beyond: over once the map sees it as another face (until then its normal is the
  // face left behind, which would turn the beam back off the edge), or the turn is complete. The
  // scan line's normal is level: it is compared in plan, so that a tilted face left is not taken
  // for another face.
  const double cos_new = std::cos(config_.edge_new_face_rad);
  bool seen = plane_normal && plane_normal->dot(edge_normal_) < cos_new * plane_normal->norm();
  if (line_normal && !seen) {
    const Eigen::Vector2d a = line_normal->head<2>(), b = edge_normal_.head<2>();
    seen = a.norm() > 0.0 && b.norm() > 1e-6 && a.dot(b) < cos_new * a.norm() * b.norm();
  }
  if (!edgeTurned() && !seen) return EdgeTurnEnd::Turning;
  // A new surface: the track's chords would span the edge, and the trim was the last face's.
  track_count_ = 0;
  chords_.setZero();
  range_trim_m_ = 0.0;
  return EdgeTurnEnd::FaceBeyond;
}

void MapController::observeStandoff(double mean_error_m) {
  if (std::abs(mean_error_m) > config_.range_skip_m) return;
  range_trim_m_ = std::clamp(range_trim_m_ + config_.range_gain * mean_error_m,
                             -config_.range_trim_max_m, config_.range_trim_max_m);
}

void MapController::correctFrame(const Eigen::Isometry3d& correction) {
  for (int k = 0; k < track_count_; ++k) track_[k] = correction * track_[k];
  search_target_ = correction * search_target_;
  edge_point_ = correction * edge_point_;
  edge_normal_ = correction.linear() * edge_normal_;
  edge_dir_ = correction.linear() * edge_dir_;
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
  return {aim - (config_.D_g_m + config_.L_m - range_trim_m_) * beam_c_, beam_c_};
}

}  // namespace surfmap::control
