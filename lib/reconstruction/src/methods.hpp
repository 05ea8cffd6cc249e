// Internal: the three CGAL methods and the shared clean-up, each compiled on its own.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "surfmap/reconstruction/reconstruction.hpp"

namespace surfmap::reconstruction::internal {

// A method's raw output. vertex_normals (same size as vertices) orient the faces.
struct Soup {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3d> vertex_normals;
  std::vector<std::array<int, 3>> faces;
  std::string note;  // what the method wants the user to know (faces trimmed)
};

// Each throws std::runtime_error when CGAL gives up on the input.
Soup advancingFront(const OrientedPoints& input, const ReconstructionConfig& config);
Soup poisson(const OrientedPoints& input, const ReconstructionConfig& config);
Soup scaleSpace(const OrientedPoints& input, const ReconstructionConfig& config);

// Soup -> CGAL Surface_mesh: made orientable (non-manifold vertices split), degenerate faces and
// isolated vertices removed, each connected component turned to agree with the normals.
scene::TriangleMesh cleanUp(const Soup& soup, int* removed_degenerate_faces);

}  // namespace surfmap::reconstruction::internal
