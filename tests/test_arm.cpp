// Tests of the arm: URDF loading, FK/Jacobian, home pose, min-norm IK and the drive model.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <stdexcept>
#include <string>

#include "scratch.hpp"
#include "surfmap/geometry/paper.hpp"
#include "surfmap/robot/arm.hpp"

using namespace surfmap;
using namespace surfmap::robot;

namespace {

const std::string kUrdf = std::string(SURFMAP_SOURCE_DIR) + "/datasets/robots/hermies3.urdf";
constexpr double kTick = 1.0 / 300.0;

ArmKinematics loadArm() { return ArmKinematics(ArmModelConfig{kUrdf}); }

Eigen::Isometry3d rz(double a) {
  return Eigen::Isometry3d(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()));
}
Eigen::Isometry3d ry(double a) {
  return Eigen::Isometry3d(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()));
}
Eigen::Isometry3d tz(double d) { return Eigen::Isometry3d(Eigen::Translation3d(0, 0, d)); }

// The chain written out from the URDF's numbers, independently of KDL and of the loader.
Eigen::Isometry3d handByHand(const Eigen::VectorXd& q) {
  return rz(q(0)) * tz(0.20) * ry(q(1)) * tz(0.275) * rz(q(2)) * tz(0.275) * ry(q(3)) * tz(0.275) *
         rz(q(4)) * tz(0.275) * ry(q(5)) * tz(0.10) * rz(q(6)) * tz(0.10) * ry(-kPi / 2.0);
}

double rotationAngle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a * b.transpose()).angle();
}

std::string writeTemp(const std::string& name, const std::string& text) {
  const std::string path = (surfmap_test::scratchRoot() / name).string();
  std::ofstream(path) << text;
  return path;
}

template <class F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(ArmKinematics, LoadsSevenRevoluteJointsWithLimits) {
  const ArmKinematics arm = loadArm();
  ASSERT_EQ(arm.numJoints(), 7);
  EXPECT_EQ(arm.jointNames().front(), "joint1");
  EXPECT_EQ(arm.jointNames().back(), "joint7");
  for (int i = 0; i < 7; ++i) {
    EXPECT_LT(arm.lowerLimits()(i), arm.upperLimits()(i));
    EXPECT_GT(arm.velocityLimits()(i), 0.0);
  }
}

TEST(ArmKinematics, HomeIsThePaperHome) {
  const ArmKinematics arm = loadArm();
  const Eigen::VectorXd q = ArmKinematics::homeJoints();
  ASSERT_EQ(q.size(), 7);
  const Eigen::Isometry3d T = arm.fk(q);
  const Pose2 p = ArmKinematics::planar(T);
  EXPECT_NEAR(p.x, -0.880, 1e-6);
  EXPECT_NEAR(p.y, -0.356, 1e-6);
  EXPECT_NEAR(p.theta, kPi / 2.0, 1e-6);
  EXPECT_NEAR(T.translation().z(), ArmKinematics::kHomeHandZ_m, 1e-6);
  EXPECT_NEAR(T.translation().z(), -0.30, 1e-6);
  EXPECT_NEAR(T.linear().col(0).z(), 0.0, 1e-6);                        // beam horizontal
  EXPECT_NEAR(rotationAngle(T.linear(), rz(kPi).linear()), 0.0, 1e-6);  // R_AH = Rz(pi)

  const Pose2 h = paper::handInPlatform(p, 0.574);
  EXPECT_NEAR(h.x, 1.454, 1e-6);
  EXPECT_NEAR(h.y, 0.356, 1e-6);
  EXPECT_NEAR(h.theta, 0.0, 1e-6);

  // Comfortably inside the limits and away from singularities.
  EXPECT_GT((q - arm.lowerLimits()).minCoeff(), 0.4);
  EXPECT_GT((arm.upperLimits() - q).minCoeff(), 0.4);
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(arm.jacobian(q));
  EXPECT_GT(svd.singularValues()(5), 0.15);
}

