// The ground-truth shapes, built from two primitives: a lathe (surfaces of revolution about z)
// and a vertical extrusion of a thin strip (walls, box). Both emit closed, outward-wound solids.
#include "surfmap/scene/shapes.hpp"

#include <cmath>
#include <stdexcept>

#include "surfmap/geometry/types.hpp"

namespace surfmap::scene {
namespace {

void require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(what);
}

// The default-constructed struct ({0, 0}) stands for "this shape's own resolution". It used to be
// {256, 64}, which made `surfmap mesh sphere --segments 256 --rings 64` the default 192 x 96.
ShapeResolution resolve(const ShapeResolution& res, ShapeResolution shape_default) {
  if (res.segments == 0 && res.rings == 0) return shape_default;
  require(res.segments >= 3 && res.rings >= 1, "shape resolution needs segments >= 3, rings >= 1");
  return res;
}

// Revolves a (rho, z) profile about the z axis. Points with rho == 0 become single pole
// vertices. A profile with the material on its left in the (rho, z) half-plane (e.g. up the
// outside of a solid) gives outward faces: east x profile direction points out of the material.
TriangleMesh lathe(const std::vector<Eigen::Vector2d>& profile, int segments) {
  TriangleMesh m;
  std::vector<int> first;
  for (const Eigen::Vector2d& p : profile) {
    first.push_back(static_cast<int>(m.vertices.size()));
    if (p.x() == 0.0) {
      m.vertices.emplace_back(0.0, 0.0, p.y());
      continue;
    }
    for (int j = 0; j < segments; ++j) {
      const double phi = 2.0 * kPi * j / segments;
      m.vertices.emplace_back(p.x() * std::cos(phi), p.x() * std::sin(phi), p.y());
    }
  }
  const auto vid = [&](std::size_t k, int j) {
    return profile[k].x() == 0.0 ? first[k] : first[k] + j % segments;
  };
  for (std::size_t k = 0; k + 1 < profile.size(); ++k)
    for (int j = 0; j < segments; ++j) {
      const int a = vid(k, j), b = vid(k, j + 1), c = vid(k + 1, j + 1), d = vid(k + 1, j);
      if (a != b) m.faces.emplace_back(a, b, c);  // a == b next to a pole: the fan only
      if (c != d) m.faces.emplace_back(a, c, d);
    }
  return m;
}

double signedArea(const std::vector<Eigen::Vector2d>& ring) {
  double a = 0.0;
  for (std::size_t i = 0; i < ring.size(); ++i) {
    const Eigen::Vector2d& p = ring[i];
    const Eigen::Vector2d& q = ring[(i + 1) % ring.size()];
    a += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5 * a;
}

// Extrudes from z = 0 to z = height the strip between two xy polylines of equal length (the two
// faces of a wall); its caps are the quads between matching points, so it needs no general
// polygon triangulation. Either order of the sides works: the ring is made counter-clockwise.
TriangleMesh extrudeStrip(const std::vector<Eigen::Vector2d>& front,
                          const std::vector<Eigen::Vector2d>& back, double height, int rings) {
  std::vector<Eigen::Vector2d> ring(front);
  ring.insert(ring.end(), back.rbegin(), back.rend());
  if (signedArea(ring) < 0.0) return extrudeStrip(back, front, height, rings);

  TriangleMesh m;
  const int n = static_cast<int>(ring.size());
  const int pairs = static_cast<int>(front.size());
  for (int l = 0; l <= rings; ++l)
    for (const Eigen::Vector2d& p : ring) m.vertices.emplace_back(p.x(), p.y(), height * l / rings);
  for (int l = 0; l < rings; ++l)
    for (int i = 0; i < n; ++i) {
      const int a = l * n + i, b = l * n + (i + 1) % n;
      m.faces.emplace_back(a, b, b + n);
      m.faces.emplace_back(a, b + n, a + n);
    }
  const int top = rings * n;
  for (int i = 0; i + 1 < pairs; ++i) {
    const int f0 = i, f1 = i + 1, b1 = n - 2 - i, b0 = n - 1 - i;
    m.faces.emplace_back(top + f0, top + f1, top + b1);
    m.faces.emplace_back(top + f0, top + b1, top + b0);
    m.faces.emplace_back(f0, b1, f1);
    m.faces.emplace_back(f0, b0, b1);
  }
  return m;
}

}  // namespace

TriangleMesh makeBarrel(double radius_m, double height_m, const ShapeResolution& res) {
  require(radius_m > 0.0 && height_m > 0.0, "barrel needs a positive radius and height");
  const ShapeResolution r = resolve(res, defaultResolution("barrel"));
  std::vector<Eigen::Vector2d> profile{{0.0, 0.0}};
  for (int k = 0; k <= r.rings; ++k) profile.emplace_back(radius_m, height_m * k / r.rings);
  profile.emplace_back(0.0, height_m);
  return lathe(profile, r.segments);
}

TriangleMesh makeBox(double size_x_m, double size_y_m, double size_z_m) {
  require(size_x_m > 0.0 && size_y_m > 0.0 && size_z_m > 0.0, "box needs positive sizes");
  const double x = 0.5 * size_x_m, y = 0.5 * size_y_m;
  return extrudeStrip({{-x, -y}, {x, -y}}, {{-x, y}, {x, y}}, size_z_m, 1);
}

TriangleMesh makeConcaveWall(double radius_m, double sweep_deg, double height_m, double thickness_m,
                             const ShapeResolution& res) {
  require(radius_m > 0.0 && height_m > 0.0 && thickness_m > 0.0,
          "concave wall needs a positive radius, height and thickness");
  require(sweep_deg > 0.0 && sweep_deg < 360.0, "concave wall sweep must be in (0, 360) degrees");
  const ShapeResolution r = resolve(res, defaultResolution("concave_wall"));
  const double half = deg2rad(sweep_deg) / 2.0;
  std::vector<Eigen::Vector2d> inner, outer;
  for (int i = 0; i <= r.segments; ++i) {
    const double phi = kPi - half + 2.0 * half * i / r.segments;
    const Eigen::Vector2d u(std::cos(phi), std::sin(phi));
    inner.push_back(radius_m * u);
    outer.push_back((radius_m + thickness_m) * u);
  }
  return extrudeStrip(inner, outer, height_m, r.rings);
}

TriangleMesh makeWavyWall(double width_m, double height_m, double amplitude_m, double wavelength_m,
                          double thickness_m, const ShapeResolution& res) {
  require(width_m > 0.0 && height_m > 0.0 && wavelength_m > 0.0 && thickness_m > 0.0,
          "wavy wall needs a positive width, height, wavelength and thickness");
  const ShapeResolution r = resolve(res, defaultResolution("wavy_wall"));
  std::vector<Eigen::Vector2d> front, back;
  for (int i = 0; i <= r.segments; ++i) {
    const double y = -0.5 * width_m + width_m * i / r.segments;
    const double x = amplitude_m * std::sin(2.0 * kPi * y / wavelength_m);
    front.emplace_back(x, y);
    back.emplace_back(x + thickness_m, y);
  }
  return extrudeStrip(front, back, height_m, r.rings);
}

TriangleMesh makeSphere(double radius_m, const ShapeResolution& res) {
  require(radius_m > 0.0, "sphere needs a positive radius");
  const ShapeResolution r = resolve(res, defaultResolution("sphere"));
  require(r.rings >= minimumResolution("sphere")->rings, "sphere needs rings >= 2");
  std::vector<Eigen::Vector2d> profile{{0.0, 0.0}};
  for (int k = 1; k < r.rings; ++k) {
    const double theta = kPi * k / r.rings;
    profile.emplace_back(radius_m * std::sin(theta), radius_m * (1.0 - std::cos(theta)));
  }
  profile.emplace_back(0.0, 2.0 * radius_m);
  return lathe(profile, r.segments);
}

TriangleMesh makeBowl(double radius_m, double thickness_m, const ShapeResolution& res) {
  require(radius_m > 0.0 && thickness_m > 0.0 && thickness_m < radius_m,
          "bowl needs 0 < thickness < radius");
  const ShapeResolution r = resolve(res, defaultResolution("bowl"));
  const double inner = radius_m - thickness_m;
  // Up the outside to the rim, across it, and down the inside: material always on the left.
  std::vector<Eigen::Vector2d> profile{{0.0, 0.0}};
  for (int k = 1; k < r.rings; ++k) {
    const double theta = 0.5 * kPi * k / r.rings;
    profile.emplace_back(radius_m * std::sin(theta), radius_m * (1.0 - std::cos(theta)));
  }
  profile.emplace_back(radius_m, radius_m);
  profile.emplace_back(inner, radius_m);
  for (int k = r.rings - 1; k >= 1; --k) {
    const double theta = 0.5 * kPi * k / r.rings;
    profile.emplace_back(inner * std::sin(theta), radius_m - inner * std::cos(theta));
  }
  profile.emplace_back(0.0, thickness_m);
  return lathe(profile, r.segments);
}

std::vector<std::string> shapeNames() {
  return {"barrel", "box", "concave_wall", "wavy_wall", "sphere", "bowl"};
}

ShapeResolution defaultResolution(const std::string& name) {
  if (name == "barrel") return {720, 8};
  if (name == "concave_wall") return {360, 8};
  if (name == "wavy_wall") return {600, 8};
  if (name == "sphere") return {192, 96};
  if (name == "bowl") return {192, 48};
  if (name == "box") return {};
  std::string list;
  for (const std::string& n : shapeNames()) list += (list.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown shape '" + name + "' (valid: " + list + ")");
}

std::optional<ShapeResolution> minimumResolution(const std::string& name) {
  defaultResolution(name);  // rejects unknown names with the list of valid ones
  if (name == "box") return std::nullopt;
  return ShapeResolution{3, name == "sphere" ? 2 : 1};
}

TriangleMesh makeShape(const std::string& name, const ShapeResolution& res) {
  defaultResolution(name);  // rejects unknown names with the list of valid ones
  if (name == "barrel") return makeBarrel(0.286, 0.851, res);
  if (name == "box") return makeBox(0.6, 0.4, 0.8);
  if (name == "concave_wall") return makeConcaveWall(0.6, 120.0, 0.8, 0.02, res);
  if (name == "wavy_wall") return makeWavyWall(1.2, 0.8, 0.03, 0.4, 0.02, res);
  if (name == "sphere") return makeSphere(0.3, res);
  return makeBowl(0.3, 0.01, res);
}

}  // namespace surfmap::scene
