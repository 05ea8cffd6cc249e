// The 7-DOF arm: urdfdom -> KDL chain, FK/Jacobian, damped min-norm IK, joint drive model.
#include "surfmap/robot/arm.hpp"

#include <console_bridge/console.h>
#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/frames.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/joint.hpp>
#include <kdl/segment.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

namespace surfmap::robot {

namespace {

constexpr int kArmJoints = 7;

KDL::Frame toKdl(const urdf::Pose& p) {
  return KDL::Frame(
      KDL::Rotation::Quaternion(p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w),
      KDL::Vector(p.position.x, p.position.y, p.position.z));
}

std::string readFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw std::runtime_error("arm URDF '" + path +
                             "' is a folder; give the .urdf file (robot.urdf)");
  std::ifstream in(path);
  if (!in) {
    throw std::runtime_error("arm URDF '" + path +
                             "' cannot be opened: check the path (robot.urdf in the scenario)");
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The arm chain root -> tip as a KDL chain. kdl_parser (a ROS catkin package, not in Debian)
// builds a whole KDL::Tree; we only need one serial chain, so walk up from the tip link through
// parent joints until the root link, then emit the segments root-first. Each URDF joint becomes
// one KDL segment whose tip frame is the joint's origin and whose axis is expressed in the
// parent frame (the same mapping kdl_parser uses), so that segment pose = origin * Rot(axis, q).
KDL::Chain buildChain(const urdf::ModelInterface& model, const ArmModelConfig& cfg,
                      std::vector<std::string>& joint_names, std::vector<double>& lower,
                      std::vector<double>& upper, std::vector<double>& velocity) {
  const std::string& file = cfg.urdf_path;
  // The names are surfmap's, not a key: the arm runs from its base link to the hand.
  const auto missing = [&](const std::string& name, const char* what) {
    return std::runtime_error("arm URDF '" + file + "' has no link '" + name + "' (" + what +
                              "; surfmap's arm runs from a link '" + cfg.root_link +
                              "' to a link '" + cfg.tip_link + "')");
  };
  if (!model.getLink(cfg.root_link)) throw missing(cfg.root_link, "the arm's base");
  urdf::LinkConstSharedPtr link = model.getLink(cfg.tip_link);
  if (!link) throw missing(cfg.tip_link, "the hand");
  std::vector<urdf::JointConstSharedPtr> joints;  // tip -> root
  std::set<std::string> visited;
  while (link->name != cfg.root_link) {
    if (!link->parent_joint) {
      throw std::runtime_error("arm URDF '" + file + "': link '" + cfg.root_link +
                               "' is not an ancestor of link '" + cfg.tip_link + "'");
    }
    // urdfdom takes joints that close a loop (a link its own ancestor): walked up, the chain
    // would never reach the base, growing without bound.
    if (!visited.insert(link->name).second)
      throw std::runtime_error("arm URDF '" + file + "': its joints form a loop through link '" +
                               link->name + "'; a URDF is a tree");
    if (link->parent_joint->mimic)
      throw std::runtime_error("arm URDF '" + file + "': joint '" + link->parent_joint->name +
                               "' mimics another; surfmap's arm has no coupled joints");
    joints.push_back(link->parent_joint);
    link = model.getLink(link->parent_joint->parent_link_name);
    if (!link)
      throw std::runtime_error("arm URDF '" + file + "': joint '" + joints.back()->name +
                               "' names a parent link that does not exist");
  }
  std::reverse(joints.begin(), joints.end());

  KDL::Chain chain;
  for (const auto& j : joints) {
    const KDL::Frame origin = toKdl(j->parent_to_joint_origin_transform);
    if (j->type == urdf::Joint::FIXED) {
      chain.addSegment(
          KDL::Segment(j->child_link_name, KDL::Joint(j->name, KDL::Joint::None), origin));
      continue;
    }
    if (j->type != urdf::Joint::REVOLUTE) {
      throw std::runtime_error("arm URDF '" + file + "': joint '" + j->name + "' between '" +
                               cfg.root_link + "' and '" + cfg.tip_link +
                               "' must be revolute (with limits) or fixed");
    }
    if (!j->limits || !(j->limits->lower < j->limits->upper) || !(j->limits->velocity > 0.0)) {
      throw std::runtime_error("arm URDF '" + file + "': joint '" + j->name +
                               "' needs <limit lower < upper and velocity > 0>");
    }
    KDL::Vector axis(j->axis.x, j->axis.y, j->axis.z);
    if (axis.Norm() < 1e-9) {
      throw std::runtime_error("arm URDF '" + file + "': joint '" + j->name + "' has a zero axis");
    }
    axis.Normalize();
    chain.addSegment(
        KDL::Segment(j->child_link_name,
                     KDL::Joint(j->name, origin.p, origin.M * axis, KDL::Joint::RotAxis), origin));
    joint_names.push_back(j->name);
    lower.push_back(j->limits->lower);
    upper.push_back(j->limits->upper);
    velocity.push_back(j->limits->velocity);
  }
  if (static_cast<int>(joint_names.size()) != kArmJoints) {
    throw std::runtime_error("arm URDF '" + file + "': chain '" + cfg.root_link + "' -> '" +
                             cfg.tip_link + "' has " + std::to_string(joint_names.size()) +
                             " revolute joints, expected " + std::to_string(kArmJoints));
  }
  return chain;
}

Eigen::VectorXd toEigen(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

// Pose error (position; rotation vector) taking T to T_goal, both in frame A.
Eigen::Matrix<double, 6, 1> poseError(const Eigen::Isometry3d& T, const Eigen::Isometry3d& T_goal) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = T_goal.translation() - T.translation();
  const Eigen::AngleAxisd aa(T_goal.linear() * T.linear().transpose());
  e.tail<3>() = aa.angle() * aa.axis();
  return e;
}

using Jacobian7 = Eigen::Matrix<double, 6, 7>;
using Vector7 = Eigen::Matrix<double, 7, 1>;

// Jw^T (Jw Jw^T + lambda^2 I)^-1 dx equals the damped SVD solution V S/(S^2+lambda^2) U^T dx
// exactly, and a 6x6 Cholesky costs a fraction of a 6x7 SVD in the 50 Hz loop. Fixed sizes:
// nothing here allocates.
Vector7 dampedSolve(const Jacobian7& Jw, const Eigen::Matrix<double, 6, 1>& dx, double lambda) {
  Eigen::Matrix<double, 6, 6> A = Jw * Jw.transpose();
  A.diagonal().array() += lambda * lambda;
  return Jw.transpose() * A.ldlt().solve(dx);
}

// dq = W^1/2 (J W^1/2)^+_lambda dx with W = diag(w): the damped least-squares solution of
// J dq = dx minimising sum dq_i^2 / w_i (w = 1: the paper's minimum Euclidean norm).
// A constant lambda only matters near singularities: it scales a direction with singular value
// s by s^2 / (s^2 + lambda^2) (0.8 % at home, s_min = 0.22), which the next step makes up.
Vector7 weightedDampedSolve(const Jacobian7& J, const Vector7& w,
                            const Eigen::Matrix<double, 6, 1>& dx, double lambda) {
  const Vector7 sw = w.cwiseSqrt();
  const Jacobian7 Jw = J * sw.asDiagonal();
  return sw.cwiseProduct(dampedSolve(Jw, dx, lambda));
}

}  // namespace

// ------------------------------------------------------------------------------------------
// ArmKinematics

struct ArmKinematics::Impl {
  std::string urdf_path;
  KDL::Chain chain;
  std::vector<std::string> joint_names;
  Eigen::VectorXd lower, upper, velocity;
  // Solvers keep a reference to `chain`: Impl lives on the heap and is never moved.
  KDL::ChainFkSolverPos_recursive fk_solver;
  KDL::ChainJntToJacSolver jac_solver;
  KDL::JntArray q_scratch;
  KDL::Frame frame_scratch;
  KDL::Jacobian jac_scratch;

