// Scene module: analytic ray casts and closest points, shape validity, mesh file round trips.
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <array>
#include <assimp/Importer.hpp>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <random>
#include <thread>

#include "scratch.hpp"
#include "surfmap/geometry/types.hpp"
#include "surfmap/scene/mesh.hpp"
#include "surfmap/scene/scene.hpp"
#include "surfmap/scene/shapes.hpp"
#include "surfmap/scene/validate.hpp"

namespace fs = std::filesystem;
using namespace surfmap;
using namespace surfmap::scene;
using Eigen::Vector3d;

namespace {

constexpr double kBarrelR = 0.286, kBarrelH = 0.851, kSphereR = 0.3;

double angleDeg(const Vector3d& a, const Vector3d& b) {
  return rad2deg(std::atan2(a.cross(b).norm(), a.dot(b)));
}

// Signed volume by the divergence theorem: positive only for outward winding.
double signedVolume(const TriangleMesh& m) {
  double v = 0.0;
  for (const Eigen::Vector3i& f : m.faces)
    v += m.vertices[f[0]].dot(m.vertices[f[1]].cross(m.vertices[f[2]])) / 6.0;
  return v;
}

struct TempDir {
  fs::path path = surfmap_test::scratchDir("scene");
  ~TempDir() { fs::remove_all(path); }
};

std::string errorOf(const std::string& path,
                    TriangleMesh (*load)(const std::string&) = &surfmap::scene::loadMesh) {
  try {
    load(path);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

// Faces wound against their neighbours are counted by the edges two faces run along the same way:
// none in the committed meshes, three for one flipped triangle of a box (each of its edges), also
// when no vertex is shared (an STL's triangles each have their own).
TEST(Mesh, FacesWoundAgainstTheirNeighboursAreCounted) {
  for (const char* name : {"barrel", "box", "concave_wall", "wavy_wall", "sphere", "bowl"})
    EXPECT_EQ(scene::edgesWoundAlike(
                  scene::loadMesh(std::string(SURFMAP_SOURCE_DIR "/meshes/") + name + ".ply")),
              0u)
        << name;
  scene::TriangleMesh box = scene::makeBox(0.6, 0.4, 0.8);
  std::swap(box.faces[3][1], box.faces[3][2]);
  EXPECT_EQ(scene::edgesWoundAlike(box), 3u);
  scene::TriangleMesh soup;
  for (const Eigen::Vector3i& f : box.faces) {
    const int base = static_cast<int>(soup.vertices.size());
    for (int k = 0; k < 3; ++k)
      soup.vertices.push_back(box.vertices[static_cast<std::size_t>(f[k])]);
    soup.faces.emplace_back(base, base + 1, base + 2);
  }
  EXPECT_EQ(scene::edgesWoundAlike(soup), 3u);
  // A face given twice, or a third face on an edge (a T), is no winding fault.
  scene::TriangleMesh twice = scene::makeBox(0.6, 0.4, 0.8);
  twice.faces.push_back(twice.faces[0]);
  EXPECT_EQ(scene::edgesWoundAlike(twice), 0u);
  scene::TriangleMesh tee = scene::makeBox(0.6, 0.4, 0.8);
  const Eigen::Vector3i& f = tee.faces[0];
  tee.vertices.push_back({0.0, 0.0, 5.0});
  tee.faces.emplace_back(f[0], f[1], static_cast<int>(tee.vertices.size()) - 1);
  EXPECT_EQ(scene::edgesWoundAlike(tee), 0u);
}

// The parts of a mesh: one for each committed (closed) mesh; a box and a stray triangle far out
// are two, the box first, its area and bounds its own, also as a soup.
TEST(Mesh, SeparatePartsAreFoundWithTheirAreaAndBounds) {
  for (const char* name : {"barrel", "box", "concave_wall", "wavy_wall", "sphere", "bowl"})
    EXPECT_EQ(scene::meshParts(
                  scene::loadMesh(std::string(SURFMAP_SOURCE_DIR "/meshes/") + name + ".ply"))
                  .size(),
              1u)
        << name;
  scene::TriangleMesh m = scene::makeBox(0.6, 0.4, 0.8);
  const int base = static_cast<int>(m.vertices.size());
  m.vertices.insert(m.vertices.end(), {{20, 0, 0}, {20.01, 0, 0}, {20, 0.01, 0}});
  m.faces.emplace_back(base, base + 1, base + 2);
  const std::vector<scene::MeshPart> parts = scene::meshParts(m);
  ASSERT_EQ(parts.size(), 2u);
  EXPECT_NEAR(parts[0].area_m2, 2 * (0.6 * 0.4 + 0.6 * 0.8 + 0.4 * 0.8), 1e-12);
  EXPECT_EQ(parts[0].faces, 12u);
  EXPECT_NEAR(parts[0].bounds.diagonal().norm(), std::sqrt(0.36 + 0.16 + 0.64), 1e-12);
  EXPECT_NEAR(parts[1].area_m2, 0.5e-4, 1e-12);
}

TEST(Raycast, BoxFaceIsExact) {
  const Scene scene(makeBox(0.6, 0.4, 0.8));
  const auto hit = scene.raycast({-2.0, 0.05, 0.3}, {3.0, 0.0, 0.0}, 10.0);  // dir not unit
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->distance_m, 1.7, 1e-9);
  EXPECT_NEAR((hit->point_world - Vector3d(-0.3, 0.05, 0.3)).norm(), 0.0, 1e-9);
  EXPECT_LT(angleDeg(hit->normal_world, -Vector3d::UnitX()), 1e-6);
  const auto top = scene.raycast({0.1, -0.1, 5.0}, -Vector3d::UnitZ(), 10.0);
  ASSERT_TRUE(top);
  EXPECT_NEAR(top->distance_m, 4.2, 1e-9);
  EXPECT_LT(angleDeg(top->normal_world, Vector3d::UnitZ()), 1e-6);
}

// A ray through the edge two triangles share: the committed box turned 45 degrees about z, hit at
// the middle of a face, on its diagonal. With inexact predicates both triangles said no and the ray
// went on to the far face from behind (the --mesh planner then took the box for an open object).
TEST(Raycast, ARayThroughTheEdgeTwoTrianglesShareHitsThem) {
  // As a scenario's object.rpy_deg = [0, 0, 45] turns it.
  Eigen::Isometry3d yaw = Eigen::Isometry3d::Identity();
  yaw.linear() =
      (Eigen::AngleAxisd(45.0 * (kPi / 180.0), Vector3d::UnitZ()) *
       Eigen::AngleAxisd(0.0, Vector3d::UnitY()) * Eigen::AngleAxisd(0.0, Vector3d::UnitX()))
          .toRotationMatrix();
  const Scene scene(transformed(loadMesh(SURFMAP_SOURCE_DIR "/meshes/box.ply"), 1.0, yaw));
  // The ray the planner casts (closedAround): from beyond the bounds, through their centre.
  const Eigen::AlignedBox3d box = scene.bounds();
  const Eigen::Vector2d axis = box.center().head<2>();
  const double far = box.diagonal().norm() + 1.0;
  const Eigen::Vector2d dir2(std::cos(2.0 * kPi * 9 / 72), std::sin(2.0 * kPi * 9 / 72));
  const Vector3d dir(dir2.x(), dir2.y(), 0.0);
  const Eigen::Vector2d from = axis - far * dir2;
  const auto hit = scene.raycast(Vector3d(from.x(), from.y(), box.center().z()), dir, 2.0 * far);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->distance_m, far - 0.3, 1e-6);  // the face 0.3 m out along the box's x
  EXPECT_LT(hit->normal_world.dot(dir), -0.999);  // its front, not the far face's back
}

TEST(Raycast, ObliqueOntoPlane) {
  TriangleMesh plane;
  plane.vertices = {{-5, -5, 0}, {5, -5, 0}, {5, 5, 0}, {-5, 5, 0}};
  plane.faces = {{0, 1, 2}, {0, 2, 3}};
  const Scene scene(plane);
  const auto hit = scene.raycast({0.2, 0.1, 1.0}, {1.0, 1.0, -1.0}, 10.0);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->distance_m, std::sqrt(3.0), 1e-9);
  EXPECT_NEAR((hit->point_world - Vector3d(1.2, 1.1, 0.0)).norm(), 0.0, 1e-9);
  EXPECT_LT(angleDeg(hit->normal_world, Vector3d::UnitZ()), 1e-6);
}

TEST(Raycast, MissAndMaxRange) {
  const Scene scene(makeBox(0.6, 0.4, 0.8));
  EXPECT_FALSE(scene.raycast({-2.0, 0.0, 0.3}, {-1.0, 0.0, 0.0}, 10.0));  // pointing away
  EXPECT_FALSE(scene.raycast({-2.0, 0.5, 0.3}, {1.0, 0.0, 0.0}, 10.0));   // passing beside
  EXPECT_FALSE(scene.raycast({-2.0, 0.0, 0.3}, {1.0, 0.0, 0.0}, 1.69));
  EXPECT_TRUE(scene.raycast({-2.0, 0.0, 0.3}, {1.0, 0.0, 0.0}, 1.71));
  EXPECT_FALSE(scene.raycast({-2.0, 0.0, 0.3}, Vector3d::Zero(), 10.0));
}

TEST(Raycast, FromTheSurfaceFindsTheNextHit) {
  const Scene scene(makeBox(0.6, 0.4, 0.8));
  const auto hit = scene.raycast({-0.3, 0.0, 0.3}, {1.0, 0.0, 0.0}, 10.0);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->distance_m, 0.6, 1e-9);
  EXPECT_LT(angleDeg(hit->normal_world, Vector3d::UnitX()), 1e-6);
}

