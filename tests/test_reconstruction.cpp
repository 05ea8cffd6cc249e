// Reconstruction: a noiseless scan of the barrel band comes back on the barrel with each method,
// open where the scan ended; bad input is a one-line error; a slow method is stopped.
#include <CGAL/Random.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <stdexcept>
#include <utility>

#include "methods.hpp"  // internal: cleanUp
#include "surfmap/reconstruction/reconstruction.hpp"

namespace rec = surfmap::reconstruction;

namespace {

constexpr double kRadius = 0.286;  // the paper's barrel
constexpr double kZ0 = 0.35, kZ1 = 0.55;
constexpr double kArcHalf = 75.0 * M_PI / 180.0;  // the scan sees +-75 degrees

// What a scanner sees of the barrel from one side: 40 lines in z across a 150 degree arc, 125
// samples each (5000 points, ~6 mm apart along a line, ~5 mm between lines), normals outward.
rec::OrientedPoints barrelScan() {
  rec::OrientedPoints s;
  const int rows = 40, cols = 125;
  const double arc = 2.0 * kArcHalf;
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) {
      // Every other line shifted by half a step, as a raster's lines fall between each other.
      const double a = -arc / 2 + arc * (j + 0.5 * (i % 2)) / cols;
      const double z = kZ0 + (kZ1 - kZ0) * i / (rows - 1);
      const Eigen::Vector3d n(std::cos(a), std::sin(a), 0.0);
      s.points.push_back(Eigen::Vector3d(kRadius * n.x(), kRadius * n.y(), z));
      s.normals.push_back(n);
    }
  return s;
}

double radialError(const Eigen::Vector3d& p) { return std::abs(p.head<2>().norm() - kRadius); }

double faceArea(const surfmap::scene::TriangleMesh& m, const Eigen::Vector3i& f) {
  const Eigen::Vector3d &a = m.vertices[f[0]], &b = m.vertices[f[1]], &c = m.vertices[f[2]];
  return 0.5 * (b - a).cross(c - a).norm();
}

// Edges used by one face only: the mesh's boundary.
int boundaryEdges(const surfmap::scene::TriangleMesh& m) {
  std::map<std::pair<int, int>, int> uses;
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k) {
      const int a = f[k], b = f[(k + 1) % 3];
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  int n = 0;
  for (const auto& [e, count] : uses) n += count == 1;
  return n;
}

double nearestInput(const rec::OrientedPoints& in, const Eigen::Vector3d& q) {
  double best = 1e300;
  for (const auto& p : in.points) best = std::min(best, (p - q).squaredNorm());
  return std::sqrt(best);
}

class EachMethod : public ::testing::TestWithParam<rec::Method> {};

}  // namespace

TEST_P(EachMethod, BarrelBandLiesOnTheBarrel) {
  const rec::OrientedPoints scan = barrelScan();
  const rec::ReconstructionResult r = rec::reconstruct(scan, GetParam(), {});
  ASSERT_TRUE(r.ok) << r.message;
  ASSERT_GT(r.mesh.faces.size(), 500u);
  // Poisson's implicit surface curls where the scan ends, so within 2 cm of the scan's edges it
  // is held to 5 mm; everywhere else every method is within 1 mm of the barrel.
  double worst_inside = 0.0, worst = 0.0;
  for (const auto& v : r.mesh.vertices) {
    const double a = std::abs(std::atan2(v.y(), v.x())) * kRadius;  // arc length from the middle
    const bool inside = v.z() > kZ0 + 0.02 && v.z() < kZ1 - 0.02 && a < kArcHalf * kRadius - 0.02;
    (inside ? worst_inside : worst) = std::max(inside ? worst_inside : worst, radialError(v));
  }
  EXPECT_LT(worst_inside, 1e-3) << rec::methodName(GetParam());
  EXPECT_LT(worst, GetParam() == rec::Method::Poisson ? 5e-3 : 1e-3) << rec::methodName(GetParam());
  // Clean: no zero-area face, no face that uses a vertex twice, no unused vertex.
  std::vector<bool> used(r.mesh.vertices.size(), false);
  int outward = 0;
  for (const auto& f : r.mesh.faces) {
    EXPECT_TRUE(f[0] != f[1] && f[1] != f[2] && f[0] != f[2]);
    EXPECT_GT(faceArea(r.mesh, f), 1e-10);
    for (int k = 0; k < 3; ++k) used[f[k]] = true;
    const Eigen::Vector3d &a = r.mesh.vertices[f[0]], &b = r.mesh.vertices[f[1]],
                          &c = r.mesh.vertices[f[2]];
    const Eigen::Vector3d centre = (a + b + c) / 3.0;
    outward += (b - a).cross(c - a).dot(Eigen::Vector3d(centre.x(), centre.y(), 0.0)) > 0.0;
  }
  EXPECT_EQ(std::count(used.begin(), used.end(), false), 0);
  // Faces point out of the barrel, as the scan's normals do.
  EXPECT_GT(outward, 0.99 * r.mesh.faces.size()) << rec::methodName(GetParam());
  // The scan covered part of the barrel: the result is open, with the scan's edges as boundary.
  EXPECT_GT(boundaryEdges(r.mesh), 100) << rec::methodName(GetParam());
  EXPECT_GE(r.removed_degenerate_faces, 0);
  EXPECT_GT(r.seconds, 0.0);
}

