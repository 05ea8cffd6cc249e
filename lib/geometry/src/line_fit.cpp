#include "surfmap/geometry/line_fit.hpp"

#include <cmath>

namespace surfmap {

std::optional<LineFit> fitSurfaceLine(const std::vector<Eigen::Vector2d>& pts, double min_spread_m,
                                      const Eigen::Vector2d& beam_dir) {
  if (pts.size() < 2) return std::nullopt;
  Eigen::Vector2d lo = pts.front(), hi = pts.front(), mean = Eigen::Vector2d::Zero();
  for (const auto& p : pts) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
    mean += p;
  }
  mean /= static_cast<double>(pts.size());
  const Eigen::Vector2d spread = hi - lo;
  // Identical points (a platform at rest with no noise) fit no line, whatever min_spread_m says.
  if (std::max(spread.x(), spread.y()) < min_spread_m || !(spread.maxCoeff() > 0.0))
    return std::nullopt;

  LineFit fit;
  fit.centroid = mean;
  fit.y_of_x = spread.x() > spread.y();
  // Ordinary least squares of v on u, where (u, v) = (x, y) or (y, x).
  const int iu = fit.y_of_x ? 0 : 1, iv = 1 - iu;
  double suu = 0.0, suv = 0.0;
  for (const auto& p : pts) {
    const double du = p[iu] - mean[iu], dv = p[iv] - mean[iv];
    suu += du * du;
    suv += du * dv;
  }
  const double slope = suv / suu;  // suu > 0: the u spread is at least min_spread_m
  Eigen::Vector2d dir;
  dir[iu] = 1.0;
  dir[iv] = slope;
  dir.normalize();
  Eigen::Vector2d n(-dir.y(), dir.x());
  if (n.dot(beam_dir) < 0.0) n = -n;
  fit.psi = std::atan2(n.y(), n.x());
  double ss = 0.0;
  for (const auto& p : pts) {
    const double r = (p - mean).dot(n);
    ss += r * r;
  }
  fit.rms_residual_m = std::sqrt(ss / static_cast<double>(pts.size()));
  return fit;
}

}  // namespace surfmap
