// Internal: the three CGAL methods and the shared clean-up, each compiled on its own.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "surfmap/reconstruction/reconstruction.hpp"

namespace surfmap::reconstruction::internal {

// A method's raw output. vertex_normals (same size as vertices) orient the faces.
struct Soup {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3d> vertex_normals;
  std::vector<std::array<int, 3>> faces;
  std::string note;  // what the method wants the user to know (faces trimmed)
};

// Neighbours of CGAL::compute_average_spacing wherever the spacing scales a bound (Poisson's
// default too).
constexpr unsigned kSpacingNeighbors = 6;
// CGAL::compute_average_spacing over these points.
double averageSpacing(const std::vector<Eigen::Vector3d>& points, unsigned neighbors);
// The advancing front's longest facet edge: afsr_max_edge_factor x the average spacing of the
// points (k = kSpacingNeighbors), or 0 (no bound) when the factor is <= 0.
double maxEdgeLength(const std::vector<Eigen::Vector3d>& points,
                     const ReconstructionConfig& config);

// The points moved by a seeded uniform jitter of afsr_jitter_factor x their average spacing (RMS
// over the three axes), for the Delaunay triangulation the advancing front starts from: a
// noiseless scan puts each pass on one circle, and two coaxial circles on one sphere, and on such
// cospherical points the triangulation and the front's radius priorities are degenerate (13 s and
// more for 31k points, and a front that stalls into fragments). The faces then index the measured
// points, which are not moved. Factor <= 0: the points unchanged.
std::vector<Eigen::Vector3d> jittered(const std::vector<Eigen::Vector3d>& points,
                                      const ReconstructionConfig& config);

// The priority functor of CGAL's advancing front with a bound on the candidate facet's edges
// (CGAL's boundaries.cpp example bounds the perimeter the same way; its scale-space mesher the
// edges): a facet with an edge longer than the bound gets infinite priority and is never
// added. Bound 0: CGAL's default priority, the smallest Delaunay sphere radius.
struct EdgeBoundPriority {
  double bound = 0.0;
  explicit EdgeBoundPriority(double b) : bound(b) {}
  template <typename AdvancingFront, typename CellHandle>
  double operator()(const AdvancingFront& adv, CellHandle& c, const int& index) const {
    if (bound > 0.0) {
      const double b2 = bound * bound;
      for (int k = 1; k <= 3; ++k) {
        const auto& p = c->vertex((index + k) % 4)->point();
        const auto& q = c->vertex((index + k % 3 + 1) % 4)->point();
        if (static_cast<double>(squared_distance(p, q)) > b2) return adv.infinity();  // ADL: CGAL
      }
    }
    return adv.smallest_radius_delaunay_sphere(c, index);
  }
};

// Each throws std::runtime_error when CGAL gives up on the input.
Soup advancingFront(const OrientedPoints& input, const ReconstructionConfig& config);
Soup poisson(const OrientedPoints& input, const ReconstructionConfig& config);
Soup scaleSpace(const OrientedPoints& input, const ReconstructionConfig& config);

// Soup -> CGAL Surface_mesh: made orientable (non-manifold vertices split), degenerate faces and
// isolated vertices removed, each connected component turned to agree with the normals.
scene::TriangleMesh cleanUp(const Soup& soup, int* removed_degenerate_faces);

}  // namespace surfmap::reconstruction::internal
