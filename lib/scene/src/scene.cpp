// Ground-truth queries on a CGAL AABB tree over the mesh's triangles. The tree is built in the
// constructor and its distance-query kd-tree on the first unhinted query, under std::call_once,
// so const queries may run from several threads at once. A triangle soup, not a Surface_mesh: the
// queries need no connectivity, and building the halfedge structure cost more than the tree itself.
#include "surfmap/scene/scene.hpp"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/centroid.h>

#include <cmath>
#include <mutex>
#include <stdexcept>

namespace surfmap::scene {
namespace {

// Exact predicates: with plain doubles, a ray through the edge two triangles share could be told
// "no" by both (the committed box turned 45 degrees, hit mid-face on its diagonal, passed through
// to the far face's back). The constructions, and so every hit that was found before, are the same
// double arithmetic; the filtered predicates cost the session ~3 % of its speed.
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Triangle = Kernel::Triangle_3;
using Triangles = std::vector<Triangle>;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, Triangles::const_iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;

Point toPoint(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
Eigen::Vector3d toEigen(const Point& p) { return {p.x(), p.y(), p.z()}; }

}  // namespace

struct Scene::Impl {
  TriangleMesh mesh;
  std::vector<Eigen::Vector3d> normals;  // per input face
  Triangles triangles;                   // the non-degenerate faces
  std::vector<int> input_face;           // triangle index -> input face index
  Tree tree;
  // The kd-tree that seeds unhinted closest-point queries costs more to build than a whole
  // session's hinted queries (from the ray's hit) need: it is built on the first unhinted one.
  // Its points are the triangles' centroids, not CGAL's default of each one's first vertex: a
  // fan (a barrel's cap of 32768 segments) gives thousands of triangles the same first vertex,
  // and CGAL's kd-tree, splitting identical points one by one, recursed 32768 deep and
  // overflowed the stack (a segfault in `evaluate` and `run --mesh`).
  std::once_flag search_tree_built;
  void needSearchTree() {
    std::call_once(search_tree_built, [this] {
      std::vector<Tree::Point_and_primitive_id> hints;
      hints.reserve(triangles.size());
      for (auto t = triangles.cbegin(); t != triangles.cend(); ++t)
        hints.emplace_back(CGAL::centroid(*t), t);
      tree.accelerate_distance_queries(hints.cbegin(), hints.cend());
    });
  }

  int faceOf(Triangles::const_iterator t) const {
    return input_face[static_cast<std::size_t>(t - triangles.begin())];
  }
};

Scene::Scene(const TriangleMesh& mesh_world) : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.mesh = mesh_world;
  const int nv = static_cast<int>(s.mesh.vertices.size());
  s.normals.resize(s.mesh.faces.size(), Eigen::Vector3d::Zero());
  s.triangles.reserve(s.mesh.faces.size());
  s.input_face.reserve(s.mesh.faces.size());
  for (std::size_t i = 0; i < s.mesh.faces.size(); ++i) {
    const Eigen::Vector3i& f = s.mesh.faces[i];
    if (f.minCoeff() < 0 || f.maxCoeff() >= nv)
      throw std::invalid_argument("scene mesh face " + std::to_string(i) + " indexes no vertex");
    const Eigen::Vector3d& a = s.mesh.vertices[f[0]];
    const Eigen::Vector3d& b = s.mesh.vertices[f[1]];
    const Eigen::Vector3d& c = s.mesh.vertices[f[2]];
    const Eigen::Vector3d n = (b - a).cross(c - a);
    if (!(n.norm() > 0.0)) continue;  // a zero-area face can be neither hit nor oriented
    s.normals[i] = n.normalized();
    s.triangles.emplace_back(toPoint(a), toPoint(b), toPoint(c));
    s.input_face.push_back(static_cast<int>(i));
  }
  if (s.input_face.empty())
    throw std::invalid_argument(
        "the mesh has no triangle of non-zero area (every face is degenerate)");
  s.tree.insert(s.triangles.cbegin(), s.triangles.cend());
  s.tree.build();
  s.tree.do_not_accelerate_distance_queries();
}

Scene::~Scene() = default;
Scene::Scene(Scene&&) noexcept = default;
Scene& Scene::operator=(Scene&&) noexcept = default;

std::optional<RayHit> Scene::raycast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                     double max_range_m) const {
  const double length = dir.norm();
  if (!(length > 0.0) || !(max_range_m > 0.0)) return std::nullopt;
  const Eigen::Vector3d unit = dir / length;
  const Kernel::Ray_3 ray(toPoint(origin), Kernel::Vector_3(unit.x(), unit.y(), unit.z()));

  // A hit is a point, or a segment when the ray runs inside a triangle's plane: its near end.
  const auto nearest = [&](const auto& intersection) {
    if (const Point* p = boost::get<Point>(&intersection)) return toEigen(*p);
    const auto& seg = boost::get<Kernel::Segment_3>(intersection);
    const Eigen::Vector3d a = toEigen(seg.source()), b = toEigen(seg.target());
    return (a - origin).squaredNorm() <= (b - origin).squaredNorm() ? a : b;
  };
  std::optional<RayHit> best;
  const auto consider = [&](const Eigen::Vector3d& p, Triangles::const_iterator f) {
    const double t = (p - origin).dot(unit);
    if (!(t > 0.0) || t > max_range_m || (best && best->distance_m <= t)) return;
    const int face = impl_->faceOf(f);
    best = RayHit{p, impl_->normals[static_cast<std::size_t>(face)], t, face};
  };
  const auto first = impl_->tree.first_intersection(ray);
  if (!first) return std::nullopt;
  consider(nearest(first->first), first->second);
  if (best || (nearest(first->first) - origin).dot(unit) > max_range_m) return best;
  // The first hit is at t = 0, the origin lying on the surface: the answer is the next one.
  std::vector<Tree::Intersection_and_primitive_id<Kernel::Ray_3>::Type> hits;
  impl_->tree.all_intersections(ray, std::back_inserter(hits));
  for (const auto& h : hits) consider(nearest(h.first), h.second);
  return best;
}

ClosestPoint Scene::closest(const Eigen::Vector3d& p) const {
  impl_->needSearchTree();
  const auto [point, f] = impl_->tree.closest_point_and_primitive(toPoint(p));
  const Eigen::Vector3d q = toEigen(point);
  const int face = impl_->faceOf(f);
  return {q, impl_->normals[static_cast<std::size_t>(face)], (q - p).norm(), face};
}

double Scene::distance(const Eigen::Vector3d& p) const {
  impl_->needSearchTree();
  return std::sqrt(impl_->tree.squared_distance(toPoint(p)));
}

double Scene::distance(const Eigen::Vector3d& p, const Eigen::Vector3d& hint) const {
  return std::sqrt(impl_->tree.squared_distance(toPoint(p), toPoint(hint)));
}

const TriangleMesh& Scene::mesh() const { return impl_->mesh; }

Eigen::AlignedBox3d Scene::bounds() const { return surfmap::scene::bounds(impl_->mesh); }

}  // namespace surfmap::scene
