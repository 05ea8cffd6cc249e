#include "surfmap/session/session.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>

#include "surfmap/control/clock.hpp"
#include "surfmap/control/paper_controller.hpp"
#include "surfmap/control/platform_controller.hpp"
#include "surfmap/control/trajectory.hpp"
#include "surfmap/geometry/paper.hpp"
#include "surfmap/io/plot.hpp"
#include "surfmap/io/run_folder.hpp"
#include "surfmap/robot/arm.hpp"
#include "surfmap/robot/platform.hpp"
#include "surfmap/robot/range_sensor.hpp"
#include "surfmap/scene/mesh.hpp"
#include "surfmap/scene/scene.hpp"
#include "surfmap/scene/section.hpp"
#include "session_internal.hpp"

namespace surfmap::session {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const std::vector<std::string> kLogColumns = {
    "t_s",
    // platform: reference, odometry (measured), truth
    "ref_x_m", "ref_y_m", "ref_phi_rad", "odo_x_m", "odo_y_m", "odo_phi_rad", "true_x_m",
    "true_y_m", "true_phi_rad",
    // arm: goal (platform frame), measured and true hand in the arm frame
    "goal_x_c_m", "goal_y_c_m", "arm_x_b_m", "arm_y_b_m", "arm_theta_b_rad", "true_x_b_m",
    "true_y_b_m", "true_theta_b_rad",
    // sensing: D, world surface point, normal chain, with truth beside
    "D_m", "true_D_m", "xs_m", "ys_m", "true_xs_m", "true_ys_m", "theta_s_rad", "theta_g_rad",
    "theta_c_rad", "true_theta_s_rad", "normal_fitted"};

// Error sources switched off are zeroed here, once, so every module sees plain magnitudes.
io::ScenarioConfig effective(const io::ScenarioConfig& in) {
  io::ScenarioConfig c = in;
  if (!c.noise.sensor) c.sensor.noise_sigma_m = 0.0;
  if (!c.noise.slip) c.platform.contact_wander_m = c.platform.rolling_radius_noise = 0.0;
  if (!c.noise.backlash) c.arm.wrist_backlash_rad = 0.0;
  if (!c.noise.compliance) c.arm.cable_compliance_rad = 0.0;
  if (!c.noise.servo) {
    c.arm.servo_delay_s = 0.0;
    c.arm.servo_time_constant_s = 1e-9;  // the motor reaches its set-point within one tick
  }
  c.controller.L_m = c.sensor.length_m;
  return c;
}

Eigen::Isometry3d objectPose(const io::ObjectConfig& o) {
  const Eigen::Vector3d r = o.rpy_deg * (kPi / 180.0);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(r.z(), Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(r.y(), Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(r.x(), Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = o.position_m;
  return T;
}

// Independent random streams per module, all from the run's one seed, so switching one error
// source off leaves the others' draws unchanged.
std::mt19937_64 stream(std::uint64_t seed, std::uint32_t module) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    module};
  return std::mt19937_64(seq);
}

}  // namespace

RunResult simulate(const io::ScenarioConfig& scenario, const Progress& progress) {
  const auto wall_start = std::chrono::steady_clock::now();
  io::validate(scenario);
  const io::ScenarioConfig cfg = effective(scenario);

  // --- the world
  const std::string mesh_path = io::resolvePath(cfg, cfg.object.mesh);
  const scene::TriangleMesh mesh =
      scene::transformed(scene::loadMesh(mesh_path), cfg.object.scale, objectPose(cfg.object));
  const scene::Scene world(mesh);

  // --- the clock and its rates
  const control::Clock clock(cfg.rates.clock_hz);
  const double dt = clock.dt();
  const int div_sensor = clock.divisor(cfg.sensor.rate_hz, "sensor.rate_hz");
  const int div_ctrl = clock.divisor(cfg.controller.rate_hz, "controller.rate_hz");
  const int div_ik = clock.divisor(cfg.ik.rate_hz, "ik.rate_hz");
  const int div_fk = clock.divisor(cfg.rates.fk_hz, "rates.fk_hz");
  const int div_odo = clock.divisor(cfg.rates.odometry_hz, "rates.odometry_hz");
  const int div_plat = clock.divisor(cfg.platform_control.rate_hz, "platform_control.rate_hz");
  const int div_log = clock.divisor(cfg.rates.log_hz, "rates.log_hz");

  // --- the robot
  const robot::ArmKinematics kin({io::resolvePath(cfg, cfg.robot.urdf), "arm_base", "hand"});
  const robot::ArmIk ik(kin, cfg.ik);
  robot::ArmDrive drive(kin.numJoints(), dt, cfg.arm);
  const Eigen::Isometry3d T_home = robot::ArmKinematics::handFrame(cfg.robot.home_arm, cfg.robot.home_z_m);
  const robot::IkResult home = ik.solve(robot::ArmKinematics::homeJoints(), T_home);
  if (!home.converged)
    throw std::runtime_error("robot.home is out of the arm's reach (IK error " +
                             std::to_string(home.position_error_m) + " m)");
  drive.reset(home.q);
  robot::Platform platform(cfg.platform);
  platform.reset(cfg.robot.start_world);
  robot::Odometry odometry(cfg.platform);
  odometry.reset(cfg.robot.start_world, platform.encoders());
  const robot::RangeSensor sensor(cfg.sensor);
  const double B = cfg.controller.B_m;
  // T_platform_arm: arm base at (B, 0, height), turned 180 degrees about z (eqs. 1-3).
  const Eigen::Isometry3d T_platform_arm =
      Eigen::Translation3d(B, 0.0, cfg.robot.arm_base_height_m) *
      Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitZ());

