#include "surfmap/session/session.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <deque>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>

#include "session_internal.hpp"
#include "surfmap/control/clock.hpp"
#include "surfmap/control/map_controller.hpp"
#include "surfmap/control/paper_controller.hpp"
#include "surfmap/control/platform_controller.hpp"
#include "surfmap/control/trajectory.hpp"
#include "surfmap/geometry/paper.hpp"
#include "surfmap/io/plot.hpp"
#include "surfmap/io/run_folder.hpp"
#include "surfmap/mapping/surface_map.hpp"
#include "surfmap/robot/arm.hpp"
#include "surfmap/robot/platform.hpp"
#include "surfmap/robot/range_sensor.hpp"
#include "surfmap/scene/mesh.hpp"
#include "surfmap/scene/scene.hpp"
#include "surfmap/scene/section.hpp"
#include "surfmap/session/products.hpp"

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
    "theta_c_rad", "true_theta_s_rad", "normal_fitted",
    // 3-D: world point height, the map's normal and where the arm's orientation came from
    "zs_m", "true_zs_m", "goal_z_m", "goal_theta_b_rad", "map_nx", "map_ny", "map_nz",
    "map_support", "normal_source", "pass",
    // the measured beam the map was fed: its origin (sensor face) and unit direction, world frame
    "sensor_x_m", "sensor_y_m", "sensor_z_m", "beam_x", "beam_y", "beam_z",
    // the map controller's stand-off trim (MapController::rangeTrim; 0 in the other modes)
    "range_trim_m"};

// normal_source values: what set this cycle's arm goal.
constexpr double kSourceHold = 0.0;     // no new normal: the paper's filters hold theta_s
constexpr double kSourceLineFit = 1.0;  // the paper's line fit of the last M points
constexpr double kSourceMap = 2.0;      // the live map's normal
constexpr double kSourceSearch = 3.0;   // no return for map.search_after_s: searching
// The map mode's fall-back on a level scan line: the map's normal across the line (its
// neighbourhood in space) in place of the line fit of the last M points, through the paper's
// filters.
constexpr double kSourceMapLine = 4.0;
// The map mode's turn about a convex edge the beam ran off (MapController::edgeTurn).
constexpr double kSourceEdgeTurn = 5.0;
// The time without a return that may start a turn about an edge: a cycle of the paper's 10 Hz,
// ten sensor samples.
constexpr double kEdgeGap_s = 0.1;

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

}  // namespace

Eigen::Isometry3d handGoalFrame(const Eigen::Vector3d& hand, const Eigen::Vector3d& beam) {
  const Eigen::Vector3d x = beam.normalized();
  Eigen::Vector3d z = Eigen::Vector3d::UnitZ() - x.z() * x;
  if (z.norm() < 1e-6) z = Eigen::Vector3d::UnitX() - x.x() * x;  // beam straight up or down
  z.normalize();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = z.cross(x);
  T.linear().col(2) = z;
  T.translation() = hand;
  return T;
}

Eigen::Isometry3d platformToArm(const io::ScenarioConfig& c) {
  return Eigen::Translation3d(c.controller.B_m, 0.0, c.robot.arm_base_height_m) *
         Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitZ());
}

RateDivisors rateDivisors(const io::ScenarioConfig& c) {
  const control::Clock clock(c.rates.clock_hz);
  return {clock.divisor(c.sensor.rate_hz, "sensor.rate_hz"),
          clock.divisor(c.controller.rate_hz, "controller.rate_hz"),
          clock.divisor(c.ik.rate_hz, "ik.rate_hz"),
          clock.divisor(c.rates.fk_hz, "rates.fk_hz"),
          clock.divisor(c.rates.odometry_hz, "rates.odometry_hz"),
          clock.divisor(c.platform_control.rate_hz, "platform_control.rate_hz"),
          clock.divisor(c.rates.log_hz, "rates.log_hz")};
}

void checkArmMount(const robot::ArmKinematics& kin, const io::ScenarioConfig& c) {
  // A mount on another link (a URDF whose platform is named otherwise, or with a torso between)
  // is not the platform frame the paper's equations use: left to the scenario's keys.
  if (!kin.mount() || kin.mount()->parent_link != "platform") return;
  const Eigen::Isometry3d& urdf = kin.mount()->T_parent_root;
  const Eigen::Isometry3d scenario = platformToArm(c);
  const Eigen::Vector3d p = urdf.translation();
  const double turned = Eigen::AngleAxisd(urdf.linear().transpose() * scenario.linear()).angle();
  const std::string joint =
      fmt::format("robot.urdf '{}': joint '{}'", kin.urdfPath(), kin.mount()->joint);
  // Within what a URDF writes: pi as 3.14159 is 2.7e-6 rad off, 3.1416 7e-6; 1e-4 rad and 10 um
  // are far below anything the arm could tell.
  constexpr double kTurned = 1e-4, kMoved = 1e-5;
  if (std::abs(p.y()) > kMoved || turned > kTurned)
    throw std::runtime_error(fmt::format(
        "{} mounts arm_base at ({:.4g}, {:.4g}, {:.4g}) m, rotated {:.4g} deg from a half turn "
        "about z: surfmap's arm sits on the platform's x axis turned 180 deg about z (the paper's "
        "eqs. 1-3), so give the joint xyz=\"B 0 height\" rpy=\"0 0 3.141592653589793\"",
        joint, p.x(), p.y(), p.z(), turned * (180.0 / kPi)));
  if ((p - scenario.translation()).norm() > kMoved)
    throw std::runtime_error(fmt::format(
        "{} mounts arm_base {:.4g} m ahead at {:.4g} m height, where the scenario has "
        "robot.arm_base_x_m = {:.4g} and robot.arm_base_height_m = {:.4g}: make the two agree",
        joint, p.x(), p.z(), c.controller.B_m, c.robot.arm_base_height_m));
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

namespace {

// The map a run starts from: empty, or a saved session's points and octree.
mapping::SurfaceMap initialMap(const io::ScenarioConfig& c) {
  if (c.map_initial_points.empty() && c.map_initial_octree.empty())
    return mapping::SurfaceMap(c.map);
  return mapping::SurfaceMap::load(
      c.map_initial_points.empty() ? "" : io::resolvePath(c, c.map_initial_points),
      c.map_initial_octree.empty() ? "" : io::resolvePath(c, c.map_initial_octree), c.map);
}

// The map's answer handed to the controller as a value: the latest point moved onto the local
// plane (the plane averages many samples, the point is one), with the plane's normal.
control::SurfaceEstimate mapEstimate(const mapping::LocalSurface& l, const Eigen::Vector3d& p) {
  const Eigen::Vector3d& n = l.normal_world;
  return {true, p - (n.dot(p) + l.plane.w()) * n, n, l.support};
}

// Independent random streams per module, all from the run's one seed, so switching one error
// source off leaves the others' draws unchanged.
std::mt19937_64 stream(std::uint64_t seed, std::uint32_t module) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    module};
  return std::mt19937_64(seq);
}

}  // namespace

