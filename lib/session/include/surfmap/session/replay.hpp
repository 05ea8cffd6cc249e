// `surfmap replay`: the map, the reconstruction and the metrics rebuilt from a logged session,
// from its measured columns only, so that a real robot's log in the same columns goes through
// the same pipeline as a simulated one.
#pragma once

#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "surfmap/io/csv.hpp"
#include "surfmap/io/scenario.hpp"
#include "surfmap/mapping/surface_map.hpp"
#include "surfmap/scene/mesh.hpp"

namespace surfmap::session {

// The columns replay reads; every other column of log.csv is ignored. A row with a finite D_m
// and beam is one range sample; rows with D_m = nan (no return) count as dropouts.
const std::vector<std::string>& replayColumns();  // t_s, D_m, sensor_x_m ... beam_z
// Read when present: pass (default 0).

struct ReplayMetrics {
  int rows = 0, samples = 0, dropouts = 0, passes = 0;
  double duration_s = 0.0;
  // D - D_g over the samples.
  double standoff_mean_m = 0, standoff_rms_m = 0, standoff_max_abs_m = 0, standoff_within_20pct = 0;
  int map_points = 0, map_refused = 0;
  // Against the truth (when given): each map point's distance to it, and the angle between the
  // map's normal and the truth's normal at the closest point (points with a normal only).
  bool scored = false;
  double world_error_mean_m = 0, world_error_rms_m = 0, world_error_max_m = 0;
  double map_normal_rms_deg = 0;
  int map_normals = 0;
  // A simulated log's true hits lie on the object it was simulated against: their median
  // distance to the truth scored against (up to 1000 of them, evenly spread; nan without them)
  // tells a truth that is not the log's object, or not placed as it was.
  double true_hits_median_off_m = std::numeric_limits<double>::quiet_NaN();
};

struct ReplayResult {
  std::shared_ptr<mapping::SurfaceMap> map;  // normals estimated
  ReplayMetrics metrics;
  // A simulated log's true hits (true_xs_m, true_ys_m, true_zs_m) of the samples the map took,
  // the swept region a live run scores on (a sample whose true hit is nan is left out); empty for
  // a log without them (a real robot's), which is scored on the map's points instead.
  std::vector<Eigen::Vector3d> swept_world;
};

// Rebuilds the map with the scenario's map settings: each sample goes in as origin
// (sensor_*) and point origin + D * beam, and the rays are integrated whenever t_s moves on by a
// controller cycle (1 / controller.rate_hz), as in a live run. Throws std::runtime_error naming
// `log_name` for a missing column, a beam that is not a unit vector, or a log without samples.
ReplayResult replayLog(const io::CsvTable& log, const std::string& log_name,
                       const io::ScenarioConfig& config, const scene::TriangleMesh* truth_world);

// Reads the log, replays it, reconstructs and writes the folder (metrics.json, points.ply,
// points.pcd, map.bt, mesh files, mesh_error.ply with a truth) atomically. Returns the summary.
// truth_path names the file truth_world came from ("" for the config's object), so that the
// output folder may not hold it. object_world is the config's object as placed, where it loaded:
// metrics.json records it (as a run does) for a run continuing the folder to check against,
// whatever the replay was scored with, unless the log's true hits lie off it (a log of another
// object than its config names); null records none.
std::string replay(const std::string& log_path, const io::ScenarioConfig& config,
                   const std::optional<scene::TriangleMesh>& truth_world,
                   const std::string& out_dir, bool overwrite, const std::string& truth_path = "",
                   const scene::TriangleMesh* object_world = nullptr);

}  // namespace surfmap::session