TEST(Raycast, PerpendicularOntoBarrel) {
  const Scene scene(makeShape("barrel"));
  const double sagitta = kBarrelR * (1.0 - std::cos(kPi / 720));
  const double d = 1.0;
  for (int i = 0; i < 100; ++i) {
    const double phi = 2.0 * kPi * (i + 0.37) / 100;
    const Vector3d radial(std::cos(phi), std::sin(phi), 0.0);
    const auto hit = scene.raycast(d * radial + Vector3d(0, 0, 0.4), -radial, 5.0);
    ASSERT_TRUE(hit);
    EXPECT_GE(hit->distance_m, d - kBarrelR - 1e-12);
    EXPECT_LE(hit->distance_m, d - kBarrelR + sagitta + 1e-12);
    EXPECT_LT(angleDeg(hit->normal_world, radial), 0.5);
  }
  const auto cap = scene.raycast({0.1, 0.0, 2.0}, -Vector3d::UnitZ(), 5.0);
  ASSERT_TRUE(cap);
  EXPECT_NEAR(cap->distance_m, 2.0 - kBarrelH, 1e-9);
}

TEST(Raycast, NormalsMatchTheAnalyticSurfaces) {
  // The concave face looks at the axis: from the origin every hit's normal points back to it.
  const Scene wall(makeShape("concave_wall"));
  for (double deg = -55.0; deg <= 55.0; deg += 5.5) {
    const Vector3d dir(-std::cos(deg2rad(deg)), std::sin(deg2rad(deg)), 0.0);
    const auto hit = wall.raycast({0.0, 0.0, 0.4}, dir, 5.0);
    ASSERT_TRUE(hit);
    EXPECT_NEAR(hit->distance_m, 0.6, 0.6 * (1.0 - std::cos(deg2rad(120.0 / 360 / 2))) + 1e-12);
    EXPECT_LT(angleDeg(hit->normal_world, -dir), 0.5);
  }
  // The wavy face x = a sin(k y) seen from -x; its outward normal is (-1, a k cos(k y), 0).
  const Scene wavy(makeShape("wavy_wall"));
  const double a = 0.03, k = 2.0 * kPi / 0.4;
  double worst = 0.0;
  for (double y = -0.59; y <= 0.59; y += 0.0037) {
    const auto hit = wavy.raycast({-1.0, y, 0.4}, Vector3d::UnitX(), 5.0);
    ASSERT_TRUE(hit);
    worst = std::max(worst, std::abs(hit->point_world.x() - a * std::sin(k * y)));
    EXPECT_LT(angleDeg(hit->normal_world, Vector3d(-1.0, a * k * std::cos(k * y), 0.0)), 0.5);
  }
  EXPECT_LT(worst, 2e-5);
  std::cout << "wavy_wall max chordal error " << worst * 1e3 << " mm\n";
}

TEST(Closest, SphereIsRadiusDistance) {
  const Scene scene(makeShape("sphere"));
  const Vector3d centre(0, 0, kSphereR);
  const double chord = kSphereR - scene.distance(centre);
  std::cout << "sphere max chordal error " << chord * 1e3 << " mm\n";
  EXPECT_GT(chord, 0.0);
  EXPECT_LT(chord, 1e-4);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0), radius(0.05, 1.0);
  for (int i = 0; i < 200; ++i) {
    const Vector3d dir = Vector3d(u(rng), u(rng), u(rng)).normalized();
    const double rho = radius(rng);
    const ClosestPoint c = scene.closest(centre + rho * dir);
    EXPECT_NEAR(c.distance_m, std::abs(rho - kSphereR), chord + 1e-12);
    EXPECT_NEAR(c.distance_m, scene.distance(centre + rho * dir), 1e-12);
    EXPECT_NEAR((c.point_world - centre).norm(), kSphereR, chord + 1e-12);
    EXPECT_LT(angleDeg(c.normal_world, dir), 2.0 * 360.0 / 192);  // within a facet's size
  }
}

TEST(Shapes, ChordalErrorsOfTheCurvedSurfaces) {
  const double barrel = kBarrelR - Scene(makeShape("barrel")).distance({0, 0, 0.4});
  const double wall = 0.6 - Scene(makeShape("concave_wall")).distance({0, 0, 0.4});
  const double bowl = 0.29 - Scene(makeShape("bowl")).distance({0, 0, 0.3});
  std::cout << "chordal error mm: barrel " << barrel * 1e3 << ", concave_wall " << wall * 1e3
            << ", bowl (inside) " << bowl * 1e3 << "\n";
  EXPECT_NEAR(barrel, kBarrelR * (1.0 - std::cos(kPi / 720)), 1e-12);
  EXPECT_LT(barrel, 2e-5);
  EXPECT_LT(wall, 2e-5);
  EXPECT_LT(bowl, 1e-4);
}

TEST(Shapes, AreClosedOutwardAndFaithful) {
  using Surface = CGAL::Surface_mesh<CGAL::Simple_cartesian<double>::Point_3>;
  namespace PMP = CGAL::Polygon_mesh_processing;
  const double ri = 0.29, t = 0.02;
  const std::map<std::string, double> volume{
      {"barrel", kPi * kBarrelR * kBarrelR * kBarrelH},
      {"box", 0.6 * 0.4 * 0.8},
      {"concave_wall", deg2rad(120.0) / 2.0 * (0.62 * 0.62 - 0.36) * 0.8},
      {"wavy_wall", 1.2 * t * 0.8},
      {"sphere", 4.0 / 3.0 * kPi * std::pow(kSphereR, 3)},
      {"bowl", 2.0 / 3.0 * kPi * (std::pow(0.3, 3) - std::pow(ri, 3))}};
  for (const std::string& name : shapeNames()) {
    SCOPED_TRACE(name);
    const TriangleMesh m = makeShape(name);
    Surface sm;
    for (const Vector3d& v : m.vertices) sm.add_vertex({v.x(), v.y(), v.z()});
    for (const Eigen::Vector3i& f : m.faces)
      ASSERT_NE(sm.add_face(Surface::Vertex_index(f[0]), Surface::Vertex_index(f[1]),
                            Surface::Vertex_index(f[2])),
                Surface::null_face());
    EXPECT_TRUE(CGAL::is_closed(sm));
    EXPECT_TRUE(PMP::is_outward_oriented(sm));
    EXPECT_NEAR(PMP::volume(sm) / volume.at(name), 1.0, 1e-3);
    const MeshReport report = inspectMesh(m);  // exact predicates, for the coplanar wall faces
    EXPECT_TRUE(report.closed && report.outward);
    EXPECT_FALSE(report.self_intersecting);
    EXPECT_NEAR(signedVolume(m) / volume.at(name), 1.0, 1e-3);
    EXPECT_NEAR(bounds(m).min().z(), 0.0, 1e-12);
  }
  const Eigen::AlignedBox3d b = bounds(makeShape("barrel"));
  EXPECT_NEAR((b.min() - Vector3d(-kBarrelR, -kBarrelR, 0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((b.max() - Vector3d(kBarrelR, kBarrelR, kBarrelH)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(bounds(makeShape("sphere")).max().z(), 2 * kSphereR, 1e-12);
  EXPECT_NEAR(bounds(makeShape("bowl")).max().z(), 0.3, 1e-12);
  EXPECT_NEAR(bounds(makeShape("concave_wall")).min().x(), -0.62, 1e-12);
}

TEST(Shapes, ResolutionOverrideAndNames) {
  const TriangleMesh coarse = makeBarrel(1.0, 1.0, {64, 2});
  EXPECT_EQ(coarse.vertices.size(), 64u * 3 + 2);
  EXPECT_EQ(coarse.faces.size(), 64u * 2 * 2 + 2 * 64);
  EXPECT_EQ(makeShape("barrel").vertices.size(), 720u * 9 + 2);
  // 256 x 64 is a resolution like any other, not the marker for the shape's own (192 x 96 for the
  // sphere): it was, so that asking for it gave the default.
  EXPECT_EQ(makeBarrel(1.0, 1.0, {256, 64}).vertices.size(), 256u * 65 + 2);
  EXPECT_NE(makeShape("sphere", {256, 64}).vertices.size(), makeShape("sphere").vertices.size());
  EXPECT_EQ(makeShape("box").faces.size(), 12u);
  try {
    makeShape("cone");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("wavy_wall"), std::string::npos) << e.what();
  }
}

TEST(Shapes, TheMinimumResolutionIsTheCoarsestSolid) {
  EXPECT_FALSE(minimumResolution("box"));
  EXPECT_THROW(minimumResolution("cone"), std::invalid_argument);
  for (const std::string& name : shapeNames()) {
    SCOPED_TRACE(name);
    const std::optional<ShapeResolution> least = minimumResolution(name);
    if (!least) continue;
    const MeshReport report = inspectMesh(makeShape(name, *least));
    EXPECT_TRUE(report.closed && report.outward);
    EXPECT_GT(report.volume_m3, 0.0);
  }
  // One ring less is no solid: the sphere of 1 ring was two poles and no face.
  EXPECT_EQ(minimumResolution("sphere")->rings, 2);
  EXPECT_THROW(makeSphere(0.3, {3, 1}), std::invalid_argument);
}

TEST(Shapes, InspectFlagsBadMeshes) {
  TriangleMesh m = makeBox(1, 1, 1);
  std::swap(m.faces[0][1], m.faces[0][2]);  // one face wound inwards
  EXPECT_FALSE(inspectMesh(m).manifold);
  m = makeBox(1, 1, 1);
  m.faces.pop_back();
  const MeshReport open = inspectMesh(m);
  EXPECT_TRUE(open.manifold);
  EXPECT_FALSE(open.closed);
  m = makeBox(1, 1, 1);
  for (Eigen::Vector3i& f : m.faces) std::swap(f[1], f[2]);
  const MeshReport inside_out = inspectMesh(m);
  EXPECT_TRUE(inside_out.closed);
  EXPECT_FALSE(inside_out.outward);
  EXPECT_NEAR(inspectMesh(makeBox(1, 2, 3)).volume_m3, 6.0, 1e-12);
}

TEST(Scene, RejectsEmptyAndAcceptsNonManifold) {
  EXPECT_THROW(Scene(TriangleMesh{}), std::invalid_argument);
  TriangleMesh fin;  // three triangles on one edge, plus a degenerate one
  fin.vertices = {{0, -1, 0}, {0, 1, 0}, {1, 0, 0}, {-1, 0, 0}, {0, 0, 1}};
  fin.faces = {{0, 1, 2}, {0, 1, 3}, {0, 1, 4}, {0, 0, 1}};
  const Scene scene(fin);
  const auto hit = scene.raycast({0.5, 0.0, 1.0}, -Vector3d::UnitZ(), 5.0);
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->face, 0);
  EXPECT_NEAR(hit->distance_m, 1.0, 1e-12);
}

TEST(Scene, ConstQueriesFromThreads) {
  const Scene scene(makeShape("sphere"));
  const auto cast = [&](int i) {
    const double phi = 0.01 * i;
    return scene
        .raycast({2 * std::cos(phi), 2 * std::sin(phi), 0.3 + 0.1 * std::sin(i)},
                 {-std::cos(phi), -std::sin(phi), 0.0}, 5.0)
        ->distance_m;
  };
  std::vector<double> serial(4000), parallel(4000);
  for (int i = 0; i < 4000; ++i) serial[i] = cast(i);
  std::vector<std::thread> pool;
  for (int t = 0; t < 4; ++t)
    pool.emplace_back([&, t] {
      for (int i = t; i < 4000; i += 4) parallel[i] = cast(i);
    });
  for (std::thread& th : pool) th.join();
  EXPECT_EQ(serial, parallel);
}

TEST(MeshIo, RoundTripEveryFormat) {
  const TempDir dir;
  const TriangleMesh m = makeShape("barrel");
  for (const std::string ext : {"ply", "obj", "stl", "glb", "gltf", "off"}) {
    SCOPED_TRACE(ext);
    const std::string path = (dir.path / ("barrel." + ext)).string();
    saveMesh(m, path);
    const TriangleMesh back = loadMesh(path);
    EXPECT_EQ(back.faces.size(), m.faces.size());
    EXPECT_EQ(back.vertices.size(), m.vertices.size());
    EXPECT_TRUE(bounds(back).isApprox(bounds(m), 1e-6));
    EXPECT_NEAR(signedVolume(back) / signedVolume(m), 1.0, 1e-5);  // winding kept
  }
  EXPECT_TRUE(fs::exists(dir.path / "barrel.mtl"));
  EXPECT_TRUE(fs::exists(dir.path / "barrel.bin"));
  for (const fs::directory_entry& e : fs::directory_iterator(dir.path))
    EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << e.path();
}

namespace {

// A write that fails part-way through, as on a full disk. Writes past RLIMIT_FSIZE fail with
// EFBIG (SIGXFSZ ignored), which holds for root too, unlike a read-only folder.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    getrlimit(RLIMIT_FSIZE, &old_);
    old_handler_ = std::signal(SIGXFSZ, SIG_IGN);
    rlimit limit = old_;
    limit.rlim_cur = bytes;
    setrlimit(RLIMIT_FSIZE, &limit);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &old_);
    std::signal(SIGXFSZ, old_handler_);
  }

 private:
  rlimit old_{};
  void (*old_handler_)(int) = nullptr;
};

}  // namespace

