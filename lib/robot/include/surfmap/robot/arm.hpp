// The 7-DOF arm: URDF kinematics (KDL inside), min-norm velocity IK and the joint drive model.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "surfmap/geometry/types.hpp"

namespace surfmap::robot {

// Where the arm model comes from. The chain runs from root_link (arm frame A) to tip_link (hand
// frame H, the range sensor's beam along +x_H).
struct ArmModelConfig {
  std::string urdf_path;
  std::string root_link = "arm_base";
  std::string tip_link = "hand";
};

// Where the URDF mounts the arm: the fixed joint into root_link from its parent link.
struct ArmMount {
  std::string joint, parent_link;
  Eigen::Isometry3d T_parent_root = Eigen::Isometry3d::Identity();
};

// Forward kinematics and Jacobian of the arm chain, in the arm frame A. Copyable; not safe to
// call concurrently on one object (solver scratch space is reused so calls do not allocate).
class ArmKinematics {
 public:
  // Throws std::runtime_error (naming the file or link) if the URDF is missing or malformed, a
  // link is absent, or the chain root -> tip is not exactly 7 revolute joints with limits.
  explicit ArmKinematics(const ArmModelConfig& config);
  ArmKinematics(const ArmKinematics& other);
  ArmKinematics& operator=(const ArmKinematics& other);
  ArmKinematics(ArmKinematics&&) noexcept;
  ArmKinematics& operator=(ArmKinematics&&) noexcept;
  ~ArmKinematics();

  int numJoints() const;
  const std::vector<std::string>& jointNames() const;
  const std::string& urdfPath() const;
  // The URDF's mount of the arm base, if root_link hangs from a parent by a fixed joint.
  const std::optional<ArmMount>& mount() const { return mount_; }

  // T_arm_hand for joint vector q (rad). Throws std::invalid_argument if q has the wrong size.
  Eigen::Isometry3d fk(const Eigen::VectorXd& q) const;
  // Geometric Jacobian, rows (v_x, v_y, v_z, w_x, w_y, w_z) in frame A, velocity of the hand
  // origin: d(p, orientation) = J dq.
  Eigen::Matrix<double, 6, Eigen::Dynamic> jacobian(const Eigen::VectorXd& q) const;

  const Eigen::VectorXd& lowerLimits() const;         // rad
  const Eigen::VectorXd& upperLimits() const;         // rad
  const Eigen::VectorXd& velocityLimits() const;      // rad/s
  bool withinLimits(const Eigen::VectorXd& q) const;  // lower <= q <= upper

  // The paper's home, committed for datasets/robots/hermies3.urdf:
  // (x_b, y_b, theta_b) = (-0.880, -0.356, pi/2), z_b = kHomeHandZ_m, R_AH = Rz(pi).
  static Eigen::VectorXd homeJoints();
  static constexpr double kHomeHandZ_m = -0.30;

  // Hand frame from the paper's planar arm configuration (x_b, y_b, theta_b) at height z_b:
  // Translation(x_b, y_b, z_b) * Rz(theta_b + pi/2), i.e. the beam horizontal at yaw theta_b+pi/2.
  static Eigen::Isometry3d handFrame(const Pose2& hand_arm_planar, double z_b_m);
  // The paper's (x_b, y_b, theta_b): hand position in A and theta_b = atan2(beam) - pi/2.
  static Pose2 planar(const Eigen::Isometry3d& T_arm_hand);

 private:
  friend class ArmIk;
  // The loader enforces exactly 7 revolute joints, so the IK can use fixed-size types.
  static constexpr int kJoints = 7;
  using Jacobian7 = Eigen::Matrix<double, 6, kJoints>;
  // fk(q) and jacobian(q) from one walk down the chain (the same arithmetic as the two KDL
  // solvers, which would each walk it); does not allocate. Throws like fk() on a bad q size.
  void fkJacobian(const Eigen::VectorXd& q, Eigen::Isometry3d& T_arm_hand, Jacobian7& J) const;

  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::optional<ArmMount> mount_;
};

// The arm's redundancy resolution (paper: minimum Euclidean norm, 50 Hz).
struct ArmIkConfig {
  double rate_hz = 50.0;               // how often step() is called; solve() uses 1/rate_hz
  double gain = 1.0;                   // fraction of the Cartesian error removed per step, <= 1
  double damping = 0.02;               // lambda of damped least squares near singularities
  double max_joint_speed_rad_s = 1.5;  // cap on every joint (URDF velocity limits also apply)
  double position_tolerance_m = 1e-5;  // solve(): converged below this position error ...
  double orientation_tolerance_rad = 1e-5;  // ... and below this orientation error
  double joint_limit_margin_rad = 0.17;     // joints closer than this to a limit get less weight
};

struct IkResult {
  Eigen::VectorXd q;
  bool converged = false;
  int iterations = 0;
  double position_error_m = 0.0;
  double orientation_error_rad = 0.0;
};

// One-step velocity IK: damped, weighted minimum-norm pseudo-inverse on the KDL Jacobian.
// step() remembers its last set-point so it can rate-limit the set-point itself: were the limit
// applied relative to the measured joints, a servo lagging its set-point by ~0.1 s would move
// ~5x slower than the limit. That memory is mutable so a const ArmIk can be stepped; like
// ArmKinematics, one object is not safe to use from several threads at once (single-threaded
// use only). step() works in fixed-size (7-joint) types and one combined FK/Jacobian pass, so
// it allocates nothing beyond its by-value result.
class ArmIk {
 public:
  // Throws std::invalid_argument on a config value out of range.
  explicit ArmIk(const ArmKinematics& kinematics, const ArmIkConfig& config = {});