  // Reach: the object must come within the stretched arm plus the sensor's range.
  {
    const Eigen::Vector3d base_world =
        (toIsometry(cfg.robot.start_world) * T_platform_arm).translation();
    const double reach = home.q.size() ? ik_reach(kin) : 0.0;
    const double nearest = world.distance(base_world);
    if (nearest > reach + cfg.sensor.length_m + cfg.sensor.max_range_m) {
      std::ostringstream m;
      m.precision(3);
      m << "the object is out of the arm's reach: its nearest point is " << nearest
        << " m from the arm base, the arm reaches " << reach << " m and the sensor "
        << cfg.sensor.length_m + cfg.sensor.max_range_m << " m more (check object.position_m "
        << "and robot.start)";
      throw std::runtime_error(m.str());
    }
  }

  // --- control
  const control::ArcTrajectory trajectory(cfg.trajectory, cfg.robot.start_world);
  control::PaperController controller(cfg.controller);
  controller.reset(paper::handInPlatform(robot::ArmKinematics::planar(kin.fk(home.q)), B).theta);
  const double duration = cfg.duration_s > 0.0 ? cfg.duration_s : trajectory.duration();
  checkWheelSpeeds(cfg, trajectory);

  std::mt19937_64 rng_platform = stream(cfg.seed, 1), rng_arm = stream(cfg.seed, 2),
                  rng_sensor = stream(cfg.seed, 3);

  RunResult result;
  result.log = io::CsvTable(kLogColumns);
  SeriesCollector series;

  Eigen::Isometry3d T_goal = kin.fk(home.q);
  Eigen::VectorXd setpoint = home.q;
  // The arm's measured hand pose, from encoder FK at the FK rate (150 Hz).
  Eigen::Isometry3d T_arm_hand_meas = kin.fk(drive.encoderJoints());
  Pose2 hand_meas = robot::ArmKinematics::planar(T_arm_hand_meas);
  control::PaperControllerOutput out;
  control::TrajectoryPoint ref = trajectory.at(0.0);
  robot::RangeReading reading;
  Eigen::Vector2d last_world_point(kNaN, kNaN);