TEST(MeshIo, AWriteThatFailsLeavesNoFileAndKeepsTheOldOne) {
  // assimp's PLY, OBJ and STL writers reported success for a truncated file.
  const TempDir dir;
  const TriangleMesh big = makeShape("barrel");  // every format over 200 kB
  for (const std::string ext : {"ply", "obj", "stl", "glb", "gltf", "off"}) {
    SCOPED_TRACE(ext);
    const fs::path sub = dir.path / ext;
    fs::create_directories(sub);
    const std::string path = (sub / ("mesh." + ext)).string();
    saveMesh(makeShape("box"), path);  // the old file, well under the limit
    std::map<fs::path, std::string> before;
    for (const fs::directory_entry& e : fs::directory_iterator(sub)) {
      std::ifstream f(e.path(), std::ios::binary);
      before[e.path()] = std::string((std::istreambuf_iterator<char>(f)), {});
    }
    std::string message = "no error";
    {
      const FileSizeLimit limit(16 * 1024);
      try {
        saveMesh(big, path);
      } catch (const std::runtime_error& e) {
        message = e.what();
      }
    }
    EXPECT_NE(message.find("cannot write mesh '" + path + "'"), std::string::npos) << message;
    EXPECT_NE(message.find(std::strerror(EFBIG)), std::string::npos) << message;
    if (ext == "gltf") {  // the .gltf is written, its .bin is not: the side file is named
      EXPECT_NE(message.find("mesh.bin"), std::string::npos) << message;
    }
    // The old file and its side files as they were, nothing else: no temporary, no new .mtl.
    std::map<fs::path, std::string> after;
    for (const fs::directory_entry& e : fs::directory_iterator(sub)) {
      std::ifstream f(e.path(), std::ios::binary);
      after[e.path()] = std::string((std::istreambuf_iterator<char>(f)), {});
    }
    EXPECT_TRUE(after == before);
    EXPECT_EQ(loadMesh(path).faces.size(), 12u);
  }
}

TEST(MeshIo, VertexValuesThatCannotBeWrittenSayWhy) {
  const TempDir dir;
  const std::string path = (dir.path / "error.ply").string();
  const TriangleMesh box = makeShape("box");
  saveMeshWithVertexValues(box, std::vector<double>(box.vertices.size(), 0.0), 0.005, path);
  const auto old_size = fs::file_size(path);
  const TriangleMesh big = makeShape("barrel");
  std::string message = "no error";
  {
    const FileSizeLimit limit(16 * 1024);
    try {
      saveMeshWithVertexValues(big, std::vector<double>(big.vertices.size(), 0.0), 0.005, path);
    } catch (const std::runtime_error& e) {
      message = e.what();
    }
  }
  EXPECT_NE(message.find("cannot write mesh '" + path + "': " + std::strerror(EFBIG)),
            std::string::npos)
      << message;
  EXPECT_EQ(fs::file_size(path), old_size);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path), fs::directory_iterator()), 1);
}

TEST(MeshIo, ErrorColourScale) {
  EXPECT_EQ(errorColour(0.0, 0.005), Eigen::Vector3i(0, 0, 255));
  EXPECT_EQ(errorColour(-1.0, 0.005), Eigen::Vector3i(0, 0, 255));
  EXPECT_EQ(errorColour(0.005 / 3, 0.005), Eigen::Vector3i(0, 255, 0));
  EXPECT_EQ(errorColour(0.005 * 2 / 3, 0.005), Eigen::Vector3i(255, 255, 0));
  EXPECT_EQ(errorColour(0.005, 0.005), Eigen::Vector3i(255, 0, 0));
  EXPECT_EQ(errorColour(1.0, 0.005), Eigen::Vector3i(255, 0, 0));
  EXPECT_EQ(errorColour(0.005 / 6, 0.005), Eigen::Vector3i(0, 128, 128));  // halfway blue-green
  EXPECT_EQ(errorColour(std::nan(""), 0.005), Eigen::Vector3i(128, 128, 128));
}

TEST(MeshIo, VertexValuesAsColourAndQuality) {
  const TempDir dir;
  const TriangleMesh m = makeShape("box");
  std::vector<double> values;
  for (std::size_t i = 0; i < m.vertices.size(); ++i) values.push_back(0.001 * double(i));
  const std::string path = (dir.path / "error.ply").string();
  saveMeshWithVertexValues(m, values, 0.005, path);
  // assimp reads it as the same mesh ...
  const TriangleMesh back = loadMesh(path);
  EXPECT_EQ(back.faces.size(), m.faces.size());
  EXPECT_EQ(back.vertices.size(), m.vertices.size());
  // ... and the bytes hold each vertex's position, colour and value in the declared layout.
  std::ifstream f(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(f)), {});
  const std::size_t body = bytes.find("end_header\n") + 11;
  ASSERT_NE(bytes.find("property float quality"), std::string::npos);
  ASSERT_NE(bytes.find("property uchar red"), std::string::npos);
  const std::size_t stride = 3 * 4 + 3 + 4;
  ASSERT_GE(bytes.size(), body + stride * m.vertices.size() + m.faces.size() * 13);
  EXPECT_EQ(bytes.size(), body + stride * m.vertices.size() + m.faces.size() * 13);
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    const char* v = bytes.data() + body + i * stride;
    float x, quality;
    std::memcpy(&x, v, 4);
    std::memcpy(&quality, v + 15, 4);
    EXPECT_FLOAT_EQ(x, static_cast<float>(m.vertices[i].x()));
    EXPECT_FLOAT_EQ(quality, static_cast<float>(values[i]));
    const Eigen::Vector3i c = errorColour(values[i], 0.005);
    EXPECT_EQ(static_cast<unsigned char>(v[12]), c[0]) << i;
    EXPECT_EQ(static_cast<unsigned char>(v[14]), c[2]) << i;
  }
  EXPECT_THROW(saveMeshWithVertexValues(m, {1.0}, 0.005, path), std::runtime_error);
  EXPECT_THROW(saveMeshWithVertexValues(m, values, 0.0, path), std::runtime_error);
}

TEST(MeshIo, BinaryPlyStartingWithANewlineByte) {
  // The wavy wall's first vertex x = 0.02f has 0x0A as its low byte, which assimp's PLY reader
  // would skip; saveMesh renumbers a vertex so the file reads back.
  const TempDir dir;
  const TriangleMesh m = makeShape("wavy_wall");
  const std::string path = (dir.path / "wavy.ply").string();
  saveMesh(m, path);
  const TriangleMesh back = loadMesh(path);
  EXPECT_EQ(back.vertices.size(), m.vertices.size());
  EXPECT_EQ(back.faces.size(), m.faces.size());
  EXPECT_TRUE(bounds(back).isApprox(bounds(m), 1e-6));
  EXPECT_NEAR(signedVolume(back) / signedVolume(m), 1.0, 1e-5);
}

