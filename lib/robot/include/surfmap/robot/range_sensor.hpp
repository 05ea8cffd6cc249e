// The single-beam LED triangulation range finder, ray cast from the TRUE sensor pose.
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <random>

#include "surfmap/scene/scene.hpp"

namespace surfmap::robot {

struct RangeSensorConfig {
  double rate_hz = 100.0;
  double noise_sigma_m = 2e-5;  // 0.02 mm precision
  double min_range_m = 0.03;    // measured from the detector, which sits L ahead of the hand
  double max_range_m = 0.25;
  double max_incidence_deg = 75.0;  // no return beyond this angle between beam and normal
  double length_m = 0.062;          // L: hand to detector along the beam
};

struct RangeReading {
  std::optional<double> distance_m;       // D as measured (with noise); none: no return
  std::optional<scene::RayHit> true_hit;  // ground truth, for evaluation only
  double incidence_rad = 0.0;             // true angle between beam and surface normal
};

class RangeSensor {
 public:
  explicit RangeSensor(const RangeSensorConfig& config) : config_(config) {}
  // T_world_hand is the true hand pose; the beam is the hand's +x axis. Draws one normal
  // variate per call, hit or not, so the random stream does not depend on the geometry.
  RangeReading measure(const scene::Scene& scene, const Eigen::Isometry3d& T_world_hand,
                       std::mt19937_64& rng) const;
  const RangeSensorConfig& config() const { return config_; }

 private:
  RangeSensorConfig config_;
};

}  // namespace surfmap::robot
