// What a session leaves besides its log: the reconstructed surface, its exports, an
// error-coloured copy and the reconstruction metrics. Shared by `surfmap run` and `replay`.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "surfmap/evaluation/reconstruction_metrics.hpp"
#include "surfmap/io/run_folder.hpp"
#include "surfmap/io/scenario.hpp"
#include "surfmap/mapping/surface_map.hpp"
#include "surfmap/reconstruction/reconstruction.hpp"
#include "surfmap/scene/mesh.hpp"

namespace surfmap::session {

struct SurfaceProducts {
  bool attempted = false;  // reconstruction.enabled and the map had points
  bool ok = false;         // a mesh came out
  std::string method;
  std::string message;  // why not ok, or the method's notes
  std::size_t input_points = 0, points_without_normal = 0;
  reconstruction::ReconstructionResult result;
  // Against the truth, when one is given: per-vertex distance and the metrics (seed = run seed).
  std::vector<double> vertex_error_m;
  std::optional<evaluation::ReconstructionEvaluation> evaluation;
  // What marked the swept region: "true_hits", "map_points", or "true_hits_and_map_points" (a
  // continued run: the earlier map's points, then this run's true hits).
  std::string swept_by;
  double evaluation_seconds = 0.0;
  // The truth's sampling density used; lowered from evaluation.sample_density_per_m2 where the
  // truth would have had more than max_truth_samples (a large object).
  double sample_density_per_m2 = 0.0;
  bool sample_density_lowered = false;
  double max_truth_samples = 0.0;
};

// The map's points that have a normal. A saved map keeps points whose neighbourhood was too thin
// for a normal (NaN): they cannot orient a surface, so they are left out and counted in `dropped`.
reconstruction::OrientedPoints orientedPoints(const mapping::SurfaceMap& map, std::size_t& dropped);

// Why `method` cannot mesh the map's points, or nothing when it can try. Poisson solves for a
// closed indicator function: on points that are one curve (SurfaceMap::spansASurface false, as on
// a single scan line) it takes tens of seconds to give a ribbon, so it is refused up front. afsr
// and scale-space interpolate the points and mesh a line's ribbon quickly.
std::optional<std::string> cannotReconstruct(const mapping::SurfaceMap& map,
                                             reconstruction::Method method);

// Reconstructs the map's points that have a normal (the map's normals must be estimated) with
// the scenario's method and parameters, and scores the mesh against `truth_world` (may be null:
// no scoring), restricted to the region `swept` marks: the beam's true hits (RunResult::
// swept_world, ReplayResult::swept_world), or with null the map's own points (a real robot's
// log has no true hits); the first `swept_measured` of `swept` are measured points (a continued
// map's). A failing method is reported in the result (ok = false), not thrown: the session's
// other outputs stand without it. The truth is sampled whole, at evaluation.sample_density_per_m2
// or lower: at most max_truth_samples (a run scans a band of a large object, whose samples took
// minutes and gigabytes).
SurfaceProducts makeSurfaceProducts(const mapping::SurfaceMap& map,
                                    const io::ScenarioConfig& config,
                                    const scene::TriangleMesh* truth_world,
                                    const std::vector<Eigen::Vector3d>* swept = nullptr,
                                    std::size_t swept_measured = 0, double max_truth_samples = 2e6);

// Writes mesh.<ext> for each of reconstruction.formats and, with a truth, mesh_error.ply into the
// folder; returns the names written (none when there is no mesh).
std::vector<std::string> writeSurfaceProducts(const SurfaceProducts& products,
                                              const io::ScenarioConfig& config,
                                              const io::RunFolder& folder);

// The `reconstruction` object of metrics.json, as JSON text.
std::string surfaceProductsJson(const SurfaceProducts& products, const io::ScenarioConfig& config);
// The summary's lines about it (empty when not attempted).
std::string surfaceProductsSummary(const SurfaceProducts& products);

}  // namespace surfmap::session