// assimp 5.2 skips a binary PLY's first data byte when it is a line feed and reads the rest one
// byte off (a mesh: a validation error or an abort in its triangulation; a cloud: other points,
// silently). Such files, from any writer, are read with CGAL: the same vertices and faces.
TEST(MeshIo, AnyBinaryPlyStartingWithANewlineByteReadsRight) {
  const TempDir dir;
  const auto write = [&](const std::string& name, int faces) {
    std::string header =
        "ply\nformat binary_little_endian 1.0\nelement vertex 4\n"
        "property float x\nproperty float y\nproperty float z\n";
    if (faces > 0)
      header +=
          "element face " + std::to_string(faces) + "\nproperty list uchar int vertex_indices\n";
    header += "end_header\n";
    std::ofstream f(dir.path / name, std::ios::binary);
    f << header;
    const unsigned char x_bytes[4] = {0x0A, 0x00, 0x80, 0x3F};  // 1.0000006f, low byte '\n'
    float x = 0.0f;
    std::memcpy(&x, x_bytes, 4);
    const float v[4][3] = {{x, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
    f.write(reinterpret_cast<const char*>(v), sizeof v);
    const std::array<std::int32_t, 3> triangles[2] = {{0, 1, 2}, {1, 2, 3}};
    for (int k = 0; k < faces; ++k) {
      f.put(3);
      f.write(reinterpret_cast<const char*>(triangles[k].data()), 12);
    }
    return std::make_pair((dir.path / name).string(), x);
  };
  const auto [mesh_path, x] = write("mesh.ply", 2);
  const TriangleMesh m = loadMesh(mesh_path);
  ASSERT_EQ(m.vertices.size(), 4u);
  ASSERT_EQ(m.faces.size(), 2u);
  EXPECT_EQ(m.vertices[0], Eigen::Vector3d(x, 0, 0));
  EXPECT_EQ(m.vertices[3], Eigen::Vector3d(1, 1, 1));
  EXPECT_EQ(m.faces[1], Eigen::Vector3i(1, 2, 3));
  // As assimp gives a mesh: only the vertices its faces use (vertex 3 here), renumbered.
  const TriangleMesh one = loadMesh(write("one.ply", 1).first);
  EXPECT_EQ(one.vertices.size(), 3u);
  EXPECT_EQ(one.faces.size(), 1u);
  const TriangleMesh cloud = loadPointsOrMesh(write("cloud.ply", 0).first);
  ASSERT_EQ(cloud.vertices.size(), 4u);
  EXPECT_TRUE(cloud.faces.empty());
  EXPECT_EQ(cloud.vertices[0], Eigen::Vector3d(x, 0, 0));
  EXPECT_EQ(cloud.vertices[2], Eigen::Vector3d(0, 0, 1));
  // A mesh whose every vertex has such an x, which the writer cannot renumber away: 1 cm box.
  const std::string box = (dir.path / "box.ply").string();
  saveMesh(makeBox(0.01, 0.01, 0.01), box);
  EXPECT_EQ(loadMesh(box).faces.size(), 12u);
}

TEST(MeshIo, TransformedAndBounds) {
  const Eigen::Isometry3d T(Eigen::Translation3d(1, 2, 3) *
                            Eigen::AngleAxisd(kPi / 2, Vector3d::UnitZ()));
  const Eigen::AlignedBox3d b = bounds(transformed(makeBox(0.6, 0.4, 0.8), 2.0, T));
  EXPECT_TRUE(b.min().isApprox(Vector3d(0.6, 1.4, 3.0), 1e-12));
  EXPECT_TRUE(b.max().isApprox(Vector3d(1.4, 2.6, 4.6), 1e-12));
}

// assimp took a negative element count as none: a mesh with 'element face -2' was read as a
// cloud of its vertices, silently.
TEST(MeshIo, ANegativeElementCountIsACorruptHeader) {
  const TempDir dir;
  const std::string path = (dir.path / "neg.ply").string();
  std::ofstream(path) << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty "
                         "float y\nproperty float z\nelement face -2\nproperty list uchar int "
                         "vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
  for (const auto load : {&loadMesh, &loadPointsOrMesh})
    EXPECT_NE(errorOf(path, load).find("'element face -2' gives no count of 0 or more"),
              std::string::npos)
        << errorOf(path, load);
}

// A barrel's cap is a fan: at 32768 segments that many triangles share their first vertex, which
// CGAL's distance-query kd-tree took as each one's point and split one by one, 32768 calls deep:
// a stack overflow (segfault) in `evaluate` and `run --mesh` of a mesh `surfmap mesh` writes.
TEST(Scene, AFanOfManyTrianglesIsQueriedWithoutOverflow) {
  ShapeResolution res;
  res.segments = 32768;
  res.rings = 1;
  const Scene barrel(makeBarrel(0.286, 0.851, res));
  const ClosestPoint cap = barrel.closest({0.01, 0.02, 0.9});
  EXPECT_NEAR(cap.distance_m, 0.9 - 0.851, 1e-9);
  EXPECT_NEAR(barrel.closest({1.0, 0.0, 0.4}).distance_m, 1.0 - 0.286, 1e-6);
}

TEST(MeshIo, ErrorsNameTheFile) {
  const TempDir dir;
  const std::string missing = (dir.path / "missing.ply").string();
  const std::string empty = (dir.path / "empty.ply").string();
  const std::string corrupt = (dir.path / "corrupt.ply").string();
  std::ofstream(empty).close();
  std::ofstream(corrupt) << "\x13\x37garbage\xff\xfe not a mesh \x01\x02\x03";
  // A scenario named as a mesh: assimp's guess at its format ("Invalid .ply file", for a YAML that
  // names a .ply) is said to be a guess.
  const std::string yaml = (dir.path / "scenario.yaml").string();
  std::ofstream(yaml) << "object:\n  mesh: ../meshes/sphere.ply\n";
  EXPECT_NE(errorOf(yaml).find("(a .yaml file: surfmap reads meshes and clouds as OBJ, STL, PLY"),
            std::string::npos)
      << errorOf(yaml);
  // assimp reads paper_barrel.yaml as an empty scene: "truncated or corrupt?" blamed the file.
  const std::string scenario =
      std::string(SURFMAP_SOURCE_DIR) + "/datasets/scenarios/paper_barrel.yaml";
  EXPECT_NE(errorOf(scenario).find("(a .yaml file: surfmap reads"), std::string::npos)
      << errorOf(scenario);
  EXPECT_EQ(errorOf(scenario).find("truncated"), std::string::npos) << errorOf(scenario);
  for (const auto& [path, what] :
       {std::pair{missing, "does not exist"}, {empty, "is empty"}, {corrupt, "cannot read mesh"}}) {
    const std::string msg = errorOf(path);
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
  try {
    saveMesh(makeBox(1, 1, 1), (dir.path / "box.xyz").string());
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(".ply"), std::string::npos) << e.what();
  }
  EXPECT_THROW(saveMesh(makeBox(1, 1, 1), (dir.path / "no" / "box.ply").string()),
               std::runtime_error);
}

namespace {

// A glTF of one unit square (z = 0, facing +z) that the nodes place: `nodes` is the JSON array of
// nodes, `roots` the scene's. Each node with "mesh": 0 holds a copy.
std::string squareGltf(const fs::path& dir, const std::string& name, const std::string& nodes,
                       const std::string& roots = "[0]",
                       const std::string& primitive = R"("indices": 1)") {
  const float positions[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  const std::uint32_t indices[6] = {0, 1, 2, 0, 2, 3};
  std::ofstream bin(dir / (name + ".bin"), std::ios::binary);
  bin.write(reinterpret_cast<const char*>(positions), sizeof positions);
  bin.write(reinterpret_cast<const char*>(indices), sizeof indices);
  const std::string path = (dir / (name + ".gltf")).string();
  std::ofstream(path) << R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": )"
                      << roots << R"(}], "nodes": )" << nodes << R"(,
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, )"
                      << primitive << R"(}]}],
    "accessors": [
      {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
       "min": [0, 0, 0], "max": [1, 1, 0]},
      {"bufferView": 1, "componentType": 5125, "count": 6, "type": "SCALAR"}],
    "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                    {"buffer": 0, "byteOffset": 48, "byteLength": 24}],
    "buffers": [{"byteLength": 72, "uri": ")"
                      << name << R"(.bin"}]})";
  return path;
}

double area(const TriangleMesh& m) {
  double a = 0.0;
  for (const Eigen::Vector3i& f : m.faces)
    a += 0.5 *
         (m.vertices[f[1]] - m.vertices[f[0]]).cross(m.vertices[f[2]] - m.vertices[f[0]]).norm();
  return a;
}

}  // namespace

// The CGAL path for such files (above) triangulates a polygon as assimp does: an L-shaped
// hexagon starting at a convex corner, which a fan from that corner folds over itself (4 m^2,
// one triangle facing down), is 3 m^2 of upward triangles.
TEST(MeshIo, AConcavePolygonInANewlineStartingPlyIsTriangulatedInside) {
  const TempDir dir;
  const std::string path = (dir.path / "ell.ply").string();
  {
    std::ofstream f(path, std::ios::binary);
    f << "ply\nformat binary_little_endian 1.0\nelement vertex 6\n"
         "property float x\nproperty float y\nproperty float z\nelement face 1\n"
         "property list uchar int vertex_indices\nend_header\n";
    const unsigned char x_bytes[4] = {0x0A, 0x00, 0x00, 0x40};  // 2.0000024f, low byte '\n'
    float x = 0.0f;
    std::memcpy(&x, x_bytes, 4);
    // Counter-clockwise seen from +z: (2, 1), (1, 1), (1, 2), (0, 2), (0, 0), (2, 0).
    const float v[6][3] = {{x, 1, 0}, {1, 1, 0}, {1, 2, 0}, {0, 2, 0}, {0, 0, 0}, {2, 0, 0}};
    f.write(reinterpret_cast<const char*>(v), sizeof v);
    const std::int32_t face[6] = {0, 1, 2, 3, 4, 5};
    f.put(6);
    f.write(reinterpret_cast<const char*>(face), sizeof face);
  }
  const TriangleMesh m = loadMesh(path);
  EXPECT_EQ(m.vertices.size(), 6u);
  ASSERT_EQ(m.faces.size(), 4u);
  EXPECT_NEAR(area(m), 3.0, 1e-5);
  for (const Eigen::Vector3i& t : m.faces)
    EXPECT_GT((m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]).z(),
              0.0);
}

