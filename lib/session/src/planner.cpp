#include "surfmap/session/planner.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <vector>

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
  const double up = beam_world.normalized().z();
  if (1.0 - up * up < 1e-12) return false;  // beam straight up or down: never planned for
  const Eigen::Isometry3d T_world_arm = toIsometry(platform) * platformToArm(c);
  const robot::IkResult r =
      ik.solve(seed, T_world_arm.inverse() * handGoalFrame(hand_world, beam_world), 600);
  const bool ok = r.converged || (r.position_error_m < 5e-4 && r.orientation_error_rad < 5e-3);
  if (ok) seed = r.q;
  return ok;
}

Eigen::Vector2d unit(double angle) { return {std::cos(angle), std::sin(angle)}; }

// A level beam: from `origin` (x, y) along `dir` (unit), at any height.
struct LevelRay {
  Eigen::Vector2d origin, dir;
};

// The first hit of the level ray at height h within `range`, or none when there is none, or it
// is the back of a face (the sensor returns nothing from a face's back: a single-sheet mesh is
// seen from the side its normals point to), or, with `followable`, the surface there is too
// oblique to the beam (more than 60 degrees off it) to follow.
std::optional<scene::RayHit> levelHit(const scene::Scene& world, const LevelRay& ray, double h,
                                      double range, bool followable = true) {
  const Eigen::Vector3d dir(ray.dir.x(), ray.dir.y(), 0.0);
  auto hit = world.raycast(Eigen::Vector3d(ray.origin.x(), ray.origin.y(), h), dir, range);
  if (hit && hit->normal_world.dot(dir) > (followable ? -0.5 : 0.0)) hit.reset();
  return hit;
}

// Where the platform drives: turning rigidly about `center`, starting with the beam along
// `start`, through `sweep_deg` (counter-clockwise), and back when `back`.
struct Path {
  Eigen::Vector2d center;
  LevelRay start;
  double sweep_deg = 360.0;
  bool back = false;
  // How fast the surface normal at the beam turns in the world, per radian the platform turns
  // about the centre: 1 on a drum about its axis, 0 on a flat face, far more on a wavy wall.
  double normal_turn = 1.0;
};

// The 90th percentile over [a0, a1] of |d(normal heading) / d(azimuth)|, from the hits every `da`
// differenced over `window` (so a mesh's facets do not count as turns). A percentile, not the
// largest, so that a box's corners, which no controller follows smoothly, do not set the speed.
template <typename HitAt>
double normalTurn(const HitAt& hitAt, double a0, double a1, double da, double window) {
  std::vector<std::pair<double, double>> headings;  // azimuth, the normal's heading
  for (double a = a0; a <= a1 + 1e-12; a += da)
    if (const auto hit = hitAt(a))
      headings.emplace_back(a, std::atan2(hit->normal_world.y(), hit->normal_world.x()));
  std::vector<double> rates;
  for (std::size_t i = 0, j = 0; i < headings.size(); ++i) {
    while (j < headings.size() && headings[j].first - headings[i].first < window) ++j;
    if (j == headings.size()) break;
    rates.push_back(std::abs(wrapAngle(headings[j].second - headings[i].second)) /
                    (headings[j].first - headings[i].first));
  }
  if (rates.empty()) return 1.0;
  const auto k = rates.begin() + static_cast<std::ptrdiff_t>(0.9 * (rates.size() - 1));
  std::nth_element(rates.begin(), k, rates.end());
  return *k;
}