  Impl(std::string path, KDL::Chain c, std::vector<std::string> names, Eigen::VectorXd lo,
       Eigen::VectorXd hi, Eigen::VectorXd vel)
      : urdf_path(std::move(path)),
        chain(std::move(c)),
        joint_names(std::move(names)),
        lower(std::move(lo)),
        upper(std::move(hi)),
        velocity(std::move(vel)),
        fk_solver(chain),
        jac_solver(chain),
        q_scratch(chain.getNrOfJoints()),
        jac_scratch(chain.getNrOfJoints()) {}

  Impl(const Impl& o) : Impl(o.urdf_path, o.chain, o.joint_names, o.lower, o.upper, o.velocity) {}

  void load(const Eigen::VectorXd& q) {
    if (q.size() != static_cast<Eigen::Index>(chain.getNrOfJoints())) {
      throw std::invalid_argument("ArmKinematics: joint vector has " + std::to_string(q.size()) +
                                  " entries, the arm has " + std::to_string(chain.getNrOfJoints()));
    }
    for (unsigned i = 0; i < chain.getNrOfJoints(); ++i) q_scratch(i) = q(i);
  }
};

namespace {

// urdfdom says what is wrong through console_bridge, on stderr and over several lines (its own
// source line included): held here instead, the first error goes into surfmap's one line.
class UrdfMessages : public console_bridge::OutputHandler {
 public:
  UrdfMessages() { console_bridge::useOutputHandler(this); }
  ~UrdfMessages() override { console_bridge::restorePreviousOutputHandler(); }
  UrdfMessages(const UrdfMessages&) = delete;
  UrdfMessages& operator=(const UrdfMessages&) = delete;
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR && first_error.empty())
      first_error = text;
  }
  std::string first_error;
};

}  // namespace

