#include "surfmap/scene/section.hpp"

namespace surfmap::scene {

std::vector<Segment2> sectionAtHeight(const TriangleMesh& mesh, double z) {
  std::vector<Segment2> out;
  for (const auto& f : mesh.faces) {
    Eigen::Vector2d hits[3];
    int n = 0;
    for (int e = 0; e < 3 && n < 2; ++e) {
      const Eigen::Vector3d& a = mesh.vertices[f[e]];
      const Eigen::Vector3d& b = mesh.vertices[f[(e + 1) % 3]];
      // Half-open test so that a vertex exactly on the plane is counted once.
      if ((a.z() <= z) == (b.z() <= z)) continue;
      const double t = (z - a.z()) / (b.z() - a.z());
      hits[n++] = (a + t * (b - a)).head<2>();
    }
    if (n == 2) out.emplace_back(hits[0], hits[1]);
  }
  return out;
}

}  // namespace surfmap::scene
