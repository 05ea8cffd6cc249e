#include "surfmap/session/planner.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <stdexcept>

#include "session_internal.hpp"
#include "surfmap/geometry/paper.hpp"
#include "surfmap/robot/arm.hpp"
#include "surfmap/scene/mesh.hpp"
#include "surfmap/scene/scene.hpp"

namespace surfmap::session {
namespace {

// Whether the arm, on the platform at `platform`, can put the hand at `hand_world` with the beam
// along `beam_world` (hand z as close to up as the beam allows, as the session sends it).
// `seed` is the IK's start and, when reachable, becomes the solution (the next height starts
// there).
bool reachable(const io::ScenarioConfig& c, const robot::ArmIk& ik, const Pose2& platform,
               const Eigen::Vector3d& hand_world, const Eigen::Vector3d& beam_world,
               Eigen::VectorXd& seed) {
  const Eigen::Isometry3d T_world_arm =
      toIsometry(platform) *
      Eigen::Translation3d(c.controller.B_m, 0.0, c.robot.arm_base_height_m) *
      Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d x = beam_world.normalized();
  Eigen::Vector3d z = Eigen::Vector3d::UnitZ() - x.z() * x;
  if (z.norm() < 1e-6) return false;  // beam straight up or down: never planned for
  z.normalize();
  Eigen::Isometry3d T_world_hand = Eigen::Isometry3d::Identity();
  T_world_hand.linear().col(0) = x;
  T_world_hand.linear().col(1) = z.cross(x);
  T_world_hand.linear().col(2) = z;
  T_world_hand.translation() = hand_world;
  const robot::IkResult r = ik.solve(seed, T_world_arm.inverse() * T_world_hand, 600);
  const bool ok = r.converged || (r.position_error_m < 5e-4 && r.orientation_error_rad < 5e-3);
  if (ok) seed = r.q;
  return ok;
}

}  // namespace

io::ScenarioConfig planForMesh(const std::string& mesh_path, const io::ScenarioConfig& base) {
  io::ScenarioConfig c = base;
  c.object.mesh = std::filesystem::absolute(mesh_path).lexically_normal().string();
  c.name = std::filesystem::path(mesh_path).stem().string();
  c.mode = "map";
  const scene::TriangleMesh mesh =
      scene::transformed(scene::loadMesh(c.object.mesh), c.object.scale, objectPose(c.object));
  const scene::Scene world(mesh);
  const Eigen::AlignedBox3d box = world.bounds();
  const Eigen::Vector2d axis = box.center().head<2>();

  // The beam at mid-height, within what the arm reaches comfortably about its home height.
  const double home_z_world = c.robot.arm_base_height_m + c.robot.home_z_m;
  const double z = std::clamp(box.center().z(), home_z_world - 0.25, home_z_world + 0.25);
  if (z < box.min().z() || z > box.max().z())
    throw std::runtime_error(
        "the mesh '" + mesh_path + "' lies outside the heights the arm reaches (" +
        std::to_string(home_z_world - 0.25) + " to " + std::to_string(home_z_world + 0.25) + " m)");
  c.robot.home_z_m = z - c.robot.arm_base_height_m;

  // Look at the mesh from the first of eight directions whose beam meets a surface.
  const double far = box.diagonal().norm() + 1.0;
  const robot::ArmKinematics kin({io::resolvePath(c, c.robot.urdf), "arm_base", "hand"});
  const robot::ArmIk ik(kin, c.ik);
  const double standoff = c.controller.D_g_m + c.sensor.length_m;
  for (int k = 0; k < 8; ++k) {
    const double heading = k * kPi / 4.0;  // beam direction, from outside towards the axis
    const Eigen::Vector3d dir(std::cos(heading), std::sin(heading), 0.0);
    auto hitAt = [&](double h) {
      const Eigen::Vector3d from = Eigen::Vector3d(axis.x(), axis.y(), h) - far * dir;
      auto hit = world.raycast(from, dir, 2.0 * far);
      if (hit && std::abs(hit->normal_world.dot(dir)) < 0.5) hit.reset();  // too oblique
      return hit;
    };
    // The platform placed so that the level beam at height h meets the surface at D_g at home.
    auto placeAt = [&](double h) {
      const auto hit = hitAt(h);
      if (!hit) return false;
      c.robot.home_z_m = h - c.robot.arm_base_height_m;
      const Eigen::Vector2d hand = hit->point_world.head<2>() - standoff * dir.head<2>();
      const Pose2 hand_p = paper::handInPlatform(c.robot.home_arm, c.controller.B_m);
      const double phi = heading - hand_p.theta;
      const Eigen::Vector2d offset = Eigen::Rotation2Dd(phi) * Eigen::Vector2d(hand_p.x, hand_p.y);
      c.robot.start_world = {hand.x() - offset.x(), hand.y() - offset.y(), wrapAngle(phi)};
      return true;
    };
    if (!placeAt(z)) continue;
    // A surface, not a curve: three passes climbing the mesh, with a z raster between them so the
    // map sees patches, not lines (a single scan line leaves its 3-D normal undetermined). The
    // band they cover is where, seen from the start, the surface faces the beam and the arm can
    // hold the sensor at D_g along its normal: a bowl's outside faces down, so the hand goes
    // below the hit and the arm's lowest reach sets the bottom of the band, not the hit's. The
    // raster stays inside the band, so it does not run off a rim.
    auto usable = [&](double h, Eigen::VectorXd& seed) {
      const auto hit = hitAt(h);
      if (!hit) return false;
      const Eigen::Vector3d n = hit->normal_world.normalized();  // out of the material
      return reachable(c, ik, c.robot.start_world, hit->point_world + standoff * n, -n, seed);
    };
    constexpr double kStep = 0.005;  // the band is searched in 5 mm steps
    const double top = std::min(box.max().z(), home_z_world + 0.25);
    double lo = z, hi = z;
    bool any = false;
    for (double h = z; h <= top && !any; h += kStep) {  // the lowest usable height from z up
      Eigen::VectorXd seed = robot::ArmKinematics::homeJoints();
      if (usable(h, seed)) {
        any = true;
        lo = hi = h;
        Eigen::VectorXd up = seed;
        while (hi + kStep <= top && usable(hi + kStep, up)) hi += kStep;
        while (h == z && lo - kStep >= box.min().z() && usable(lo - kStep, seed)) lo -= kStep;
      }
    }
    double amplitude = 0.02, first = z, room = 0.0;
    if (any) {
      // 1 cm kept clear at each end for what the plan cannot see: slip, lag, the arm's jitter.
      constexpr double kMargin = 0.01;
      if (hi - lo > 4.0 * kMargin) {
        lo += kMargin;
        hi -= kMargin;
      }
      amplitude = std::clamp(0.25 * (hi - lo), 0.005, 0.02);
      first = std::clamp(z, lo + amplitude, std::max(lo + amplitude, hi - amplitude));
      room = std::max(0.0, hi - amplitude - first);
      if (first != z && !placeAt(first)) placeAt(z);
    }
    c.trajectory.center_m = axis;
    c.trajectory.sweep_deg = 360.0;
    c.trajectory.return_to_start = false;
    // The fastest wheel is the one farthest from the axis; keep it at 80 % of its limit.
    double r_max = 0.0;
    for (const auto& w : c.platform.wheel_positions_m)
      r_max = std::max(r_max, (transformPoint(c.robot.start_world, w) - axis).norm());
    const double r_origin =
        std::hypot(c.robot.start_world.x - axis.x(), c.robot.start_world.y - axis.y());
    c.trajectory.speed_mps =
        std::min(c.trajectory.speed_mps, 0.8 * c.platform.max_wheel_speed_mps * r_origin / r_max);
    c.coverage.passes = 3;
    c.coverage.z_step_m = std::clamp(room / 2.0, 0.0, 0.08);
    c.coverage.raster_amplitude_m = amplitude;
    c.coverage.raster_period_s = 0.6;
    c.map.normal_radius_m = 0.02;
    return c;
  }
  throw std::runtime_error("no side of the mesh '" + mesh_path + "' faces the sensor at height " +
                           std::to_string(z) + " m");
}

}  // namespace surfmap::session