  // Forget the last set-point; the next step() rate-limits from q (default: from q_measured).
  void reset(const Eigen::VectorXd& q) const;
  void reset() const;
  // Next joint set-point from the measured joints (encoders) towards T_goal (T_arm_hand):
  // q_measured + dq with dq removing `gain` of the pose error, then moved from the last
  // set-point by no more than each joint's speed limit x dt (the whole change scaled, keeping
  // its direction), then clamped to the joint limits (the result is always within limits).
  Eigen::VectorXd step(const Eigen::VectorXd& q_measured, const Eigen::Isometry3d& T_goal,
                       double dt_s) const;
  // Iterates the step law with dt = 1/rate_hz from q_seed (the set-point fed back as the
  // measurement) until both tolerances are met. Does not touch step()'s state.
  IkResult solve(const Eigen::VectorXd& q_seed, const Eigen::Isometry3d& T_goal,
                 int max_iterations = 2000) const;

  const ArmKinematics& kinematics() const { return kin_; }
  const ArmIkConfig& config() const { return cfg_; }

 private:
  using JointVector7 = Eigen::Matrix<double, ArmKinematics::kJoints, 1>;
  JointVector7 next(const Eigen::VectorXd& q_measured, const Eigen::VectorXd& q_previous,
                    const Eigen::Isometry3d& T_goal, double dt_s) const;

  ArmKinematics kin_;
  ArmIkConfig cfg_;
  mutable Eigen::VectorXd last_setpoint_;  // empty until the first step() or reset(q)
};

// Joint servo and transmission. Set-point -> transport delay -> first-order lag = motor angle
// (what the encoders read); link angle (true) = motor + wrist backlash + cable compliance.
struct ArmDriveConfig {
  double servo_time_constant_s = 0.05;    // first-order lag of the motor behind its set-point
  double servo_delay_s = 0.05;            // transport delay, rounded to whole ticks
  double wrist_backlash_rad = 0.0;        // dead-band width on the last three (wrist) joints
  double wrist_rattle_rate_hz = 20.0;     // how fast the link rattles across the dead-band
  double cable_compliance_rad = 0.0;      // std of the compliance angle on every joint
  double compliance_bandwidth_hz = 10.0;  // corner frequency of the compliance process
};

class ArmDrive {
 public:
  // tick_s: the fixed step the drive is run at (sizes the delay line). Throws
  // std::invalid_argument on a bad config.
  ArmDrive(int num_joints, double tick_s, const ArmDriveConfig& config = {});

  // All states at rest at q: motor = link = q, delay line full of q, no backlash or compliance.
  void reset(const Eigen::VectorXd& q);
  // Advance one tick. dt_s must equal the tick given at construction. Draws the same number of
  // random numbers every call, in a fixed order, whatever the config. Does not allocate.
  void step(double dt_s, const Eigen::VectorXd& setpoint, std::mt19937_64& rng);

  const Eigen::VectorXd& encoderJoints() const { return motor_; }  // motor side (measured)
  const Eigen::VectorXd& linkJoints() const { return link_; }      // link side (true)
  int delayTicks() const { return delay_ticks_; }
  const ArmDriveConfig& config() const { return cfg_; }

 private:
  ArmDriveConfig cfg_;
  int n_;
  double tick_s_;
  int delay_ticks_;
  int first_wrist_joint_;
  Eigen::MatrixXd delay_line_;  // n x delay_ticks ring buffer of set-points
  int delay_head_ = 0;
  Eigen::VectorXd motor_, link_, backlash_, compliance_state_;
  // The exact discretisations for the tick, computed once (step is called at 300 Hz).
  double alpha_ = 1.0, a_ou_ = 0.0, s_ou_ = 1.0, rattle_ = 0.0;
};

}  // namespace surfmap::robot
