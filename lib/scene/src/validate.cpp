// Mesh checks on a CGAL Surface_mesh with exact predicates; inexact ones flag the coplanar,
// vertex-sharing triangles of extruded walls as intersecting.
#include "surfmap/scene/validate.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>

namespace surfmap::scene {

MeshReport inspectMesh(const TriangleMesh& mesh) {
  using Surface = CGAL::Surface_mesh<CGAL::Exact_predicates_inexact_constructions_kernel::Point_3>;
  namespace PMP = CGAL::Polygon_mesh_processing;
  MeshReport report;
  Surface sm;
  for (const Eigen::Vector3d& v : mesh.vertices) sm.add_vertex({v.x(), v.y(), v.z()});
  const auto nv = static_cast<int>(mesh.vertices.size());
  for (const Eigen::Vector3i& f : mesh.faces) {
    if (f.minCoeff() < 0 || f.maxCoeff() >= nv) return report;
    if (sm.add_face(Surface::Vertex_index(f[0]), Surface::Vertex_index(f[1]),
                    Surface::Vertex_index(f[2])) == Surface::null_face())
      return report;
  }
  report.manifold = !mesh.faces.empty();
  report.closed = report.manifold && CGAL::is_closed(sm);
  report.outward = report.closed && PMP::is_outward_oriented(sm);
  report.self_intersecting = report.manifold && PMP::does_self_intersect(sm);
  if (report.closed) report.volume_m3 = CGAL::to_double(PMP::volume(sm));
  return report;
}

}  // namespace surfmap::scene