control::MapControllerConfig mapControllerConfig(const io::ScenarioConfig& c) {
  control::MapControllerConfig m = c.map_control;
  m.D_g_m = c.controller.D_g_m;
  m.L_m = c.sensor.length_m;
  // map.range_gain is the share of the error trimmed per 0.1 s (a cycle of the paper's 10 Hz): per
  // cycle of a faster controller it is that much smaller. Taken per cycle at 300 Hz, it integrated
  // 30 times as fast as the arm could answer, wound up to -14 mm on the sphere and froze there
  // (errors beyond map.range_skip_m are skipped): 14 mm RMS instead of 0.5.
  m.range_gain = std::min(1.0, c.map_control.range_gain * 10.0 / c.controller.rate_hz);
  // map.edge_turn_rad is a turn per 0.1 s, as the range gain: a faster controller turns less a
  // cycle, so the arm's lag weighs the same (at 50 Hz, taken per cycle, the box's stand-off RMS
  // went to 17.5 mm against 12.0 without the turn).
  m.edge_turn_rad = c.map_control.edge_turn_rad * 10.0 / c.controller.rate_hz;
  m.cycle_s = 1.0 / c.controller.rate_hz;
  return m;
}

namespace {

// The object's mesh file as the scenario scales and places it.
scene::TriangleMesh placed(const scene::TriangleMesh& file_mesh, const io::ScenarioConfig& cfg) {
  return scene::transformed(file_mesh, cfg.object.scale, objectPose(cfg.object));
}

}  // namespace

scene::TriangleMesh truthMesh(const io::ScenarioConfig& cfg) {
  return placed(scene::loadMesh(io::resolvePath(cfg, cfg.object.mesh)), cfg);
}

