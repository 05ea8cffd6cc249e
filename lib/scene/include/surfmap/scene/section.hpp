// Horizontal cross-sections of a mesh: the true curve a planar surface follower traces.
#pragma once

#include <Eigen/Core>
#include <utility>
#include <vector>

#include "surfmap/scene/mesh.hpp"

namespace surfmap::scene {

using Segment2 = std::pair<Eigen::Vector2d, Eigen::Vector2d>;

// The segments where the plane z = height cuts the mesh's triangles (x, y in the mesh frame).
std::vector<Segment2> sectionAtHeight(const TriangleMesh& mesh, double height_m);

}  // namespace surfmap::scene