// An object that a level ray from every side meets before its vertical axis, on a face turned
// away from the axis, and at nearly the same distance from it all round (a drum, a sphere, a
// bowl, a box not far from square), is circled once about that axis. A wall or a shell is not:
// from some side the ray passes the axis, through an opening, or meets a face that looks towards
// it; and a long box or a wall's slab, though closed, keeps a circle's sensor far from its long
// sides.
bool closedAround(const scene::Scene& world, const Eigen::Vector2d& axis, double z, double far) {
  // How much the distance from the axis may change round the circle: what the arm absorbs. The
  // committed box (0.6 x 0.4 m: 0.16 m) is followed within +-20 % of D_g 98 % of the time.
  constexpr double kMaxRadialSpread = 0.25;
  constexpr int kAround = 72;  // every 5 degrees
  double r_min = far, r_max = 0.0;
  for (int k = 0; k < kAround; ++k) {
    const Eigen::Vector2d dir = unit(2.0 * kPi * k / kAround);
    const auto hit = levelHit(world, {axis - far * dir, dir}, z, 2.0 * far, false);
    if (!hit || hit->distance_m >= far) return false;
    const Eigen::Vector2d out = hit->point_world.head<2>() - axis;
    if (hit->normal_world.head<2>().dot(out) <= 0.0) return false;
    r_min = std::min(r_min, out.norm());
    r_max = std::max(r_max, out.norm());
  }
  return r_max - r_min <= kMaxRadialSpread;
}