TEST(MeshIo, ACloudsNodeTransformIsApplied) {
  // The square's corners as points (glTF mode 0), 2 mm up: placed as a mesh is (assimp gives
  // each point a face of one index, so the mesh path places them).
  const TempDir dir;
  const TriangleMesh cloud = loadPointsOrMesh(
      squareGltf(dir.path, "cloud", R"([{"mesh": 0, "translation": [0.5, 0, 0.002]}])", "[0]",
                 R"("mode": 0)"));
  ASSERT_EQ(cloud.vertices.size(), 4u);
  EXPECT_TRUE(cloud.faces.empty());
  // glTF's +z is surfmap's -y (its +y up is surfmap's +z).
  for (const Vector3d& v : cloud.vertices) EXPECT_NEAR(v.y(), -0.002, 1e-9);
  EXPECT_NEAR(bounds(cloud).min().x(), 0.5, 1e-9);
}

TEST(MeshIo, NodeTransformsAreAppliedHoweverSmall) {
  // assimp's PreTransformVertices took transforms within 1 % of identity for identity.
  const TempDir dir;
  for (const auto load : {&loadMesh, &loadPointsOrMesh}) {
    const TriangleMesh up =
        load(squareGltf(dir.path, "up", R"([{"mesh": 0, "translation": [0, 0, 0.002]}])"));
    ASSERT_EQ(up.vertices.size(), 4u);
    // glTF's +z is surfmap's -y (its +y up is surfmap's +z).
    for (const Vector3d& v : up.vertices) EXPECT_NEAR(v.y(), -0.002, 1e-9);

    const TriangleMesh scaled =
        load(squareGltf(dir.path, "scaled", R"([{"mesh": 0, "scale": [1.005, 1.005, 1.005]}])"));
    EXPECT_NEAR(area(scaled), 1.005 * 1.005, 1e-6);

    // A parent's transform and its child's, 1 mm each.
    const TriangleMesh nested = load(squareGltf(dir.path, "nested",
                                                R"([{"children": [1], "translation": [0, 0, 0.001]},
            {"mesh": 0, "translation": [0, 0, 0.001]}])"));
    for (const Vector3d& v : nested.vertices) EXPECT_NEAR(v.y(), -0.002, 1e-9);

    // One mesh placed by two nodes: both copies, each where its node puts it.
    const TriangleMesh twice = load(squareGltf(
        dir.path, "twice",
        R"([{"children": [1, 2]}, {"mesh": 0}, {"mesh": 0, "translation": [0, 0, 0.003]}])"));
    ASSERT_EQ(twice.vertices.size(), 8u);
    ASSERT_EQ(twice.faces.size(), 4u);
    int low = 0, high = 0;
    for (const Vector3d& v : twice.vertices) {
      low += std::abs(v.y()) < 1e-9;
      high += std::abs(v.y() + 0.003) < 1e-9;
    }
    EXPECT_EQ(low, 4);
    EXPECT_EQ(high, 4);

    // A mirror keeps the faces facing the way they did (glTF +z, surfmap -y): the winding is
    // reversed with it.
    const TriangleMesh mirrored =
        load(squareGltf(dir.path, "mirrored", R"([{"mesh": 0, "scale": [-1, 1, 1]}])"));
    EXPECT_NEAR(bounds(mirrored).min().x(), -1.0, 1e-9);
    for (const Eigen::Vector3i& f : mirrored.faces) {
      const Vector3d n = (mirrored.vertices[f[1]] - mirrored.vertices[f[0]])
                             .cross(mirrored.vertices[f[2]] - mirrored.vertices[f[0]]);
      EXPECT_LT(n.y(), 0.0);
    }
  }
}

// A glTF is +y up: a square standing in glTF's x-y plane (up its +y) stands in surfmap's x-z
// plane, and a mesh surfmap writes as glTF lies in the file with its +z along the file's +y.
TEST(MeshIo, AGltfIsReadAndWrittenYUp) {
  const TempDir dir;
  const TriangleMesh standing = loadMesh(squareGltf(dir.path, "standing", R"([{"mesh": 0}])"));
  const Eigen::AlignedBox3d box = bounds(standing);
  EXPECT_NEAR(box.min().z(), 0.0, 1e-9);
  EXPECT_NEAR(box.max().z(), 1.0, 1e-9);
  EXPECT_NEAR(box.max().y() - box.min().y(), 0.0, 1e-9);
  // A 2 m tall box written as glb: assimp's own reader (no turn) sees it 2 m along +y.
  const std::string glb = (dir.path / "tall.glb").string();
  saveMesh(makeBox(0.5, 0.5, 2.0), glb);
  Assimp::Importer importer;
  const aiScene* raw = importer.ReadFile(glb, aiProcess_PreTransformVertices);
  ASSERT_NE(raw, nullptr);
  float lo = 1e9f, hi = -1e9f;
  for (unsigned int v = 0; v < raw->mMeshes[0]->mNumVertices; ++v) {
    lo = std::min(lo, raw->mMeshes[0]->mVertices[v].y);
    hi = std::max(hi, raw->mMeshes[0]->mVertices[v].y);
  }
  EXPECT_NEAR(hi - lo, 2.0, 1e-6);
  // And back: the same box, upright.
  EXPECT_NEAR(bounds(loadMesh(glb)).sizes().z(), 2.0, 1e-6);
}

TEST(MeshIo, AnOffFaceIndexingAMissingVertexIsRefused) {
  // assimp's OFF reader used the last vertex instead, and 0 for an index that is not there.
  const TempDir dir;
  const std::string past = (dir.path / "past.off").string();
  const std::string missing = (dir.path / "missing.off").string();
  const std::string renamed = (dir.path / "past.mesh3d").string();  // read as OFF by its content
  std::ofstream(past) << "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n";
  std::ofstream(missing) << "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n";
  fs::copy_file(past, renamed);
  for (const auto load : {&loadMesh, &loadPointsOrMesh})
    for (const auto& [path, what] :
         {std::pair{past, "line 6: vertex index 7 is out of range (3 vertices, 0 to 2)"},
          {missing, "line 6: a face of 3 vertices lists 2 vertex indices"},
          {renamed, "vertex index 7"}}) {
      std::string message = "no error";
      try {
        load(path);
      } catch (const std::runtime_error& e) {
        message = e.what();
      }
      EXPECT_NE(message.find("'" + path + "'"), std::string::npos) << message;
      EXPECT_NE(message.find(what), std::string::npos) << message;
      EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    }
  // The rest of what assimp reads still reads: comments, blank and CRLF lines, a face colour.
  const std::string ok = (dir.path / "ok.off").string();
  std::ofstream(ok) << "# made by hand\nOFF\r\n# counts\n4 2 0\r\n0 0 0\r\n1 0 0\r\n\r\n1 1 0\n"
                       "0 1 0\n3 0 1 2 255 0 0\n3  0\t2 3\n";
  EXPECT_EQ(loadMesh(ok).faces.size(), 2u);
  EXPECT_EQ(loadMesh(ok).vertices.size(), 4u);
}

// Files that load without a usable surface are named: only degenerate faces (a scene with nothing
// to hit), and PLY triangle strips, which assimp read as one triangle.
TEST(MeshIo, AMeshWithoutAreaOrOfStripsIsRefused) {
  const TempDir dir;
  const std::string flat = (dir.path / "flat.obj").string();
  std::ofstream(flat) << "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n";
  const std::string strips = (dir.path / "strips.ply").string();
  std::ofstream(strips) << "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n"
                           "property float y\nproperty float z\nelement tristrips 1\n"
                           "property list int int vertex_indices\nend_header\n0 0 0\n1 0 0\n"
                           "0 1 0\n1 1 0\n4 0 1 2 3\n";
  for (const auto& [path, why] :
       {std::pair{flat, "has no triangle of non-zero area"}, {strips, "element tristrips"}}) {
    const std::string e = errorOf(path);
    EXPECT_NE(e.find("'" + path + "'"), std::string::npos) << e;
    EXPECT_NE(e.find(why), std::string::npos) << e;
  }
}

// assimp 5.2 takes a comment line among an OFF's data for a face (the last face was lost) and skips
// faces of 10 or more vertices, silently: refused, naming the line. A negative index is named.
TEST(MeshIo, AnOffsCommentsAmongTheDataAndLargeFacesAreRefused) {
  const TempDir dir;
  const std::string vertices = "OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n";
  for (const auto& [text, why] :
       {std::pair<std::string, std::string>{
            vertices + "3 0 1 2\n# the second\n3 0 2 3\n",
            "line 8: a comment among the faces, which the reader would take for one"},
        {"OFF\n4 2 0\n0 0 0\n# next\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n",
         "line 4: a comment among the vertices"},
        {vertices + "3 0 1 2\n10 0 1 2 3 0 1 2 3 0 1\n",
         "line 8: a face of 10 vertices, more than the 9 the reader takes"}}) {
    const std::string path = (dir.path / "bad.off").string();
    std::ofstream(path) << text;
    EXPECT_NE(errorOf(path).find(why), std::string::npos) << errorOf(path);
  }
  // Comments before the data, and on a line after its numbers, are read as before.
  const std::string ok = (dir.path / "ok.off").string();
  std::ofstream(ok) << "# made by hand\nOFF\n# counts\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n"
                       "3 0 1 2 # first\n3 0 2 3\n";
  EXPECT_EQ(loadMesh(ok).faces.size(), 2u);
  // A negative index is named as such (not as an index that is missing).
  const std::string negative = (dir.path / "negative.off").string();
  std::ofstream(negative) << "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n";
  EXPECT_NE(errorOf(negative).find("line 6: a face lists a negative vertex index"),
            std::string::npos)
      << errorOf(negative);
}

