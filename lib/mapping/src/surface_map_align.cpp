// SurfaceMap scan-to-map registration: point-to-plane alignment in x, y and yaw.
//
// PCL's IterativeClosestPoint (and its point-to-plane variants) estimates all six degrees of
// freedom without a prior, so on a drum or a wall, whose surface leaves some directions open, it
// slides along them with the noise; a three-parameter step taken only along the directions the
// surface pins is well-posed there. The neighbour search and plane fits are PCL's.
#include <pcl/common/centroid.h>
#include <pcl/common/eigen.h>

#include <Eigen/Dense>
#include <cmath>

#include "surface_map_impl.hpp"

namespace surfmap::mapping {

PlanarAlignment SurfaceMap::alignPlanar(const std::vector<Eigen::Vector3d>& points,
                                        long reference_count,
                                        const PlanarAlignmentConfig& config) const {
  const Impl& m = *impl_;
  PlanarAlignment out;
  if (points.empty() || reference_count <= 0) return out;
  Eigen::Vector3d pivot = Eigen::Vector3d::Zero();
  for (const auto& p : points) pivot += p;
  pivot /= static_cast<double>(points.size());

  struct Match {
    Eigen::Vector3d normal, centroid, point;
  };
  std::vector<Match> matches;
  pcl::Indices found, reference;
  std::vector<float> sqr_distances;
  for (const auto& p : points) {
    if (!p.allFinite()) continue;
    const pcl::PointXYZ q(static_cast<float>(p.x()), static_cast<float>(p.y()),
                          static_cast<float>(p.z()));
    m.index.radiusSearch(q, m.config.normal_radius_m, found, sqr_distances);
    reference.clear();
    for (const auto i : found)
      if (i < reference_count) reference.push_back(i);
    if (static_cast<int>(reference.size()) < m.config.min_support) continue;
    EIGEN_ALIGN16 Eigen::Matrix3f covariance;
    Eigen::Vector4f centroid;
    if (pcl::computeMeanAndCovarianceMatrix(*m.cloud, reference, covariance, centroid) < 3)
      continue;
    float eigenvalue = 0.0f;
    Eigen::Vector3f normal;
    pcl::eigen33(covariance, eigenvalue, normal);  // the smallest: the plane's normal
    Eigen::Vector3f eigenvalues;
    pcl::eigen33(covariance, eigenvalues);
    if (std::sqrt(std::max(0.0f, eigenvalues[1])) < m.config.min_width_m) continue;  // a line
    const Eigen::Vector3d n = normal.cast<double>().normalized();
    const Eigen::Vector3d c = centroid.head<3>().cast<double>();
    if (!n.allFinite() || std::abs(n.dot(p - c)) > config.max_residual_m) continue;
    matches.push_back({n, c, p});
  }
  out.matched = static_cast<int>(matches.size());
  if (out.matched < config.min_matched) return out;

  // r_i(xi) = n_i . (R(yaw) (p_i - pivot) + pivot + t - c_i), linearised at xi = 0, with yaw
  // scaled by a 0.1 m lever arm so the three unknowns share a unit. The step is solved in the
  // directions the surface pins (eigenvalues of the normal matrix at least `min_information` times
  // the matched count) and is zero in the others: a truncated solve, so a pinned direction is
  // corrected in full and an open one not at all.
  constexpr double kYawScale = 0.1;  // m
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double before = 0.0;
  for (const auto& mt : matches) {
    const Eigen::Vector3d v = mt.point - pivot;
    const Eigen::Vector3d J(mt.normal.x(), mt.normal.y(),
                            (mt.normal.y() * v.x() - mt.normal.x() * v.y()) / kYawScale);
    const double r = mt.normal.dot(mt.point - mt.centroid);
    A += J * J.transpose();
    b -= J * r;
    before += r * r;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(A);
  Eigen::Vector3d eta = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) {
    const double lambda = eig.eigenvalues()(k);
    if (lambda >= config.min_information * out.matched)
      eta += eig.eigenvectors().col(k) * (eig.eigenvectors().col(k).dot(b) / lambda);
  }
  const Eigen::Vector3d step(eta.x(), eta.y(), eta.z() / kYawScale);
  if (!step.allFinite()) return out;
  const auto motion = [&pivot](const Eigen::Vector3d& xi) -> Eigen::Isometry3d {
    return Eigen::Translation3d(pivot + Eigen::Vector3d(xi.x(), xi.y(), 0.0)) *
           Eigen::AngleAxisd(xi.z(), Eigen::Vector3d::UnitZ()) * Eigen::Translation3d(-pivot);
  };
  const auto rms = [&matches, &out](const Eigen::Isometry3d& T) {
    double sum = 0.0;
    for (const auto& mt : matches) {
      const double r = mt.normal.dot(T * mt.point - mt.centroid);
      sum += r * r;
    }
    return std::sqrt(sum / out.matched);
  };
  out.rms_before_m = std::sqrt(before / out.matched);
  out.judged = true;
  // The gate judges the solved fit, before the gain scales it down: a gain below 1 would
  // otherwise raise the bar, and at or below min_improvement no step could pass.
  if (!(rms(motion(step)) <= (1.0 - config.min_improvement) * out.rms_before_m)) {
    out.rms_after_m = out.rms_before_m;  // nothing is moved
    return out;
  }
  out.correction = motion(config.gain * step);
  out.rms_after_m = rms(out.correction);
  out.valid = true;
  return out;
}

}  // namespace surfmap::mapping