RunResult simulate(const io::ScenarioConfig& scenario, const Progress& progress) {
  const auto wall_start = std::chrono::steady_clock::now();
  io::validate(scenario);
  const io::ScenarioConfig cfg = effective(scenario);

  // --- the world
  // The file's own coordinates, before the placement: assimp keeps 32-bit floats, so a mesh
  // exported 500 km out (UTM) is read 6 cm coarse, and placed at the origin it looks clean.
  const scene::TriangleMesh file_mesh = scene::loadMesh(io::resolvePath(cfg, cfg.object.mesh));
  const Eigen::AlignedBox3d file_box = scene::bounds(file_mesh);
  const double file_farthest =
      std::max(file_box.min().cwiseAbs().maxCoeff(), file_box.max().cwiseAbs().maxCoeff());
  const scene::TriangleMesh mesh = placed(file_mesh, cfg);
  const scene::Scene world(mesh);

  // --- the clock and its rates
  const control::Clock clock(cfg.rates.clock_hz);
  const double dt = clock.dt();
  const RateDivisors div = rateDivisors(cfg);
  const int div_sensor = div.sensor, div_ctrl = div.controller, div_ik = div.ik, div_fk = div.fk,
            div_odo = div.odometry, div_plat = div.platform, div_log = div.log;

  // --- the robot
  const robot::ArmKinematics kin({io::resolvePath(cfg, cfg.robot.urdf), "arm_base", "hand"});
  checkArmMount(kin, cfg);
  const robot::ArmIk ik(kin, cfg.ik);
  robot::ArmDrive drive(kin.numJoints(), dt, cfg.arm);
  const Eigen::Isometry3d T_home =
      robot::ArmKinematics::handFrame(cfg.robot.home_arm, cfg.robot.home_z_m);
  const robot::IkResult home = ik.solve(robot::ArmKinematics::homeJoints(), T_home);
  if (!home.converged)
    throw std::runtime_error(
        fmt::format("robot.home is out of the arm's reach (IK error {:.3g} m): check robot.home, "
                    "or robot.urdf '{}' if its arm was changed (link lengths, joint limits)",
                    home.position_error_m, io::resolvePath(cfg, cfg.robot.urdf)));
  drive.reset(home.q);
  // Every pass's height, raster included, from the home pose: one the arm cannot hold there was
  // found only after the run ("the coverage asked for the beam at z 0.38 to 1.30 m, and it met the
  // surface at z 0.38 to 0.80 m only"), minutes later for a long coverage.
  for (int k = 0; k < cfg.coverage.passes; ++k)
    for (const double dz : cfg.coverage.raster_amplitude_m > 0.0
                               ? std::vector<double>{-cfg.coverage.raster_amplitude_m,
                                                     cfg.coverage.raster_amplitude_m}
                               : std::vector<double>{0.0}) {
      const double z = cfg.robot.home_z_m + k * cfg.coverage.z_step_m + dz;
      if (ik.solve(home.q, robot::ArmKinematics::handFrame(cfg.robot.home_arm, z)).converged)
        continue;
      // The fix named is the one that brings this height back: the raster's, where the pass's
      // own height is held.
      const double pass_z = cfg.robot.home_z_m + k * cfg.coverage.z_step_m;
      const bool raster =
          ik.solve(home.q, robot::ArmKinematics::handFrame(cfg.robot.home_arm, pass_z)).converged;
      throw std::runtime_error(fmt::format(
          "coverage pass {} of {} puts the hand at z {:.3f} m (arm frame; robot.home z_b_m {:.4g} "
          "+ {} x coverage.z_step_m {:.4g}{}), where the arm cannot hold the home pose: {}",
          k + 1, cfg.coverage.passes, z, cfg.robot.home_z_m, k, cfg.coverage.z_step_m,
          dz == 0.0 ? std::string()
                    : fmt::format(" {} coverage.raster_amplitude_m {:.4g}", dz < 0.0 ? "-" : "+",
                                  cfg.coverage.raster_amplitude_m),
          raster ? "use a smaller coverage.raster_amplitude_m"
                 : "use fewer coverage.passes or a coverage.z_step_m nearer 0"));
    }
  robot::Platform platform(cfg.platform);
  platform.reset(cfg.robot.start_world);
  robot::Odometry odometry(cfg.platform);
  odometry.reset(cfg.robot.start_world, platform.encoders());
  const robot::RangeSensor sensor(cfg.sensor);
  const double B = cfg.controller.B_m;
  // T_platform_arm: arm base at (B, 0, height), turned 180 degrees about z (eqs. 1-3).
  const Eigen::Isometry3d T_platform_arm = platformToArm(cfg);

  // Reach: the object must come within the stretched arm plus the sensor's range.
  {
    const Eigen::Vector3d base_world =
        (toIsometry(cfg.robot.start_world) * T_platform_arm).translation();
    const double reach = armReach(kin);
    // Hinted by the nearest vertex: the run asks no unhinted query, so the scene never builds
    // its search tree.
    const Eigen::Vector3d* hint = &mesh.vertices.front();
    for (const Eigen::Vector3d& v : mesh.vertices)
      if ((v - base_world).squaredNorm() < (*hint - base_world).squaredNorm()) hint = &v;
    const double nearest = world.distance(base_world, *hint);
    if (nearest > reach + cfg.sensor.length_m + cfg.sensor.max_range_m) {
      std::ostringstream m;
      m.precision(3);
      m << "the object is out of the arm's reach: its nearest point is " << nearest
        << " m from the arm base, the arm reaches " << reach << " m and the sensor "
        << cfg.sensor.length_m + cfg.sensor.max_range_m << " m more (check object.position_m "
        << "and robot.start)";
      throw std::runtime_error(m.str());
    }
    // The map's octree spans 2^15 voxels either side of the world origin: beyond it every sample
    // would be refused. A mesh in millimetres read as metres puts the robot there. And its cloud
    // keeps 32-bit floats, which a map reloaded (--continue, reconstruct) refuses past 10 km.
    const double extent = std::min(cfg.map.resolution_m * 32768.0, 1e4);
    const double farthest =
        base_world.cwiseAbs().maxCoeff() + reach + cfg.sensor.length_m + cfg.sensor.max_range_m;
    if (farthest >= extent) {
      std::ostringstream m;
      m.precision(4);
      m << "the robot works up to " << farthest << " m from the world origin, beyond the map's +-"
        << extent << " m at map.resolution_m = " << cfg.map.resolution_m;
      // The beam's own range may be what reaches out (sensor.max_range_m = 1000 was told to try
      // a mesh in millimetres).
      if (cfg.sensor.max_range_m > 0.5 * farthest)
        m << " (sensor.max_range_m = " << cfg.sensor.max_range_m
          << " m reaches that far: lower it, or coarsen map.resolution_m)";
      else
        m << " (a mesh in millimetres? --set object.scale=0.001; or move the object nearer the "
             "origin with object.position_m)";
      throw std::runtime_error(m.str());
    }
  }

  // --- control and the map
  const control::ArcTrajectory trajectory(cfg.trajectory, cfg.robot.start_world);
  const control::CoveragePlan plan(cfg.coverage, trajectory);
  control::PaperController controller(cfg.controller);
  controller.reset(paper::handInPlatform(robot::ArmKinematics::planar(kin.fk(home.q)), B).theta);
  const double duration = cfg.duration_s > 0.0 ? cfg.duration_s : plan.duration();
  if (!(duration <= 36000.0)) {
    // duration_s itself is bounded in io::validate; a path's own length only shows here.
    std::ostringstream m;
    // Printed as a double: llround of a path beyond 9e18 s (a sweep of 1e300 deg) was negative.
    std::ostringstream takes;
    takes << (plan.duration() < 1e9 ? std::fixed : std::scientific) << std::setprecision(0)
          << plan.duration();
    m << "the path takes " << takes.str()
      << " s (trajectory.sweep_deg = " << cfg.trajectory.sweep_deg << " at "
      << cfg.trajectory.speed_mps << " m/s and " << cfg.trajectory.accel_mps2 << " m/s², "
      << cfg.coverage.passes
      << " pass(es), trajectory.start_delay_s = " << cfg.trajectory.start_delay_s
      << ", trajectory.end_dwell_s = " << cfg.trajectory.end_dwell_s
      << "), more than 36000 s: shorten one of them, or set duration_s";
    throw std::runtime_error(m.str());
  }
  checkWheelSpeeds(cfg, trajectory);
  mapping::SurfaceMap map = initialMap(cfg);
  // The truth the beam scanned, for the reconstruction's swept region: where each sample the map
  // took truly hit, after a continued map's own marks (its swept.ply, else its measured points).
  std::vector<Eigen::Vector3d> swept;
  std::size_t initial_points = 0;  // measured points among the marks
  if (cfg.map_initial_swept.empty()) {
    swept = map.points();
    initial_points = swept.size();
  } else {
    const std::string path = io::resolvePath(cfg, cfg.map_initial_swept);
    std::vector<Eigen::Vector3d> hits;
    try {
      hits = scene::loadPointsOrMesh(path).vertices;
    } catch (const std::exception& e) {
      throw std::runtime_error(std::string("map.initial_swept: ") + e.what());
    }
    if (static_cast<long>(hits.size()) != map.size()) {
      std::ostringstream m;
      m << "map.initial_swept '" << path << "' holds " << hits.size()
        << " points and the continued map " << map.size() << ": they are not of one run";
      throw std::runtime_error(m.str());
    }
    swept = std::move(hits);
  }
  control::MapController map_ctl(mapControllerConfig(cfg));
  const bool map_mode = cfg.mode == "map";
  // decoupled (the paper's proposal, DESIGN §1): the distance loop runs in the arm frame on each
  // raw D, at the sensor's rate, and never through odometry; the normal stays the world-frame line
  // fit's theta_c of eqs. (6)-(10).
  const bool decoupled = cfg.mode == "decoupled";
  const double home_z_world = cfg.robot.arm_base_height_m + cfg.robot.home_z_m;
  double z_target_now = home_z_world;
  double z_asked_lo = std::numeric_limits<double>::infinity(), z_asked_hi = -z_asked_lo;
  map_ctl.reset(
      (toIsometry(cfg.robot.start_world) * T_platform_arm * kin.fk(home.q)).linear().col(0));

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
  control::TrajectoryPoint ref = plan.at(0.0);
  robot::RangeReading reading;
  Eigen::Vector2d last_world_point(kNaN, kNaN);
  // The latest 3-D surface point and detector position, from measurements only.
  std::optional<Eigen::Vector3d> point_W, origin_W;
  // The same in the map frame as it is now: point_W and origin_W stay as the map and the log hold
  // them, these move with each registration step, so the controller never steers from a point
  // in the frame before (after a step, until the next sample, or while returns have stopped).
  std::optional<Eigen::Vector3d> ctl_point, ctl_origin;
  // Scan-to-map registration: the map frame is the odometry frame corrected by T_map_odom; the
  // recent samples (map frame) are aligned to the map's older points every registration.every_s.
  Eigen::Isometry3d T_map_odom = Eigen::Isometry3d::Identity();
  std::deque<std::pair<double, Eigen::Vector3d>> recent;  // (t, point in the map frame)
  std::deque<std::pair<double, long>> map_sizes;          // (t, map size) per controller cycle
  // How many of the map's points are older than min_age_s: a continued session's loaded map
  // is older than anything this run adds.
  long reference = map.size();
  double yaw_map_odom = 0.0;  // the map frame's turn from the odometry frame
  double next_registration_t = cfg.registration.every_s;
  double reg_before_sum = 0.0, reg_after_sum = 0.0;
  // When the map frame last moved (a registration step): the points measured until then, the
  // one on that tick included, are in the frame before, off the later ones by the step, so the
  // map controller's queries leave them out.
  double frame_moved_t = -std::numeric_limits<double>::infinity();
  int reg_updates = 0, reg_attempts = 0;
  mapping::LocalSurface local;
  double source = kSourceHold;
  // The map mode's search for a lost surface: when the last return was, and the hand position
  // (arm frame) the search holds.
  double last_return_t = 0.0;
  std::optional<Eigen::Vector3d> search_hand_arm;
  int search_cycles = 0, edge_turn_cycles = 0;
  bool turning_at_edge = false;  // turning about an edge (MapController::edgeTurn)
  double last_gap_s = 0.0;       // the time without a return at the last control cycle
  // This control cycle's returns, for the map controller's stand-off trim.
  double cycle_error_sum = 0.0;
  int cycle_returns = 0;
  std::vector<Eigen::Vector3d> cycle_points;  // map frame, for the map controller's fall-back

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
      ref = plan.at(t);
      platform.command(robot::wheelCommandsFor(
          control::trackingTwist(ref, odometry.pose(), cfg.platform_control), cfg.platform));
    }
    if (control::Clock::due(n, div_sensor)) {
      // The world is sensed from the TRUE pose; everything after uses measurements only.
      const Eigen::Isometry3d T_world_hand =
          toIsometry(platform.truePose()) * T_platform_arm * kin.fk(drive.linkJoints());
      reading = sensor.measure(world, T_world_hand, rng_sensor);
      if (reading.distance_m) {
        last_return_t = t;
        const double D = *reading.distance_m;
        cycle_error_sum += D - cfg.controller.D_g_m;
        ++cycle_returns;
        const Pose2 hand_p = paper::handInPlatform(hand_meas, B);  // (1)-(3)
        const Eigen::Vector2d p_d =
            paper::surfaceInPlatform(hand_p, D, cfg.controller.L_m);               // (4)-(5)
        const Eigen::Vector2d p_s = paper::platformToWorld(odometry.pose(), p_d);  // (6)-(7)
        if (decoupled && out.has_goal) {
          // Eqs. (11)-(12) on this sample's own platform-frame point: no odometry in the loop.
          const Eigen::Vector2d c =
              paper::handGoal(p_d, out.theta_c, cfg.controller.D_g_m, cfg.controller.L_m);
          const Pose2 goal_arm = paper::handInArm({c.x(), c.y(), out.theta_c}, B);
          T_goal =
              robot::ArmKinematics::handFrame(goal_arm, z_target_now - cfg.robot.arm_base_height_m);
        }
        const double beam = odometry.pose().theta + hand_p.theta;
        controller.addSample({t, p_s, Eigen::Vector2d(std::cos(beam), std::sin(beam)), D});
        last_world_point = p_s;
        // The same measurement in 3-D for the map: the full encoder FK, not just its yaw.
        const Eigen::Isometry3d T_W_hand =
            toIsometry(odometry.pose()) * T_platform_arm * T_arm_hand_meas;
        const Eigen::Vector3d beam_W = T_map_odom.linear() * T_W_hand.linear().col(0);
        origin_W =
            T_map_odom * (T_W_hand.translation() + cfg.sensor.length_m * T_W_hand.linear().col(0));
        point_W = *origin_W + D * beam_W;
        ctl_point = point_W;
        ctl_origin = origin_W;
        if (map_mode) cycle_points.push_back(*point_W);
        if (map.insert({*point_W, *origin_W, t, plan.pass(t)})) {
          swept.push_back(reading.true_hit->point_world);
          if (cfg.registration.enabled) recent.emplace_back(t, *point_W);
        }
        series.addSample(D - cfg.controller.D_g_m, reading.incidence_rad,
                         world.distance(*point_W, reading.true_hit->point_world),
                         reading.true_hit->point_world.z());
      } else {
        series.addDropout();
      }
    }
    if (control::Clock::due(n, div_ctrl)) {
      map.integrate();
      std::optional<Eigen::Isometry3d> step;  // this cycle's registration step, if one was taken
      if (cfg.registration.enabled) {
        map_sizes.emplace_back(t, map.size());
        while (!map_sizes.empty() && map_sizes.front().first <= t - cfg.registration.min_age_s) {
          reference = map_sizes.front().second;
          map_sizes.pop_front();
        }
        // Trimmed here, every cycle, so that after a gap in the returns it does not reach back
        // into the reference.
        while (!recent.empty() && recent.front().first < t - cfg.registration.window_s)
          recent.pop_front();
        if (t >= next_registration_t - 1e-9 && reference > 0) {
          next_registration_t = t + cfg.registration.every_s;
          // At most 100 of the window's points, evenly spread (a second of samples at 100 Hz):
          // the fit has 3 unknowns, and the neighbour searches are the cost.
          constexpr std::size_t kMaxPoints = 100;
          const std::size_t stride =
              std::max<std::size_t>(1, (recent.size() + kMaxPoints - 1) / kMaxPoints);
          std::vector<Eigen::Vector3d> window;
          window.reserve(kMaxPoints);
          for (std::size_t i = 0; i < recent.size(); i += stride)
            window.push_back(recent[i].second);
          const mapping::PlanarAlignment a =
              map.alignPlanar(window, reference, cfg.registration.align);
          if (a.judged) ++reg_attempts;
          if (a.valid) {
            step = a.correction;
            T_map_odom = a.correction * T_map_odom;
            for (auto& r : recent) r.second = a.correction * r.second;
            map_ctl.correctFrame(a.correction);
            // The latest sample stays as the map holds it (and as the log writes it); the
            // correction places the next one. The controller's copies move by `step` below,
            // after this cycle's query, which is made in the frame before.
            ++reg_updates;
            reg_before_sum += a.rms_before_m;
            reg_after_sum += a.rms_after_m;
          }
        }
      }
      const double z_target = home_z_world + plan.zOffset(t);
      z_target_now = z_target;
      z_asked_lo = std::min(z_asked_lo, z_target);
      z_asked_hi = std::max(z_asked_hi, z_target);
      // Recent points only, of the current frame: older ones carry the odometry's drift since
      // (map.max_age_s), and those measured up to the last step are in the frame before it.
      const double max_age = cfg.map_control.max_age_s;
      const double inf = std::numeric_limits<double>::infinity();
      const double newer_than =
          std::max(std::isinf(frame_moved_t) ? -inf : std::nextafter(frame_moved_t, inf),
                   max_age > 0.0 ? t - max_age : -inf);
      local = ctl_point ? map.query(*ctl_point, *ctl_origin, newer_than) : mapping::LocalSurface{};
      // A step taken this cycle: the query above was made in the frame before, among the points
      // of that frame; the controller works in the frame the goal goes out in, so the point, this
      // cycle's hits and the plane move by the step, and the frame's points start after now.
      if (step) {
        frame_moved_t = t;
        if (ctl_point) *ctl_point = *step * *ctl_point;
        if (ctl_origin) *ctl_origin = *step * *ctl_origin;
        for (Eigen::Vector3d& q : cycle_points) q = *step * q;
        if (local.valid) {
          local.normal_world = step->linear() * local.normal_world;
          local.centroid_world = *step * local.centroid_world;
          local.plane << local.normal_world, -local.normal_world.dot(local.centroid_world);
        }
        local.line_normal_world = step->linear() * local.line_normal_world;
      }
      yaw_map_odom = std::atan2(T_map_odom.linear()(1, 0), T_map_odom.linear()(0, 0));
      const bool lost = map_mode && point_W && t > last_return_t &&
                        t - last_return_t >= cfg.map_control.search_after_s - 1e-9;
      // The beam's heading in the platform frame, where the paper's filters run.
      const auto heading = [&](const Eigen::Vector3d& beam_world) {
        const Eigen::Vector3d b = T_map_odom.linear().transpose() * beam_world;
        return wrapAngle(std::atan2(b.y(), b.x()) - odometry.pose().theta);
      };
      // No return for 0.1 s (a cycle of the paper's 10 Hz), where the last cycle had one, may be
      // the beam run off a convex edge: the map controller turns it about the edge
      // (MapController::startEdgeTurn) at once, instead of searching after map.search_after_s from
      // the hand the platform has carried on. The turn ends with returns from the face beyond, or
      // from the face left (there was no edge), or in the search. It is decided before the
      // paper's filters run, so that they start from the beam the cycle keeps.
      const double gap_s = t - last_return_t;
      const bool gap_starts = gap_s >= kEdgeGap_s - 1e-9 && last_gap_s < kEdgeGap_s - 1e-9;
      last_gap_s = gap_s;
      if (turning_at_edge && lost) {
        map_ctl.abandonEdgeTurn();
        turning_at_edge = false;
      } else if (turning_at_edge) {
        const control::EdgeTurnEnd end = map_ctl.finishEdgeTurn(
            cycle_points, local.valid ? &local.normal_world : nullptr,
            !local.valid && local.line_valid ? &local.line_normal_world : nullptr);
        turning_at_edge = end == control::EdgeTurnEnd::Turning;
        if (end == control::EdgeTurnEnd::NoEdge) controller.align(heading(map_ctl.beamTarget()));
      }
      // Only where the platform's plan drives on at speed through the next second, the time a
      // turn takes, since its motion carries the hand round the edge: at an arc's end it slows,
      // stops and turns back, and there the search's aim holds the beam on a wall's end for the
      // way back (turned about the concave wall's ends, the beam met their end faces and was 2 cm
      // off D_g when the platform came back: stand-off RMS 0.41 -> 0.88 mm). The plan is sampled
      // every 0.25 s: a turnaround keeps the speed below half for longer.
      if (map_mode && !lost && !turning_at_edge && gap_starts && point_W && origin_W) {
        bool driving = true;
        for (double ahead = 0.0; ahead <= 1.0 + 1e-9; ahead += 0.25) {
          const Twist2 v = plan.at(t + ahead).twist_body;
          driving = driving && std::hypot(v.vx, v.vy) >= 0.5 * cfg.trajectory.speed_mps;
        }
        if (driving) turning_at_edge = map_ctl.startEdgeTurn((*point_W - *origin_W).normalized());
      }
      // Where the map has no plane but a level scan line (one pass at one height), its normal
      // across the line replaces the paper's fit of the last M samples: it is fitted to the
      // neighbours within twice map.normal_radius_m in space, which on paper_barrel hold 45 hits
      // as it drives against the fit's 10, and the hits' scatter from the arm's compliance averages
      // out (the normal's high-frequency scatter 4.0 -> 1.3 deg). The paper's filters and goal then
      // run on it.
      const bool scan_line = map_mode && !lost && !local.valid && local.line_valid;
      std::optional<double> psi;
      if (scan_line)
        psi = std::atan2(-local.line_normal_world.y(), -local.line_normal_world.x()) - yaw_map_odom;
      // Through the paper's mu, but the map's rate bound: the map's normal may turn as fast as the
      // map mode's own cycles turn the beam. With the paper's 0.01 rad a cycle it could not follow
      // a flat face as the platform turns about the object (the face's normal turns 0.015 rad a
      // cycle in the platform's frame, where the paper's filters run): on the box the beam fell
      // 20 deg behind the map's normal along each face and left it at a grazing angle.
      out = controller.update(
          odometry.pose(), psi,
          scan_line ? std::optional<double>(cfg.map_control.delta_rad) : std::nullopt);
      source = !out.normal_updated ? kSourceHold : scan_line ? kSourceMapLine : kSourceLineFit;
      // The arm seen from the map frame (the odometry frame when registration is off).
      const Eigen::Isometry3d T_arm_W =
          (T_map_odom * toIsometry(odometry.pose()) * T_platform_arm).inverse();
      if (!lost) search_hand_arm.reset();
      if (map_mode && !lost && cycle_returns > 0)
        map_ctl.observeStandoff(cycle_error_sum / cycle_returns);
      cycle_error_sum = 0.0;
      cycle_returns = 0;
      if (lost) {
        // Held at a world pose, the goal would be carried out of reach by the platform with the
        // beam still aimed past the edge it ran off: the hand rides with the platform instead,
        // from where it is measured, and the beam aims behind the last hit
        // (MapController::search). Its height is held too: a pass change or the raster waits
        // until returns resume.
        if (!search_hand_arm) search_hand_arm = T_arm_hand_meas.translation();
        const control::MapGoal g = map_ctl.search(T_arm_W.inverse() * *search_hand_arm);
        T_goal = handGoalFrame(*search_hand_arm, T_arm_W.linear() * g.beam_world);
        source = kSourceSearch;
        // The paper's filters, which give the fall-back its yaw when returns resume, restart from
        // the search's beam (platform frame) instead of turning back towards the face it left.
        controller.reset(heading(g.beam_world));
      } else if (turning_at_edge) {
        // The goal in the world, like the map's: the turn is about a point on the object.
        const control::MapGoal g =
            map_ctl.edgeTurn(T_arm_W.inverse() * T_arm_hand_meas.translation());
        T_goal = handGoalFrame(T_arm_W * g.hand_world, T_arm_W.linear() * g.beam_world);
        source = kSourceEdgeTurn;
        controller.reset(heading(g.beam_world));
      } else if (map_mode && local.valid) {
        // The map knows the surface around the point: aim along its normal, in 3-D.
        const control::MapGoal g = map_ctl.update(mapEstimate(local, *ctl_point), z_target);
        T_goal = handGoalFrame(T_arm_W * g.hand_world, T_arm_W.linear() * g.beam_world);
        source = kSourceMap;
        // A fall-back cycle after this one turns from where the beam points: the paper's filters,
        // left to themselves, lag a flat face's normal as the platform turns (see the scan line's
        // rate bound above) and pulled the beam 20 deg back off the box's faces whenever the map
        // had no plane for a cycle (box, seeds 1-12: stand-off RMS 13.2 -> 12.5 mm).
        controller.align(heading(g.beam_world));
      } else if (map_mode && point_W && out.has_goal) {
        // The map cannot answer here yet: the paper's line fit steers the yaw (logged as such).
        const control::MapGoal g = map_ctl.fallBack(
            *ctl_point, odometry.pose().theta + yaw_map_odom + out.theta_c, z_target, cycle_points);
        T_goal = handGoalFrame(T_arm_W * g.hand_world, T_arm_W.linear() * g.beam_world);
      } else if (out.has_goal) {
        // The paper's controller: eqs. (11)-(12) in the plane, the hand at the wanted height.
        const Pose2 goal_arm = paper::handInArm(out.goal_platform, B);
        T_goal = robot::ArmKinematics::handFrame(goal_arm, z_target - cfg.robot.arm_base_height_m);
      }
      cycle_points.clear();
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
      // The beam columns only on the tick the sensor measured, so a log faster than the sensor
      // does not repeat a sample for replay.
      const bool sensed = fresh && control::Clock::due(n, div_sensor);
      const Eigen::Vector3d beam_dir =
          sensed ? Eigen::Vector3d((*point_W - *origin_W).normalized()) : Eigen::Vector3d::Zero();
      // The map's plane normal, or on a scan line's cycle the normal across the line that fed
      // the filters; nan where the map gave neither.
      const Eigen::Vector3d map_normal = local.valid ? local.normal_world
                                         : source == kSourceMapLine
                                             ? local.line_normal_world
                                             : Eigen::Vector3d::Constant(kNaN);
      result.log.addRow({t,
                         ref.pose_world.x,
                         ref.pose_world.y,
                         ref.pose_world.theta,
                         odo.x,
                         odo.y,
                         odo.theta,
                         truth.x,
                         truth.y,
                         truth.theta,
                         out.has_goal ? out.goal_platform.x : kNaN,
                         out.has_goal ? out.goal_platform.y : kNaN,
                         hand_meas.x,
                         hand_meas.y,
                         hand_meas.theta,
                         hand_true.x,
                         hand_true.y,
                         hand_true.theta,
                         D,
                         true_D,
                         fresh ? last_world_point.x() : kNaN,
                         fresh ? last_world_point.y() : kNaN,
                         true_xs,
                         true_ys,
                         out.theta_s,
                         out.theta_g,
                         out.theta_c,
                         true_theta_s,
                         out.normal_updated ? 1.0 : 0.0,
                         fresh ? point_W->z() : kNaN,
                         reading.true_hit ? reading.true_hit->point_world.z() : kNaN,
                         cfg.robot.arm_base_height_m + T_goal.translation().z(),
                         robot::ArmKinematics::planar(T_goal).theta,
                         map_normal.x(),
                         map_normal.y(),
                         map_normal.z(),
                         static_cast<double>(local.support),
                         source,
                         static_cast<double>(plan.pass(t)),
                         sensed ? origin_W->x() : kNaN,
                         sensed ? origin_W->y() : kNaN,
                         sensed ? origin_W->z() : kNaN,
                         sensed ? beam_dir.x() : kNaN,
                         sensed ? beam_dir.y() : kNaN,
                         sensed ? beam_dir.z() : kNaN,
                         map_ctl.rangeTrim()});
      const double goal_theta_b = robot::ArmKinematics::planar(T_goal).theta;
      series.addCycle(out, true_theta_s, goal_theta_b, hand_meas.theta, truth, odo);
      if (source == kSourceSearch) ++search_cycles;
      if (source == kSourceEdgeTurn) ++edge_turn_cycles;
      if (local.valid && reading.true_hit)
        series.addMapNormal(local.normal_world, reading.true_hit->normal_world,
                            odo.theta + yaw_map_odom, truth.theta, source == kSourceMap);
      else if (source == kSourceMapLine && reading.true_hit)
        series.addMapNormal(local.line_normal_world, reading.true_hit->normal_world,
                            odo.theta + yaw_map_odom, truth.theta, true, true);
    }
    if (control::Clock::due(n, div_ik))
      setpoint = ik.step(drive.encoderJoints(), T_goal, div_ik * dt);

    // Then the physics advances one tick.
    platform.step(dt, rng_platform);
    drive.step(dt, setpoint, rng_arm);
    if (progress && n % progress_every == 0 && ticks > 0)
      progress(static_cast<double>(n) / static_cast<double>(ticks));
  }
  if (progress) progress(1.0);

  if (series.samples() == 0) {
    throw std::runtime_error(
        fmt::format("the sensor never saw the surface: no valid range reading in {:g} s (check "
                    "object.position_m, robot.start and sensor.max_range_m)",
                    duration));
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  result.metrics = series.finish(cfg, duration, wall);
  result.metrics.z_asked_lo_m = z_asked_lo;
  result.metrics.z_asked_hi_m = z_asked_hi;
  const mapping::MapStats stats = map.stats();
  result.metrics.map_points = static_cast<int>(map.size());
  result.metrics.map_refused = static_cast<int>(stats.refused_nonfinite + stats.refused_range);
  result.metrics.registration_updates = reg_updates;
  result.metrics.registration_attempts = reg_attempts;
  result.metrics.map_search_cycles = search_cycles;
  result.metrics.map_edge_turn_cycles = edge_turn_cycles;
  if (reg_updates > 0) {
    // Where the robot ends: how far the map frame has moved from odometry there.
    const Eigen::Vector3d robot = toIsometry(odometry.pose()).translation();
    result.metrics.registration_shift_m = (T_map_odom * robot - robot).head<2>().norm();
    result.metrics.registration_yaw_deg =
        std::atan2(T_map_odom.linear()(1, 0), T_map_odom.linear()(0, 0)) * 180.0 / kPi;
    result.metrics.registration_rms_before_m = reg_before_sum / reg_updates;
    result.metrics.registration_rms_after_m = reg_after_sum / reg_updates;
  }
  result.metrics.mesh_file_farthest_m = file_farthest;
  for (const Eigen::Vector3d& p : swept) {
    result.metrics.farthest_hit_m =
        std::max(result.metrics.farthest_hit_m, p.cwiseAbs().maxCoeff());
    result.metrics.z_hit_lo_m = std::min(result.metrics.z_hit_lo_m, p.z());
    result.metrics.z_hit_hi_m = std::max(result.metrics.z_hit_hi_m, p.z());
  }
  result.map = std::make_shared<mapping::SurfaceMap>(std::move(map));
  result.swept_world = std::move(swept);
  result.swept_measured = initial_points;
  result.section_csv = sectionCsv(mesh, series.meanHitHeight());
  result.truth_world = mesh;
  return result;
}

