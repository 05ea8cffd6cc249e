#include "surfmap/session/replay.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>

#include "session_internal.hpp"
#include "surfmap/evaluation/series.hpp"
#include "surfmap/geometry/types.hpp"
#include "surfmap/io/run_folder.hpp"
#include "surfmap/scene/scene.hpp"
#include "surfmap/session/products.hpp"

namespace surfmap::session {

const std::vector<std::string>& replayColumns() {
  static const std::vector<std::string> columns = {
      "t_s", "D_m", "sensor_x_m", "sensor_y_m", "sensor_z_m", "beam_x", "beam_y", "beam_z"};
  return columns;
}

namespace {

// The median distance from up to 1000 of `hits` (evenly spread) to `mesh`; nan without hits.
double medianOffset(const std::vector<Eigen::Vector3d>& hits, const scene::Scene& mesh) {
  if (hits.empty()) return std::numeric_limits<double>::quiet_NaN();
  const std::size_t stride = std::max<std::size_t>(1, hits.size() / 1000);
  std::vector<double> off;
  for (std::size_t i = 0; i < hits.size(); i += stride)
    off.push_back(mesh.closest(hits[i]).distance_m);
  std::nth_element(off.begin(), off.begin() + off.size() / 2, off.end());
  return off[off.size() / 2];
}

// 1 mm: a mesh's own hits lie on it to its float rounding (a millionth of a metre), another
// mesh's, or this one moved, centimetres off.
constexpr double kHitsOffObject_m = 1e-3;

}  // namespace

ReplayResult replayLog(const io::CsvTable& log, const std::string& log_name,
                       const io::ScenarioConfig& cfg, const scene::TriangleMesh* truth_world) {
  std::vector<int> col;
  for (const std::string& name : replayColumns()) {
    col.push_back(log.columnIndex(name));
    if (col.back() < 0)
      throw std::runtime_error("'" + log_name + "' has no column " + name +
                               " (replay reads t_s, D_m, sensor_x_m/y/z and beam_x/y/z)");
  }
  const int pass_col = log.columnIndex("pass");
  const int true_col[3] = {log.columnIndex("true_xs_m"), log.columnIndex("true_ys_m"),
                           log.columnIndex("true_zs_m")};
  const bool true_hits = true_col[0] >= 0 && true_col[1] >= 0 && true_col[2] >= 0;

  ReplayResult result;
  result.map = std::make_shared<mapping::SurfaceMap>(cfg.map);
  mapping::SurfaceMap& map = *result.map;
  ReplayMetrics& m = result.metrics;
  std::vector<double> standoff;
  std::set<int> passes;
  const double cycle_s = 1.0 / cfg.controller.rate_hz;
  long cycle = std::numeric_limits<long>::min();
  double t_first = 0.0, t_last = 0.0;
  long held = 0;  // rows with a distance and no beam
  int pass = 0;   // the row's pass: the last one given
  for (size_t i = 0; i < log.rows(); ++i) {
    const std::vector<double>& row = log.row(i);
    const double t = row[static_cast<size_t>(col[0])];
    if (!std::isfinite(t))
      throw std::runtime_error("'" + log_name + "' row " + std::to_string(i + 1) + ": t_s is " +
                               (std::isnan(t) ? "nan (empty)" : "infinite"));
    if (std::abs(t) > 1e9)
      throw std::runtime_error("'" + log_name + "' row " + std::to_string(i + 1) +
                               ": t_s is out of range");
    // The rows are a session in time order: the map's batches and the age of its points follow
    // it, and a log out of order is not one session (two concatenated, or sorted by another
    // column).
    if (m.rows > 0 && t < t_last)
      throw std::runtime_error("'" + log_name + "' row " + std::to_string(i + 1) +
                               ": t_s goes back in time (logs are in time order)");
    if (m.rows == 0) t_first = t;
    t_last = t;
    ++m.rows;
    // A new controller cycle: the rays gathered so far go into the octree, as in a live run,
    // where the sample taken on a controller tick joins the batch integrated on that tick: a
    // cycle is (k-1, k] controller periods.
    const long c = static_cast<long>(std::ceil(t / cycle_s - 1e-9));
    if (c != cycle) {
      map.integrate();
      cycle = c;
    }
    // Checked on every row, a dropout's too: a column that is not a pass is refused wherever it
    // shows. An empty cell (nan) is the pass of the row before (a cell lost from a log with the
    // column; pass 0 before any), not a pass of its own.
    const double pass_value = pass_col >= 0 ? row[static_cast<size_t>(pass_col)] : 0.0;
    if (!std::isnan(pass_value) &&
        (pass_value < 0.0 || pass_value > 1e6 || pass_value != std::floor(pass_value)))
      throw std::runtime_error(
          "'" + log_name + "' row " + std::to_string(i + 1) +
          fmt::format(": pass must be a whole number in [0, 1e6], got {}", pass_value));
    if (!std::isnan(pass_value)) pass = static_cast<int>(pass_value);
    const double D = row[static_cast<size_t>(col[1])];
    // No return: nan, or a distance that is not one (a robot may log 0 or -1 for "none").
    if (!std::isfinite(D) || D <= 0.0) {
      ++m.dropouts;
      continue;
    }
    const Eigen::Vector3d origin(row[static_cast<size_t>(col[2])], row[static_cast<size_t>(col[3])],
                                 row[static_cast<size_t>(col[4])]);
    const Eigen::Vector3d beam(row[static_cast<size_t>(col[5])], row[static_cast<size_t>(col[6])],
                               row[static_cast<size_t>(col[7])]);
    // A distance without a beam is a reading held from an earlier row (a log faster than the
    // sensor): not a new sample.
    if (beam.array().isNaN().all()) {
      ++held;
      continue;
    }
    // The log keeps 10 significant digits: a unit vector reads back to within ~1e-9.
    if (!beam.allFinite() || std::abs(beam.norm() - 1.0) > 1e-6)
      throw std::runtime_error("'" + log_name + "' row " + std::to_string(i + 1) +
                               ": beam_x/y/z is not a unit vector");
    ++m.samples;
    passes.insert(pass);
    const bool kept = map.insert({origin + D * beam, origin, t, pass});
    // A reading the map refuses (beyond map.max_range_m, a robot's "no return" value such as
    // 5000, or with no finite origin) is no distance to the surface either: counted as refused,
    // not in the stand-off. A run's own log has none (its sensor's range is within the map's).
    if (kept) standoff.push_back(D - cfg.controller.D_g_m);
    if (kept && true_hits) {
      const Eigen::Vector3d hit(row[static_cast<size_t>(true_col[0])],
                                row[static_cast<size_t>(true_col[1])],
                                row[static_cast<size_t>(true_col[2])]);
      if (hit.allFinite()) result.swept_world.push_back(hit);  // a row edited by hand may lack it
    }
  }
  map.integrate();
  // Every distance without a beam: the beam columns are what is missing, not the distances.
  if (m.samples == 0 && held > 0)
    throw std::runtime_error("'" + log_name + "': none of its " + std::to_string(held) +
                             " rows with a distance has a beam (beam_x/y/z empty or nan): each "
                             "sample needs its beam direction");
  if (m.samples == 0)
    throw std::runtime_error("'" + log_name +
                             "' holds no range sample (every D_m is nan, zero or negative: no "
                             "return)");
  m.passes = static_cast<int>(passes.size());
  m.duration_s = t_last - t_first;
  if (standoff.empty())
    throw std::runtime_error("'" + log_name + "': the map refused every range sample (" +
                             std::to_string(m.samples) +
                             "): beyond map.max_range_m, or without a finite sensor origin");
  const evaluation::ErrorStats s = evaluation::summarize(standoff);
  m.standoff_mean_m = s.mean;
  m.standoff_rms_m = s.rms;
  m.standoff_max_abs_m = s.max_abs;
  m.standoff_within_20pct = evaluation::fractionWithin(standoff, 0.2 * cfg.controller.D_g_m);
  const mapping::MapStats stats = map.stats();
  m.map_points = static_cast<int>(map.size());
  m.map_refused = static_cast<int>(stats.refused_nonfinite + stats.refused_range);
  map.estimateNormals();

  if (truth_world != nullptr) {
    const scene::Scene truth(*truth_world);
    const std::vector<Eigen::Vector3d> points = map.points(), normals = map.normals();
    std::vector<double> error, normal_error_deg;
    for (size_t i = 0; i < points.size(); ++i) {
      const scene::ClosestPoint cp = truth.closest(points[i]);
      error.push_back(cp.distance_m);
      if (!normals[i].allFinite()) continue;
      // Map normals point toward the sensor, out of the material, as the mesh's do.
      const double c = std::clamp(normals[i].normalized().dot(cp.normal_world), -1.0, 1.0);
      normal_error_deg.push_back(rad2deg(std::acos(c)));
    }
    const evaluation::ErrorStats e = evaluation::summarize(error);
    m.scored = true;
    m.world_error_mean_m = e.mean;
    m.world_error_rms_m = e.rms;
    m.world_error_max_m = e.max_abs;
    m.map_normals = static_cast<int>(normal_error_deg.size());
    m.map_normal_rms_deg = evaluation::summarize(normal_error_deg).rms;
    m.true_hits_median_off_m = medianOffset(result.swept_world, truth);
  }
  return result;
}

namespace {

std::string replayJson(const std::string& log_path, const io::ScenarioConfig& cfg,
                       const ReplayMetrics& m, const SurfaceProducts& products,
                       const std::string& object) {
  nlohmann::ordered_json j;
  j["log"] = log_path;
  if (!object.empty()) j["object"] = nlohmann::ordered_json::parse(object);
  j["rows"] = m.rows;
  j["samples"] = {{"valid", m.samples}, {"dropouts", m.dropouts}, {"passes", m.passes}};
  j["duration_s"] = m.duration_s;
  j["standoff"] = {{"D_g_m", cfg.controller.D_g_m},
                   {"mean_m", m.standoff_mean_m},
                   {"rms_m", m.standoff_rms_m},
                   {"max_abs_m", m.standoff_max_abs_m},
                   {"within_20pct", m.standoff_within_20pct}};
  j["map"] = {{"points", m.map_points}, {"refused_samples", m.map_refused}};
  if (m.scored) {
    j["world_points"] = {{"mean_error_m", m.world_error_mean_m},
                         {"rms_error_m", m.world_error_rms_m},
                         {"max_error_m", m.world_error_max_m}};
    // The saved (PCL) normals of every point, against the truth's at the closest point: not the
    // live query normals a run's map.normal_rms_error_deg scores.
    j["map"]["point_normal_rms_error_deg"] =
        m.map_normals > 0 ? nlohmann::ordered_json(m.map_normal_rms_deg) : nlohmann::ordered_json();
    j["map"]["point_normals"] = m.map_normals;
    if (std::isfinite(m.true_hits_median_off_m))
      j["world_points"]["true_hits_median_off_truth_m"] = m.true_hits_median_off_m;
  }
  if (products.attempted)
    j["reconstruction"] = nlohmann::ordered_json::parse(surfaceProductsJson(products, cfg));
  return j.dump(2) + "\n";
}

}  // namespace

std::string replay(const std::string& log_path, const io::ScenarioConfig& cfg,
                   const std::optional<scene::TriangleMesh>& truth_world,
                   const std::string& out_dir, bool overwrite, const std::string& truth_path,
                   const scene::TriangleMesh* object_world) {
  io::validate(cfg, io::Use::Replay);
  // The config.yaml written below runs again (`surfmap run`): its rates must divide the clock.
  rateDivisors(cfg);
  const io::CsvTable log = io::readCsv(log_path);
  // The log (and the scenario and mesh it is scored with) must outlive a --force onto its folder.
  std::vector<std::string> inputs = {log_path, cfg.source_path, truth_path};
  if (truth_world && truth_path.empty() && !cfg.object.mesh.empty())
    inputs.push_back(io::resolvePath(cfg, cfg.object.mesh));
  io::RunFolder folder(out_dir, overwrite, inputs);
  const scene::TriangleMesh* truth = truth_world ? &*truth_world : nullptr;
  const ReplayResult r = replayLog(log, log_path, cfg, truth);
  const SurfaceProducts products =
      makeSurfaceProducts(*r.map, cfg, truth, r.swept_world.empty() ? nullptr : &r.swept_world);
  const ReplayMetrics& m = r.metrics;
  // The object its config.yaml names, as a run records it, so that a run continuing this folder
  // can tell whether that file still holds it; a --truth of another file is not that object.
  const scene::TriangleMesh* own = truth != nullptr && truth_path.empty() ? truth : object_world;
  // Where the log's true hits lie off it, the log is of another object than its config names: the
  // record says the map's object is not known, and a run continuing the folder is refused (its
  // config.yaml would name the wrong one).
  std::string object = own ? objectJson(cfg, *own) : "";
  if (own != nullptr && !r.swept_world.empty()) {
    const double off =
        own == truth ? m.true_hits_median_off_m : medianOffset(r.swept_world, scene::Scene(*own));
    if (!(off <= kHitsOffObject_m))
      object = unknownObjectJson(fmt::format(
          "the log it was replayed from is of another object: its true hits lie {:.1f} mm "
          "(median) from its config's {}",
          1e3 * off, io::resolvePath(cfg, cfg.object.mesh)));
  }
  folder.write("metrics.json", replayJson(log_path, cfg, m, products, object));
  folder.write("config.yaml", io::toYaml(cfg));  // the settings the replay used
  r.map->savePly(folder.path("points.ply"));
  r.map->savePcd(folder.path("points.pcd"));
  r.map->saveOctree(folder.path("map.bt"));
  const std::vector<std::string> meshes = writeSurfaceProducts(products, cfg, folder);

  std::string text = fmt::format(
      "replay of {}: {} rows over {:.1f} s, {} samples ({} without a return), {} passes\n",
      log_path, m.rows, m.duration_s, m.samples, m.dropouts, m.passes);
  text += fmt::format("  standoff D - D_g: RMS {:.2f} mm, peak {:.2f} mm; {} % within +/-20 %\n",
                      1e3 * m.standoff_rms_m, 1e3 * m.standoff_max_abs_m,
                      percentText(m.standoff_within_20pct));
  text += fmt::format("  map: {} points ({} refused)", m.map_points, m.map_refused);
  if (m.scored)
    text += fmt::format("; off the truth: mean {:.2f} mm, max {:.2f} mm; ",
                        1e3 * m.world_error_mean_m, 1e3 * m.world_error_max_m) +
            (m.map_normals > 0 ? fmt::format("point normals {:.2f} deg RMS", m.map_normal_rms_deg)
                               : std::string("no point normal (too few neighbours everywhere)"));
  text += "\n";
  if (m.true_hits_median_off_m > kHitsOffObject_m)
    text += fmt::format(
        "  warning: the log's true hits lie {:.1f} mm (median) from the truth scored against, "
        "where a simulated run's lie on its object: is it the log's object, placed as it was?\n",
        1e3 * m.true_hits_median_off_m);
  text += surfaceProductsSummary(products);
  folder.commit();
  text +=
      "wrote " + folder.shownPath() + "/: config.yaml metrics.json points.ply points.pcd map.bt";
  for (const auto& f : meshes) text += " " + f;
  return text + "\n";
}

}  // namespace surfmap::session