  const auto ticks = static_cast<std::int64_t>(std::llround(duration / dt));
  const std::int64_t progress_every = std::max<std::int64_t>(1, ticks / 200);
  for (std::int64_t n = 0; n <= ticks; ++n) {
    const double t = clock.time(n);
    // Measurements first, from the state at the start of the tick.
    if (control::Clock::due(n, div_fk)) {
      T_arm_hand_meas = kin.fk(drive.encoderJoints());
      hand_meas = robot::ArmKinematics::planar(T_arm_hand_meas);
    }
    if (control::Clock::due(n, div_odo) && n > 0)
      odometry.update(platform.encoders(), div_odo * dt);
    if (control::Clock::due(n, div_plat)) {
      ref = trajectory.at(t);
      platform.command(robot::wheelCommandsFor(
          control::trackingTwist(ref, odometry.pose(), cfg.platform_control), cfg.platform));
    }
    const Eigen::Isometry3d T_world_arm = toIsometry(platform.truePose()) * T_platform_arm;
    if (control::Clock::due(n, div_sensor)) {
      // The world is sensed from the TRUE pose; everything after uses measurements only.
      const Eigen::Isometry3d T_world_hand = T_world_arm * kin.fk(drive.linkJoints());
      reading = sensor.measure(world, T_world_hand, rng_sensor);
      if (reading.distance_m) {
        const double D = *reading.distance_m;
        const Pose2 hand_p = paper::handInPlatform(hand_meas, B);                   // (1)-(3)
        const Eigen::Vector2d p_d = paper::surfaceInPlatform(hand_p, D, cfg.controller.L_m);  // (4)-(5)
        const Eigen::Vector2d p_s = paper::platformToWorld(odometry.pose(), p_d);    // (6)-(7)
        const double beam = odometry.pose().theta + hand_p.theta;
        controller.addSample({t, p_s, Eigen::Vector2d(std::cos(beam), std::sin(beam)), D});
        last_world_point = p_s;
        const double z_meas = cfg.robot.arm_base_height_m + T_arm_hand_meas.translation().z();
        series.addSample(D - cfg.controller.D_g_m, reading.incidence_rad,
                         world.distance(Eigen::Vector3d(p_s.x(), p_s.y(), z_meas)),
                         reading.true_hit->point_world.z());
      } else {
        series.addDropout();
      }
    }
    if (control::Clock::due(n, div_ctrl)) {
      out = controller.update(odometry.pose());
      if (out.has_goal) {
        const Pose2 goal_arm = paper::handInArm(out.goal_platform, B);
        T_goal = robot::ArmKinematics::handFrame(goal_arm, cfg.robot.home_z_m);
      }
    }
    if (control::Clock::due(n, div_log)) {
      const Pose2 truth = platform.truePose();
      const Pose2 odo = odometry.pose();
      const Pose2 hand_true = robot::ArmKinematics::planar(kin.fk(drive.linkJoints()));
      double true_D = kNaN, true_xs = kNaN, true_ys = kNaN, true_theta_s = kNaN;
      if (reading.true_hit) {
        true_D = reading.true_hit->distance_m;
        true_xs = reading.true_hit->point_world.x();
        true_ys = reading.true_hit->point_world.y();
        const Eigen::Vector3d& nrm = reading.true_hit->normal_world;
        true_theta_s = wrapAngle(std::atan2(-nrm.y(), -nrm.x()) - truth.theta);
      }
      const double D = reading.distance_m ? *reading.distance_m : kNaN;
      const bool fresh = reading.distance_m.has_value();
      result.log.addRow({t, ref.pose_world.x, ref.pose_world.y, ref.pose_world.theta, odo.x, odo.y,
                         odo.theta, truth.x, truth.y, truth.theta,
                         out.has_goal ? out.goal_platform.x : kNaN,
                         out.has_goal ? out.goal_platform.y : kNaN, hand_meas.x, hand_meas.y,
                         hand_meas.theta, hand_true.x, hand_true.y, hand_true.theta, D, true_D,
                         fresh ? last_world_point.x() : kNaN, fresh ? last_world_point.y() : kNaN,
                         true_xs, true_ys, out.theta_s, out.theta_g, out.theta_c, true_theta_s,
                         out.normal_updated ? 1.0 : 0.0});
      series.addCycle(out, true_theta_s, hand_meas.theta, truth, odo);
    }
    if (control::Clock::due(n, div_ik)) setpoint = ik.step(drive.encoderJoints(), T_goal, div_ik * dt);

    // Then the physics advances one tick.
    platform.step(dt, rng_platform);
    drive.step(dt, setpoint, rng_arm);
    if (progress && n % progress_every == 0) progress(static_cast<double>(n) / static_cast<double>(ticks));
  }
  if (progress) progress(1.0);

  if (series.samples() == 0) {
    throw std::runtime_error(
        "the sensor never saw the surface: no valid range reading in " + std::to_string(duration) +
        " s (check object.position_m, robot.start and sensor.max_range_m)");
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  result.metrics = series.finish(cfg, duration, wall);
  result.section_csv = sectionCsv(mesh, series.meanHitHeight());
  return result;
}

std::string run(const io::ScenarioConfig& config, const std::string& out_dir, bool overwrite,
                const Progress& progress) {
  io::validate(config);
  io::RunFolder folder(out_dir, overwrite);
  const RunResult r = simulate(config, progress);
  folder.write("config.yaml", io::toYaml(config));
  folder.write("log.csv", r.log.str());
  folder.write("section.csv", r.section_csv);
  folder.write("metrics.json", metricsJson(config, r.metrics));
  const io::PlotResult plots =
      io::renderFigures(folder.path(""), io::paperFigures(config.controller.D_g_m));
  std::string text = summary(config, r.metrics);
  folder.commit();
  text += "wrote " + folder.finalPath() + "/: config.yaml log.csv metrics.json section.csv";
  for (const auto& f : plots.written) text += " " + f;
  text += "\n";
  if (!plots.warning.empty()) text += "warning: " + plots.warning + "\n";
  return text;
}

}  // namespace surfmap::session