// assimp's glTF reader drops a face whose index is past the last vertex, and says so only to its
// logger: the rest loaded as if it were the mesh.
TEST(MeshIo, AGltfFaceIndexingAMissingVertexIsRefused) {
  const TempDir dir;
  const float positions[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  const auto write = [&](const std::string& name, std::uint16_t last) {
    const std::uint16_t indices[6] = {0, 1, 2, 1, 3, last};
    {
      std::ofstream bin(dir.path / (name + ".bin"), std::ios::binary);
      bin.write(reinterpret_cast<const char*>(positions), sizeof positions);
      bin.write(reinterpret_cast<const char*>(indices), sizeof indices);
    }
    std::ofstream(dir.path / (name + ".gltf"))
        << R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
  "nodes": [{"mesh": 0}],
  "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
  "buffers": [{"uri": ")"
        << name << R"(.bin", "byteLength": 60}],
  "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                  {"buffer": 0, "byteOffset": 48, "byteLength": 12}],
  "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
                 "min": [0, 0, 0], "max": [1, 1, 0]},
                {"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"}]})";
    return (dir.path / (name + ".gltf")).string();
  };
  EXPECT_EQ(loadMesh(write("good", 2)).faces.size(), 2u);
  const std::string bad = write("bad", 9);
  for (const auto load : {&loadMesh, &loadPointsOrMesh})
    EXPECT_NE(errorOf(bad, load).find("out-of-range indices"), std::string::npos)
        << errorOf(bad, load);
}

// assimp's OFF reader allocates for the header's counts before reading them (3 GB for a 100-byte
// file declaring 2e8 faces) and reads missing lines as zeros: a file that ends early is refused.
// A concave polygon in OBJ, OFF and ASCII PLY (read by assimp), listed from each of its corners:
// assimp's own triangulation split the L-shaped hexagon from some of them across its notch
// (0.16 m^2 instead of 0.12, a Hausdorff distance of 65 mm between two listings of one face).
TEST(MeshIo, AConcavePolygonIsTriangulatedInsideFromAnyCorner) {
  const TempDir dir;
  const double ell[6][2] = {{0, 0}, {0.4, 0}, {0.4, 0.2}, {0.2, 0.2}, {0.2, 0.4}, {0, 0.4}};
  for (int start = 0; start < 6; ++start) {
    SCOPED_TRACE(start);
    const std::string obj = (dir.path / ("ell" + std::to_string(start) + ".obj")).string();
    const std::string off = (dir.path / ("ell" + std::to_string(start) + ".off")).string();
    const std::string ply = (dir.path / ("ell" + std::to_string(start) + ".ply")).string();
    std::ostringstream corners, face;
    for (int k = 0; k < 6; ++k)
      corners << ell[(start + k) % 6][0] << ' ' << ell[(start + k) % 6][1] << " 0\n";
    std::ofstream o(obj), f(off), p(ply);
    std::istringstream lines(corners.str());
    for (std::string line; std::getline(lines, line);) o << "v " << line << "\n";
    o << "f 1 2 3 4 5 6\n";
    f << "OFF\n6 1 0\n" << corners.str() << "6 0 1 2 3 4 5\n";
    p << "ply\nformat ascii 1.0\nelement vertex 6\nproperty float x\nproperty float y\n"
         "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      << corners.str() << "6 0 1 2 3 4 5\n";
    o.close();
    f.close();
    p.close();
    for (const std::string& path : {obj, off, ply}) {
      const TriangleMesh m = loadMesh(path);
      EXPECT_NEAR(area(m), 0.12, 1e-6) << path;
      for (const Eigen::Vector3i& t : m.faces)
        EXPECT_GT(
            (m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]).z(),
            0.0)
            << path;
    }
  }
}

// An OFF holding more faces than its header declares: the reader dropped the rest (a box's six
// faces declared as four lost two, without a word). Refused, naming the line; a comment or blank
// line after the faces is not a face, and declared edges may follow them.
TEST(MeshIo, AnOffWithMoreFacesThanItsHeaderDeclaresIsRefused) {
  const TempDir dir;
  const std::string more = (dir.path / "more.off").string();
  const std::string fine = (dir.path / "fine.off").string();
  const std::string body = "0 0 0\n1 0 0\n0 1 0\n0 0 1\n";
  std::ofstream(more) << "OFF\n4 2 0\n" << body << "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  std::ofstream(fine) << "OFF\n4 4 0\n"
                      << body << "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n\n# the end\n";
  // A line of spaces among the faces is one to the reader, which then drops the last face (with
  // any edge count); among the vertices, one vertex. A DOS end-of-file byte after the faces is
  // nothing.
  const std::string spaces = (dir.path / "spaces.off").string();
  std::ofstream(spaces) << "OFF\n4 4 12\n" << body << "3 0 2 1\n   \n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  const std::string spaced_vertex = (dir.path / "spaced_vertex.off").string();
  std::ofstream(spaced_vertex) << "OFF\n4 4 0\n0 0 0\n  \n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n";
  const std::string ctrl_z = (dir.path / "ctrl_z.off").string();
  std::ofstream(ctrl_z, std::ios::binary) << "OFF\n4 4 0\n"
                                          << body << "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n\x1a";
  for (const auto load : {&loadMesh, &loadPointsOrMesh}) {
    const std::string message = errorOf(more, load);
    EXPECT_NE(message.find("line 9: a line after the 2 faces the header declares"),
              std::string::npos)
        << message;
    EXPECT_EQ(load(fine).faces.size(), 4u);
    EXPECT_NE(errorOf(spaces, load).find("line 8: a line of spaces among the faces"),
              std::string::npos)
        << errorOf(spaces, load);
    EXPECT_NE(errorOf(spaced_vertex, load).find("line 4: a line of spaces among the vertices"),
              std::string::npos)
        << errorOf(spaced_vertex, load);
    EXPECT_EQ(load(ctrl_z).faces.size(), 4u);
  }
}

// glTF's KHR_mesh_quantization was read as garbage (a point 1e-33 mm across, scored as lying on
// the truth) where it quantizes the positions: refused, naming it, before assimp reads it. The
// extension named with float positions (normals quantized, or only listed) reads right.
TEST(MeshIo, AGltfWithQuantizedPositionsIsRefused) {
  const TempDir dir;
  // A 2 m x 2 m grid of 8 triangles at y = 0 (4 m^2), its positions FLOAT (5126).
  const std::string grid =
      R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
      "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}]}],
      "accessors": [{"bufferView": 0, "componentType": 5126, "count": 9, "type": "VEC3",
      "min": [0.0, 0.0, 0.0], "max": [2.0, 0.0, 2.0]}, {"bufferView": 1, "componentType": 5123,
      "count": 24, "type": "SCALAR"}], "bufferViews": [{"buffer": 0, "byteOffset": 0,
      "byteLength": 108}, {"buffer": 0, "byteOffset": 108, "byteLength": 48}], "buffers":
      [{"byteLength": 156, "uri": "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAQAAAAAAAAAAAAAAAAAAAAAAAAIA/AACAPwAAAAAAAIA/AAAAQAAAAAAAAIA/AAAAAAAAAAAAAABAAACAPwAAAAAAAABAAAAAQAAAAAAAAABAAAADAAEAAQADAAQAAQAEAAIAAgAEAAUAAwAGAAQABAAGAAcABAAHAAUABQAHAAgA"}],
      "extensionsUsed": ["KHR_mesh_quantization"]})";
  const std::string listed = (dir.path / "listed.gltf").string();
  std::ofstream(listed) << grid;
  EXPECT_NEAR(area(loadMesh(listed)), 4.0, 1e-6);
  std::string shorts = grid;
  const std::string floats = "\"componentType\": 5126";
  shorts.replace(shorts.find(floats), floats.size(), "\"componentType\": 5122");  // SHORT
  const std::string quantized = (dir.path / "quantized.gltf").string();
  std::ofstream(quantized) << shorts;
  for (const auto load : {&loadMesh, &loadPointsOrMesh}) {
    const std::string message = errorOf(quantized, load);
    EXPECT_NE(message.find("its positions are quantized (KHR_mesh_quantization"), std::string::npos)
        << message;
  }
}

// An OBJ whose mtllib names a folder ("mtllib .") failed as "File read error"; a missing material
// file was only a warning. Both read, and a real material file beside it still does.
TEST(MeshIo, AnObjsMaterialLibraryThatIsAFolderIsLeftOut) {
  const TempDir dir;
  fs::create_directories(dir.path / "sub");
  const std::string tetra =
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  for (const char* lib : {"mtllib .", "mtllib sub\r", "mtllib missing.mtl", "mtllib t.mtl"}) {
    std::ofstream(dir.path / "t.mtl") << "newmtl a\nKd 1 0 0\n";
    const std::string path = (dir.path / "t.obj").string();
    std::ofstream(path) << std::string(lib) << "\n" << tetra;
    const TriangleMesh m = loadMesh(path);
    EXPECT_EQ(m.faces.size(), 4u) << lib;
    EXPECT_EQ(m.vertices.size(), 4u) << lib;
  }
  // A face that is wrong is still refused.
  const std::string bad = (dir.path / "bad.obj").string();
  std::ofstream(bad) << "mtllib .\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n";
  EXPECT_THROW(loadMesh(bad), std::runtime_error);
}