ArmKinematics::ArmKinematics(const ArmModelConfig& config) {
  const std::string xml = readFile(config.urdf_path);
  urdf::ModelInterfaceSharedPtr model;
  std::string why;
  {
    UrdfMessages messages;
    model = urdf::parseURDF(xml);
    why = messages.first_error;
  }
  if (!model) {
    // One line: the message's own line breaks and surrounding spaces go.
    for (char& c : why)
      if (c == '\n' || c == '\r') c = ' ';
    while (!why.empty() && (why.back() == ' ' || why.back() == '.')) why.pop_back();
    throw std::runtime_error("arm URDF '" + config.urdf_path + "' could not be parsed" +
                             (why.empty() ? std::string() : " (" + why + ")") +
                             ": check that it is well-formed URDF XML");
  }
  std::vector<std::string> names;
  std::vector<double> lo, hi, vel;
  KDL::Chain chain = buildChain(*model, config, names, lo, hi, vel);
  impl_ = std::make_unique<Impl>(config.urdf_path, std::move(chain), std::move(names), toEigen(lo),
                                 toEigen(hi), toEigen(vel));
  const urdf::LinkConstSharedPtr root = model->getLink(config.root_link);
  if (root->parent_joint && root->parent_joint->type == urdf::Joint::FIXED) {
    const urdf::Pose& o = root->parent_joint->parent_to_joint_origin_transform;
    ArmMount m{root->parent_joint->name, root->parent_joint->parent_link_name,
               Eigen::Isometry3d::Identity()};
    m.T_parent_root.translation() = Eigen::Vector3d(o.position.x, o.position.y, o.position.z);
    m.T_parent_root.linear() =
        Eigen::Quaterniond(o.rotation.w, o.rotation.x, o.rotation.y, o.rotation.z)
            .normalized()
            .toRotationMatrix();
    mount_ = m;
  }
}

ArmKinematics::ArmKinematics(const ArmKinematics& other)
    : impl_(std::make_unique<Impl>(*other.impl_)), mount_(other.mount_) {}
ArmKinematics& ArmKinematics::operator=(const ArmKinematics& other) {
  if (this != &other) {
    impl_ = std::make_unique<Impl>(*other.impl_);
    mount_ = other.mount_;
  }
  return *this;
}
ArmKinematics::ArmKinematics(ArmKinematics&&) noexcept = default;
ArmKinematics& ArmKinematics::operator=(ArmKinematics&&) noexcept = default;
ArmKinematics::~ArmKinematics() = default;