TEST(ArmKinematics, FkMatchesHandComputation) {
  const ArmKinematics arm = loadArm();
  // Zero: straight up, beam along +z.
  const Eigen::Isometry3d T0 = arm.fk(Eigen::VectorXd::Zero(7));
  EXPECT_NEAR((T0.translation() - Eigen::Vector3d(0, 0, 1.50)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((T0.linear().col(0) - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-12);
  EXPECT_NEAR((T0.linear().col(2) + Eigen::Vector3d::UnitX()).norm(), 0.0, 1e-12);
  // Yaw 90 deg, elbow 90 deg: forearm horizontal along +y, hand frame = Rz(pi/2).
  Eigen::VectorXd q = Eigen::VectorXd::Zero(7);
  q(0) = kPi / 2.0;
  q(3) = kPi / 2.0;
  const Eigen::Isometry3d T1 = arm.fk(q);
  EXPECT_NEAR((T1.translation() - Eigen::Vector3d(0, 0.75, 0.75)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(rotationAngle(T1.linear(), rz(kPi / 2.0).linear()), 0.0, 1e-9);
  // Arbitrary joints against the chain written out by hand.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (int k = 0; k < 20; ++k) {
    for (int i = 0; i < 7; ++i) q(i) = u(rng);
    const Eigen::Isometry3d T = arm.fk(q), H = handByHand(q);
    EXPECT_NEAR((T.translation() - H.translation()).norm(), 0.0, 1e-12);
    EXPECT_NEAR(rotationAngle(T.linear(), H.linear()), 0.0, 1e-9);
  }
}

TEST(ArmKinematics, JacobianMatchesFiniteDifferences) {
  const ArmKinematics arm = loadArm();
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  Eigen::VectorXd q = ArmKinematics::homeJoints();
  const double h = 1e-6;
  for (int k = 0; k < 5; ++k) {
    const Eigen::Matrix<double, 6, Eigen::Dynamic> J = arm.jacobian(q);
    ASSERT_EQ(J.cols(), 7);
    for (int i = 0; i < 7; ++i) {
      Eigen::VectorXd qp = q, qm = q;
      qp(i) += h;
      qm(i) -= h;
      const Eigen::Isometry3d Tp = arm.fk(qp), Tm = arm.fk(qm);
      const Eigen::Vector3d v = (Tp.translation() - Tm.translation()) / (2 * h);
      const Eigen::AngleAxisd aa(Tp.linear() * Tm.linear().transpose());
      const Eigen::Vector3d w = aa.angle() * aa.axis() / (2 * h);
      EXPECT_NEAR((J.col(i).head<3>() - v).norm(), 0.0, 1e-6) << "joint " << i;
      EXPECT_NEAR((J.col(i).tail<3>() - w).norm(), 0.0, 1e-6) << "joint " << i;
    }
    for (int i = 0; i < 7; ++i) q(i) = u(rng);
  }
}

TEST(ArmKinematics, HandFrameAndPlanarAreInverse) {
  const Pose2 p{-0.7, 0.2, 1.1};
  const Eigen::Isometry3d T = ArmKinematics::handFrame(p, -0.25);
  const Pose2 back = ArmKinematics::planar(T);
  EXPECT_NEAR(back.x, p.x, 1e-12);
  EXPECT_NEAR(back.y, p.y, 1e-12);
  EXPECT_NEAR(back.theta, p.theta, 1e-12);
  EXPECT_NEAR(T.translation().z(), -0.25, 1e-12);
  // theta_b = pi/2: beam along -x_A.
  const Eigen::Isometry3d H = ArmKinematics::handFrame({0, 0, kPi / 2.0}, 0.0);
  EXPECT_NEAR((H.linear().col(0) + Eigen::Vector3d::UnitX()).norm(), 0.0, 1e-12);
}

TEST(ArmKinematics, CopyIsIndependentAndEquivalent) {
  const ArmKinematics a = loadArm();
  ArmKinematics b = a;
  ArmKinematics c = std::move(b);
  const Eigen::VectorXd q = ArmKinematics::homeJoints();
  EXPECT_TRUE(a.fk(q).isApprox(c.fk(q), 1e-15));
}

TEST(ArmKinematics, ErrorsNameTheFileOrLink) {
  const std::string missing = "/nonexistent/dir/hermies3.urdf";
  EXPECT_NE(errorOf([&] { ArmKinematics(ArmModelConfig{missing}); }).find(missing),
            std::string::npos);

  const std::string bad = writeTemp("malformed_arm.urdf", "<robot name=\"x\"><link name=");
  EXPECT_NE(errorOf([&] { ArmKinematics(ArmModelConfig{bad}); }).find(bad), std::string::npos);

  const std::string e1 = errorOf([&] {
    ArmKinematics(ArmModelConfig{kUrdf, "arm_base", "gripper"});
  });
  EXPECT_NE(e1.find("gripper"), std::string::npos) << e1;
  EXPECT_NE(e1.find(kUrdf), std::string::npos) << e1;

  const std::string e2 = errorOf([&] { ArmKinematics(ArmModelConfig{kUrdf, "link2", "hand"}); });
  EXPECT_NE(e2.find("5 revolute joints"), std::string::npos) << e2;

  const std::string e3 = errorOf([&] {
    ArmKinematics(ArmModelConfig{kUrdf, "left_wheel", "hand"});
  });
  EXPECT_NE(e3.find("not an ancestor"), std::string::npos) << e3;

  // Through the platform the chain meets fixed joints only; still 7 revolute joints.
  EXPECT_EQ(ArmKinematics(ArmModelConfig{kUrdf, "platform", "hand"}).numJoints(), 7);
  const std::string e4 = errorOf([&] {
    ArmKinematics(ArmModelConfig{kUrdf, "platform", "left_wheel"});
  });
  EXPECT_NE(e4.find("left_steer"), std::string::npos) << e4;  // continuous joints rejected

  // urdfdom takes a loop (joint1 hanging the arm from its own link7): walked up from the hand,
  // the chain grew without bound (a gigabyte in 5 s). And a mimic joint was run as a free one.
  std::ifstream in(kUrdf);
  const std::string urdf((std::istreambuf_iterator<char>(in)), {});
  const auto edited = [&](const std::string& name, const std::string& from, const std::string& to) {
    std::string text = urdf;
    const std::size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    return writeTemp(name, text);
  };
  const std::string loop =
      edited("loop.urdf", "<parent link=\"arm_base\"/>\n    <child link=\"link1\"/>",
             "<parent link=\"link7\"/>\n    <child link=\"link1\"/>");
  EXPECT_NE(errorOf([&] { ArmKinematics(ArmModelConfig{loop}); }).find("its joints form a loop"),
            std::string::npos);
  const std::string mimic = edited("mimic.urdf", "<parent link=\"link2\"/>",
                                   "<parent link=\"link2\"/><mimic joint=\"joint2\"/>");
  EXPECT_NE(
      errorOf([&] { ArmKinematics(ArmModelConfig{mimic}); }).find("joint 'joint3' mimics another"),
      std::string::npos);
  // The mount: the fixed joint from the platform into arm_base, as the URDF gives it.
  const ArmKinematics arm{ArmModelConfig{kUrdf}};
  ASSERT_TRUE(arm.mount().has_value());
  EXPECT_EQ(arm.mount()->joint, "arm_mount");
  EXPECT_EQ(arm.mount()->parent_link, "platform");
  EXPECT_TRUE(arm.mount()->T_parent_root.translation().isApprox(Eigen::Vector3d(0.574, 0, 0.75)));
  EXPECT_TRUE(arm.mount()->T_parent_root.linear().isApprox(rz(kPi).linear(), 1e-12));
  EXPECT_FALSE(ArmKinematics(ArmModelConfig{kUrdf, "platform", "hand"}).mount().has_value());
  const std::string folder = std::filesystem::path(loop).parent_path().string();
  EXPECT_NE(errorOf([&] { ArmKinematics(ArmModelConfig{folder}); }).find("is a folder"),
            std::string::npos);
}

TEST(ArmIk, SolvesGoalsAroundHome) {
  const ArmKinematics arm = loadArm();
  const ArmIk ik(arm);
  const Eigen::VectorXd home = ArmKinematics::homeJoints();
  const Eigen::Isometry3d T_home = arm.fk(home);
  const double d = 0.15, yaw = deg2rad(20.0);
  const double offsets[][4] = {{d, 0, 0, 0},      {-d, 0, 0, 0},    {0, d, 0, 0},
                               {0, -d, 0, 0},     {0, 0, d, 0},     {0, 0, -d, 0},
                               {0, 0, 0, yaw},    {0, 0, 0, -yaw},  {d, d, 0, yaw},
                               {-d, -d, d, -yaw}, {d, -d, -d, yaw}, {-d, d, -d, -yaw}};
  for (const auto& o : offsets) {
    Eigen::Isometry3d G = T_home;
    G.translation() += Eigen::Vector3d(o[0], o[1], o[2]);
    G.linear() = rz(o[3]).linear() * T_home.linear();
    const IkResult r = ik.solve(home, G, 2000);
    EXPECT_TRUE(r.converged) << o[0] << " " << o[1] << " " << o[2] << " " << o[3];
    EXPECT_LE(r.position_error_m, 1e-5);
    EXPECT_LE(r.orientation_error_rad, 1e-5);
    EXPECT_TRUE(arm.withinLimits(r.q));
    EXPECT_LE((arm.fk(r.q).translation() - G.translation()).norm(), 1e-5);
    EXPECT_LT(r.iterations, 200);
  }
}

TEST(ArmIk, OutOfReachDoesNotConvergeAndStaysInLimits) {
  const ArmKinematics arm = loadArm();
  const ArmIk ik(arm);
  const Pose2 far{-2.5, -0.5, kPi / 2.0};
  const IkResult r =
      ik.solve(ArmKinematics::homeJoints(), ArmKinematics::handFrame(far, -0.3), 500);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.iterations, 500);
  EXPECT_GT(r.position_error_m, 0.5);
  EXPECT_TRUE(arm.withinLimits(r.q));
  EXPECT_TRUE(r.q.allFinite());
}

TEST(ArmIk, StepRespectsSpeedAndPositionLimits) {
  const ArmKinematics arm = loadArm();
  ArmIkConfig cfg;
  const ArmIk ik(arm, cfg);  // const: the session steps a const ArmIk
  const double dt = 1.0 / cfg.rate_hz;
  // A goal far away asks for big joint motion: every step is capped at the speed limit.
  Eigen::VectorXd q = ArmKinematics::homeJoints();
  const Eigen::Isometry3d G = ArmKinematics::handFrame({-0.3, 0.6, 0.0}, 0.2);
  for (int k = 0; k < 300; ++k) {
    const Eigen::VectorXd next = ik.step(q, G, dt);
    EXPECT_LE((next - q).cwiseAbs().maxCoeff(), cfg.max_joint_speed_rad_s * dt + 1e-12);
    ASSERT_TRUE(arm.withinLimits(next));
    q = next;
  }
  // The set-point, not its distance from a lagging measurement, is what is rate-limited: with
  // the measurement stuck, successive set-points still advance by the full speed limit.
  ik.reset(ArmKinematics::homeJoints());
  Eigen::VectorXd prev = ArmKinematics::homeJoints();
  for (int k = 0; k < 5; ++k) {
    const Eigen::VectorXd next = ik.step(ArmKinematics::homeJoints(), G, dt);
    EXPECT_NEAR((next - prev).cwiseAbs().maxCoeff(), cfg.max_joint_speed_rad_s * dt, 1e-12);
    prev = next;
  }
  EXPECT_GT((prev - ArmKinematics::homeJoints()).cwiseAbs().maxCoeff(),
            4.5 * cfg.max_joint_speed_rad_s * dt);
  // A joint sitting on its limit is never pushed beyond it.
  ik.reset();
  Eigen::VectorXd q_lim = ArmKinematics::homeJoints();
  q_lim(1) = arm.upperLimits()(1);
  for (int k = 0; k < 50; ++k) {
    q_lim = ik.step(q_lim, ArmKinematics::handFrame({-1.4, -0.4, kPi / 2.0}, -0.9), dt);
    ASSERT_TRUE(arm.withinLimits(q_lim));
  }
}

TEST(ArmIk, RejectsBadConfig) {
  const ArmKinematics arm = loadArm();
  ArmIkConfig cfg;
  cfg.gain = 1.5;
  EXPECT_THROW(ArmIk(arm, cfg), std::invalid_argument);
}

TEST(ArmDrive, DelayThenFirstOrderLag) {
  ArmDriveConfig cfg;  // tau 0.05 s, delay 0.05 s, noise off
  ArmDrive drive(7, kTick, cfg);
  ASSERT_EQ(drive.delayTicks(), 15);
  drive.reset(Eigen::VectorXd::Zero(7));
  std::mt19937_64 rng(1);
  const Eigen::VectorXd sp = Eigen::VectorXd::Ones(7);
  for (int k = 0; k < 15; ++k) {
    drive.step(kTick, sp, rng);
    EXPECT_EQ(drive.encoderJoints()(0), 0.0) << "tick " << k;
  }
  for (int k = 0; k < 15; ++k) {  // one time constant of motion
    drive.step(kTick, sp, rng);
    EXPECT_GT(drive.encoderJoints()(0), 0.0);
  }
  const double expected = 1.0 - std::exp(-1.0);
  for (int i = 0; i < 7; ++i) {
    EXPECT_NEAR(drive.encoderJoints()(i), expected, 0.02 * expected);
    EXPECT_EQ(drive.linkJoints()(i), drive.encoderJoints()(i));  // no noise configured
  }
}

TEST(ArmDrive, BacklashDeadBandReversesLag) {
  ArmDriveConfig cfg;
  cfg.wrist_backlash_rad = 0.02;
  cfg.wrist_rattle_rate_hz = 0.0;  // pure dead-band
  ArmDrive drive(7, kTick, cfg);
  drive.reset(Eigen::VectorXd::Zero(7));
  std::mt19937_64 rng(2);
  Eigen::VectorXd sp = Eigen::VectorXd::Zero(7);
  double prev_motor = 0.0, direction = 0.0, travel = 0.0;
  int up = 0, down = 0;
  for (int k = 0; k < 1200; ++k) {  // 4 s: two periods of a 0.3 rad sine
    sp.setConstant(0.3 * std::sin(2.0 * kPi * k * kTick / 2.0));
    drive.step(kTick, sp, rng);
    for (int i = 0; i < 7; ++i) {
      const double gap = drive.linkJoints()(i) - drive.encoderJoints()(i);
      if (i < 4) {
        EXPECT_EQ(gap, 0.0);
      } else {
        EXPECT_LE(std::abs(gap), 0.01 + 1e-12);
      }
    }
    // Once the motor has travelled a full band width since it last reversed, the link trails it
    // at the band's edge: below it on the way up, above it on the way down.
    const double motor = drive.encoderJoints()(5), gap = drive.linkJoints()(5) - motor;
    const double dm = motor - prev_motor;
    prev_motor = motor;
    if (dm * direction < 0.0) travel = 0.0;
    if (dm != 0.0) direction = dm > 0.0 ? 1.0 : -1.0;
    travel += std::abs(dm);
    if (travel > 0.02 + 1e-9) {
      EXPECT_NEAR(gap, -0.01 * direction, 1e-9) << "tick " << k;
      ++(direction > 0 ? up : down);
    } else if (travel < 0.01 && k > 100) {
      EXPECT_GT(std::abs(gap - (-0.01 * direction)), 0.0);  // still crossing: not at the edge
    }
  }
  EXPECT_GT(up, 100);
  EXPECT_GT(down, 100);
}

TEST(ArmDrive, BacklashRattleIsNoiseInsideTheBand) {
  ArmDriveConfig cfg;
  cfg.wrist_backlash_rad = 0.02;
  ArmDrive drive(7, kTick, cfg);
  drive.reset(Eigen::VectorXd::Zero(7));
  std::mt19937_64 rng(4);
  const Eigen::VectorXd sp = Eigen::VectorXd::Zero(7);
  double sum = 0, sum2 = 0;
  const int n = 30000;
  for (int k = 0; k < n; ++k) {
    drive.step(kTick, sp, rng);
    const double gap = drive.linkJoints()(6) - drive.encoderJoints()(6);
    ASSERT_LE(std::abs(gap), 0.01 + 1e-12);
    sum += gap;
    sum2 += gap * gap;
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  // A reflected random walk fills the band uniformly: sd = width / sqrt(12).
  EXPECT_NEAR(sd, 0.02 / std::sqrt(12.0), 0.15 * 0.02 / std::sqrt(12.0));
}

TEST(ArmDrive, ComplianceStdMatchesConfig) {
  ArmDriveConfig cfg;
  cfg.cable_compliance_rad = 0.004;
  cfg.compliance_bandwidth_hz = 10.0;
  ArmDrive drive(7, kTick, cfg);
  drive.reset(ArmKinematics::homeJoints());
  std::mt19937_64 rng(5);
  const Eigen::VectorXd sp = ArmKinematics::homeJoints();
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(7), sum2 = Eigen::VectorXd::Zero(7);
  const int warmup = 300, n = 60000;  // 200 s
  for (int k = 0; k < warmup + n; ++k) {
    drive.step(kTick, sp, rng);
    if (k < warmup) continue;
    const Eigen::VectorXd gap = drive.linkJoints() - drive.encoderJoints();
    sum += gap;
    sum2 += gap.cwiseProduct(gap);
  }
  for (int i = 0; i < 7; ++i) {
    const double mean = sum(i) / n, sd = std::sqrt(sum2(i) / n - mean * mean);
    EXPECT_NEAR(sd, 0.004, 0.1 * 0.004) << "joint " << i;
  }
}

TEST(ArmDrive, SameSeedSameSequence) {
  ArmDriveConfig cfg;
  cfg.wrist_backlash_rad = 0.01;
  cfg.cable_compliance_rad = 0.003;
  auto run = [&](std::uint64_t seed) {
    ArmDrive drive(7, kTick, cfg);
    drive.reset(ArmKinematics::homeJoints());
    std::mt19937_64 rng(seed);
    Eigen::VectorXd sp = ArmKinematics::homeJoints();
    std::vector<double> out;
    for (int k = 0; k < 2000; ++k) {
      sp(5) += 0.001 * std::sin(k * 0.01);
      drive.step(kTick, sp, rng);
      for (int i = 0; i < 7; ++i) out.push_back(drive.linkJoints()(i));
    }
    return out;
  };
  EXPECT_EQ(run(11), run(11));
  EXPECT_NE(run(11), run(12));
}

TEST(ArmDrive, RejectsBadInput) {
  ArmDriveConfig cfg;
  cfg.compliance_bandwidth_hz = 0.0;
  EXPECT_THROW(ArmDrive(7, kTick, cfg), std::invalid_argument);
  ArmDrive drive(7, kTick);
  std::mt19937_64 rng(1);
  EXPECT_THROW(drive.step(0.01, Eigen::VectorXd::Zero(7), rng), std::invalid_argument);
  EXPECT_THROW(drive.step(kTick, Eigen::VectorXd::Zero(6), rng), std::invalid_argument);
  EXPECT_THROW(drive.reset(Eigen::VectorXd::Zero(3)), std::invalid_argument);
}
