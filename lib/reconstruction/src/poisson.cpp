// Poisson: a watertight implicit surface through the oriented points, trimmed back to the scan.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/IO/facets_in_complex_2_to_triangle_mesh.h>
#include <CGAL/Implicit_surface_3.h>
#include <CGAL/Orthogonal_k_neighbor_search.h>
#include <CGAL/Poisson_reconstruction_function.h>
#include <CGAL/Random.h>
#include <CGAL/Search_traits_3.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_default_criteria_3.h>
#include <CGAL/Surface_mesh_default_triangulation_3.h>
#include <CGAL/assertions_behaviour.h>
#include <CGAL/compute_average_spacing.h>
#include <CGAL/make_surface_mesh.h>
#include <CGAL/property_map.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "methods.hpp"

namespace surfmap::reconstruction::internal {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Vector = Kernel::Vector_3;

// Nearest input point, for trimming and for the normals that orient the output.
class Nearest {
 public:
  explicit Nearest(const std::vector<Point>& points) {
    for (std::size_t i = 0; i < points.size(); ++i) index_[points[i]] = i;
    tree_.insert(points.begin(), points.end());
  }
  // (index, distance)
  std::pair<std::size_t, double> operator()(const Point& q) const {
    Search search(tree_, q, 1);
    const auto& hit = *search.begin();
    return {index_.at(hit.first), std::sqrt(hit.second)};
  }

 private:
  using Traits = CGAL::Search_traits_3<Kernel>;
  using Search = CGAL::Orthogonal_k_neighbor_search<Traits>;
  Search::Tree tree_;
  std::map<Point, std::size_t> index_;
};

// CGAL's poisson_surface_reconstruction_delaunay, except that the mesher's bounding sphere is
// 1.5x the points' (CGAL takes 5x): whatever lies beyond the scan is trimmed anyway, and on a
// thin band the implicit surface wanders far out, where meshing it cost 100x the rest (0.3 s
// instead of 35 s for a 400-point band; 2.5x still took over 60 s). The sphere is centred on
// Poisson's inner point, which lies among the points, so 1.5x holds the scanned region.
bool solve(const std::vector<std::pair<Point, Vector>>& oriented, double spacing,
           const ReconstructionConfig& config, CGAL::Surface_mesh<Point>* mesh) {
  using Function = CGAL::Poisson_reconstruction_function<Kernel>;
  using Tr = CGAL::Surface_mesher::Surface_mesh_default_triangulation_3_generator<Kernel>::Type;
  using C2t3 = CGAL::Surface_mesh_complex_2_in_triangulation_3<Tr>;
  using Surface = CGAL::Implicit_surface_3<Kernel, Function>;
  Function function(oriented.begin(), oriented.end(),
                    CGAL::First_of_pair_property_map<std::pair<Point, Vector>>(),
                    CGAL::Second_of_pair_property_map<std::pair<Point, Vector>>());
  if (!function.compute_implicit_function()) return false;
  const Point inner = function.get_inner_point();
  const double radius = std::sqrt(function.bounding_sphere().squared_radius());
  const double sphere_radius = 1.5 * radius;
  const double dichotomy_error = config.poisson_distance_factor * spacing / 1000.0;
  Surface surface(function, Kernel::Sphere_3(inner, sphere_radius * sphere_radius),
                  dichotomy_error / sphere_radius);
  CGAL::Surface_mesh_default_criteria_3<Tr> criteria(config.poisson_angle_deg,
                                                     config.poisson_radius_factor * spacing,
                                                     config.poisson_distance_factor * spacing);
  Tr tr;
  C2t3 c2t3(tr);
  CGAL::make_surface_mesh(c2t3, surface, criteria, CGAL::Manifold_with_boundary_tag());
  if (tr.number_of_vertices() == 0) return false;
  CGAL::facets_in_complex_2_to_triangle_mesh(c2t3, *mesh);
  return true;
}

}  // namespace

Soup poisson(const OrientedPoints& input, const ReconstructionConfig& config) {
  std::vector<std::pair<Point, Vector>> oriented;
  std::vector<Point> points;
  oriented.reserve(input.points.size());
  for (std::size_t i = 0; i < input.points.size(); ++i) {
    const Eigen::Vector3d& p = input.points[i];
    const Eigen::Vector3d n = input.normals[i].normalized();
    oriented.emplace_back(Point(p.x(), p.y(), p.z()), Vector(n.x(), n.y(), n.z()));
    points.push_back(oriented.back().first);
  }
  const double spacing = CGAL::compute_average_spacing<CGAL::Sequential_tag>(points, 6);
  CGAL::Surface_mesh<Point> mesh;
  bool solved = false;
  // The surface mesher seeds itself from CGAL's default generator, which is seeded from the
  // clock: a fixed seed makes the same points give the same mesh. On thin, sparse clouds the
  // mesher sometimes trips its own assertion on a seed point it has inserted already; another
  // seed usually gets through. (This runs in the child: the parent's generator is untouched.)
  for (int seed = 0;; ++seed) {
    CGAL::get_default_random() = CGAL::Random(seed);
    mesh.clear();
    try {
      solved = solve(oriented, spacing * config.poisson_spacing_factor, config, &mesh);
      break;
    } catch (const CGAL::Failure_exception&) {
      if (seed == 4) throw;
    }
  }
  if (!solved || mesh.number_of_faces() == 0)
    throw std::runtime_error("Poisson's solver found no surface (are the normals consistent?)");

  // The implicit surface is closed: where the scan ended it goes on around the unseen side. A
  // face with any corner or its centre farther than the trim distance from every measured point
  // was never seen, so it goes.
  const double trim = config.trim_distance_m > 0.0 ? config.trim_distance_m : 2.0 * spacing;
  const Nearest nearest(points);
  Soup soup;
  std::vector<int> new_index(mesh.number_of_vertices(), -1);
  long trimmed = 0;
  for (auto f : mesh.faces()) {
    std::array<CGAL::Surface_mesh<Point>::Vertex_index, 3> v{};
    int k = 0;
    for (auto w : CGAL::vertices_around_face(mesh.halfedge(f), mesh)) {
      if (k < 3) v[k] = w;
      ++k;
    }
    if (k != 3) continue;
    const Point c = CGAL::centroid(mesh.point(v[0]), mesh.point(v[1]), mesh.point(v[2]));
    bool keep = nearest(c).second <= trim;
    for (int j = 0; j < 3 && keep; ++j) keep = nearest(mesh.point(v[j])).second <= trim;
    if (!keep) {
      ++trimmed;
      continue;
    }
    std::array<int, 3> face{};
    for (int j = 0; j < 3; ++j) {
      int& idx = new_index[v[j].idx()];
      if (idx < 0) {
        const Point& p = mesh.point(v[j]);
        idx = static_cast<int>(soup.vertices.size());
        soup.vertices.emplace_back(p.x(), p.y(), p.z());
        soup.vertex_normals.push_back(input.normals[nearest(p).first]);
      }
      face[j] = idx;
    }
    soup.faces.push_back(face);
  }
  if (soup.faces.empty())
    throw std::runtime_error("Poisson's surface lies nowhere within the trim distance (" +
                             (std::ostringstream() << trim).str() + " m) of the points");
  char note[128];
  std::snprintf(note, sizeof note, "trimmed %ld Poisson faces farther than %.3g mm from the points",
                trimmed, trim * 1000.0);
  soup.note = note;
  return soup;
}

}  // namespace surfmap::reconstruction::internal