int ArmKinematics::numJoints() const { return static_cast<int>(impl_->chain.getNrOfJoints()); }
const std::vector<std::string>& ArmKinematics::jointNames() const { return impl_->joint_names; }
const std::string& ArmKinematics::urdfPath() const { return impl_->urdf_path; }

Eigen::Isometry3d ArmKinematics::fk(const Eigen::VectorXd& q) const {
  impl_->load(q);
  impl_->fk_solver.JntToCart(impl_->q_scratch, impl_->frame_scratch);
  const KDL::Frame& f = impl_->frame_scratch;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    T.translation()(r) = f.p(r);
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = f.M(r, c);
  }
  return T;
}

Eigen::Matrix<double, 6, Eigen::Dynamic> ArmKinematics::jacobian(const Eigen::VectorXd& q) const {
  impl_->load(q);
  // KDL's reference point is the tip origin and its rows are (v; w) in the base frame.
  impl_->jac_solver.JntToJac(impl_->q_scratch, impl_->jac_scratch);
  return impl_->jac_scratch.data;
}

void ArmKinematics::fkJacobian(const Eigen::VectorXd& q, Eigen::Isometry3d& T, Jacobian7& J) const {
  impl_->load(q);
  // KDL::ChainJntToJacSolver::JntToJac, keeping the frame it builds (which is exactly what
  // ChainFkSolverPos_recursive computes: the same products in the same order).
  const KDL::Chain& chain = impl_->chain;
  const KDL::JntArray& qk = impl_->q_scratch;
  KDL::Twist cols[kJoints];
  KDL::Frame T_tmp = KDL::Frame::Identity();
  KDL::Twist t_tmp = KDL::Twist::Zero();
  int j = 0;
  for (unsigned i = 0; i < chain.getNrOfSegments(); ++i) {
    const KDL::Segment& seg = chain.getSegment(i);
    const bool moving = seg.getJoint().getType() != KDL::Joint::Fixed;
    KDL::Frame total;
    if (moving) {
      total = T_tmp * seg.pose(qk(j));
      t_tmp = T_tmp.M * seg.twist(qk(j), 1.0);
    } else {
      total = T_tmp * seg.pose(0.0);
    }
    const KDL::Vector dp = total.p - T_tmp.p;
    for (int c = 0; c < j; ++c) cols[c] = cols[c].RefPoint(dp);
    if (moving) cols[j++] = t_tmp;
    T_tmp = total;
  }
  for (int c = 0; c < kJoints; ++c) {
    J.col(c) << cols[c].vel(0), cols[c].vel(1), cols[c].vel(2), cols[c].rot(0), cols[c].rot(1),
        cols[c].rot(2);
  }
  T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    T.translation()(r) = T_tmp.p(r);
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = T_tmp.M(r, c);
  }
}

const Eigen::VectorXd& ArmKinematics::lowerLimits() const { return impl_->lower; }
const Eigen::VectorXd& ArmKinematics::upperLimits() const { return impl_->upper; }
const Eigen::VectorXd& ArmKinematics::velocityLimits() const { return impl_->velocity; }

bool ArmKinematics::withinLimits(const Eigen::VectorXd& q) const {
  return q.size() == impl_->lower.size() && (q.array() >= impl_->lower.array()).all() &&
         (q.array() <= impl_->upper.array()).all();
}

Eigen::VectorXd ArmKinematics::homeJoints() {
  // Found once by numerical IK (Newton on the pose error plus a null-space descent towards mid
  // range and away from singularities) on datasets/robots/hermies3.urdf; keep in sync with the
  // comment block there.
  Eigen::VectorXd q(kArmJoints);
  q << -2.239106516908, 1.708668707669, -0.665438216458, 1.173418686476, 1.027802281201,
      -0.898756925409, 0.167089957714;
  return q;
}

