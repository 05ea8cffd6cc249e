// Scenario files: every setting of a run, parsed strictly from YAML (unknown keys are errors).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "surfmap/control/map_controller.hpp"
#include "surfmap/control/paper_controller.hpp"
#include "surfmap/control/platform_controller.hpp"
#include "surfmap/control/trajectory.hpp"
#include "surfmap/evaluation/reconstruction_metrics.hpp"
#include "surfmap/geometry/types.hpp"
#include "surfmap/mapping/surface_map.hpp"
#include "surfmap/reconstruction/reconstruction.hpp"
#include "surfmap/robot/arm.hpp"
#include "surfmap/robot/platform.hpp"
#include "surfmap/robot/range_sensor.hpp"

namespace surfmap::io {

struct ObjectConfig {
  std::string mesh;  // relative paths are relative to the scenario file (default: the drum)
  double scale = 1.0;
  Eigen::Vector3d position_m{0.0, 0.0, 0.0};
  Eigen::Vector3d rpy_deg{0.0, 0.0, 0.0};
};

struct RobotConfig {
  std::string urdf;  // default: datasets/robots/hermies3.urdf of the source tree
  Pose2 start_world{-1.904, -0.356, 0.0};   // platform start (x_m, y_m, heading; heading in rad)
  double arm_base_height_m = 0.75;          // arm base above the floor
  Pose2 home_arm{-0.880, -0.356, kPi / 2};  // the paper's (x_b, y_b, theta_b)
  double home_z_m = -0.30;                  // hand height in the arm frame
};

// Which error sources are on; off multiplies the matching magnitude by zero.
struct NoiseSwitches {
  bool sensor = true;      // range noise
  bool slip = true;        // wheel contact wander and rolling-radius error
  bool backlash = true;    // wrist gear backlash
  bool compliance = true;  // cable compliance
  bool servo = true;       // servo lag and transport delay (off: ideal joint servos)
};

struct RatesConfig {
  double clock_hz = 300.0;
  double fk_hz = 150.0;
  double odometry_hz = 20.0;
  double log_hz = 10.0;
};

// What `surfmap run` makes of the map at the end: a mesh, its exports and an error-coloured copy.
struct ReconstructionRunConfig {
  bool enabled = true;                      // false: the run ends with the map only
  std::string method = "afsr";              // afsr | poisson | scale-space
  std::vector<std::string> formats{"ply"};  // mesh.<ext> for each: ply, obj, stl, glb, gltf, off
  double error_scale_m = 0.005;  // mesh_error.ply: blue at 0, red at and beyond this distance
  reconstruction::ReconstructionConfig params;
};

// Scan-to-map registration of the live map: every every_s, the points of the last window_s are
// aligned (x, y, yaw) to the map's points older than min_age_s, and the correction (times
// align.gain) then places every new sample. It
// takes out the slip drift between passes that odometry cannot see; the map, the controller's goals
// and the logged beam are in the corrected (map) frame.
struct RegistrationConfig {
  bool enabled = false;
  double every_s = 1.0;
  double window_s = 1.0;
  double min_age_s = 5.0;
  mapping::PlanarAlignmentConfig align;
};

struct ScenarioConfig {
  // The module configs start from their own defaults; the constructor then sets the calibrated
  // error magnitudes (README, "Calibration"), so every scenario starts from the paper's robot.
  ScenarioConfig();
  std::string name = "scenario";
  std::uint64_t seed = 1;
  double duration_s = 0.0;  // 0: the trajectory's own duration
  ObjectConfig object;
  RobotConfig robot;
  robot::PlatformConfig platform;
  robot::ArmIkConfig ik;
  robot::ArmDriveConfig arm;
  robot::RangeSensorConfig sensor;
  control::ArcTrajectoryConfig trajectory;
  control::CoverageConfig coverage;
  control::PlatformControllerConfig platform_control;
  std::string mode = "paper";  // paper: eqs. (1)-(12); map: 3-D from the live map's normal
  control::PaperControllerConfig controller;
  mapping::SurfaceMapConfig map;
  control::MapControllerConfig map_control;
  std::string map_initial_points;  // continue a session: its points.pcd/.ply ...
  std::string map_initial_octree;  // ... and its map.bt
  // ... and its swept.ply: the true hits of those points, so the continued run's swept region is
  // marked by true hits throughout (empty: the continued map's measured points mark their part)
  std::string map_initial_swept;
  RegistrationConfig registration;
  ReconstructionRunConfig reconstruction;
  // Scores the mesh against the truth; its seed is the run's seed.
  evaluation::ReconstructionMetricsConfig evaluation;
  NoiseSwitches noise;
  RatesConfig rates;
  std::string source_path;  // where it was read from (empty: built-in defaults)
  // Where each key given was set, for validate()'s errors: the file's path, or what applied it
  // (--set, a bench case's set); a key left at its default is not here. The last setting wins.
  std::map<std::string, std::string> key_origins;
};

// Reads a scenario file. Throws std::runtime_error naming the file and the key for a missing or
// malformed file, an unknown key, a value of the wrong type or out of range.
ScenarioConfig loadScenario(const std::string& path);
// The defaults with only the file's object.* keys (a run folder's config.yaml, which may come
// from another version of surfmap and hold keys this one does not know): what the run mapped.
// Throws std::runtime_error for a file that is not YAML or an object key it cannot read.
ScenarioConfig loadObjectOnly(const std::string& path);

// Applies `key=value` overrides (YAML values, dotted keys as in the file). A relative path
// (object.mesh, robot.urdf, map.initial_*) is taken relative to `relative_to`, by default the
// current directory, and stored absolute. `origin` names where they were given in errors (a bench
// case's `set`, say).
void applyOverrides(ScenarioConfig& config, const std::vector<std::string>& assignments,
                    const std::string& relative_to = "", const std::string& origin = "--set");

// Records `origin` (as "planned for the mesh") as where each key set differently in `after` than
// in `before` was set, for validate()'s errors.
void noteChanges(const ScenarioConfig& before, ScenarioConfig& after, const std::string& origin);

// What a configuration is checked for: a session that runs it, or a replay, which rebuilds the
// map from a log and runs no controller (a rule on how the controller's keys go together, such as
// map.max_z_shift_m = 0 under a coverage, is not its to judge: an older run's config.yaml holds
// what it held).
enum class Use { Run, Replay };
// Checks every value's range; throws std::runtime_error naming the key, and where the key was
// set ("(in scenarios/x.yaml)", "(from --set)") where it was given rather than left at its default.
void validate(const ScenarioConfig& config, Use use = Use::Run);

// The effective configuration as YAML that loadScenario reads back to the same values, with
// paths made absolute so the file runs from anywhere.
std::string toYaml(const ScenarioConfig& config);

// All keys a scenario may set, in file order.
std::vector<std::string> scenarioKeys();
// Every key with its value in `config`, in the same order, as `key = value` lines with the value
// in YAML's flow style (a list as [0, 0, 0.35]) and paths absolute, as the run reads them: what
// `surfmap run --list-keys` prints.
std::string describeKeys(const ScenarioConfig& config);

// A relative path in the scenario resolved against the scenario file's folder.
std::string resolvePath(const ScenarioConfig& config, const std::string& path);

}  // namespace surfmap::io
