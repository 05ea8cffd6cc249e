// The ground truth: a mesh in a CGAL AABB tree for first-hit ray casting and closest points.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <optional>

#include "surfmap/scene/mesh.hpp"

namespace surfmap::scene {

struct RayHit {
  Eigen::Vector3d point_world;
  Eigen::Vector3d normal_world;  // unit face normal, pointing out of the material
  double distance_m = 0.0;       // from the ray origin
  int face = -1;
};

struct ClosestPoint {
  Eigen::Vector3d point_world;
  Eigen::Vector3d normal_world;  // unit normal of the face the point lies on
  double distance_m = 0.0;
  int face = -1;
};

class Scene {
 public:
  // Builds the AABB tree once. Throws std::invalid_argument for a mesh without triangles.
  explicit Scene(const TriangleMesh& mesh_world);
  ~Scene();
  Scene(Scene&&) noexcept;
  Scene& operator=(Scene&&) noexcept;

  // First intersection of the ray origin + t * dir, 0 < t <= max_range_m (dir need not be unit).
  std::optional<RayHit> raycast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                double max_range_m) const;
  // Closest point on the surface to p.
  ClosestPoint closest(const Eigen::Vector3d& p) const;
  // Unsigned distance from p to the surface.
  double distance(const Eigen::Vector3d& p) const;
  // The same, exact, with the search started from a known point near the answer (e.g. where a
  // ray hit): skips the search for a starting point, which dominates when p is close to it.
  double distance(const Eigen::Vector3d& p, const Eigen::Vector3d& hint) const;

  const TriangleMesh& mesh() const;
  Eigen::AlignedBox3d bounds() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace surfmap::scene
