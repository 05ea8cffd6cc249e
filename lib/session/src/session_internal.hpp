// Pieces of a run shared by session.cpp and metrics.cpp; not part of the public interface.
#pragma once

#include <string>
#include <vector>

#include "surfmap/control/paper_controller.hpp"
#include "surfmap/control/trajectory.hpp"
#include "surfmap/io/scenario.hpp"
#include "surfmap/robot/arm.hpp"
#include "surfmap/scene/mesh.hpp"
#include "surfmap/session/session.hpp"

namespace surfmap::session {

// The instants the log shares with the controller, which the yaw lag is found on: every
// `every`-th log row, `cycles_per_sample` controller cycles apart, `shared_hz` of them a second.
// Both rates divide the clock (io::validate and the session check).
struct SharedInstants {
  std::size_t every = 1;
  double cycles_per_sample = 1.0;
  double shared_hz = 0.0;
};
SharedInstants sharedInstants(const io::ScenarioConfig& cfg);

// Gathers the per-sample and per-cycle series during a run and turns them into Metrics.
class SeriesCollector {
 public:
  void addSample(double standoff_m, double incidence_rad, double world_error_m, double hit_z_m);
  void addDropout() { ++dropouts_; }
  // The map's normal and the true one (both towards the sensor) at a 10 Hz cycle; scan_line:
  // the map's level normal across a scan line (LocalSurface::line_normal_world), not a plane's.
  void addMapNormal(const Eigen::Vector3d& map_normal, const Eigen::Vector3d& true_normal,
                    double phi_odometry, double phi_true, bool used, bool scan_line = false);
  // theta_b_goal: the yaw the arm was sent (theta_c + pi/2 in the paper's mode).
  void addCycle(const control::PaperControllerOutput& out, double true_theta_s, double theta_b_goal,
                double theta_b_measured, const Pose2& truth, const Pose2& odometry);
  int samples() const { return static_cast<int>(standoff_.size()); }
  double meanHitHeight() const;
  Metrics finish(const io::ScenarioConfig& cfg, double simulated_s, double wall_s) const;

 private:
  std::vector<double> standoff_, incidence_, world_error_, hit_z_;
  std::vector<double> theta_s_err_, theta_c_err_, theta_s_, theta_c_, yaw_target_, yaw_meas_;
  std::vector<double> drift_, drift_heading_;
  std::vector<double> map_err_, map_yaw_;
  int dropouts_ = 0, normals_ = 0, map_used_ = 0, map_line_ = 0;
};

// Largest distance from the arm base the hand reaches (sampled over the joint space).
double armReach(const robot::ArmKinematics& kin);

// Throws when the trajectory would drive a wheel faster than the platform can.
void checkWheelSpeeds(const io::ScenarioConfig& cfg, const control::ArcTrajectory& trajectory);

// A hand frame with the beam (x) along `beam` and z as close to up as the beam allows (the
// session sends the arm such goals; the --mesh planner checks them with IK).
Eigen::Isometry3d handGoalFrame(const Eigen::Vector3d& hand, const Eigen::Vector3d& beam);

// Each rate's tick divisor of the simulation clock (cfg.rates.clock_hz); throws, naming the key
// and the nearest rates that divide it, for a rate that does not.
struct RateDivisors {
  int sensor, controller, ik, fk, odometry, platform, log;
};
RateDivisors rateDivisors(const io::ScenarioConfig& config);

// A share as a percentage for the summaries: whole, except near 0 and 100 %, where it keeps two
// decimals rather than round a 99.97 % up to "100".
std::string percentText(double fraction);

// The arm base in the platform frame: B ahead, at its height, turned by pi (eqs. 1-3).
Eigen::Isometry3d platformToArm(const io::ScenarioConfig& config);
// Throws when the URDF mounts the arm on link `platform` elsewhere than platformToArm places it
// (robot.arm_base_x_m, robot.arm_base_height_m): one robot, described twice, must agree.
void checkArmMount(const robot::ArmKinematics& kin, const io::ScenarioConfig& config);

// The object's placement from the scenario (position, roll-pitch-yaw in degrees).
Eigen::Isometry3d objectPose(const io::ObjectConfig& object);

// section.csv: the mesh cut at the given height, as gnuplot line segments.
std::string sectionCsv(const scene::TriangleMesh& mesh, double height_m);

}  // namespace surfmap::session
