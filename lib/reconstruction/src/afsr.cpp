// Advancing front: interpolates the input points, so a partial scan stays an open surface.
#include <CGAL/Advancing_front_surface_reconstruction.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/compute_average_spacing.h>

#include <cmath>
#include <random>
#include <stdexcept>

#include "methods.hpp"

namespace surfmap::reconstruction::internal {

double averageSpacing(const std::vector<Eigen::Vector3d>& input, unsigned neighbors) {
  using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
  std::vector<Kernel::Point_3> points;
  points.reserve(input.size());
  for (const Eigen::Vector3d& p : input) points.emplace_back(p.x(), p.y(), p.z());
  return CGAL::compute_average_spacing<CGAL::Sequential_tag>(points, neighbors);
}

double maxEdgeLength(const std::vector<Eigen::Vector3d>& points,
                     const ReconstructionConfig& config) {
  if (config.afsr_max_edge_factor <= 0.0) return 0.0;
  return config.afsr_max_edge_factor * averageSpacing(points, kSpacingNeighbors);
}

std::vector<Eigen::Vector3d> jittered(const std::vector<Eigen::Vector3d>& points,
                                      const ReconstructionConfig& config) {
  if (config.afsr_jitter_factor <= 0.0) return points;
  // Uniform in [-a, a] per axis: a / sqrt(3) per axis, a over the three (RMS).
  const double amplitude = config.afsr_jitter_factor * averageSpacing(points, kSpacingNeighbors);
  std::mt19937_64 rng(config.seed);
  std::uniform_real_distribution<double> u(-amplitude, amplitude);
  std::vector<Eigen::Vector3d> out;
  out.reserve(points.size());
  for (const Eigen::Vector3d& p : points)
    out.push_back(p + Eigen::Vector3d(u(rng), u(rng), u(rng)));
  return out;
}

Soup advancingFront(const OrientedPoints& input, const ReconstructionConfig& config) {
  using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
  std::vector<Kernel::Point_3> points;
  points.reserve(input.points.size());
  // The connectivity comes from the jittered copy; the vertices below are the measured points.
  for (const Eigen::Vector3d& p : jittered(input.points, config))
    points.emplace_back(p.x(), p.y(), p.z());
  std::vector<std::array<std::size_t, 3>> facets;
  // CGAL's own priority functor with a bound on the facet's edges (as its scale-space mesher and
  // the boundaries.cpp example do): without it the front closes the gaps around a partial scan
  // with a few facets hundreds of millimetres long.
  CGAL::advancing_front_surface_reconstruction(
      points.begin(), points.end(), std::back_inserter(facets),
      EdgeBoundPriority(maxEdgeLength(input.points, config)), config.afsr_radius_ratio_bound,
      config.afsr_beta_rad);
  if (facets.empty()) throw std::runtime_error("advancing front found no surface in the points");
  // The facets index the input, so the vertices and their normals are the input's own.
  Soup soup{input.points, input.normals, {}, {}};
  soup.faces.reserve(facets.size());
  for (const auto& f : facets)
    soup.faces.push_back({static_cast<int>(f[0]), static_cast<int>(f[1]), static_cast<int>(f[2])});
  return soup;
}

}  // namespace surfmap::reconstruction::internal
