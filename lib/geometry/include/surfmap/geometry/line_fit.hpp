// Least-squares line through the last M world points: the paper's surface-normal estimate.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

namespace surfmap {

struct LineFit {
  double psi = 0.0;          // world-frame normal direction, pointing into the surface (rad)
  Eigen::Vector2d centroid;  // mean of the points (m)
  double rms_residual_m = 0.0;
  bool y_of_x = true;  // which form was fitted: y = f(x) (true) or x = f(y)
};

// Fits a line to the points as the paper does (sec. 2.2): y = f(x) when the x spread exceeds
// the y spread, else x = f(y); no fit (nullopt) when the larger spread is below min_spread_m.
// The normal is oriented to point along beam_dir_world (from the sensor into the surface), so
// the sign never flips at random.
std::optional<LineFit> fitSurfaceLine(const std::vector<Eigen::Vector2d>& points_world,
                                      double min_spread_m, const Eigen::Vector2d& beam_dir_world);

}  // namespace surfmap
