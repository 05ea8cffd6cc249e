// One surface-following run: the only module that wires scene, robot, control and evaluation.
#pragma once

#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "surfmap/control/map_controller.hpp"
#include "surfmap/io/csv.hpp"
#include "surfmap/io/scenario.hpp"
#include "surfmap/mapping/surface_map.hpp"
#include "surfmap/scene/mesh.hpp"

namespace surfmap::session {

// The run's figures of merit (metrics.json). Lengths in metres, angles in degrees.
struct Metrics {
  // Standoff e = D - D_g over every valid 100 Hz sample.
  double standoff_mean_m = 0, standoff_rms_m = 0, standoff_max_abs_m = 0;
  double standoff_within_20pct = 0, standoff_within_1mm = 0;
  double standoff_lowfreq_peak_m = 0;  // peak |e| of its 1 s centred moving average
  double standoff_highfreq_std_m = 0;  // std of e minus that average
  // Angle between the beam and the true mesh normal at the hit (100 Hz).
  double orientation_mean_deg = 0, orientation_rms_deg = 0, orientation_max_deg = 0;
  // theta_s and theta_c against the true normal in the true platform frame (10 Hz).
  double normal_theta_s_rms_deg = 0, normal_theta_c_rms_deg = 0;
  double theta_s_highfreq_std_deg = 0, theta_c_highfreq_std_deg = 0;  // 1 s high-pass
  double yaw_lag_cycles = 0;      // measured theta_b behind theta_c + pi/2, in controller cycles
  bool yaw_lag_at_limit = false;  // the lag is at least the 0.5 s searched: a bound, not a value
  bool yaw_lag_measured = true;   // false: the target never turned (by 1 mrad), no lag to measure
  // false: the measured yaw turned by less than a tenth of its target's turn (an arm held still,
  // ik.max_joint_speed_rad_s=1e-9): no lag to measure either (yaw_lag_measured false).
  bool yaw_followed = true;
  // World points (x_s, y_s, z) against the mesh.
  double world_error_mean_m = 0, world_error_rms_m = 0, world_error_max_m = 0;
  double world_error_lowfreq_rms_m = 0, world_error_highfreq_std_m = 0;
  // Platform: true pose against odometry.
  double drift_final_m = 0, drift_max_m = 0, drift_heading_final_deg = 0;
  // The map: its normal against the true normal at the hit (10 Hz, where it answers), the
  // high-frequency part of its yaw in the platform frame, how often it drove the arm (of which
  // map_line_cycles by its level normal across a scan line, through the paper's filters), and how
  // often the map mode searched for a surface it had lost (map.search_after_s).
  double map_normal_rms_deg = 0, map_normal_highfreq_std_deg = 0;
  int map_answers = 0, map_cycles_used = 0, map_line_cycles = 0, map_points = 0, map_refused = 0;
  int map_search_cycles = 0;
  int map_edge_turn_cycles = 0;  // cycles turning the beam about an edge it ran off
  // Scan-to-map registration (map.register): the corrections applied, how far the map frame
  // sits from odometry at the end (the shift at the robot's final position, and the turn), and
  // the matched points' point-to-plane RMS before and after each correction (mean, over the
  // corrections applied). Attempts: alignments with enough matches, whether their step was taken
  // or refused by map.register_min_improvement.
  int registration_updates = 0, registration_attempts = 0;
  double registration_shift_m = 0, registration_yaw_deg = 0;
  double registration_rms_before_m = 0, registration_rms_after_m = 0;
  // The largest |coordinate| of a surface point the beam hit: where the map's 32-bit points are
  // coarser than the sensor resolves, the summary says so (not in metrics.json).
  double farthest_hit_m = 0;
  // The largest |coordinate| in the object's mesh file, before object.scale and the placement: the
  // file's 32-bit coordinates are read that coarse (summary only).
  double mesh_file_farthest_m = 0;
  // The heights the coverage asked the beam for (its passes and raster) and those its true hits
  // reached: a span asked for beyond the arm's reach (or the surface's) is clamped, and the
  // summary says so (not in metrics.json). Lows above highs where there were none.
  double z_asked_lo_m = std::numeric_limits<double>::infinity(),
         z_asked_hi_m = -std::numeric_limits<double>::infinity();
  double z_hit_lo_m = std::numeric_limits<double>::infinity(),
         z_hit_hi_m = -std::numeric_limits<double>::infinity();
  // Samples.
  int samples = 0, dropouts = 0, normals_fitted = 0, cycles = 0;
  double simulated_s = 0, wall_s = 0, real_time_factor = 0;
};

struct RunResult {
  io::CsvTable log{{}};
  std::shared_ptr<mapping::SurfaceMap> map;  // every valid sample of the run
  std::string section_csv;                   // the true section at the beam's height, for Fig. 7
  scene::TriangleMesh truth_world;           // the object's mesh as placed in the world
  // Where the beam truly hit for each sample the map took (after a continued map's own points):
  // the truth the run scanned, free of the odometry's drift that the map's points carry.
  std::vector<Eigen::Vector3d> swept_world;
  std::size_t swept_measured = 0;  // of which the first are a continued map's (measured) points
  Metrics metrics;
};

using Progress = std::function<void(double fraction)>;
// What a run does after its simulation, said as each step begins (the slow ones: the paper's
// comparison run, the normals, the reconstruction and its scores, the files and figures).
using Stage = std::function<void(const std::string& what)>;

// The scenario's object mesh as placed in the world (object.scale, position_m, rpy_deg).
// Throws std::runtime_error naming the file when it does not load.
scene::TriangleMesh truthMesh(const io::ScenarioConfig& config);

// The map controller's settings for a scenario: its map_control keys with the controller's D_g,
// the sensor's length, the stand-off trim's gain per cycle (map.range_gain is per 0.1 s) and the
// cycle the sweep counts in.
control::MapControllerConfig mapControllerConfig(const io::ScenarioConfig& config);

// Simulates the scenario. Throws std::runtime_error for input the run cannot use: a mesh that
// does not load, an object out of the arm's reach, a surface the sensor never sees.
RunResult simulate(const io::ScenarioConfig& config, const Progress& progress = {});

// metrics.json for the run; with `paper`, the same scenario under the paper's controller beside it;
// with `reconstruction` (surfaceProductsJson), that object under the key "reconstruction"; with
// `object` (objectJson), that under "object".
std::string metricsJson(const io::ScenarioConfig& config, const Metrics& metrics,
                        const std::optional<Metrics>& paper = std::nullopt,
                        const std::string& reconstruction = {}, const std::string& object = {});
// The placed object's fingerprint for metrics.json: its mesh file, vertex and face counts, area
// and bounds (world frame). A run that continues this one checks its object against it
// (objectDifference): by then the same path may hold another mesh, whose truth the old points
// would be scored against.
std::string objectJson(const io::ScenarioConfig& config, const scene::TriangleMesh& placed);
// The record of a map whose object is not known (a replay of a log that is not of its config's
// object), saying why; objectDifference gives `why` for it, whatever is compared.
std::string unknownObjectJson(const std::string& why);
// What differs between the object a run folder's metrics.json (its text) records and `placed`
// ("1728 faces then, 12 now", ...); empty when they agree, nullopt when the file records none (a
// folder from before the fingerprint), the record's reason where its object is not known.
// Throws std::runtime_error when the text is not JSON.
std::optional<std::string> objectDifference(const std::string& metrics_json,
                                            const scene::TriangleMesh& placed);
// The few lines `surfmap run` prints.
std::string summary(const io::ScenarioConfig& config, const Metrics& metrics,
                    const std::optional<Metrics>& paper = std::nullopt);

// Simulates and writes the run folder (config.yaml, log.csv, metrics.json, points.ply/.pcd,
// map.bt, section.csv, figures, and the reconstructed mesh files) atomically: on any error nothing
// is left at out_dir. Returns the printed summary.
std::string run(const io::ScenarioConfig& config, const std::string& out_dir, bool overwrite,
                const Progress& progress = {}, const Stage& stage = {});

}  // namespace surfmap::session
