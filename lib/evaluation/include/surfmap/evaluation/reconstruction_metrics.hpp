// Reconstruction vs ground truth: accuracy, completeness, Chamfer-L1,
// precision/recall/F-score (Tanks and Temples), Hausdorff and 95th percentile.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "surfmap/scene/mesh.hpp"

namespace surfmap::evaluation {

struct ReconstructionMetricsConfig {
  double sample_density_per_m2 = 1e6;  // surface samples per m² drawn on each mesh
  // The truth's own density where it differs (0: sample_density_per_m2): a run lowers it for a
  // large object, whose whole surface it samples to score the band it scanned.
  double truth_sample_density_per_m2 = 0.0;
  std::size_t min_samples = 1000;  // at least this many per mesh, however small its area
  std::vector<double> thresholds_m{0.001, 0.002, 0.005};  // tau for precision/recall/F (m)
  std::uint64_t seed = 1;                                 // of the sampling generator
  // The swept region, where the `swept` metrics look for the truth. With swept_local_hull (the
  // default), a truth sample g is swept when the swept points within swept_radius_m of g,
  // projected on the truth's tangent plane at g, surround it: no angular gap between them, seen
  // from g, exceeds 180 deg (g lies inside their convex hull), and they spread across their main
  // direction by swept_min_spread_m or more (standard deviation): a scan line's own scatter is no
  // area. That is the scanned area itself, and gaps narrower than about the radius (between passes,
  // lines or samples) are inside it; a strip beyond the outermost pass is not, however close to it.
  // The radius must exceed the widest gap the scan leaves between its passes or lines; 5 mm holds
  // the 3 mm pass step of barrel_band.yaml. swept_local_hull = false: every truth sample within
  // swept_radius_m of a swept point is swept (a ball around each point), which adds a strip
  // swept_radius_m wide around the scan that no beam hit. A swept region of less than one disc of
  // swept_radius_m (a single scan line, whose few truth samples on the line would score a recall of
  // 1) counts as none.
  double swept_radius_m = 0.005;
  bool swept_local_hull = true;
  // A single scan line's hits scatter about 0.6 mm across it (paper_barrel's drum, in z); two
  // passes 3 mm apart spread 1.5 mm. Passes closer than about twice this count as one line. Below
  // half swept_radius_m (points filling the radius spread half of it). Not used by the ball.
  double swept_min_spread_m = 0.001;
  // Threads for the distance queries, 0 for one per processor it may use. The figures do not depend
  // on it: each query writes its own slot.
  unsigned threads = 0;
};

struct ThresholdScore {
  double tau_m = 0.0;
  double precision = 0.0;  // share of reconstruction samples r with d(r, G) < tau
  double recall = 0.0;     // share of truth samples g with d(g, R) < tau
  double fscore = 0.0;     // 2 P R / (P + R), 0 when both are 0
};

struct ReconstructionMetrics {
  double accuracy_m = 0.0;             // mean d(r, G)
  double completeness_m = 0.0;         // mean d(g, R)
  double chamfer_l1_m = 0.0;           // (accuracy + completeness) / 2
  double hausdorff_m = 0.0;            // max of both directions' distances
  double p95_m = 0.0;                  // 95th percentile of both directions' distances pooled
  std::vector<ThresholdScore> scores;  // one per configured threshold, in the same order
  std::size_t reconstruction_samples = 0;
  std::size_t truth_samples = 0;
  // Without truth samples (a single scan line sweeps no area of the truth: nothing surrounds a
  // truth sample) there is no completeness, Chamfer-L1, recall or F-score: not a perfect 0, no
  // value. Every report (JSON null, table "-", summary) asks this.
  bool hasTruthSide() const { return truth_samples > 0; }
  bool hasReconstructionSide() const { return reconstruction_samples > 0; }
};

struct ReconstructionEvaluation {
  ReconstructionMetrics unrestricted;
  std::optional<ReconstructionMetrics> swept;  // truth restricted to the swept region, if given
  double truth_area_m2 = 0.0;
  double reconstruction_area_m2 = 0.0;  // 0 for a point cloud
  bool reconstruction_is_cloud = false;
  std::size_t swept_points = 0;
  double swept_truth_area_m2 = 0.0;  // truth area in the swept region (share of samples x area)
  // The truth area the swept points reached where that was less than one disc of the swept radius
  // and so no region (swept_truth_area_m2 0): a scan line, or a radius as large as the region.
  double swept_below_disc_m2 = 0.0;
  // Per-sample distances of the unrestricted comparison, for histograms.
  std::vector<double> reconstruction_to_truth_m;        // d(r, G)
  std::vector<double> truth_to_reconstruction_m;        // d(g, R)
  std::vector<double> swept_truth_to_reconstruction_m;  // d(g, R) of the swept truth only
};

// Total area of the faces (m²).
double surfaceArea(const scene::TriangleMesh& mesh);

// `count` points uniformly distributed over the surface by area (a triangle is picked with
// probability proportional to its area, then a uniform point inside it).
// Throws std::invalid_argument for a mesh without area.
std::vector<Eigen::Vector3d> sampleSurface(const scene::TriangleMesh& mesh, std::size_t count,
                                           std::mt19937_64& rng);

// The number of samples the config asks for on a surface of this area.
std::size_t sampleCount(double area_m2, const ReconstructionMetricsConfig& config);

// Metrics from the two directions' distances (exposed so that tests and other callers can
// score distances computed elsewhere). Empty inputs give zeros.
ReconstructionMetrics metricsFromDistances(const std::vector<double>& reconstruction_to_truth_m,
                                           const std::vector<double>& truth_to_reconstruction_m,
                                           const std::vector<double>& thresholds_m);

// A reconstruction mesh against the truth mesh. `swept_points_world` (e.g. a run's world points)
// restricts the truth for the `swept` metrics; empty means no restriction and no `swept` result.
// With `vertex_distance_m`, also each reconstruction vertex's distance to the truth (for an
// error-coloured mesh), from the same AABB tree.
// Throws std::invalid_argument for a mesh without area or a bad config value.
ReconstructionEvaluation evaluateReconstruction(
    const scene::TriangleMesh& reconstruction, const scene::TriangleMesh& truth,
    const std::vector<Eigen::Vector3d>& swept_points_world,
    const ReconstructionMetricsConfig& config, std::vector<double>* vertex_distance_m = nullptr);

// The same for a point cloud taken as is: d(g, R) is the distance to the nearest cloud point.
// Throws std::invalid_argument for an empty cloud.
ReconstructionEvaluation evaluateReconstruction(
    const std::vector<Eigen::Vector3d>& reconstruction_points, const scene::TriangleMesh& truth,
    const std::vector<Eigen::Vector3d>& swept_points_world,
    const ReconstructionMetricsConfig& config);

// A mesh or a point file read for evaluation: assimp formats (a PLY without faces gives points
// only) or a CSV with a header naming xs_m, ys_m, zs_m (log.csv) or x_m, y_m, z_m or x, y, z.
// With true_hits_first, a CSV's true_xs_m, true_ys_m, true_zs_m are taken before those, on the
// rows of a sample with a return (D_m a positive number, beam_x not nan), where there are any: a
// simulated log's true hits, the swept region free of the drift its measured points carry
// (*used_true_hits says whether they were taken).
// Rows with a non-finite coordinate are skipped (log.csv has nan where the beam missed), and
// counted in *rows_skipped, of the rows the points were taken from.
// Throws std::runtime_error naming the file when it is missing, unreadable or holds no points.
scene::TriangleMesh loadMeshOrPoints(const std::string& path, bool true_hits_first = false,
                                     bool* used_true_hits = nullptr,
                                     std::size_t* rows_skipped = nullptr);

// The evaluation as JSON (config values, both metric sets and the sample counts).
std::string toJson(const ReconstructionEvaluation& evaluation,
                   const ReconstructionMetricsConfig& config);

}  // namespace surfmap::evaluation
