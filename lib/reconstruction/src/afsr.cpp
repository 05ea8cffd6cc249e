// Advancing front: interpolates the input points, so a partial scan stays an open surface.
#include <CGAL/Advancing_front_surface_reconstruction.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <stdexcept>

#include "methods.hpp"

namespace surfmap::reconstruction::internal {

Soup advancingFront(const OrientedPoints& input, const ReconstructionConfig& config) {
  using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
  std::vector<Kernel::Point_3> points;
  points.reserve(input.points.size());
  for (const Eigen::Vector3d& p : input.points) points.emplace_back(p.x(), p.y(), p.z());
  std::vector<std::array<std::size_t, 3>> facets;
  CGAL::advancing_front_surface_reconstruction(
      points.begin(), points.end(), std::back_inserter(facets), config.afsr_radius_ratio_bound,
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
