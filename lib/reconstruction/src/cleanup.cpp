// The shared end of every method: polygon soup -> clean, consistently oriented Surface_mesh.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/repair.h>
#include <CGAL/Polygon_mesh_processing/repair_degeneracies.h>
#include <CGAL/Surface_mesh.h>

#include <map>
#include <tuple>

#include "methods.hpp"

namespace surfmap::reconstruction::internal {

namespace PMP = CGAL::Polygon_mesh_processing;

scene::TriangleMesh cleanUp(const Soup& soup, int* removed_degenerate_faces) {
  using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
  using Point = Kernel::Point_3;
  using Mesh = CGAL::Surface_mesh<Point>;

  std::vector<Point> points;
  points.reserve(soup.vertices.size());
  // orient_polygon_soup duplicates non-manifold vertices, so normals are looked up by position.
  std::map<std::tuple<double, double, double>, Eigen::Vector3d> normal_at;
  for (std::size_t i = 0; i < soup.vertices.size(); ++i) {
    const Eigen::Vector3d& p = soup.vertices[i];
    points.emplace_back(p.x(), p.y(), p.z());
    normal_at[{p.x(), p.y(), p.z()}] = soup.vertex_normals[i];
  }
  std::vector<std::vector<std::size_t>> polygons;
  polygons.reserve(soup.faces.size());
  for (const auto& f : soup.faces)
    polygons.push_back({static_cast<std::size_t>(f[0]), static_cast<std::size_t>(f[1]),
                        static_cast<std::size_t>(f[2])});
  // Advancing front may leave faces whose orientations disagree across an edge, or vertices
  // shared by two fans; a halfedge mesh needs both fixed before it can be built.
  PMP::orient_polygon_soup(points, polygons);
  Mesh mesh;
  PMP::polygon_soup_to_polygon_mesh(points, polygons, mesh);

  const auto before = static_cast<long>(mesh.number_of_faces());
  PMP::remove_degenerate_faces(mesh);
  PMP::remove_isolated_vertices(mesh);
  mesh.collect_garbage();
  *removed_degenerate_faces = static_cast<int>(before - static_cast<long>(mesh.number_of_faces()));

  // Each component is turned as its majority of faces says: a face agrees when its normal points
  // the same way as the measured normals at its corners (out of the material).
  auto component = mesh.add_property_map<Mesh::Face_index, std::size_t>("f:component").first;
  const std::size_t components = PMP::connected_components(mesh, component);
  std::vector<double> vote(components, 0.0);
  for (auto f : mesh.faces()) {
    std::array<Eigen::Vector3d, 3> p;
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    int k = 0;
    for (auto v : CGAL::vertices_around_face(mesh.halfedge(f), mesh)) {
      const Point& q = mesh.point(v);
      if (k < 3) p[k] = Eigen::Vector3d(q.x(), q.y(), q.z());
      auto it = normal_at.find({q.x(), q.y(), q.z()});
      if (it != normal_at.end()) n += it->second;
      ++k;
    }
    vote[component[f]] += ((p[1] - p[0]).cross(p[2] - p[0]).dot(n) >= 0.0) ? 1.0 : -1.0;
  }
  for (std::size_t c = 0; c < components; ++c) {
    if (vote[c] >= 0.0) continue;
    std::vector<Mesh::Face_index> faces;
    for (auto f : mesh.faces())
      if (component[f] == c) faces.push_back(f);
    PMP::reverse_face_orientations(faces, mesh);
  }

  // The copies orient_polygon_soup made of a non-manifold vertex are one vertex again: a halfedge
  // mesh needed them apart, a triangle list does not, and assimp's OBJ and glTF writers join them
  // anyway, so that without this a Poisson mesh had 1334 vertices as PLY and 1307 as OBJ.
  scene::TriangleMesh out;
  out.vertices.reserve(mesh.number_of_vertices());
  std::map<std::tuple<double, double, double>, int> index_at;
  std::vector<int> index(mesh.number_of_vertices());
  for (auto v : mesh.vertices()) {
    const Point& q = mesh.point(v);
    const auto [it, fresh] = index_at.emplace(std::make_tuple(q.x(), q.y(), q.z()),
                                              static_cast<int>(out.vertices.size()));
    if (fresh) out.vertices.emplace_back(q.x(), q.y(), q.z());
    index[v.idx()] = it->second;
  }
  out.faces.reserve(mesh.number_of_faces());
  for (auto f : mesh.faces()) {
    Eigen::Vector3i face;
    int k = 0;
    for (auto v : CGAL::vertices_around_face(mesh.halfedge(f), mesh))
      if (k < 3) face[k++] = index[v.idx()];
    out.faces.push_back(face);
  }
  return out;
}

}  // namespace surfmap::reconstruction::internal