// An open object (a wall, a shell) is followed along one face, out and back. The face is the
// longest one that a level view from one of 16 directions sees; a circle fitted to
// it gives the arc's centre (a face flatter than a 10 m radius is followed along a 10 m arc, which
// is straight to within 18 mm over 1.2 m, or a longer one for a face over 2 m long), and the arc
// runs along the circle for as long as the beam meets that face near it.
Path arcAlongOneFace(const scene::Scene& world, const Eigen::AlignedBox3d& box, double z,
                     double far, const std::string& mesh_path) {
  const Eigen::Vector2d axis = box.center().head<2>();
  const double half = 0.5 * box.diagonal().head<2>().norm();
  constexpr double kStep = 0.005;  // faces are sampled every 5 mm
  std::vector<Eigen::Vector2d> points, normals;
  for (int k = 0; k < 16; ++k) {
    const Eigen::Vector2d dir = unit(k * kPi / 8.0);
    const Eigen::Vector2d across(-dir.y(), dir.x());
    // The view's longest run of neighbouring hits whose normal turns by under 20 degrees from one
    // to the next and whose depth along the view steps by under 2 cm (a face inclined by less
    // than 76 degrees to it): one face, not two faces meeting at an edge (a box seen across its
    // corner), nor parallel faces at different depths (an L-shaped block's two fronts, an object
    // behind another), which the circle fit below would bend into one.
    std::vector<Eigen::Vector2d> p, n;
    double last_depth = 0.0;
    auto keep = [&] {
      if (p.size() > points.size()) {
        points = p;
        normals = n;
      }
      p.clear();
      n.clear();
    };
    for (double s = -half; s <= half; s += kStep) {
      const auto hit = levelHit(world, {axis + s * across - far * dir, dir}, z, 2.0 * far);
      if (!hit) {
        keep();
        continue;
      }
      const Eigen::Vector2d normal = hit->normal_world.head<2>().normalized();
      const double depth = (hit->point_world.head<2>() - axis).dot(dir);
      if (!n.empty() && (n.back().dot(normal) < std::cos(20.0 * kPi / 180.0) ||
                         std::abs(depth - last_depth) > 4.0 * kStep))
        keep();
      last_depth = depth;
      p.push_back(hit->point_world.head<2>());
      n.push_back(normal);
    }
    keep();
  }
  if (points.size() < 3)
    throw std::runtime_error(
        fmt::format("no side of the mesh '{}' faces a level sensor at z {:.3f} m (if it is closed, "
                    "its faces may be wound inside out: their normals point in)",
                    mesh_path, z));

  // Kasa's algebraic circle fit: x^2 + y^2 + a x + b y + c = 0 in the least-squares sense.
  Eigen::MatrixXd A(points.size(), 3);
  Eigen::VectorXd rhs(points.size());
  Eigen::Vector2d mean_p = Eigen::Vector2d::Zero(), mean_n = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector2d q = points[i] - axis;  // centred, for conditioning
    A.row(i) << q.x(), q.y(), 1.0;
    rhs(i) = -q.squaredNorm();
    mean_p += points[i];
    mean_n += normals[i];
  }
  mean_p /= static_cast<double>(points.size());
  mean_n.normalize();
  const Eigen::Vector3d abc = A.colPivHouseholderQr().solve(rhs);
  Eigen::Vector2d center = axis - 0.5 * abc.head<2>();
  double radius = std::sqrt(0.25 * abc.head<2>().squaredNorm() - abc(2));
  // The algebraic fit draws a small circle through a nearly straight face, so it is kept only
  // when its points lie closer to it than to their least-squares line.
  double circle_ss = 0.0, outward = 0.0;
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector2d r = points[i] - center;
    circle_ss += std::pow(r.norm() - radius, 2);
    outward += normals[i].dot(r.normalized());  // normals pointing away from the centre: convex
    scatter += (points[i] - mean_p) * (points[i] - mean_p).transpose();
  }
  const double line_ss = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(scatter).eigenvalues()(0);
  constexpr double kMaxRadius = 10.0;
  bool convex = outward > 0.0;
  if (!std::isfinite(radius) || radius > kMaxRadius || !(circle_ss < line_ss)) {
    // A 10 m arc departs from a straight face by 6 cm (the beam's tolerance below) 1.1 m either
    // side of its middle: a face longer than 2 m gets the radius at which the arc stays within
    // 5 cm of it over its whole length (a 5 m wall: 62.5 m), so that it is followed end to end.
    const Eigen::Vector2d along(-mean_n.y(), mean_n.x());
    double lo_s = HUGE_VAL, hi_s = -HUGE_VAL;
    for (const Eigen::Vector2d& q : points) {
      lo_s = std::min(lo_s, (q - mean_p).dot(along));
      hi_s = std::max(hi_s, (q - mean_p).dot(along));
    }
    const double half_length = 0.5 * (hi_s - lo_s);
    radius = std::max(kMaxRadius, half_length * half_length / (2.0 * 0.05));
    center = mean_p - radius * mean_n;
    convex = true;
  }

  // The beam at azimuth a about the centre: from outside towards the centre on a convex face, from
  // the centre outwards on a concave one. It counts while it meets the face within 6 cm of the
  // circle (a wavy wall's waves, a flat face's departure from its 10 m arc).
  auto rayAt = [&](double a) -> LevelRay {
    const Eigen::Vector2d u = unit(a);
    return convex ? LevelRay{center + (radius + far) * u, -u} : LevelRay{center, u};
  };
  auto onFace = [&](double a) {
    const auto hit = levelHit(world, rayAt(a), z, radius + 2.0 * far);
    // On the near side of the centre (not the far side of a C seen through its opening), and
    // near the circle.
    return hit && (!convex || hit->distance_m < far + radius) &&
           std::abs((hit->point_world.head<2>() - center).norm() - radius) < 0.06;
  };
  const Eigen::Vector2d mid = points[points.size() / 2] - center;
  const double a_mid = std::atan2(mid.y(), mid.x());
  const double da = kStep / radius;
  double lo = a_mid, hi = a_mid;
  while (hi - lo < 2.0 * kPi && onFace(hi + da)) hi += da;
  while (hi - lo < 2.0 * kPi && onFace(lo - da)) lo -= da;
  Path path;
  path.center = center;
  auto hitAt = [&](double a) { return levelHit(world, rayAt(a), z, radius + 2.0 * far); };
  const double window = 0.02 / radius;    // 2 cm of the face
  if (hi - lo >= 2.0 * kPi - 2.0 * da) {  // the face goes all the way round
    path.start = rayAt(a_mid);
    path.normal_turn = normalTurn(hitAt, a_mid, a_mid + 2.0 * kPi, da, window);
    return path;
  }
  // 3 cm of the face kept clear at each end, for slip and the beam's footprint.
  const double margin = 0.03 / radius;
  if ((hi - lo - 2.0 * margin) * radius < 0.05)
    throw std::runtime_error(fmt::format(
        "the face of the mesh '{}' that the sensor sees at z {:.3f} m is under 11 cm wide: too "
        "small to follow",
        mesh_path, z));
  path.start = rayAt(lo + margin);
  path.sweep_deg = (hi - lo - 2.0 * margin) * 180.0 / kPi;
  path.back = true;
  path.normal_turn = normalTurn(hitAt, lo + margin, hi - margin, da, window);
  return path;
}

}  // namespace