Eigen::Isometry3d ArmKinematics::handFrame(const Pose2& p, double z_b_m) {
  return Eigen::Translation3d(p.x, p.y, z_b_m) *
         Eigen::AngleAxisd(p.theta + kPi / 2.0, Eigen::Vector3d::UnitZ());
}

Pose2 ArmKinematics::planar(const Eigen::Isometry3d& T) {
  const Eigen::Vector3d beam = T.linear().col(0);
  return {T.translation().x(), T.translation().y(),
          wrapAngle(std::atan2(beam.y(), beam.x()) - kPi / 2.0)};
}

// ------------------------------------------------------------------------------------------
// ArmIk

ArmIk::ArmIk(const ArmKinematics& kinematics, const ArmIkConfig& config)
    : kin_(kinematics), cfg_(config) {
  auto bad = [](const std::string& what, double v) {
    throw std::invalid_argument("ArmIkConfig." + what + " (got " + std::to_string(v) + ")");
  };
  if (!(cfg_.rate_hz > 0.0)) bad("rate_hz must be > 0", cfg_.rate_hz);
  if (!(cfg_.gain > 0.0 && cfg_.gain <= 1.0)) bad("gain must be in (0, 1]", cfg_.gain);
  if (!(cfg_.damping >= 0.0)) bad("damping must be >= 0", cfg_.damping);
  if (!(cfg_.max_joint_speed_rad_s > 0.0)) {
    bad("max_joint_speed_rad_s must be > 0", cfg_.max_joint_speed_rad_s);
  }
  if (!(cfg_.position_tolerance_m > 0.0)) {
    bad("position_tolerance_m must be > 0", cfg_.position_tolerance_m);
  }
  if (!(cfg_.orientation_tolerance_rad > 0.0)) {
    bad("orientation_tolerance_rad must be > 0", cfg_.orientation_tolerance_rad);
  }
  if (!(cfg_.joint_limit_margin_rad > 0.0)) {
    bad("joint_limit_margin_rad must be > 0", cfg_.joint_limit_margin_rad);
  }
  // ArmKinematics refuses any other chain; step() relies on it for its fixed-size types.
  if (kin_.numJoints() != ArmKinematics::kJoints) {
    throw std::logic_error("ArmIk: the arm must have 7 joints");
  }
}

void ArmIk::reset(const Eigen::VectorXd& q) const {
  if (q.size() != kin_.numJoints()) {
    throw std::invalid_argument("ArmIk::reset: joint vector has " + std::to_string(q.size()) +
                                " entries, the arm has " + std::to_string(kin_.numJoints()));
  }
  last_setpoint_ = q;
}

void ArmIk::reset() const { last_setpoint_.resize(0); }

Eigen::VectorXd ArmIk::step(const Eigen::VectorXd& q_measured, const Eigen::Isometry3d& T_goal,
                            double dt_s) const {
  const Eigen::VectorXd& previous = last_setpoint_.size() == 0 ? q_measured : last_setpoint_;
  const JointVector7 q = next(q_measured, previous, T_goal, dt_s);
  last_setpoint_ = q;  // sized once; later steps copy in place
  return last_setpoint_;
}