INSTANTIATE_TEST_SUITE_P(Methods, EachMethod,
                         ::testing::Values(rec::Method::AdvancingFront, rec::Method::Poisson,
                                           rec::Method::ScaleSpace),
                         [](const auto& info) {
                           std::string n = rec::methodName(info.param);
                           n.erase(std::remove(n.begin(), n.end(), '-'), n.end());
                           return n;
                         });

TEST(Reconstruction, AdvancingFrontUsesTheMeasuredPoints) {
  const rec::OrientedPoints scan = barrelScan();
  const rec::ReconstructionResult r = rec::reconstruct(scan, rec::Method::AdvancingFront, {});
  ASSERT_TRUE(r.ok) << r.message;
  // It interpolates: every vertex is an input point, and (noiseless, evenly spaced) nearly all
  // input points are vertices.
  for (const auto& v : r.mesh.vertices) EXPECT_LT(nearestInput(scan, v), 1e-12);
  EXPECT_GT(r.mesh.vertices.size(), 0.98 * scan.points.size());
}

// Stacked passes as a map run makes them: `passes` lines of constant z, `step` apart, each
// sampled every `along` over a 120 degree arc and driven out and back (the return samples fall
// between the outgoing ones). The open side of the band is a 495 mm chord.
rec::OrientedPoints stackedPasses(int passes, double step, double along) {
  rec::OrientedPoints s;
  const double arc = 2.0 * M_PI / 3.0;
  const int n = static_cast<int>(arc * kRadius / along);
  for (int i = 0; i < passes; ++i)
    for (int k = 0; k < 2 * n; ++k) {
      const double a = -arc / 2 + arc * ((k < n) ? k : (2 * n - k - 0.5)) / n;
      const Eigen::Vector3d normal(std::cos(a), std::sin(a), 0.0);
      s.points.emplace_back(kRadius * normal.x(), kRadius * normal.y(), kZ0 + i * step);
      s.normals.push_back(normal);
    }
  return s;
}

double longestEdge(const surfmap::scene::TriangleMesh& m) {
  double longest = 0.0;
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k)
      longest = std::max(longest, (m.vertices[f[k]] - m.vertices[f[(k + 1) % 3]]).norm());
  return longest;
}

// The band's faces span the passes and nothing else: no face bridges the open side, and the
// mesh's area is the band's (arc x height). Without the edge bound (factor 0) the front closed
// the band with faces up to the 495 mm chord, a quarter of the area.
TEST(Reconstruction, StackedPassesAreNotBridged) {
  const double step = 0.003, along = 0.001;
  const int passes = 8;
  const rec::OrientedPoints scan = stackedPasses(passes, step, along);
  const double band_area = (2.0 * M_PI / 3.0) * kRadius * (passes - 1) * step;
  for (rec::Method method : {rec::Method::AdvancingFront, rec::Method::ScaleSpace}) {
    const rec::ReconstructionResult r = rec::reconstruct(scan, method, {});
    ASSERT_TRUE(r.ok) << r.message;
    // The widest gap is between passes: 3 mm, a diagonal of sqrt(3² + 0.5²) mm.
    EXPECT_LT(longestEdge(r.mesh), 2.0 * step) << rec::methodName(method);
    double area = 0.0;
    for (const auto& f : r.mesh.faces) area += faceArea(r.mesh, f);
    EXPECT_NEAR(area, band_area, 0.02 * band_area) << rec::methodName(method);
  }
  rec::ReconstructionConfig unbounded;
  unbounded.afsr_max_edge_factor = 0.0;
  const rec::ReconstructionResult r =
      rec::reconstruct(scan, rec::Method::AdvancingFront, unbounded);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_GT(longestEdge(r.mesh), 0.1);
}

