// Surface reconstruction from oriented points (CGAL advancing front, Poisson, scale space).
#pragma once

#include <Eigen/Core>
#include <cstdint>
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
  // Every method: a point closer than this to an earlier kept point is the same spot measured
  // again and is dropped (metres; 0: only exact duplicates go). A pass driven out and back
  // hits its own spots again, 0.4 um apart in a noiseless run; such pairs make the Delaunay
  // triangulation degenerate (AFSR took 13 s on 31k points, the front stalling into
  // fragments). 0.05 mm is far below the along-line spacing (~0.4 mm) and any evaluation
  // threshold, and 2.5 sigma of the sensor's default noise, so noisy re-measurements also merge.
  double merge_distance_m = 5e-5;
  // Advancing front (also the mesher of scale space). Candidates outside the beta wedge are
  // refused when their radius exceeds radius_ratio_bound times the surface triangle's: this is
  // what leaves a partial scan open instead of bridging its edges.
  double afsr_radius_ratio_bound = 5.0;  // dimensionless, CGAL's default
  double afsr_beta_rad = 0.52;           // half-angle of the wedge, radians (CGAL's ~30 deg)
  // Longest edge of an advancing-front facet, x the points' average spacing (CGAL's
  // compute_average_spacing, 6 neighbours); CGAL's priority functor refuses longer candidates.
  // Without the bound the front bridges the open sides of a partial scan with faces hundreds of
  // mm long. It must exceed the widest gap the surface should span (on a scan, the step between
  // passes or lines over the spacing along them). The same bound applies to scale space's mesher.
  // <= 0: no bound (CGAL's plain priority).
  double afsr_max_edge_factor = 10.0;
  // Advancing front and scale space triangulate a copy of the points jittered by this x the
  // average spacing (RMS, seeded by `seed`), and mesh the measured points with its connectivity:
  // a noiseless scan lays each pass on a circle, and the Delaunay triangulation of cospherical
  // points is degenerate (slow, and the front stalls). 1e-3 of a 0.5 mm spacing is 0.5 um.
  // <= 0: no jitter.
  double afsr_jitter_factor = 1e-3;
  std::uint64_t seed = 1;  // of the jitter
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
  int scale_space_neighbors = 12;  // its facets are bounded by afsr_max_edge_factor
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

// Checks every field's range; throws std::invalid_argument naming it as reconstruction.<field>.
void validate(const ReconstructionConfig& config);

}  // namespace surfmap::reconstruction
