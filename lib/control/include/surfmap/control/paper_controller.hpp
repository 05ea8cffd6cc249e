// The paper's surface-following controller, eqs. (1)-(12): line-fit normal, mu/delta filters,
// and the hand goal, all from measured data.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "surfmap/geometry/types.hpp"

namespace surfmap::control {

struct PaperControllerConfig {
  int M = 10;                   // points in the line fit
  double mu = 0.1;              // eq. (9) gain, in (0, 1]
  double delta_rad = 0.01;      // eq. (10) bound per 10 Hz cycle
  double min_spread_m = 0.003;  // no normal below this spread of the M points
  double D_g_m = 0.102;         // desired distance
  double L_m = 0.062;           // sensor length
  double B_m = 0.574;           // arm base on the platform x axis
  double rate_hz = 10.0;
};

// One world-frame surface point, eqs. (1)-(7), from measured arm, range and odometry data.
struct SurfaceSample {
  double t_s = 0.0;
  Eigen::Vector2d p_world{0.0, 0.0};  // (x_s, y_s)
  Eigen::Vector2d beam_world{1.0, 0.0};
  double D_m = 0.0;
};

struct PaperControllerOutput {
  bool normal_updated = false;  // a line was fitted this cycle (enough points, enough spread)
  double theta_s = 0.0;         // eq. (8), held from the last fit when none was possible
  double theta_g = 0.0;         // eq. (9)
  double theta_c = 0.0;         // eq. (10)
  bool has_goal = false;        // false until the first surface point
  Pose2 goal_platform;          // (x_c, y_c, theta_c), eqs. (11)-(12)
};

class PaperController {
 public:
  // Throws std::invalid_argument for M < 2, mu outside (0, 1], delta <= 0, negative distances.
  explicit PaperController(const PaperControllerConfig& config);
  // theta_h of the hand at the start: the filters start from where the arm points.
  void reset(double theta_start);
  // The filters (9)-(10) continue from theta (platform frame), the window and theta_s kept: the
  // `map` mode's cycles steered by the map's plane, so that a fall-back cycle after them turns
  // from where the beam points instead of from the filters' own lagging state.
  void align(double theta);
  // A new surface point (100 Hz).
  void addSample(const SurfaceSample& sample);
  // One 10 Hz cycle with the latest odometry pose (x_p, y_p, phi_p). A psi_world given (the
  // world-frame normal angle, along the beam as eq. (8)'s psi) replaces this cycle's line fit of
  // the last M points: the `map` mode's fall-back gives the map's scan-line normal here, and the
  // filters (9)-(10) and the goal (11)-(12) are the paper's. A delta_rad given replaces eq. (10)'s
  // bound for this cycle (the `map` mode gives its map.delta_rad with its own normal).
  PaperControllerOutput update(const Pose2& odometry_world,
                               std::optional<double> psi_world = std::nullopt,
                               std::optional<double> delta_rad = std::nullopt);

  const PaperControllerConfig& config() const { return config_; }
  // The world points the next line fit will use, oldest first.
  const std::vector<Eigen::Vector2d>& window() const { return window_; }

 private:
  PaperControllerConfig config_;
  std::vector<Eigen::Vector2d> window_;  // last M world points, oldest first
  std::optional<SurfaceSample> latest_;
  PaperControllerOutput state_;
};

// Validates the configuration; throws std::invalid_argument with the offending key and value.
void validate(const PaperControllerConfig& config);

}  // namespace surfmap::control
