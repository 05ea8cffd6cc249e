#include "surfmap/robot/range_sensor.hpp"

#include <algorithm>
#include <cmath>

#include "surfmap/geometry/types.hpp"

namespace surfmap::robot {

RangeReading RangeSensor::measure(const scene::Scene& scene, const Eigen::Isometry3d& T_world_hand,
                                  std::mt19937_64& rng) const {
  std::normal_distribution<double> n(0.0, 1.0);
  const double noise = config_.noise_sigma_m * n(rng);
  const Eigen::Vector3d beam = T_world_hand.linear().col(0).normalized();
  const Eigen::Vector3d detector = T_world_hand.translation() + config_.length_m * beam;
  RangeReading r;
  r.true_hit = scene.raycast(detector, beam, config_.max_range_m);
  if (!r.true_hit) return r;
  r.incidence_rad = std::acos(std::clamp(-beam.dot(r.true_hit->normal_world), -1.0, 1.0));
  const double D = r.true_hit->distance_m;
  if (D < config_.min_range_m || r.incidence_rad > deg2rad(config_.max_incidence_deg)) return r;
  // A reading outside the window is none: the sensor reports nothing there, noisy or not (with
  // sensor.noise_sigma_m = 1, readings of -1.2 and 3 m were kept as samples).
  const double measured = D + noise;
  if (measured < config_.min_range_m || measured > config_.max_range_m) return r;
  r.distance_m = measured;
  return r;
}

}  // namespace surfmap::robot