// CGAL's spatial sorts draw from its process-wide generator; a call must not depend on what the
// process drew before it (a bench or a map-mode run reconstructs after other CGAL work).
TEST(Reconstruction, SameInputSameMeshWhateverRanBefore) {
  const rec::OrientedPoints scan = stackedPasses(3, 0.003, 0.002);
  // (Poisson, slower, goes through the same ordering.)
  for (rec::Method method : {rec::Method::AdvancingFront, rec::Method::ScaleSpace}) {
    const rec::ReconstructionResult a = rec::reconstruct(scan, method, {});
    for (int i = 0; i < 1000; ++i) (void)CGAL::get_default_random().get_int(0, 1 << 30);
    const rec::ReconstructionResult b = rec::reconstruct(scan, method, {});
    ASSERT_TRUE(a.ok && b.ok) << a.message << b.message;
    // Byte for byte: the same faces in the same order.
    EXPECT_EQ(a.mesh.faces, b.mesh.faces) << rec::methodName(method);
    EXPECT_EQ(a.mesh.vertices, b.mesh.vertices) << rec::methodName(method);
  }
}

TEST(Reconstruction, PoissonIsTrimmedToTheScan) {
  const rec::OrientedPoints scan = barrelScan();
  rec::ReconstructionConfig c;
  c.trim_distance_m = 0.01;
  const rec::ReconstructionResult r = rec::reconstruct(scan, rec::Method::Poisson, c);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_NE(r.message.find("trimmed"), std::string::npos) << r.message;
  double far = 0.0;
  for (const auto& f : r.mesh.faces) {
    const Eigen::Vector3d centre =
        (r.mesh.vertices[f[0]] + r.mesh.vertices[f[1]] + r.mesh.vertices[f[2]]) / 3.0;
    far = std::max(far, nearestInput(scan, centre));
  }
  for (const auto& v : r.mesh.vertices) far = std::max(far, nearestInput(scan, v));
  EXPECT_LE(far, 0.01);
  // Nothing of the closed shell around the unseen side is left: the arc spans +-75 degrees.
  for (const auto& v : r.mesh.vertices) EXPECT_GT(v.x(), kRadius * std::cos(80.0 * M_PI / 180));
}

TEST(Reconstruction, DuplicatesAreRemovedAndNoted) {
  rec::OrientedPoints scan = barrelScan();
  for (int i = 0; i < 100; ++i) {
    scan.points.push_back(scan.points[i]);
    scan.normals.push_back(scan.normals[i]);
  }
  const rec::ReconstructionResult r = rec::reconstruct(scan, rec::Method::AdvancingFront, {});
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_NE(r.message.find("removed 100 duplicate points"), std::string::npos) << r.message;
}

TEST(Reconstruction, CloseRepeatsAreMerged) {
  // A pass driven back over itself: every point again, 10 um off. The repeats merge into the
  // first pass (merge_distance_m = 0.05 mm), so the mesh is the single pass's; with merging off
  // they stay.
  rec::OrientedPoints scan = barrelScan();
  const std::size_t n = scan.points.size();
  for (std::size_t i = 0; i < n; ++i) {
    scan.points.push_back(scan.points[i] + Eigen::Vector3d(0.0, 0.0, 1e-5));
    scan.normals.push_back(scan.normals[i]);
  }
  const rec::ReconstructionResult r = rec::reconstruct(scan, rec::Method::AdvancingFront, {});
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_NE(r.message.find("merged " + std::to_string(n) + " points within 0.050 mm"),
            std::string::npos)
      << r.message;
  EXPECT_LE(r.mesh.vertices.size(), n);
  for (const auto& v : r.mesh.vertices) EXPECT_LT(nearestInput(barrelScan(), v), 1e-12);
  rec::ReconstructionConfig keep;
  keep.merge_distance_m = 0.0;
  const rec::ReconstructionResult all = rec::reconstruct(scan, rec::Method::AdvancingFront, keep);
  ASSERT_TRUE(all.ok) << all.message;
  EXPECT_EQ(all.message.find("merged"), std::string::npos);
  keep.merge_distance_m = -1.0;
  EXPECT_THROW(rec::reconstruct(scan, rec::Method::AdvancingFront, keep), std::invalid_argument);
}

TEST(Reconstruction, ASlowMethodIsStoppedAtTheTimeLimit) {
  rec::ReconstructionConfig c;
  c.time_limit_s = 0.05;  // far less than Poisson needs for 5000 points (~1 s)
  const rec::ReconstructionResult r = rec::reconstruct(barrelScan(), rec::Method::Poisson, c);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("time limit of 0.05 s"), std::string::npos) << r.message;  // not 0.1
  EXPECT_LT(r.seconds, 1.0);
  EXPECT_TRUE(r.mesh.faces.empty());
}