// What assimp's OBJ reader took wrong: a byte order mark lost the first vertex, a vertex of two
// numbers or with a typo was read as 0 (both then "vertex index out of range"), a weight w divided
// the position, and a comment after a face was "Invalid face index". Each is named with its line;
// a vertex colour (six numbers) and w = 1 are fine.
TEST(MeshIo, WhatTheObjReaderWouldMisreadIsNamedWithItsLine) {
  const TempDir dir;
  const std::string tetra = "v 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n";
  const auto file = [&](const std::string& name, const std::string& text) {
    const std::string path = (dir.path / name).string();
    std::ofstream(path, std::ios::binary) << text;
    return path;
  };
  const std::pair<std::string, std::string> bad[] = {
      {"\xEF\xBB\xBFv 0 0 0\n" + tetra,
       "OBJ: line 1: the file starts with a UTF-8 byte order mark"},
      {"v 0 0\n" + tetra, "OBJ: line 1: a vertex with 2 numbers (x y z are needed)"},
      {"v 0 0 O.6\n" + tetra, "OBJ: line 1: 'O.6' where a vertex's number goes"},
      {"v 0 0 0 0.5\n" + tetra, "OBJ: line 1: a vertex weight w = 0.5, by which the reader"},
      {"v 0 0 0\n" + tetra + "f 1 2 3 # the last\n",
       "OBJ: line 9: a comment after a face's indices"}};
  int k = 0;
  for (const auto& [text, what] : bad) {
    const std::string path = file("bad" + std::to_string(k++) + ".obj", text);
    for (const auto load : {&loadMesh, &loadPointsOrMesh}) {
      const std::string message = errorOf(path, load);
      EXPECT_NE(message.find(what), std::string::npos) << message;
    }
  }
  EXPECT_EQ(loadMesh(file("colour.obj", "v 0 0 0 1 0 0\n" + tetra)).faces.size(), 4u);
  EXPECT_EQ(loadMesh(file("w1.obj", "v 0 0 0 1\n# a comment\n" + tetra)).faces.size(), 4u);
  // The mark before a comment loses nothing; lines ending in \r alone (an old Mac's) are lines.
  EXPECT_EQ(loadMesh(file("bom_comment.obj", "\xEF\xBB\xBF# made by hand\nv 0 0 0\n" + tetra))
                .faces.size(),
            4u);
  std::string cr = "v 0 0 0\n" + tetra;
  std::replace(cr.begin(), cr.end(), '\n', '\r');
  EXPECT_EQ(loadMesh(file("cr.obj", cr)).faces.size(), 4u);
  // Vertices alone are no mesh, rather than "truncated or corrupt?".
  const std::string cloud = file("cloud.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
  EXPECT_NE(errorOf(cloud).find("it holds vertices but no faces"), std::string::npos)
      << errorOf(cloud);
  // A glTF that no reader takes is said to be read as glTF, with what to check.
  const std::string broken = file("broken.gltf", "{\"asset\": {\"version\": \"2.0\"");
  EXPECT_NE(errorOf(broken).find("read as glTF 2.0: is its JSON valid"), std::string::npos)
      << errorOf(broken);
}

// A PLY header the reader would misread: a face list under another name ("no faces"), and a
// format PLY does not have ("mFaces[0]::mIndices[0] is out of range"). Another list beside
// vertex_indices (texture coordinates) is fine.
TEST(MeshIo, APlyHeaderTheReaderWouldMisreadIsNamed) {
  const TempDir dir;
  const auto ply = [&](const std::string& name, const std::string& format,
                       const std::string& face_props) {
    const std::string path = (dir.path / name).string();
    std::ofstream(path) << "ply\nformat " << format
                        << " 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                           "property float z\nelement face 1\n"
                        << face_props << "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2"
                        << (face_props.find("texcoord") != std::string::npos ? " 0" : "") << "\n";
    return path;
  };
  const std::string list = "property list uchar int ";
  EXPECT_NE(errorOf(ply("indices.ply", "ascii", list + "indices\n"))
                .find("its face element lists 'indices', which the reader does not take"),
            std::string::npos);
  EXPECT_NE(errorOf(ply("middle.ply", "binary_middle_endian", list + "vertex_indices\n"))
                .find("its header's format 'binary_middle_endian' is none of PLY's"),
            std::string::npos);
  {
    const std::string cloud = (dir.path / "cloud.ply").string();
    std::ofstream(cloud) << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                            "property float y\nproperty float z\nelement face 0\n"
                         << list << "indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
    EXPECT_EQ(loadPointsOrMesh(cloud).vertices.size(), 3u);
  }
  EXPECT_EQ(loadMesh(ply("tex.ply", "ascii",
                         list + "vertex_indices\nproperty list uchar float texcoord\n"))
                .faces.size(),
            1u);
}

TEST(MeshIo, AnOffEndingBeforeItsHeadersCountsIsRefused) {
  const TempDir dir;
  const std::string faces = (dir.path / "faces.off").string();
  const std::string vertices = (dir.path / "vertices.off").string();
  std::ofstream(faces) << "OFF\n3 200000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  std::ofstream(vertices) << "OFF\n2000000000 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  for (const auto load : {&loadMesh, &loadPointsOrMesh})
    for (const auto& [path, what] :
         {std::pair{faces, "declares 200000000 faces, the file ends after 1: truncated"},
          {vertices, "declares 2000000000 vertices, the file ends after 4: truncated"}}) {
      std::string message = "no error";
      try {
        load(path);
      } catch (const std::runtime_error& e) {
        message = e.what();
      }
      EXPECT_NE(message.find(what), std::string::npos) << message;
    }
}

// assimp trusted a PLY header's counts: a file cut short aborted the process in its
// triangulation, and a count beyond the file allocated gigabytes before reading a byte.
TEST(MeshIo, APlyEndingBeforeItsHeadersCountsIsRefused) {
  const TempDir dir;
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const std::string ok = (dir.path / "ok.ply").string();
  const std::string cut_vertex = (dir.path / "cut_vertex.ply").string();
  const std::string cut_face = (dir.path / "cut_face.ply").string();
  const std::string huge = (dir.path / "huge.ply").string();
  std::ofstream(ok) << head << "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  std::ofstream(cut_vertex) << head << "0 0 0\n1 0 0\n";
  std::ofstream(cut_face) << head << "0 0 0\n1 0 0\n0 1 0\n3 0 1\n";
  // assimp reads an ASCII element from one line: all on one line, it read one vertex and
  // aborted in its triangulation.
  const std::string oneline = (dir.path / "oneline.ply").string();
  std::ofstream(oneline) << head << "0 0 0 1 0 0 0 1 0 3 0 1 2\n";
  // Binary, little-endian: 3 vertices of 12 bytes and a face of 1 + 3 x 4, but 2e9 declared.
  {
    std::ofstream f(huge, std::ios::binary);
    f << "ply\nformat binary_little_endian 1.0\nelement vertex 2000000000\nproperty float x\n"
         "property float y\nproperty float z\nelement face 1\n"
         "property list uchar int vertex_indices\nend_header\n";
    const float v[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    f.write(reinterpret_cast<const char*>(v), sizeof v);
  }
  // More than declared: a count too low, whose rest assimp dropped (a face more, or a binary
  // vertex more, than the header says).
  const std::string more = (dir.path / "more.ply").string();
  std::ofstream(more) << head << "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 2 1 0\n";
  const std::string more_bin = (dir.path / "more_bin.ply").string();
  {
    std::ofstream f(more_bin, std::ios::binary);
    f << "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
         "property float y\nproperty float z\nend_header\n";
    const float v[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0};
    f.write(reinterpret_cast<const char*>(v), sizeof v);
  }
  EXPECT_EQ(loadMesh(ok).faces.size(), 1u);
  // Blank lines after the data are none.
  std::ofstream(ok) << head << "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n\n  \n";
  EXPECT_EQ(loadMesh(ok).faces.size(), 1u);
  // What assimp reads is not refused: a comment naming end_header, an element of no properties
  // (however many), CRLF lines.
  const std::string odd = (dir.path / "odd.ply").string();
  std::ofstream(odd) << "ply\r\nformat ascii 1.0\r\ncomment made before end_header\r\n"
                        "element junk 1000000000000000000\r\n"
                        "element vertex 3\r\nproperty float x\r\nproperty float y\r\n"
                        "property float z\r\nelement face 1\r\n"
                        "property list uchar int vertex_indices\r\nend_header\r\n"
                        "0 0 0\r\n1 0 0\r\n0 1 0\r\n3 0 1 2\r\n";
  EXPECT_EQ(errorOf(odd).find("truncated"), std::string::npos) << errorOf(odd);
  for (const auto load : {&loadMesh, &loadPointsOrMesh})
    for (const auto& [path, what] :
         {std::pair{cut_vertex, "ends at vertex 2 of the 3 its header declares (3 vertex, 1 face)"},
          {cut_face, "face 0 (line 13) has fewer values than the header's properties"},
          {oneline, "ends at vertex 1 of the 3 its header declares"},
          {huge, "has room for at most 36 of the 2000000000 vertex its header declares"},
          {more, "1 row follows the 3 vertex, 1 face its header declares: its counts are too low"},
          {more_bin, "12 bytes follow the 3 vertex its header declares"}}) {
      const std::string message = [&, path = path] {
        try {
          load(path);
        } catch (const std::runtime_error& e) {
          return std::string(e.what());
        }
        return std::string("no error");
      }();
      EXPECT_NE(message.find("'" + path + "'"), std::string::npos) << message;
      EXPECT_NE(message.find(what), std::string::npos) << message;
    }
}

// assimp reads by the extension: a file named for another format got that reader's complaint.
TEST(MeshIo, AFileNamedForAnotherFormatIsToldWhatItLooksLike) {
  const TempDir dir;
  const std::string ply_as_stl = (dir.path / "part.stl").string();
  const std::string stl_as_obj = (dir.path / "part.obj").string();
  saveMesh(makeBox(1, 1, 1), (dir.path / "box.ply").string());
  saveMesh(makeBox(1, 1, 1), (dir.path / "box.stl").string());  // binary STL
  fs::copy_file(dir.path / "box.ply", ply_as_stl);
  fs::copy_file(dir.path / "box.stl", stl_as_obj);
  EXPECT_NE(errorOf(ply_as_stl).find("(its content looks like PLY, not .stl: rename it part.ply)"),
            std::string::npos)
      << errorOf(ply_as_stl);
  EXPECT_NE(errorOf(stl_as_obj).find("(its content looks like STL, not .obj: rename it part.stl)"),
            std::string::npos)
      << errorOf(stl_as_obj);
  // A glTF that is neither: assimp answered with another reader's complaint.
  const std::string glb = (dir.path / "bad.glb").string(), gltf = (dir.path / "bad.gltf").string();
  std::ofstream(glb) << "\x01\x02 not a glb at all \xff";
  std::ofstream(gltf) << "garbage, no JSON";
  EXPECT_NE(errorOf(glb).find("a .glb starts with the bytes 'glTF'"), std::string::npos)
      << errorOf(glb);
  EXPECT_NE(errorOf(gltf).find("a .gltf is JSON text"), std::string::npos) << errorOf(gltf);
  // An ASCII STL after spaces is not taken for a binary one cut short; an OFF whose first line is
  // a comment is not taken for an OBJ.
  const std::string spaced = (dir.path / "spaced.stl").string();
  saveMesh(makeBox(1, 1, 1), (dir.path / "box.obj").string());
  {
    std::ofstream f(spaced);
    f << "   solid box\n";
    const TriangleMesh box = makeBox(1, 1, 1);
    for (const Eigen::Vector3i& t : box.faces) {
      f << "facet normal 0 0 0\nouter loop\n";
      for (int k = 0; k < 3; ++k)
        f << "vertex " << box.vertices[t[k]].x() << " " << box.vertices[t[k]].y() << " "
          << box.vertices[t[k]].z() << "\n";
      f << "endloop\nendfacet\n";
    }
    f << "endsolid box\n";
  }
  EXPECT_EQ(loadMesh(spaced).faces.size(), 12u);
  const std::string off = (dir.path / "none.off").string();
  std::ofstream(off) << "# no faces\nOFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n";
  EXPECT_EQ(errorOf(off).find("looks like"), std::string::npos) << errorOf(off);
  // Content that matches its name gets no hint: a corrupt PLY is just corrupt.
  const std::string bad_ply = (dir.path / "bad.ply").string();
  std::ofstream(bad_ply) << "ply\nformat garbage\n";
  EXPECT_EQ(errorOf(bad_ply).find("looks like"), std::string::npos) << errorOf(bad_ply);
}

// A binary STL cut short got "Failed to determine STL storage representation"; an OBJ cut in a
// face line assimp's validation text alone.
TEST(MeshIo, ATruncatedStlOrObjIsSaidToBeTruncated) {
  const TempDir dir;
  const std::string stl = (dir.path / "box.stl").string();
  saveMesh(makeBox(1, 1, 1), stl);  // binary: 84 + 12 x 50 bytes
  fs::resize_file(stl, 84 + 50 * 5 + 20);
  EXPECT_NE(errorOf(stl).find("ends at triangle 5 of the 12 its header declares"),
            std::string::npos)
      << errorOf(stl);
  // Many binary STLs start their header with "solid", as ASCII ones do: such a file cut short
  // got assimp's ASCII parser's complaint. Whole, it still loads (assimp tells it by its size).
  const std::string solid = (dir.path / "solid.stl").string();
  saveMesh(makeBox(1, 1, 1), solid);
  {
    std::fstream f(solid, std::ios::in | std::ios::out | std::ios::binary);
    f.write("solid box exported as binary", 28);
  }
  EXPECT_EQ(loadMesh(solid).faces.size(), 12u);
  fs::resize_file(solid, 84 + 50 * 7 + 3);
  EXPECT_NE(errorOf(solid).find("ends at triangle 7 of the 12 its header declares"),
            std::string::npos)
      << errorOf(solid);
  // Bytes after a binary STL's data, and an ASCII one cut inside a facet, got assimp's account of
  // its reader ("Failed to determine STL storage representation"): the file's fault is named.
  const std::string extra = (dir.path / "extra.stl").string();
  saveMesh(makeBox(1, 1, 1), extra);
  std::ofstream(extra, std::ios::app | std::ios::binary) << "xyz";
  EXPECT_NE(errorOf(extra).find("bytes after its data"), std::string::npos) << errorOf(extra);
  // The same after a header starting "solid": the reader took it for ASCII ("no vertices").
  const std::string solid_extra = (dir.path / "solid_extra.stl").string();
  fs::copy_file(solid, solid_extra);
  fs::resize_file(solid_extra, 84 + 50 * 12);
  std::ofstream(solid_extra, std::ios::app | std::ios::binary) << std::string(100, '\x01');
  EXPECT_NE(
      errorOf(solid_extra).find("holding 100 bytes after the 12 triangles its header declares"),
      std::string::npos)
      << errorOf(solid_extra);
  // An ASCII STL that does not start with "solid" in lower case was taken for binary ("ends at
  // triangle 5 of the 1886351212"), and one with its keywords in upper case (as some CAD
  // exporters write them) held "no points": each is read, as spaces before "solid" always were.
  const std::string facets =
      "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 "
      "0\nendloop\nendfacet\n"
      "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0 1 0\nvertex 0 0 "
      "1\nendloop\nendfacet\n"
      "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0 0 1\nvertex 1 0 "
      "0\nendloop\nendfacet\n";
  std::string upper = facets;
  std::transform(upper.begin(), upper.end(), upper.begin(),
                 [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  for (const std::string& text :
       {"SOLID t\n" + facets + "endsolid t\n", "\n\nsolid t\n" + facets + "endsolid t\n",
        "SOLID T\n" + upper + "ENDSOLID T\n", "Solid t\n" + upper + "EndSolid t\n"}) {
    const std::string path = (dir.path / "start.stl").string();
    std::ofstream(path) << text;
    const TriangleMesh m = loadMesh(path);
    EXPECT_EQ(m.faces.size(), 3u) << text.substr(0, 20);
    EXPECT_EQ(m.vertices.size(), 4u) << text.substr(0, 20);
  }
  // A UTF-8 name is text, not binary data ("ends at triangle 0 of the 1695166496").
  const std::string named = (dir.path / "named.stl").string();
  std::ofstream(named) << "solid W\xC3\xBCrfel\n" << facets << "endsolid W\xC3\xBCrfel\n";
  EXPECT_EQ(loadMesh(named).faces.size(), 3u);
  // An empty binary STL with an upper-case header is binary (assimp: "file is empty").
  const std::string empty_binary = (dir.path / "empty_binary.stl").string();
  {
    std::ofstream f(empty_binary, std::ios::binary);
    f << "SOLID empty" << std::string(69, ' ') << std::string(4, '\0');
  }
  EXPECT_EQ(errorOf(empty_binary).find("an ASCII STL"), std::string::npos) << errorOf(empty_binary);
  const std::string spaced = (dir.path / "spaced.stl").string();
  std::ofstream(spaced) << "   solid t\n" << facets << "endsolid t\n";
  EXPECT_EQ(loadMesh(spaced).faces.size(), 3u);
  const std::string ascii = (dir.path / "cut_ascii.stl").string();
  std::ofstream(ascii) << "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                          "vertex 0 1 0\nendloop\nendfacet\nfacet normal 0 0 1\nouter loop\n";
  EXPECT_NE(errorOf(ascii).find("ends inside a facet"), std::string::npos) << errorOf(ascii);
  std::ofstream(ascii, std::ios::app) << "vertex 0 0 0\n";
  EXPECT_NE(errorOf(ascii).find("facet of other than 3 vertices, or one cut short"),
            std::string::npos)
      << errorOf(ascii);
  const std::string obj = (dir.path / "cut.obj").string();
  std::ofstream(obj) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4\n";
  EXPECT_NE(errorOf(obj).find("(truncated or corrupt?)"), std::string::npos) << errorOf(obj);
}

TEST(MeshIo, ANonFiniteVertexAndAFolderAreRefused) {
  const TempDir dir;
  // JoinIdenticalVertices merged the NaN vertex into another, leaving a degenerate face: it is
  // refused as read, named by its value (assimp numbers an OBJ's vertices per face corner).
  const std::string obj = (dir.path / "nan.obj").string();
  std::ofstream(obj) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 1\nv 0 nan 0\nf 1 2 3\nf 4 5 2\n";
  for (const auto load : {&loadMesh, &loadPointsOrMesh}) {
    EXPECT_NE(errorOf(obj, load).find("a vertex at (0, nan, 0) is not a finite point"),
              std::string::npos)
        << errorOf(obj, load);
    EXPECT_NE(errorOf(dir.path.string(), load).find("is a folder"), std::string::npos)
        << errorOf(dir.path.string(), load);
  }
}

TEST(MeshIo, CommittedMeshesMatchTheGenerators) {
  for (const std::string& name : shapeNames()) {
    SCOPED_TRACE(name);
    const fs::path file = fs::path(SURFMAP_SOURCE_DIR) / "meshes" / (name + ".ply");
    ASSERT_TRUE(fs::exists(file)) << "regenerate with: surfmap mesh " << name;
    EXPECT_LT(fs::file_size(file), 1u << 20);
    const TriangleMesh committed = loadMesh(file.string());
    const TriangleMesh generated = makeShape(name);
    EXPECT_EQ(committed.faces.size(), generated.faces.size());
    EXPECT_EQ(committed.vertices.size(), generated.vertices.size());
    EXPECT_TRUE(bounds(committed).isApprox(bounds(generated), 1e-6));
  }
}

TEST(Scene, DistanceWithAHintIsTheSameDistance) {
  const Scene s(makeBarrel(0.286, 0.851));
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d p(u(rng), u(rng), 0.4 + u(rng));
    // Any surface point is a valid hint; a far one as well as a near one.
    const Eigen::Vector3d hint = s.closest(Eigen::Vector3d(u(rng), u(rng), 0.4)).point_world;
    EXPECT_NEAR(s.distance(p, hint), s.distance(p), 1e-12);
  }
}