std::string run(const io::ScenarioConfig& config, const std::string& out_dir, bool overwrite,
                const Progress& progress, const Stage& stage) {
  const auto say = [&stage](const std::string& what) {
    if (stage) stage(what);
  };
  io::validate(config);
  // The files the run reads: a --force onto a folder holding one of them must not delete it.
  std::vector<std::string> inputs = {config.source_path};
  for (const std::string* p : {&config.object.mesh, &config.robot.urdf, &config.map_initial_points,
                               &config.map_initial_octree, &config.map_initial_swept})
    if (!p->empty()) inputs.push_back(io::resolvePath(config, *p));
  io::RunFolder folder(out_dir, overwrite, inputs);
  const RunResult r = simulate(config, progress);
  // The map mode is judged against the paper's controller on the same scenario and seed.
  std::optional<Metrics> paper;
  if (config.mode != "paper") {
    say("the same run under the paper's controller, to compare");
    io::ScenarioConfig pc = config;
    pc.mode = "paper";
    paper = simulate(pc).metrics;
  }
  folder.write("config.yaml", io::toYaml(config));
  folder.write("log.csv", r.log.str());
  folder.write("section.csv", r.section_csv);
  say("the map's normals, " + std::to_string(r.map->size()) + " points");
  r.map->estimateNormals();
  if (config.reconstruction.enabled && r.map->size() > 0)
    say("reconstructing (" + config.reconstruction.method + ") and scoring against the truth");
  const SurfaceProducts products =
      makeSurfaceProducts(*r.map, config, &r.truth_world, &r.swept_world, r.swept_measured);
  say("writing the run folder and figures");
  folder.write("metrics.json",
               metricsJson(config, r.metrics, paper,
                           products.attempted ? surfaceProductsJson(products, config) : "",
                           objectJson(config, r.truth_world)));
  r.map->savePly(folder.path("points.ply"));
  r.map->savePcd(folder.path("points.pcd"));
  // The true hits, one per map point, for a run that continues this one; only where every mark
  // is a true hit, so that a continuation of a continuation never takes measured points for them.
  const bool swept_file = r.swept_measured == 0;
  if (swept_file) mapping::savePointsPly(r.swept_world, folder.path("swept.ply"));
  const std::vector<std::string> meshes = writeSurfaceProducts(products, config, folder);
  r.map->saveOctree(folder.path("map.bt"));
  const io::PlotResult plots = io::renderFigures(
      folder.path(""), io::paperFigures(config.controller.D_g_m, r.metrics.simulated_s));
  std::string text = summary(config, r.metrics, paper) + surfaceProductsSummary(products);
  folder.commit();
  text += "wrote " + folder.shownPath() +
          "/: config.yaml log.csv metrics.json points.ply points.pcd" +
          (swept_file ? " swept.ply" : "") + " map.bt section.csv";
  for (const auto& f : meshes) text += " " + f;
  for (const auto& f : plots.written) text += " " + f;
  text += "\n";
  if (!plots.warning.empty()) text += "warning: " + plots.warning + "\n";
  return text;
}

}  // namespace surfmap::session
