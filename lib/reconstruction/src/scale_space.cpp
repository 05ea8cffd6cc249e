// Scale space: meshes a smoothed copy of the points, then puts the mesh back on the originals.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Scale_space_reconstruction_3/Advancing_front_mesher.h>
#include <CGAL/Scale_space_reconstruction_3/Weighted_PCA_smoother.h>
#include <CGAL/Scale_space_surface_reconstruction_3.h>

#include <stdexcept>

#include "methods.hpp"

namespace surfmap::reconstruction::internal {

Soup scaleSpace(const OrientedPoints& input, const ReconstructionConfig& config) {
  using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
  using Reconstruction = CGAL::Scale_space_surface_reconstruction_3<Kernel>;
  std::vector<Kernel::Point_3> points;
  points.reserve(input.points.size());
  // Jittered like the advancing front's input (see jittered): smoothing keeps a noiseless pass on
  // its circle, and the mesher would meet the same degenerate Delaunay triangulation.
  for (const Eigen::Vector3d& p : jittered(input.points, config))
    points.emplace_back(p.x(), p.y(), p.z());
  Reconstruction rec(points.begin(), points.end());
  rec.increase_scale(config.scale_space_iterations,
                     CGAL::Scale_space_reconstruction_3::Weighted_PCA_smoother<Kernel>(
                         static_cast<unsigned>(config.scale_space_neighbors)));
  // The advancing-front mesher, not the default alpha shape: the alpha shape wraps a thin
  // scan in a closed double layer, while the front leaves it open like a partial scan is.
  // On the smoothed points the front can also close a band around its unseen side with a few long
  // facets; the advancing front's own edge bound (the same multiple of the measured points'
  // average spacing) keeps it to the scan.
  rec.reconstruct_surface(CGAL::Scale_space_reconstruction_3::Advancing_front_mesher<Kernel>(
      maxEdgeLength(input.points, config), config.afsr_radius_ratio_bound, config.afsr_beta_rad));
  // Facets index the points in input order; the smoothing only chose the connectivity, so the
  // vertices are the measured points, not their smoothed copies.
  Soup soup{input.points, input.normals, {}, {}};
  for (auto it = rec.facets_begin(); it != rec.facets_end(); ++it)
    soup.faces.push_back(
        {static_cast<int>((*it)[0]), static_cast<int>((*it)[1]), static_cast<int>((*it)[2])});
  if (soup.faces.empty()) throw std::runtime_error("scale space found no surface in the points");
  return soup;
}

}  // namespace surfmap::reconstruction::internal