std::string describePlan(const io::ScenarioConfig& c) {
  const std::string path =
      c.trajectory.return_to_start
          ? fmt::format("an arc of {:.1f} deg and back", c.trajectory.sweep_deg)
          : (c.trajectory.sweep_deg == 360.0
                 ? std::string("a full circle")
                 : fmt::format("an arc of {:.1f} deg", c.trajectory.sweep_deg));
  std::string out =
      fmt::format("planned: {} about ({:.3f}, {:.3f}) at {:.2f} m/s; ", path,
                  c.trajectory.center_m.x(), c.trajectory.center_m.y(), c.trajectory.speed_mps);
  const double first_z = c.robot.arm_base_height_m + c.robot.home_z_m;
  if (c.coverage.passes == 1)
    out += fmt::format("1 pass at z {:.3f} m", first_z);
  else
    out += fmt::format("{} passes from z {:.3f} m, {:+.3f} m apart", c.coverage.passes, first_z,
                       c.coverage.z_step_m);
  if (c.coverage.raster_amplitude_m > 0.0)
    out += fmt::format(", z raster +-{:.3f} m", c.coverage.raster_amplitude_m);
  return out;
}

io::ScenarioConfig planForMesh(const std::string& mesh_path, const io::ScenarioConfig& base,
                               std::string* notes) {
  io::ScenarioConfig c = base;
  c.object.mesh = std::filesystem::absolute(mesh_path).lexically_normal().string();
  c.name = std::filesystem::path(mesh_path).stem().string();
  c.mode = "map";
  const scene::TriangleMesh mesh =
      scene::transformed(scene::loadMesh(c.object.mesh), c.object.scale, objectPose(c.object));
  // Scaled to nothing (object.scale=1e-300), every face has lost its area: said with the file and
  // the scale, which the scene's own message knows neither of.
  const auto scaled = [&] {
    return c.object.scale == 1.0 ? std::string()
                                 : fmt::format(" at object.scale = {}", c.object.scale);
  };
  std::optional<scene::Scene> built;
  try {
    built.emplace(mesh);
  } catch (const std::exception& e) {
    throw std::runtime_error(fmt::format("the mesh '{}'{}: {}", mesh_path, scaled(), e.what()));
  }
  const scene::Scene& world = *built;
  const Eigen::AlignedBox3d box = world.bounds();
  const Eigen::Vector2d axis = box.center().head<2>();
  // The map's octree spans 2^15 voxels either side of the origin (the session refuses a robot
  // working beyond it); a mesh reaching far past it is most likely in millimetres, and planning
  // round it would take long for nothing.
  const double extent = c.map.resolution_m * 32768.0;
  const double reach = std::max(box.min().cwiseAbs().maxCoeff(), box.max().cwiseAbs().maxCoeff());
  if (reach > 2.0 * extent)
    throw std::runtime_error(fmt::format(
        "the mesh '{}'{} reaches {:.3g} m from the world origin, beyond the map's +-{:.3g} m at "
        "map.resolution_m = {}: {}",
        mesh_path, scaled(), reach, extent, c.map.resolution_m,
        // A voxel so fine that the octree spans less than a room, rather than a mesh far out.
        extent < 10.0 ? "raise map.resolution_m (2 mm spans +-65 m)"
        // An object of a size the map holds, placed far out (a 0.4 m box at 2 km): moved, not
        // shrunk, or object.scale=0.001 would make it 0.4 mm.
        : box.diagonal().norm() < extent
            ? fmt::format("it is {:.3g} m across: place it near the origin with object.position_m",
                          box.diagonal().norm())
        : c.object.scale > 1.0 ? "lower object.scale (a mesh in metres needs none)"
                               : "a mesh in millimetres? --set object.scale=0.001"));

  // A mesh a few millimetres across is most likely in other units (or scaled wrong).
  if (box.diagonal().norm() < 0.01)
    throw std::runtime_error(
        fmt::format("the mesh '{}'{} is {:.3g} mm across: too small to follow; check its units "
                    "(object.scale: a mesh in millimetres needs 0.001, one in metres none)",
                    mesh_path, scaled(), 1e3 * box.diagonal().norm()));
  // A level mesh (a floor tile, a table top) has no side for the level beam to meet, wherever it
  // is placed: said as such, not as a height out of reach or an inside-out mesh.
  if (box.max().z() - box.min().z() < 1e-3)
    throw std::runtime_error(fmt::format(
        "the mesh '{}' is flat and level (all of it within 1 mm of z {:.3f} m): the sensor "
        "follows surfaces from the side, so stand it up and place it (object.rpy_deg=[90, 0, 0], "
        "object.position_m)",
        mesh_path, box.center().z()));
  // The beam at mid-height, within what the arm reaches comfortably about its home height.
  const double home_z_world = c.robot.arm_base_height_m + c.robot.home_z_m;
  const double z = std::clamp(box.center().z(), home_z_world - 0.25, home_z_world + 0.25);
  // A mesh whose middle is out of reach must reach 1 cm into the heights the arm serves: at the
  // very edge the level beam meets only its rim (a flat torus 0 to 0.2 m tall: "no side faces the
  // sensor at z 0.200 m").
  const bool clamped = z != box.center().z();
  if (z < box.min().z() || z > box.max().z() ||
      (clamped && std::min(z - box.min().z(), box.max().z() - z) < 0.01))
    throw std::runtime_error(fmt::format(
        "the mesh '{}' spans z {:.3f} to {:.3f} m, {} the heights the arm reaches ({:.3f} "
        "to {:.3f} m): place it with object.position_m, or check its units (object.scale)",
        mesh_path, box.min().z(), box.max().z(),
        z < box.min().z() || z > box.max().z() ? "outside" : "less than 1 cm into",
        home_z_world - 0.25, home_z_world + 0.25));
  c.robot.home_z_m = z - c.robot.arm_base_height_m;

  const double far = box.diagonal().norm() + 1.0;
  Path path;
  if (closedAround(world, axis, z, far)) {
    path.center = axis;
    auto hitAt = [&](double a) {
      const Eigen::Vector2d u = unit(a);
      return levelHit(world, {axis + far * u, -u}, z, 2.0 * far);
    };
    // The circle starts from -x, or the nearest azimuth (in 1/32 turns) whose hit faces the beam
    // within 10 deg: from an edge (a box turned 45 deg about z) the band below was sized for the
    // sensor held along one face's normal, 45 deg off the beam, and came out at other heights.
    double a0 = kPi;
    for (int k = 0; k <= 16; ++k) {
      bool found = false;
      for (const double a : {kPi + k * kPi / 16.0, kPi - k * kPi / 16.0}) {
        const auto hit = hitAt(a);
        if (hit && hit->normal_world.head<2>().normalized().dot(unit(a)) > std::cos(kPi / 18.0)) {
          a0 = a;
          found = true;
          break;
        }
      }
      if (found) break;
    }
    // From -x exactly as before where that faces the beam (unit(pi) has a y of 1e-16).
    path.start = a0 == kPi
                     ? LevelRay{axis - far * Eigen::Vector2d::UnitX(), Eigen::Vector2d::UnitX()}
                     : LevelRay{axis + far * unit(a0), -unit(a0)};
    // Differenced over 2 cm of the surface, so that a coarse mesh's facets do not count as turns.
    const auto start_hit = hitAt(a0);
    const double r = start_hit ? (start_hit->point_world.head<2>() - axis).norm() : 0.0;
    const double window = std::clamp(0.02 / std::max(r, 1e-3), kPi / 360.0, kPi / 4.0);
    path.normal_turn = normalTurn(hitAt, a0, a0 + 2.0 * kPi, kPi / 360.0, window);
  } else {
    path = arcAlongOneFace(world, box, z, far, mesh_path);
  }
  const double range = (path.start.origin - path.center).norm() + 2.0 * far;
  auto hitAt = [&](double h) { return levelHit(world, path.start, h, range); };

  const robot::ArmKinematics kin({io::resolvePath(c, c.robot.urdf), "arm_base", "hand"});
  checkArmMount(kin, c);
  const robot::ArmIk ik(kin, c.ik);
  const double standoff = c.controller.D_g_m + c.sensor.length_m;
  const double heading = std::atan2(path.start.dir.y(), path.start.dir.x());
  // The platform placed so that the level beam at height h meets the surface at D_g at home.
  auto placeAt = [&](double h) {
    const auto hit = hitAt(h);
    if (!hit) return false;
    c.robot.home_z_m = h - c.robot.arm_base_height_m;
    const Eigen::Vector2d hand = hit->point_world.head<2>() - standoff * path.start.dir;
    const Pose2 hand_p = paper::handInPlatform(c.robot.home_arm, c.controller.B_m);
    const double phi = heading - hand_p.theta;
    const Eigen::Vector2d offset = Eigen::Rotation2Dd(phi) * Eigen::Vector2d(hand_p.x, hand_p.y);
    c.robot.start_world = {hand.x() - offset.x(), hand.y() - offset.y(), wrapAngle(phi)};
    return true;
  };
  if (!placeAt(z))
    throw std::runtime_error(
        fmt::format("no side of the mesh '{}'{} faces the sensor at z {:.3f} m (the level beam "
                    "meets none within 60 deg of its normal there: place it with "
                    "object.position_m)",
                    mesh_path, scaled(), z));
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
  // A step that lands on the mesh's top or bottom to within kTol (a drum's lid, a bowl's rim, 5 mm
  // steps from a round mid-height) is in the band, and tested kTol inside it: the same mesh in
  // millimetres, scaled, puts its rim a rounding below the step instead of a rounding above, and
  // planned a band one step shorter.
  constexpr double kTol = 1e-6;
  const auto usableIn = [&](double h, Eigen::VectorXd& seed) {
    const double bottom_in = box.min().z() + kTol, top_in = top - kTol;
    return usable(bottom_in <= top_in ? std::clamp(h, bottom_in, top_in) : h, seed);
  };
  double lo = z, hi = z;
  bool any = false;
  for (double h = z; h <= top + kTol && !any; h += kStep) {  // the lowest usable height from z up
    Eigen::VectorXd seed = robot::ArmKinematics::homeJoints();
    if (usableIn(h, seed)) {
      any = true;
      lo = hi = h;
      Eigen::VectorXd up = seed;
      while (hi + kStep <= top + kTol && usableIn(hi + kStep, up)) hi += kStep;
      while (h == z && lo - kStep >= box.min().z() - kTol && usableIn(lo - kStep, seed))
        lo -= kStep;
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
    // A quarter of the band, at most 2 cm; no floor: a 3 mm plate got a raster of +-5 mm, wider
    // than itself, and lost 93 % of its samples (a band of one 5 mm step gets none: a level line).
    // An object under 4 cm tall (two of the map's 2 cm normal radii) gets none either: the map's
    // plane of a strip that narrow tilts the beam off it (a 12 mm plate with +-2.5 mm lost 63 %,
    // a 25 mm one in three passes 87 %; level, neither lost any).
    amplitude = box.max().z() - box.min().z() < 0.04 ? 0.0 : std::min(0.25 * (hi - lo), 0.02);
    first = std::clamp(z, lo + amplitude, std::max(lo + amplitude, hi - amplitude));
    room = std::max(0.0, hi - amplitude - first);
    // Started at the top of the band (a tall object, whose mid-height is above what the arm
    // reaches comfortably): the passes climb down instead.
    const double below = std::max(0.0, first - amplitude - lo);
    if (below > room) room = -below;
    if (first != z && !placeAt(first)) placeAt(z);
  }
  c.trajectory.center_m = path.center;
  c.trajectory.sweep_deg = path.sweep_deg;
  c.trajectory.return_to_start = path.back;
  // The fastest wheel is the one farthest from the centre; keep it at 80 % of its limit.
  double r_max = 0.0;
  for (const auto& w : c.platform.wheel_positions_m)
    r_max = std::max(r_max, (transformPoint(c.robot.start_world, w) - path.center).norm());
  const double r_origin =
      std::hypot(c.robot.start_world.x - path.center.x(), c.robot.start_world.y - path.center.y());
  c.trajectory.speed_mps =
      std::min(c.trajectory.speed_mps, 0.8 * c.platform.max_wheel_speed_mps * r_origin / r_max);
  // The map controller turns the beam by at most map.delta_rad a cycle; the surface's normal may
  // turn at half that, so the beam keeps up. Not below 2 cm/s, where a pass would take too long.
  const double turn_limit = 0.5 * c.map_control.delta_rad * c.controller.rate_hz;  // rad/s
  if (path.normal_turn * c.trajectory.speed_mps / r_origin > turn_limit)
    c.trajectory.speed_mps =
        std::min(c.trajectory.speed_mps, std::max(0.02, turn_limit * r_origin / path.normal_turn));
  // Two more passes widen the band by `room`, at three times the time: planned only when that is
  // at least half of what one pass's raster covers (2 x amplitude). An object a centimetre or two
  // tall gets one pass, not three at (nearly) one height.
  // Without a raster (an object under 4 cm tall), passes less than 5 mm apart repeat one line.
  const bool one_band = std::abs(room) < (amplitude > 0.0 ? amplitude : 0.01) - 1e-9;
  c.coverage.passes = one_band ? 1 : 3;
  c.coverage.z_step_m = one_band ? 0.0 : std::clamp(room / 2.0, -0.08, 0.08);
  c.coverage.raster_amplitude_m = amplitude;
  c.coverage.raster_period_s = 0.6;
  c.map.normal_radius_m = 0.02;
  // The raster draws its lines across the face half a period apart, at the hit's speed along the
  // face; lines farther apart than 1.5 normal radii leave each neighbourhood one line, which has no
  // 3-D plane, and the map never answers (a drum 5 m in radius at 0.3 m/s: the map drove 35 of
  // 4255 cycles; at 0.13 m/s, 8544 of 9538). The hit moves at the platform's speed scaled by its
  // radius about the centre over the platform's. The committed meshes' hits move at 4.5-8.3 cm/s,
  // under the 10 cm/s this allows.
  if (const auto hit = hitAt(c.robot.arm_base_height_m + c.robot.home_z_m)) {
    const double r_hit = (hit->point_world.head<2>() - path.center).norm();
    const double v_hit_max =
        1.5 * c.map.normal_radius_m / (0.5 * c.coverage.raster_period_s);  // m/s
    if (r_hit * c.trajectory.speed_mps / r_origin > v_hit_max)
      c.trajectory.speed_mps = std::max(0.02, v_hit_max * r_origin / r_hit);
  }
  if (notes) {
    notes->clear();
    if (!any)
      *notes +=
          "; the arm holds the sensor along the surface's normal at no height in "
          "view, so the passes stay at one height";
    // A mesh whose faces are wound against their neighbours was followed on the part that faces
    // out, silently (a cube with every other triangle flipped: 0.19 m of one face).
    if (const std::size_t alike = scene::edgesWoundAlike(mesh))
      *notes += fmt::format(
          "; {} edges of the mesh have two faces wound the same way along them: some faces are "
          "wound against their neighbours, their normals pointing in, and are taken as facing "
          "away (re-orient the faces coherently, e.g. in MeshLab)",
          alike);
    // Two objects in one file, or a stray fragment far out: the plan is for their common bounds,
    // about whose centre it turns (a cube with a 1 cm triangle 20 m away was followed along one
    // face, 2.5 deg of a 10 m arc).
    const std::vector<scene::MeshPart> parts = scene::meshParts(mesh);
    double area = 0.0;
    for (const scene::MeshPart& part : parts) area += part.area_m2;
    if (parts.size() > 1 && parts.front().bounds.diagonal().norm() < 0.9 * box.diagonal().norm())
      *notes += fmt::format(
          "; the mesh is {} separate parts spread over {:.2f} m, the largest {:.0f} % of its area "
          "and {:.2f} m across: the plan is for them all together (give one object a file of its "
          "own to map it whole)",
          parts.size(), box.diagonal().norm(),
          100.0 * parts.front().area_m2 / std::max(1e-300, area),
          parts.front().bounds.diagonal().norm());
    const double size = box.diagonal().norm();
    if (size > 20.0 && c.object.scale == 1.0)
      *notes += fmt::format(
          "; the mesh is {:.0f} m across: if its units are millimetres, add "
          "--set object.scale=0.001",
          size);
  }
  io::noteChanges(base, c, "planned for " + mesh_path + " by --mesh");
  return c;
}

}  // namespace surfmap::session