ArmIk::JointVector7 ArmIk::next(const Eigen::VectorXd& q_measured,
                                const Eigen::VectorXd& q_previous, const Eigen::Isometry3d& T_goal,
                                double dt_s) const {
  if (!(dt_s > 0.0)) {
    throw std::invalid_argument("ArmIk::step: dt must be > 0 (got " + std::to_string(dt_s) + ")");
  }
  constexpr int n = ArmKinematics::kJoints;
  Eigen::Isometry3d T;
  Jacobian7 J;
  kin_.fkJacobian(q_measured, T, J);  // checks q_measured's size
  const Vector7 qm = q_measured;
  const Vector7 qp = q_previous;
  const Eigen::VectorXd& lo = kin_.lowerLimits();
  const Eigen::VectorXd& hi = kin_.upperLimits();
  const Eigen::Matrix<double, 6, 1> dx = cfg_.gain * poseError(T, T_goal);

  // Plain minimum-norm first (w = 1, so J W^1/2 = J); then, if it drives a joint into the
  // margin near a limit, solve again with that joint's weight cut (quadratically to ~0 at the
  // limit), so the redundancy moves the other joints instead of the clamp below distorting the
  // motion.
  Vector7 dq = dampedSolve(J, dx, cfg_.damping);
  Vector7 w = Vector7::Ones();
  bool reweighted = false;
  for (int i = 0; i < n; ++i) {
    const double room = dq(i) < 0.0 ? qm(i) - lo(i) : hi(i) - qm(i);
    if (room < cfg_.joint_limit_margin_rad) {
      const double r = std::max(room, 0.0) / cfg_.joint_limit_margin_rad;
      w(i) = std::max(r * r, 1e-4);
      reweighted = true;
    }
  }
  if (reweighted) dq = weightedDampedSolve(J, w, dx, cfg_.damping);

  // Scale the set-point change (keeping its direction) so the fastest joint meets its limit.
  const Vector7 change = qm + dq - qp;
  double scale = 1.0;
  const Eigen::VectorXd& vmax = kin_.velocityLimits();
  for (int i = 0; i < n; ++i) {
    const double lim = std::min(cfg_.max_joint_speed_rad_s, vmax(i)) * dt_s;
    if (std::abs(change(i)) > lim) scale = std::min(scale, lim / std::abs(change(i)));
  }
  return (qp + scale * change).cwiseMax(lo).cwiseMin(hi);
}

IkResult ArmIk::solve(const Eigen::VectorXd& q_seed, const Eigen::Isometry3d& T_goal,
                      int max_iterations) const {
  IkResult r;
  r.q = q_seed;
  const double dt = 1.0 / cfg_.rate_hz;
  for (;;) {
    const Eigen::Matrix<double, 6, 1> e = poseError(kin_.fk(r.q), T_goal);
    r.position_error_m = e.head<3>().norm();
    r.orientation_error_rad = e.tail<3>().norm();
    r.converged = r.position_error_m <= cfg_.position_tolerance_m &&
                  r.orientation_error_rad <= cfg_.orientation_tolerance_rad &&
                  kin_.withinLimits(r.q);
    if (r.converged || r.iterations >= max_iterations) return r;
    r.q = next(r.q, r.q, T_goal, dt);
    ++r.iterations;
  }
}

// ------------------------------------------------------------------------------------------
// ArmDrive

ArmDrive::ArmDrive(int num_joints, double tick_s, const ArmDriveConfig& config)
    : cfg_(config), n_(num_joints), tick_s_(tick_s) {
  auto bad = [](const std::string& what, double v) {
    throw std::invalid_argument("ArmDrive: " + what + " (got " + std::to_string(v) + ")");
  };
  if (n_ < 1) bad("num_joints must be >= 1", n_);
  if (!(tick_s_ > 0.0)) bad("tick_s must be > 0", tick_s_);
  if (!(cfg_.servo_time_constant_s >= 0.0)) {
    bad("ArmDriveConfig.servo_time_constant_s must be >= 0", cfg_.servo_time_constant_s);
  }
  if (!(cfg_.servo_delay_s >= 0.0))
    bad("ArmDriveConfig.servo_delay_s must be >= 0", cfg_.servo_delay_s);
  if (!(cfg_.wrist_backlash_rad >= 0.0)) {
    bad("ArmDriveConfig.wrist_backlash_rad must be >= 0", cfg_.wrist_backlash_rad);
  }
  if (!(cfg_.wrist_rattle_rate_hz >= 0.0)) {
    bad("ArmDriveConfig.wrist_rattle_rate_hz must be >= 0", cfg_.wrist_rattle_rate_hz);
  }
  if (!(cfg_.cable_compliance_rad >= 0.0)) {
    bad("ArmDriveConfig.cable_compliance_rad must be >= 0", cfg_.cable_compliance_rad);
  }
  if (!(cfg_.compliance_bandwidth_hz > 0.0)) {
    bad("ArmDriveConfig.compliance_bandwidth_hz must be > 0", cfg_.compliance_bandwidth_hz);
  }
  delay_ticks_ = static_cast<int>(std::lround(cfg_.servo_delay_s / tick_s_));
  // First-order lag and a unit-variance Ornstein-Uhlenbeck process with corner frequency f
  // (correlation time 1/(2 pi f)); the rattle is a random walk that would take ~1/rate to
  // diffuse across the backlash band.
  const double tau = cfg_.servo_time_constant_s;
  alpha_ = tau > 0.0 ? 1.0 - std::exp(-tick_s_ / tau) : 1.0;
  a_ou_ = std::exp(-2.0 * kPi * cfg_.compliance_bandwidth_hz * tick_s_);
  s_ou_ = std::sqrt(1.0 - a_ou_ * a_ou_);
  rattle_ = cfg_.wrist_backlash_rad * std::sqrt(tick_s_ * cfg_.wrist_rattle_rate_hz);
  first_wrist_joint_ = std::max(0, n_ - 3);  // the spherical wrist: joints 5-7 of 7
  delay_line_.resize(n_, std::max(delay_ticks_, 1));
  motor_.resize(n_);
  link_.resize(n_);
  backlash_.resize(n_);
  compliance_state_.resize(n_);
  reset(Eigen::VectorXd::Zero(n_));
}