namespace {

// Expects reconstruct to throw std::runtime_error whose message contains needle.
void expectError(const rec::OrientedPoints& in, rec::Method m, const std::string& needle) {
  try {
    rec::reconstruct(in, m, {});
    ADD_FAILURE() << "no error, expected: " << needle;
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
  }
}

}  // namespace

TEST(Reconstruction, BadInput) {
  const Eigen::Vector3d up(0, 0, 1);
  const rec::OrientedPoints two{{{0, 0, 0}, {1, 0, 0}}, {up, up}};
  for (rec::Method m : {rec::Method::AdvancingFront, rec::Method::Poisson, rec::Method::ScaleSpace})
    expectError(two, m, "needs at least");
  expectError({}, rec::Method::AdvancingFront, "got 0");

  rec::OrientedPoints nan = barrelScan();
  nan.points[7].y() = std::nan("");
  expectError(nan, rec::Method::AdvancingFront, "point 7 is not finite");
  nan = barrelScan();
  nan.normals[3] = Eigen::Vector3d(std::nan(""), 0, 0);
  expectError(nan, rec::Method::Poisson, "normal 3");

  rec::OrientedPoints line;
  for (int i = 0; i < 50; ++i) {
    line.points.emplace_back(0.01 * i, 0.02 * i, 0.3);
    line.normals.push_back(up);
  }
  for (rec::Method m : {rec::Method::AdvancingFront, rec::Method::Poisson, rec::Method::ScaleSpace})
    expectError(line, m, "lie on one line");

  rec::OrientedPoints plane;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j) {
      plane.points.emplace_back(0.01 * i, 0.01 * j, 0.3);
      plane.normals.push_back(up);
    }
  expectError(plane, rec::Method::Poisson, "lie in one plane");
  // One point 1000 km out makes a patch of the scan look like a line: the verdict names how far
  // it lies.
  rec::OrientedPoints outlier = barrelScan();
  outlier.points.resize(100);
  outlier.normals.resize(100);
  outlier.points[0] = Eigen::Vector3d(1e6, 0, 0);
  expectError(outlier, rec::Method::AdvancingFront, "the farthest of them 989999.7");

  rec::OrientedPoints mismatch = barrelScan();
  mismatch.normals.pop_back();
  expectError(mismatch, rec::Method::AdvancingFront, "5000 points but 4999 normals");

  try {
    rec::parseMethod("marching-cubes");
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("marching-cubes"), std::string::npos) << w;
    EXPECT_NE(w.find("afsr, poisson or scale-space"), std::string::npos) << w;
  }
  EXPECT_EQ(rec::parseMethod("scale-space"), rec::Method::ScaleSpace);
  EXPECT_EQ(rec::methodName(rec::parseMethod("afsr")), "afsr");

  rec::ReconstructionConfig c;
  c.time_limit_s = 0.0;
  EXPECT_THROW(rec::reconstruct(barrelScan(), rec::Method::AdvancingFront, c),
               std::invalid_argument);
}

// Two triangles that meet at one vertex only (a bow tie): a halfedge mesh needs that vertex twice,
// and CGAL's orient_polygon_soup makes the copy. The mesh given back has it once, as every file
// format then writes it (a Poisson mesh was 1334 vertices as PLY and 1307 as OBJ).
TEST(Reconstruction, ANonManifoldVertexIsOneVertexInTheResult) {
  rec::internal::Soup soup;
  soup.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {-1, 0, 0}, {-1, -1, 0}};
  soup.vertex_normals.assign(5, Eigen::Vector3d::UnitZ());
  soup.faces = {{0, 1, 2}, {0, 3, 4}};
  int removed = -1;
  const auto mesh = rec::internal::cleanUp(soup, &removed);
  EXPECT_EQ(removed, 0);
  ASSERT_EQ(mesh.faces.size(), 2u);
  EXPECT_EQ(mesh.vertices.size(), 5u);
  // Both faces use the one vertex at the origin, and both face +z as the normals do.
  for (const auto& f : mesh.faces) {
    int at_origin = 0;
    for (int k = 0; k < 3; ++k) at_origin += mesh.vertices[f[k]].norm() == 0.0;
    EXPECT_EQ(at_origin, 1);
    const Eigen::Vector3d n = (mesh.vertices[f[1]] - mesh.vertices[f[0]])
                                  .cross(mesh.vertices[f[2]] - mesh.vertices[f[0]]);
    EXPECT_GT(n.z(), 0.0);
  }
}
