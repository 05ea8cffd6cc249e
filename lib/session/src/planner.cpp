#include "surfmap/session/planner.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <stdexcept>

#include "session_internal.hpp"
#include "surfmap/geometry/paper.hpp"
#include "surfmap/scene/mesh.hpp"
#include "surfmap/scene/scene.hpp"

namespace surfmap::session {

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
  for (int k = 0; k < 8; ++k) {
    const double heading = k * kPi / 4.0;  // beam direction, from outside towards the axis
    const Eigen::Vector3d dir(std::cos(heading), std::sin(heading), 0.0);
    const Eigen::Vector3d from = Eigen::Vector3d(axis.x(), axis.y(), z) - far * dir;
    const auto hit = world.raycast(from, dir, 2.0 * far);
    if (!hit || std::abs(hit->normal_world.dot(dir)) < 0.5) continue;  // too oblique to start on
    // Hand D_g + L before the hit along the beam; the platform places it there at home.
    const Eigen::Vector2d hand =
        hit->point_world.head<2>() - (c.controller.D_g_m + c.sensor.length_m) * dir.head<2>();
    const Pose2 hand_p = paper::handInPlatform(c.robot.home_arm, c.controller.B_m);
    const double phi = heading - hand_p.theta;
    const Eigen::Vector2d offset = Eigen::Rotation2Dd(phi) * Eigen::Vector2d(hand_p.x, hand_p.y);
    c.robot.start_world = {hand.x() - offset.x(), hand.y() - offset.y(), wrapAngle(phi)};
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
    // A surface, not a curve: three passes climbing the mesh, with a z raster between them so the
    // map sees patches, not lines (a single scan line leaves its 3-D normal undetermined).
    const double room = std::max(0.0, std::min(box.max().z(), home_z_world + 0.25) - z);
    c.coverage.passes = 3;
    c.coverage.z_step_m = std::clamp(room / 3.0, 0.0, 0.08);
    c.coverage.raster_amplitude_m = 0.02;
    c.coverage.raster_period_s = 0.6;
    c.map.normal_radius_m = 0.02;
    return c;
  }
  throw std::runtime_error("no side of the mesh '" + mesh_path + "' faces the sensor at height " +
                           std::to_string(z) + " m");
}

}  // namespace surfmap::session