void ArmDrive::reset(const Eigen::VectorXd& q) {
  if (q.size() != n_) {
    throw std::invalid_argument("ArmDrive::reset: joint vector has " + std::to_string(q.size()) +
                                " entries, the drive has " + std::to_string(n_));
  }
  delay_line_.colwise() = q;
  delay_head_ = 0;
  motor_ = q;
  link_ = q;
  backlash_.setZero();
  compliance_state_.setZero();
}

void ArmDrive::step(double dt_s, const Eigen::VectorXd& setpoint, std::mt19937_64& rng) {
  if (std::abs(dt_s - tick_s_) > 1e-9 * tick_s_) {
    throw std::invalid_argument("ArmDrive::step: dt " + std::to_string(dt_s) +
                                " s differs from the tick " + std::to_string(tick_s_) +
                                " s the delay line was sized for");
  }
  if (setpoint.size() != n_) {
    throw std::invalid_argument("ArmDrive::step: set-point has " + std::to_string(setpoint.size()) +
                                " entries, the drive has " + std::to_string(n_));
  }
  // dt_s is the tick (checked above), so the constructor's discretisations apply.
  const double alpha = alpha_, a_ou = a_ou_, s_ou = s_ou_, rattle = rattle_;
  const double half = 0.5 * cfg_.wrist_backlash_rad;
  // A fresh distribution each call, so the draws depend only on the engine's state.
  std::normal_distribution<double> normal(0.0, 1.0);

  for (int i = 0; i < n_; ++i) {
    double target = setpoint(i);
    if (delay_ticks_ > 0) {
      target = delay_line_(i, delay_head_);  // the set-point of delay_ticks_ calls ago
      delay_line_(i, delay_head_) = setpoint(i);
    }
    const double motor_before = motor_(i);
    motor_(i) += alpha * (target - motor_(i));

    const double n_ou = normal(rng);
    compliance_state_(i) = a_ou * compliance_state_(i) + s_ou * n_ou;

    if (i >= first_wrist_joint_) {
      const double n_rattle = normal(rng);
      // The link stays where it was while the motor moves inside the band, and is dragged
      // along once the motor reaches the band's edge.
      double b = std::clamp(backlash_(i) + motor_before - motor_(i), -half, half);
      if (half > 0.0) {
        // Rattle inside the band, folded back at the edges (a triangle wave of period 4 half).
        const double period = 4.0 * half;
        double u = std::fmod(b + rattle * n_rattle + half, period);
        if (u < 0.0) u += period;
        b = u <= 2.0 * half ? u - half : 3.0 * half - u;
      }
      backlash_(i) = b;
    }
    link_(i) = motor_(i) + backlash_(i) + cfg_.cable_compliance_rad * compliance_state_(i);
  }
  if (delay_ticks_ > 0) delay_head_ = (delay_head_ + 1) % delay_ticks_;
}

}  // namespace surfmap::robot
