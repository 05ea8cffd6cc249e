// Surface reconstruction from oriented points (CGAL advancing front, Poisson, scale space).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "surfmap/scene/mesh.hpp"

namespace surfmap::reconstruction {

// Points with one normal each (world frame, metres). Normals point out of the material, toward
// the sensor that saw the point, as SurfaceMap writes them.
struct OrientedPoints {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> normals;
};

enum class Method { AdvancingFront, Poisson, ScaleSpace };

// "afsr" | "poisson" | "scale-space"; anything else throws std::invalid_argument listing them.
Method parseMethod(const std::string& name);
std::string methodName(Method method);
// Fewest points the method accepts (scale space needs its neighbourhood).
int minimumPoints(Method method, int scale_space_neighbors);

struct ReconstructionConfig {
  // Advancing front (also the mesher of scale space). Candidates outside the beta wedge are
  // refused when their radius exceeds radius_ratio_bound times the surface triangle's: this is
  // what leaves a partial scan open instead of bridging its edges.
  double afsr_radius_ratio_bound = 5.0;  // dimensionless, CGAL's default
  double afsr_beta_rad = 0.52;           // half-angle of the wedge, radians (CGAL's ~30 deg)
  // Poisson: the mesher's size bounds are multiples of the average point spacing (k = 6).
  double poisson_spacing_factor = 1.0;  // x average spacing; smaller = finer mesh, slower
  double poisson_angle_deg = 20.0;      // minimum facet angle of the surface mesher
  // Delaunay ball radius bound, x spacing. CGAL's example takes 30, which left ~130 faces on a
  // 5000-point band; 2 gives about one vertex per 5 points.
  double poisson_radius_factor = 2.0;
  double poisson_distance_factor = 0.375;  // centre-centre distance bound, x spacing
  // Poisson closes the surface; faces farther than this from every input point are beyond the
  // scan and removed. <= 0: 2 x the average spacing.
  double trim_distance_m = 0.0;
  // Scale space: smoothing iterations and the neighbours that set its scale (and the spacing).
  int scale_space_iterations = 4;
  int scale_space_neighbors = 12;
  double scale_space_max_facet_factor = 5.0;  // longest facet edge, x average spacing
  // The method runs in a child process that is killed past this wall time (seconds, > 0).
  double time_limit_s = 60.0;
};

struct ReconstructionResult {
  scene::TriangleMesh mesh;  // faces oriented so their normals agree with the input normals
  bool ok = false;           // false: the method failed or ran past the time limit
  std::string message;       // why not ok, or notes (duplicates removed, faces trimmed)
  double seconds = 0.0;      // wall time of the whole call
  int removed_degenerate_faces = 0;
};

// Throws std::runtime_error (one line) for input no method can use: sizes that differ, fewer
// points than the method needs, a NaN or inf point or normal (named by index), all points
// collinear, or coplanar for Poisson. Exact duplicate points are removed and noted in message.
ReconstructionResult reconstruct(const OrientedPoints& input, Method method,
                                 const ReconstructionConfig& config = {});

}  // namespace surfmap::reconstruction
