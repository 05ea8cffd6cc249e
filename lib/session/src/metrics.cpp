#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <sstream>
#include <stdexcept>

#include "session_internal.hpp"
#include "surfmap/evaluation/series.hpp"
#include "surfmap/io/csv.hpp"
#include "surfmap/scene/section.hpp"

namespace surfmap::session {
namespace {

std::vector<double> finite(const std::vector<double>& v) {
  std::vector<double> out;
  out.reserve(v.size());
  for (double x : v)
    if (std::isfinite(x)) out.push_back(x);
  return out;
}

std::vector<double> scaled(std::vector<double> v, double k) {
  for (double& x : v) x *= k;
  return v;
}

}  // namespace

SharedInstants sharedInstants(const io::ScenarioConfig& cfg) {
  const long log_ticks = std::lround(cfg.rates.clock_hz / cfg.rates.log_hz);
  const long cycle_ticks = std::lround(cfg.rates.clock_hz / cfg.controller.rate_hz);
  const long common = std::lcm(log_ticks, cycle_ticks);
  return {static_cast<std::size_t>(common / log_ticks), static_cast<double>(common / cycle_ticks),
          cfg.rates.clock_hz / static_cast<double>(common)};
}

void SeriesCollector::addSample(double e, double inc, double werr, double z) {
  standoff_.push_back(e);
  incidence_.push_back(inc);
  world_error_.push_back(werr);
  hit_z_.push_back(z);
}

void SeriesCollector::addCycle(const control::PaperControllerOutput& out, double true_theta_s,
                               double theta_b_goal, double theta_b, const Pose2& truth,
                               const Pose2& odo) {
  if (out.normal_updated) ++normals_;
  if (std::isfinite(true_theta_s)) {
    theta_s_err_.push_back(wrapAngle(out.theta_s - true_theta_s));
    theta_c_err_.push_back(wrapAngle(out.theta_c - true_theta_s));
  }
  theta_s_.push_back(out.theta_s);
  theta_c_.push_back(out.theta_c);
  // Unwrapped against the previous sample so that the lag fit never sees a 2 pi jump.
  const auto unwrap = [](const std::vector<double>& v, double a) {
    return v.empty() ? a : v.back() + wrapAngle(a - v.back());
  };
  yaw_target_.push_back(unwrap(yaw_target_, theta_b_goal));
  yaw_meas_.push_back(unwrap(yaw_meas_, theta_b));
  drift_.push_back(std::hypot(truth.x - odo.x, truth.y - odo.y));
  drift_heading_.push_back(wrapAngle(truth.theta - odo.theta));
}

void SeriesCollector::addMapNormal(const Eigen::Vector3d& n, const Eigen::Vector3d& truth,
                                   double phi, double phi_true, bool used, bool scan_line) {
  // Each in its own platform frame: the map lives in the odometry's world, the truth in the true
  // one, and the heading drift between them is not the map's error (the arm never sees it).
  const Eigen::Vector3d n_p = Eigen::AngleAxisd(-phi, Eigen::Vector3d::UnitZ()) * n;
  const Eigen::Vector3d t_p = Eigen::AngleAxisd(-phi_true, Eigen::Vector3d::UnitZ()) * truth;
  map_err_.push_back(std::atan2(n_p.cross(t_p).norm(), n_p.dot(t_p)));
  // The beam direction the normal asks for, as a yaw in the platform frame (like theta_s).
  map_yaw_.push_back(wrapAngle(std::atan2(-n.y(), -n.x()) - phi));
  map_used_ += used;
  map_line_ += scan_line;
}

double SeriesCollector::meanHitHeight() const {
  if (hit_z_.empty()) return 0.0;
  double s = 0.0;
  for (double z : hit_z_) s += z;
  return s / static_cast<double>(hit_z_.size());
}

Metrics SeriesCollector::finish(const io::ScenarioConfig& cfg, double sim_s, double wall_s) const {
  using namespace evaluation;
  const double deg = 180.0 / kPi;
  // One-second windows split low from high frequencies, at the rates this run used.
  const int samples_per_s = std::max(1, static_cast<int>(std::lround(cfg.sensor.rate_hz)));
  const int cycles_per_s = std::max(1, static_cast<int>(std::lround(cfg.rates.log_hz)));
  Metrics m;
  const ErrorStats e = summarize(standoff_);
  m.standoff_mean_m = e.mean;
  m.standoff_rms_m = e.rms;
  m.standoff_max_abs_m = e.max_abs;
  m.standoff_within_20pct = fractionWithin(standoff_, 0.2 * cfg.controller.D_g_m);
  m.standoff_within_1mm = fractionWithin(standoff_, 0.001);
  m.standoff_lowfreq_peak_m = summarize(movingAverage(standoff_, samples_per_s)).max_abs;
  m.standoff_highfreq_std_m = highFrequencyStd(standoff_, samples_per_s);
  const ErrorStats inc = summarize(scaled(incidence_, deg));
  m.orientation_mean_deg = inc.mean;
  m.orientation_rms_deg = inc.rms;
  m.orientation_max_deg = inc.max_abs;
  m.normal_theta_s_rms_deg = summarize(scaled(theta_s_err_, deg)).rms;
  m.normal_theta_c_rms_deg = summarize(scaled(theta_c_err_, deg)).rms;
  m.theta_s_highfreq_std_deg = highFrequencyStd(scaled(theta_s_, deg), cycles_per_s);
  m.theta_c_highfreq_std_deg = highFrequencyStd(scaled(theta_c_, deg), cycles_per_s);
  // The lag in controller cycles, found on the controller's own instants as the paper's 10 Hz
  // log shows it (Fig. 6): a finer log holds each target for several rows, and that hold would
  // take half a cycle off the figure (0.9 instead of 1.35 cycles at 100 Hz). The rows kept are
  // those at the instants the log and the controller share (every row at 10 Hz, every tenth at
  // 100 Hz, every fifth at 25 Hz, whose common instants are 5 Hz); searched up to 5 cycles in
  // steps of a twentieth of a cycle. Both rates divide the clock (the session checks).
  const SharedInstants shared = sharedInstants(cfg);
  const std::size_t every = shared.every;
  const double cycles_per_sample = shared.cycles_per_sample;
  std::vector<double> target, measured;
  for (std::size_t i = 0; i < yaw_target_.size() && i < yaw_meas_.size(); i += every) {
    target.push_back(yaw_target_[i]);
    measured.push_back(yaw_meas_[i]);
  }
  // Up to 0.5 s (5 cycles at the paper's 10 Hz): the servo's 100 ms is 30 cycles of a 300 Hz
  // controller, which a search of 5 cycles reported as 5.00.
  const double max_cycles = std::max(5.0, 0.5 * cfg.controller.rate_hz);
  m.yaw_lag_cycles = estimateLag(target, measured, max_cycles / cycles_per_sample,
                                 static_cast<int>(std::lround(20.0 * cycles_per_sample))) *
                     cycles_per_sample;
  m.yaw_lag_at_limit = m.yaw_lag_cycles >= max_cycles - 1e-9;
  // A target that never turned (no line fit, a path at rest) has no lag to measure.
  const auto [lo, hi] = std::minmax_element(target.begin(), target.end());
  m.yaw_lag_measured = !target.empty() && *hi - *lo > 1e-3;
  // Nor does an arm that never turned after it: its "lag" was whatever the search ended on.
  if (m.yaw_lag_measured) {
    const auto [mlo, mhi] = std::minmax_element(measured.begin(), measured.end());
    m.yaw_followed = *mhi - *mlo >= 0.1 * (*hi - *lo);
    m.yaw_lag_measured = m.yaw_followed;
  }
  const std::vector<double> w = finite(world_error_);
  const ErrorStats we = summarize(w);
  m.world_error_mean_m = we.mean;
  m.world_error_rms_m = we.rms;
  m.world_error_max_m = we.max_abs;
  m.world_error_lowfreq_rms_m = summarize(movingAverage(w, samples_per_s)).rms;
  m.world_error_highfreq_std_m = highFrequencyStd(w, samples_per_s);
  if (!drift_.empty()) {
    m.drift_final_m = drift_.back();
    m.drift_max_m = *std::max_element(drift_.begin(), drift_.end());
    m.drift_heading_final_deg = drift_heading_.back() * deg;
  }
  m.map_normal_rms_deg = summarize(scaled(map_err_, deg)).rms;
  m.map_normal_highfreq_std_deg = highFrequencyStd(scaled(map_yaw_, deg), cycles_per_s);
  m.map_answers = static_cast<int>(map_err_.size());
  m.map_cycles_used = map_used_;
  m.map_line_cycles = map_line_;
  m.samples = static_cast<int>(standoff_.size());
  m.dropouts = dropouts_;
  m.normals_fitted = normals_;
  m.cycles = static_cast<int>(theta_s_.size());
  m.simulated_s = sim_s;
  m.wall_s = wall_s;
  m.real_time_factor = wall_s > 0.0 ? sim_s / wall_s : 0.0;
  return m;
}

double armReach(const robot::ArmKinematics& kin) {
  // A fixed local stream: this is a property of the arm, not of the run.
  std::mt19937_64 rng(12345);
  const Eigen::VectorXd lo = kin.lowerLimits(), hi = kin.upperLimits();
  double reach = 0.0;
  Eigen::VectorXd q(kin.numJoints());
  for (int k = 0; k < 500; ++k) {
    // A revolute joint repeats every turn: limits wider than +-2 pi (a URDF's +-1e308 for "none")
    // are sampled as one turn either way, where uniform_real_distribution would overflow.
    for (int j = 0; j < q.size(); ++j)
      q[j] = std::uniform_real_distribution<double>(std::max(lo[j], -2.0 * kPi),
                                                    std::min(hi[j], 2.0 * kPi))(rng);
    reach = std::max(reach, kin.fk(q).translation().norm());
  }
  return reach;
}

void checkWheelSpeeds(const io::ScenarioConfig& cfg, const control::ArcTrajectory& traj) {
  for (const auto& w : cfg.platform.wheel_positions_m) {
    const Eigen::Vector2d p = transformPoint(cfg.robot.start_world, w);
    const double speed = traj.peakRate() * (p - cfg.trajectory.center_m).norm();
    if (speed > cfg.platform.max_wheel_speed_mps * (1.0 + 1e-9)) {
      std::ostringstream m;
      m.precision(3);
      m << "trajectory.speed_mps = " << cfg.trajectory.speed_mps << " drives a wheel at " << speed
        << " m/s, above platform.max_wheel_speed_mps = " << cfg.platform.max_wheel_speed_mps;
      throw std::runtime_error(m.str());
    }
  }
}

std::string sectionCsv(const scene::TriangleMesh& mesh, double z) {
  std::string out = "x_m,y_m\n";
  for (const auto& [a, b] : scene::sectionAtHeight(mesh, z)) {
    out += io::formatNumber(a.x()) + "," + io::formatNumber(a.y()) + "\n";
    out += io::formatNumber(b.x()) + "," + io::formatNumber(b.y()) + "\n\n";
  }
  return out;
}

}  // namespace surfmap::session
