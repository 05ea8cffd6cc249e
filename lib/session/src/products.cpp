#include "surfmap/session/products.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <nlohmann/json.hpp>

namespace surfmap::session {

reconstruction::OrientedPoints orientedPoints(const mapping::SurfaceMap& map,
                                              std::size_t& dropped) {
  const std::vector<Eigen::Vector3d> points = map.points(), normals = map.normals();
  reconstruction::OrientedPoints oriented;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (points[i].allFinite() && normals[i].allFinite() && normals[i].norm() > 0.0) {
      oriented.points.push_back(points[i]);
      // Unit length: a file's normals may be of any length, and one of 1e-20 is still a direction
      // (the methods refused it as zero, where a zero one was left out).
      oriented.normals.push_back(normals[i].normalized());
    }
  dropped = points.size() - oriented.points.size();
  return oriented;
}

namespace {

// Points at distinct positions (a map may hold one position many times: a robot parked).
std::size_t distinctPoints(const mapping::SurfaceMap& map) {
  std::vector<Eigen::Vector3d> p = map.points();
  const auto less = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  };
  std::sort(p.begin(), p.end(), less);
  return static_cast<std::size_t>(std::unique(p.begin(), p.end()) - p.begin());
}

}  // namespace

std::optional<std::string> cannotReconstruct(const mapping::SurfaceMap& map,
                                             reconstruction::Method method) {
  if (method != reconstruction::Method::Poisson || map.size() == 0 || map.spansASurface())
    return std::nullopt;
  // Too few positions are no curve either: the method's own count says so ("needs at least 10
  // distinct points, got 1"), not a curve a ribbon could be meshed from.
  if (distinctPoints(map) < static_cast<std::size_t>(reconstruction::minimumPoints(method, 0)))
    return std::nullopt;
  return std::string(
      "the points are one curve (their neighbours lie along a line everywhere, as on a single "
      "scan line) and poisson needs a surface");
}

SurfaceProducts makeSurfaceProducts(const mapping::SurfaceMap& map, const io::ScenarioConfig& cfg,
                                    const scene::TriangleMesh* truth_world,
                                    const std::vector<Eigen::Vector3d>* swept,
                                    std::size_t swept_measured, double max_truth_samples) {
  SurfaceProducts p;
  p.max_truth_samples = max_truth_samples;
  p.method = cfg.reconstruction.method;
  if (!cfg.reconstruction.enabled) return p;
  const reconstruction::OrientedPoints input = orientedPoints(map, p.points_without_normal);
  p.input_points = input.points.size();
  p.attempted = true;
  // Said as a reconstruction that could not be made, as any other (it was left out of the
  // summary and of metrics.json).
  if (map.size() == 0) {
    p.message = "the map has no points";
    return p;
  }
  if (input.points.empty()) {
    p.message = "no map point has a normal (too few neighbours everywhere)";
    return p;
  }
  const reconstruction::Method method = reconstruction::parseMethod(cfg.reconstruction.method);
  if (const auto why = cannotReconstruct(map, method)) {
    // The advancing front meshes a ribbon of 4 or more distinct points; fewer, it refuses too.
    p.message = *why + "; reconstruction.method=afsr meshes its ribbon";
    return p;
  }
  reconstruction::ReconstructionConfig params = cfg.reconstruction.params;
  params.seed = cfg.seed;
  try {
    p.result = reconstruction::reconstruct(input, method, params);
  } catch (const std::exception& e) {  // input the method cannot use, e.g. too few points
    p.message = e.what();
    return p;
  }
  p.ok = p.result.ok && !p.result.mesh.faces.empty();
  p.message = p.result.ok && p.result.mesh.faces.empty() ? "the method returned no faces"
                                                         : p.result.message;
  if (!p.ok || truth_world == nullptr) return p;

  const auto start = std::chrono::steady_clock::now();
  evaluation::ReconstructionMetricsConfig ec = cfg.evaluation;
  ec.seed = cfg.seed;
  // The truth is sampled whole, but a run scans a band of it: on a large object the samples cost
  // minutes and gigabytes (a drum scaled 15x, 460 m² at 1e5 per m²: 4.6e7 samples, 4.5 min, 4.3 GB)
  // for a region a few centimetres tall. At most max_truth_samples: the truth's density is lowered
  // to that (metrics.json's evaluation config holds it; the summary says so). The reconstruction
  // keeps its density: its samples cost little, and they set how finely its accuracy is measured.
  const double truth_area_m2 = evaluation::surfaceArea(*truth_world);
  if (truth_area_m2 * ec.sample_density_per_m2 > max_truth_samples) {
    ec.truth_sample_density_per_m2 = max_truth_samples / truth_area_m2;
    p.sample_density_lowered = true;
  }
  p.sample_density_per_m2 =
      p.sample_density_lowered ? ec.truth_sample_density_per_m2 : ec.sample_density_per_m2;
  p.swept_by = !swept                            ? "map_points"
               : swept_measured == 0             ? "true_hits"
               : swept_measured >= swept->size() ? "map_points"
                                                 : "true_hits_and_map_points";
  p.evaluation = evaluation::evaluateReconstruction(
      p.result.mesh, *truth_world, swept ? *swept : map.points(), ec, &p.vertex_error_m);
  p.evaluation_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return p;
}

std::vector<std::string> writeSurfaceProducts(const SurfaceProducts& p,
                                              const io::ScenarioConfig& cfg,
                                              const io::RunFolder& folder) {
  std::vector<std::string> written;
  if (!p.ok) return written;
  for (const std::string& ext : cfg.reconstruction.formats) {
    const std::string name = "mesh." + ext;
    scene::saveMesh(p.result.mesh, folder.path(name));
    written.push_back(name);
  }
  if (!p.vertex_error_m.empty()) {
    scene::saveMeshWithVertexValues(p.result.mesh, p.vertex_error_m,
                                    cfg.reconstruction.error_scale_m,
                                    folder.path("mesh_error.ply"));
    written.push_back("mesh_error.ply");
  }
  return written;
}

std::string surfaceProductsJson(const SurfaceProducts& p, const io::ScenarioConfig& cfg) {
  nlohmann::ordered_json j;
  j["enabled"] = cfg.reconstruction.enabled;
  j["method"] = p.method;
  j["ok"] = p.ok;
  j["message"] = p.message;
  j["input_points"] = p.input_points;
  j["points_without_normal"] = p.points_without_normal;
  if (p.ok) {
    j["vertices"] = p.result.mesh.vertices.size();
    j["faces"] = p.result.mesh.faces.size();
    j["removed_degenerate_faces"] = p.result.removed_degenerate_faces;
  }
  if (!p.vertex_error_m.empty()) {
    double sum = 0.0, worst = 0.0;
    for (double d : p.vertex_error_m) {
      sum += d;
      worst = std::max(worst, d);
    }
    j["vertex_error_m"] = {{"mean", sum / static_cast<double>(p.vertex_error_m.size())},
                           {"max", worst},
                           {"colour_scale_m", cfg.reconstruction.error_scale_m}};
  }
  if (p.evaluation) {
    evaluation::ReconstructionMetricsConfig ec = cfg.evaluation;
    ec.seed = cfg.seed;
    if (p.sample_density_lowered) ec.truth_sample_density_per_m2 = p.sample_density_per_m2;
    j["swept_by"] = p.swept_by;
    j["sample_density_lowered"] = p.sample_density_lowered;
    j["metrics"] = nlohmann::ordered_json::parse(evaluation::toJson(*p.evaluation, ec));
  }
  return j.dump(2);
}

namespace {

// Said below the scores of a truth sampled more coarsely than the scenario asks.
std::string densityNote(const SurfaceProducts& p) {
  if (!p.sample_density_lowered) return {};
  return fmt::format(
      "  (the truth's {:.0f} m² sampled at {:.0f} per m², lowered from "
      "evaluation.sample_density_per_m2 to hold it in {:.0f} samples; `surfmap evaluate mesh.ply "
      "--truth ... --swept swept.ply --density ...` scores it more finely)\n",
      p.evaluation->truth_area_m2, p.sample_density_per_m2, p.max_truth_samples);
}

}  // namespace

std::string surfaceProductsSummary(const SurfaceProducts& p) {
  if (!p.attempted) return {};
  if (!p.ok) return "  reconstruction (" + p.method + ") failed: " + p.message + "\n";
  std::string s =
      fmt::format("  reconstruction ({}): {} vertices, {} faces from {} points\n", p.method,
                  p.result.mesh.vertices.size(), p.result.mesh.faces.size(), p.input_points);
  if (!p.evaluation) return s;
  if (p.evaluation->swept && !p.evaluation->swept->hasTruthSide()) {
    // One scan line surrounds no truth sample: only the mesh-to-truth direction exists.
    const evaluation::ReconstructionMetrics& m = *p.evaluation->swept;
    s += fmt::format("  mesh vs truth: accuracy {:.2f} mm, precision", 1e3 * m.accuracy_m);
    for (std::size_t i = 0; i < m.scores.size(); ++i)
      s += fmt::format("{} {:.3f} at {:g} mm", i == 0 ? "" : ",", m.scores[i].precision,
                       1e3 * m.scores[i].tau_m);
    return s + "; the scan sweeps no area of the truth, so no completeness or recall\n" +
           densityNote(p);
  }
  const evaluation::ReconstructionMetrics& m =
      p.evaluation->swept ? *p.evaluation->swept : p.evaluation->unrestricted;
  s += fmt::format(
      "  mesh vs truth ({}): accuracy {:.2f} mm, completeness {:.2f} mm, "
      "Chamfer-L1 {:.2f} mm, F-score",
      !p.evaluation->swept         ? "whole truth"
      : p.swept_by == "true_hits"  ? "swept region"
      : p.swept_by == "map_points" ? "swept region, marked by the map's points"
                                   : "swept region, partly marked by the continued map's points",
      1e3 * m.accuracy_m, 1e3 * m.completeness_m, 1e3 * m.chamfer_l1_m);
  for (std::size_t i = 0; i < m.scores.size(); ++i)
    s += fmt::format("{} {:.3f} at {:g} mm", i == 0 ? "" : ",", m.scores[i].fscore,
                     1e3 * m.scores[i].tau_m);
  return s + "\n" + densityNote(p);
}

}  // namespace surfmap::session
