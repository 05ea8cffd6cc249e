// Tests for the mapping module: SurfaceMap against exact geometry (plane, cylinder) and file I/O.
#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "surfmap/mapping/surface_map.hpp"
// RayBatch is the module's private class; its exact-equality test needs it directly.
#include "ray_batch.hpp"
#include "scratch.hpp"

namespace fs = std::filesystem;
using surfmap::mapping::LocalSurface;
using surfmap::mapping::MapSample;
using surfmap::mapping::Occupancy;
using surfmap::mapping::PlanarAlignment;
using surfmap::mapping::PlanarAlignmentConfig;
using surfmap::mapping::SurfaceMap;
using surfmap::mapping::SurfaceMapConfig;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kSigma_m = 2e-5;  // range noise, as the sensor model's 0.02 mm
constexpr double kRadius_m = 0.286;

double angleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double c = std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0);
  return std::acos(c) * 180.0 / kPi;
}

// The measured point: the exact hit moved along the beam by Gaussian range noise.
MapSample measured(const Eigen::Vector3d& hit, const Eigen::Vector3d& origin, std::mt19937& rng,
                   int pass) {
  std::normal_distribution<double> noise(0.0, kSigma_m);
  const Eigen::Vector3d beam = (hit - origin).normalized();
  return MapSample{hit + noise(rng) * beam, origin, 0.0, pass};
}

// Plane z = z0 on a 2 mm grid over [-half, half]^2, seen from origins `height` above (below when
// negative). Slanted rays come from origins offset up to 20 mm sideways; vertical ones do not.
std::vector<MapSample> scanPlane(double z0, double height, bool slanted, std::mt19937& rng,
                                 double half_m = 0.04) {
  std::uniform_real_distribution<double> offset(-0.02, 0.02);
  std::vector<MapSample> out;
  int row = 0;
  for (double y = -half_m; y <= half_m + 1e-9; y += 0.002, ++row)
    for (double x = -half_m; x <= half_m + 1e-9; x += 0.002) {
      const Eigen::Vector3d hit(x, y, z0);
      Eigen::Vector3d origin = hit + Eigen::Vector3d(0.0, 0.0, height);
      if (slanted) origin += Eigen::Vector3d(offset(rng), offset(rng), 0.0);
      out.push_back(measured(hit, origin, rng, row));
    }
  return out;
}

// The cylinder x^2 + y^2 = R^2, z in [0, 0.04], all the way round, seen from outside along rays
// 0.1 m long tilted up to ~8 degrees from the radial direction.
std::vector<MapSample> scanCylinder(std::mt19937& rng) {
  std::uniform_real_distribution<double> tilt(-0.15, 0.15);
  std::vector<MapSample> out;
  const int n_around = static_cast<int>(2.0 * kPi * kRadius_m / 0.002);
  int pass = 0;
  for (double z = 0.0; z <= 0.04 + 1e-9; z += 0.002, ++pass)
    for (int i = 0; i < n_around; ++i) {
      const double a = 2.0 * kPi * i / n_around;
      const Eigen::Vector3d radial(std::cos(a), std::sin(a), 0.0);
      const Eigen::Vector3d tangent(-std::sin(a), std::cos(a), 0.0);
      const Eigen::Vector3d hit = kRadius_m * radial + Eigen::Vector3d(0.0, 0.0, z);
      const Eigen::Vector3d out_dir =
          (radial + tilt(rng) * tangent + tilt(rng) * Eigen::Vector3d::UnitZ()).normalized();
      out.push_back(measured(hit, hit + 0.1 * out_dir, rng, pass));
    }
  return out;
}

// Inserts all samples, integrating every 10 like the session's 10 Hz cycle of 100 Hz samples.
void insertAll(SurfaceMap& map, const std::vector<MapSample>& samples) {
  for (std::size_t i = 0; i < samples.size(); ++i) {
    ASSERT_TRUE(map.insert(samples[i])) << "sample " << i;
    if ((i + 1) % 10 == 0) map.integrate();
  }
  map.integrate();
}

Eigen::Vector3d radialOf(const Eigen::Vector3d& p) {
  return Eigen::Vector3d(p.x(), p.y(), 0.0).normalized();
}

using VoxelIndex = std::array<long, 3>;
std::set<VoxelIndex> voxelSet(const std::vector<Eigen::Vector3d>& centres, double res) {
  std::set<VoxelIndex> out;
  for (const Eigen::Vector3d& c : centres)
    out.insert({std::lround(std::floor(c.x() / res)), std::lround(std::floor(c.y() / res)),
                std::lround(std::floor(c.z() / res))});
  return out;
}

class SurfaceMapFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = surfmap_test::scratchDir(info->name());
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  // Why loading the file `name` (points only) fails, or "loaded".
  std::string loadError(const std::string& name) const {
    try {
      SurfaceMap::load(path(name), "", SurfaceMapConfig{});
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "loaded";
  }
  fs::path dir_;
};

void writeText(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

}  // namespace

// ---- (a) plane z = 0 ----

TEST(SurfaceMapPlane, QueryNormalsWithinOneDegreeAndTowardTheOrigin) {
  std::mt19937 rng(1);
  const auto samples = scanPlane(0.0, 0.1, true, rng);
  SurfaceMap map(SurfaceMapConfig{});
  // Queries see points at once: no integrate() needed.
  for (const MapSample& s : samples) ASSERT_TRUE(map.insert(s));
  double worst_deg = 0.0;
  int checked = 0;
  for (std::size_t i = 0; i < samples.size(); i += 7) {
    const MapSample& s = samples[i];
    const LocalSurface q = map.query(s.point_world, s.origin_world);
    ASSERT_TRUE(q.valid) << "at " << s.point_world.transpose() << " support " << q.support;
    EXPECT_GE(q.support, 8);
    EXPECT_NEAR(q.normal_world.norm(), 1.0, 1e-6);
    EXPECT_GT(q.normal_world.dot(s.origin_world - s.point_world), 0.0);
    worst_deg = std::max(worst_deg, angleDeg(q.normal_world, Eigen::Vector3d::UnitZ()));
    EXPECT_NEAR(q.centroid_world.z(), 0.0, 2e-5);
    EXPECT_NEAR(q.plane.head<3>().dot(q.centroid_world) + q.plane[3], 0.0, 1e-6);
    EXPECT_LT(q.curvature, 1e-3);
    ++checked;
  }
  std::cout << "plane query: " << checked << " queries, worst " << worst_deg << " deg\n";
  EXPECT_LT(worst_deg, 1.0);
}

TEST(SurfaceMapPlane, EstimatedNormalsWithinOneDegree) {
  std::mt19937 rng(2);
  const auto samples = scanPlane(0.0, 0.1, true, rng);
  SurfaceMap map(SurfaceMapConfig{});
  insertAll(map, samples);
  map.estimateNormals();
  const auto normals = map.normals();
  ASSERT_EQ(normals.size(), samples.size());
  double worst_deg = 0.0;
  for (const Eigen::Vector3d& n : normals) {
    ASSERT_TRUE(n.allFinite());
    worst_deg = std::max(worst_deg, angleDeg(n, Eigen::Vector3d::UnitZ()));
  }
  std::cout << "plane estimateNormals: " << normals.size() << " normals, worst " << worst_deg
            << " deg\n";
  EXPECT_LT(worst_deg, 1.0);
}

// A robot parked on one spot scans it over and over: every point is a neighbour of every other.
// The fit takes at most 1000 of them (the time had grown with the square of the points); the
// normals stay as good.
TEST(SurfaceMapPlane, ASpotScannedOverAndOverStillHasItsNormals) {
  std::mt19937 rng(4);
  std::vector<MapSample> samples;
  for (int k = 0; k < 6; ++k)  // 6 x 121 points within 1 cm: 726 neighbours each
    for (const MapSample& s : scanPlane(0.0, 0.1, true, rng, 0.01)) samples.push_back(s);
  for (int k = 0; k < 4; ++k)  // and as many again: past the cap
    for (const MapSample& s : scanPlane(0.0, 0.1, true, rng, 0.01)) samples.push_back(s);
  SurfaceMap map(SurfaceMapConfig{});
  insertAll(map, samples);
  map.estimateNormals();
  double worst_deg = 0.0;
  for (const Eigen::Vector3d& n : map.normals()) {
    ASSERT_TRUE(n.allFinite());
    worst_deg = std::max(worst_deg, angleDeg(n, Eigen::Vector3d::UnitZ()));
  }
  EXPECT_EQ(map.size(), static_cast<long>(samples.size()));
  EXPECT_LT(worst_deg, 1.0);
}

// The local query takes at most 20000 neighbours: a spot scanned for long made every point there
// one, and the 10 Hz query grew with the time (parked 4000 s: 40 s of simulation, now 5 s). Capped,
// it still answers with the plane.
TEST(SurfaceMapPlane, TheLocalQueryOfASpotScannedForLongIsCapped) {
  std::mt19937 rng(5);
  std::vector<MapSample> samples;
  for (int k = 0; k < 400; ++k)  // 400 x 121 points, 30000 of them within the radius
    for (const MapSample& s : scanPlane(0.0, 0.1, true, rng, 0.01)) samples.push_back(s);
  SurfaceMap map(SurfaceMapConfig{});
  insertAll(map, samples);
  const LocalSurface l = map.query(Eigen::Vector3d::Zero(), Eigen::Vector3d(0.0, 0.0, 0.1));
  EXPECT_EQ(l.support, 20000);
  ASSERT_TRUE(l.valid);
  EXPECT_LT(angleDeg(l.normal_world, Eigen::Vector3d::UnitZ()), 1.0);
}

// The cap must not hide a long-parked spot's recent points: the octree's first 20000 of its 60000
// neighbours could all be old ones. A query for recent points only (the live controller's) finds
// them among the map's last points. The old scans here lie on a plane tilted by 20 deg (drift);
// the recent scan is level.
TEST(SurfaceMapPlane, TheCappedQueryStillFindsTheRecentPoints) {
  std::mt19937 rng(6);
  const Eigen::AngleAxisd tilt(20.0 * M_PI / 180.0, Eigen::Vector3d::UnitX());
  std::vector<MapSample> samples;
  for (int k = 0; k < 800; ++k)  // 800 x 121 points tilted, ~60000 within the radius
    for (MapSample s : scanPlane(0.0, 0.1, true, rng, 0.01)) {
      s.point_world = tilt * s.point_world;
      s.origin_world = tilt * s.origin_world;
      s.t_s = 0.01 * k;
      samples.push_back(s);
    }
  for (MapSample s : scanPlane(0.0, 0.1, true, rng, 0.01)) {  // then one level scan
    s.t_s = 100.0;
    samples.push_back(s);
  }
  SurfaceMap map(SurfaceMapConfig{});
  insertAll(map, samples);
  const Eigen::Vector3d origin(0.0, 0.0, 0.1);
  const LocalSurface all = map.query(Eigen::Vector3d::Zero(), origin);
  EXPECT_EQ(all.support, 20000);
  const LocalSurface recent = map.query(Eigen::Vector3d::Zero(), origin, 50.0);
  // Every point of the level scan within the radius (about 81 of its 121), as stored (in float).
  int within = 0;
  for (const MapSample& s : samples)
    if (s.t_s >= 50.0 && s.point_world.cast<float>().squaredNorm() <= 0.01f * 0.01f) ++within;
  EXPECT_GT(within, 60);
  EXPECT_EQ(recent.support, within);
  ASSERT_TRUE(recent.valid);
  EXPECT_LT(angleDeg(recent.normal_world, Eigen::Vector3d::UnitZ()), 1.0);

  // Inserted out of time order (the level scan first, then the old ones), the map's last points
  // are not its newest, and the query falls back to filtering what the octree found: looked for
  // among the last points, it found none.
  std::vector<MapSample> shuffled(samples.end() - 121, samples.end());
  shuffled.insert(shuffled.end(), samples.begin(), samples.end() - 121);
  SurfaceMap unordered(SurfaceMapConfig{});
  insertAll(unordered, shuffled);
  EXPECT_GT(unordered.query(Eigen::Vector3d::Zero(), origin, 50.0).support, 0);
}

// ---- (b) cylinder ----

TEST(SurfaceMapCylinder, NormalsWithinOneDegreeOfRadial) {
  std::mt19937 rng(3);
  const auto samples = scanCylinder(rng);
  SurfaceMap map(SurfaceMapConfig{});
  insertAll(map, samples);
  double worst_query_deg = 0.0;
  for (std::size_t i = 0; i < samples.size(); i += 13) {
    const MapSample& s = samples[i];
    const LocalSurface q = map.query(s.point_world, s.origin_world);
    ASSERT_TRUE(q.valid);
    worst_query_deg = std::max(worst_query_deg, angleDeg(q.normal_world, radialOf(s.point_world)));
  }
  map.estimateNormals();
  const auto points = map.points();
  const auto normals = map.normals();
  double worst_estimate_deg = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i)
    worst_estimate_deg = std::max(worst_estimate_deg, angleDeg(normals[i], radialOf(points[i])));
  std::cout << "cylinder (" << points.size() << " points): worst query " << worst_query_deg
            << " deg, worst estimateNormals " << worst_estimate_deg << " deg\n";
  EXPECT_LT(worst_query_deg, 1.0);
  EXPECT_LT(worst_estimate_deg, 1.0);
}

// ---- (c) occupancy ----

// Free check along one ray: every point short of the hit by more than 2.5 voxels.
int expectFreeAlong(const SurfaceMap& map, const MapSample& s, double res) {
  const Eigen::Vector3d d = s.point_world - s.origin_world;
  const double length = d.norm();
  int checked = 0;
  for (double t = 0.0; t < length - 2.5 * res; t += 0.5 * res, ++checked) {
    const Eigen::Vector3d p = s.origin_world + (t / length) * d;
    if (map.occupancy(p) != Occupancy::Free) {
      ADD_FAILURE() << "not free at " << p.transpose() << ", " << length - t << " m before the hit";
      return checked;
    }
  }
  return checked;
}

TEST(SurfaceMapOccupancy, PlaneHitsOccupiedRaysFree) {
  // The plane lies mid-voxel (z = res/2) and the rays are vertical: a plane on a voxel boundary
  // puts noisy hits of one column into two voxels, and the upper one is then also passed through
  // by the rays to the lower one, so "every hit voxel occupied" would not be a property of the map.
  const SurfaceMapConfig config;
  const double res = config.resolution_m;
  std::mt19937 rng(4);
  const auto samples = scanPlane(0.5 * res, 0.1, false, rng);
  SurfaceMap map(config);
  insertAll(map, samples);
  EXPECT_EQ(map.stats().rays_integrated, static_cast<long>(samples.size()));
  int free_checked = 0;
  for (const MapSample& s : samples) {
    EXPECT_EQ(map.occupancy(s.point_world), Occupancy::Occupied) << s.point_world.transpose();
    free_checked += expectFreeAlong(map, s, res);
  }
  const auto occupied = map.occupiedVoxelCentres();
  ASSERT_FALSE(occupied.empty());
  for (const Eigen::Vector3d& c : occupied)
    EXPECT_LE(std::abs(c.z() - 0.5 * res), std::sqrt(3.0) * res) << c.transpose();
  std::cout << "plane occupancy: " << samples.size() << " hits occupied, " << free_checked
            << " free checks, " << occupied.size() << " occupied voxels\n";
  // Beside the rays: never observed.
  EXPECT_EQ(map.occupancy(Eigen::Vector3d(0.5, 0.5, 0.5)), Occupancy::Unknown);
  EXPECT_EQ(map.occupancy(Eigen::Vector3d(0.0, 0.0, -0.01)), Occupancy::Unknown);
}

TEST(SurfaceMapOccupancy, CylinderOccupiedVoxelsHugTheSurface) {
  const SurfaceMapConfig config;
  const double res = config.resolution_m;
  std::mt19937 rng(5);
  const auto samples = scanCylinder(rng);
  SurfaceMap map(config);
  insertAll(map, samples);
  int free_checked = 0;
  int hits_occupied = 0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (map.occupancy(samples[i].point_world) == Occupancy::Occupied) ++hits_occupied;
    if (i % 5 == 0) free_checked += expectFreeAlong(map, samples[i], res);
  }
  const auto occupied = map.occupiedVoxelCentres();
  double worst_m = 0.0;
  for (const Eigen::Vector3d& c : occupied)
    worst_m = std::max(worst_m, std::abs(std::hypot(c.x(), c.y()) - kRadius_m));
  const double fraction = static_cast<double>(hits_occupied) / static_cast<double>(samples.size());
  std::cout << "cylinder occupancy: " << occupied.size() << " occupied voxels, worst centre "
            << worst_m * 1e3 << " mm off the surface; " << free_checked << " free checks; "
            << 100.0 * fraction << " % of hit voxels occupied\n";
  EXPECT_LE(worst_m, std::sqrt(3.0) * res);
  // Slanted rays end in voxels that neighbouring rays of other cycles also pass through, but a
  // voxel is hit more often than grazed: all of them end up occupied (measured: 100 %).
  EXPECT_GE(fraction, 0.99);
}

TEST(SurfaceMapOccupancy, OccupiedWinsWithinABatchAndFreeRaysCountOncePerBatch) {
  const SurfaceMapConfig config;
  const Eigen::Vector3d voxel(0.001, 0.001, 0.005);  // a voxel centre (2 mm voxels)
  const Eigen::Vector3d above(0.001, 0.001, 0.1);
  const MapSample hit{voxel, above, 0.0, 0};
  const MapSample through{Eigen::Vector3d(0.001, 0.001, -0.05), above, 0.0, 0};

  SurfaceMap same_batch(config);
  same_batch.insert(through);
  same_batch.insert(hit);
  same_batch.insert(through);
  same_batch.integrate();
  EXPECT_EQ(same_batch.occupancy(voxel), Occupancy::Occupied);

  // A hit (+0.85 log-odds) in one cycle; then three pass-throughs in one cycle count as one miss
  // (-0.41), where per-ray updates would have made the voxel free (0.85 - 3 x 0.41 < 0). It takes
  // a third cycle of misses.
  SurfaceMap cycles(config);
  cycles.insert(hit);
  cycles.integrate();
  for (int i = 0; i < 3; ++i) cycles.insert(through);
  cycles.integrate();
  EXPECT_EQ(cycles.occupancy(voxel), Occupancy::Occupied);
  cycles.insert(through);
  cycles.integrate();
  EXPECT_EQ(cycles.occupancy(voxel), Occupancy::Occupied);
  cycles.insert(through);
  cycles.integrate();
  EXPECT_EQ(cycles.occupancy(voxel), Occupancy::Free);
  EXPECT_EQ(cycles.stats().rays_integrated, 6);
}

// The reference: OctoMap's own calls for a batch (KeySets, occupied wins, lazy updateNode) on the
// same cycles; every voxel must end in the same state. (Lazy leaf updates do not depend on inner
// nodes, so the reference's updateInnerOccupancy can wait until the end.)
TEST(SurfaceMapOccupancy, IntegrateMatchesOctomapLazyUpdates) {
  const SurfaceMapConfig config;
  std::mt19937 rng(10);
  const auto samples = scanCylinder(rng);
  SurfaceMap map(config);
  octomap::OcTree reference(config.resolution_m);
  reference.setProbHit(config.prob_hit);
  reference.setProbMiss(config.prob_miss);
  octomap::KeyRay ray;
  octomap::KeySet free_keys, occupied_keys;
  auto flush = [&] {
    for (const auto& key : free_keys)
      if (occupied_keys.find(key) == occupied_keys.end()) reference.updateNode(key, false, true);
    for (const auto& key : occupied_keys) reference.updateNode(key, true, true);
    free_keys.clear();
    occupied_keys.clear();
    map.integrate();
  };
  // Three passes over the same scan, so that free space saturates, gets pruned and is revisited.
  for (int pass = 0; pass < 3; ++pass)
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const MapSample& s = samples[i];
      ASSERT_TRUE(map.insert(s));
      const octomap::point3d o(s.origin_world.x(), s.origin_world.y(), s.origin_world.z());
      const octomap::point3d p(s.point_world.x(), s.point_world.y(), s.point_world.z());
      if (reference.computeRayKeys(o, p, ray)) free_keys.insert(ray.begin(), ray.end());
      occupied_keys.insert(reference.coordToKey(p));
      if ((i + 1) % 10 == 0) flush();
    }
  flush();
  reference.updateInnerOccupancy();
  long occupied = 0, free = 0, mismatched = 0;
  for (auto it = reference.begin_leafs(), end = reference.end_leafs(); it != end; ++it) {
    const octomap::point3d c = it.getCoordinate();
    const bool ref_occupied = reference.isNodeOccupied(*it);
    (ref_occupied ? occupied : free)++;
    const Occupancy got = map.occupancy(Eigen::Vector3d(c.x(), c.y(), c.z()));
    if (got != (ref_occupied ? Occupancy::Occupied : Occupancy::Free)) ++mismatched;
  }
  std::cout << "vs OctoMap lazy updates: " << occupied << " occupied, " << free << " free leaves, "
            << mismatched << " differ\n";
  EXPECT_GT(occupied, 10000);
  EXPECT_EQ(mismatched, 0);
  EXPECT_EQ(voxelSet(map.occupiedVoxelCentres(), config.resolution_m).size(),
            static_cast<std::size_t>(occupied));
}

// Stricter than the test above, on RayBatch itself: its own ray walk and tree pass must leave the
// very tree OctoMap's own non-lazy calls leave (computeRayKeys, occupied wins, updateNode per
// unique key, pruning on the way up): every node, inner ones included, with the same log-odds,
// compared as OctoMap's full serialisation. Rays of every slope, along axes, inside one voxel,
// and from voxel corners; three passes so that free space saturates, is pruned and revisited.
TEST(RayBatchTest, TreeIdenticalToOctomapNonLazyUpdates) {
  const SurfaceMapConfig config;
  octomap::OcTree batched(config.resolution_m), reference(config.resolution_m);
  for (octomap::OcTree* tree : {&batched, &reference}) {
    tree->setProbHit(config.prob_hit);
    tree->setProbMiss(config.prob_miss);
  }
  surfmap::mapping::RayBatch batch;
  octomap::KeyRay ray;
  octomap::KeySet free_keys, occupied_keys;
  for (int pass = 0; pass < 3; ++pass) {
    std::mt19937 rng(5);  // the same rays every pass
    std::uniform_real_distribution<float> spread(-0.02f, 0.02f);
    std::uniform_int_distribution<int> kind(0, 6), count(1, 30), voxel(0, 3);
    for (int cycle = 0; cycle < 400; ++cycle) {
      const octomap::point3d origin(0.05f * std::sin(0.02f * cycle),
                                    0.05f * std::cos(0.02f * cycle), 0.0f);
      for (int r = count(rng); r > 0; --r) {
        octomap::point3d end(spread(rng), spread(rng), -0.1f + spread(rng));
        switch (kind(rng)) {
          case 0:
            end = octomap::point3d(origin.x(), origin.y(), end.z());
            break;  // along z
          case 1:
            end = octomap::point3d(end.x(), origin.y(), origin.z());
            break;  // along x
          case 2:
            end = origin + octomap::point3d(0.0005f, 0.0f, 0.0f);
            break;  // one voxel
          case 3:
            end = octomap::point3d(0.002f * std::round(end.x() / 0.002f),
                                   0.002f * std::round(end.y() / 0.002f), end.z());
            break;  // on voxel borders
          case 4:
            // Into a cube of 4x4x4 voxels, hit so often that whole blocks clamp occupied and
            // collapse (a thin surface never fills one).
            end = octomap::point3d(0.011f + 0.002f * voxel(rng), 0.011f + 0.002f * voxel(rng),
                                   -0.089f + 0.002f * voxel(rng));
            break;
          default:
            break;
        }
        batch.add(origin, end);
        if (reference.computeRayKeys(origin, end, ray)) free_keys.insert(ray.begin(), ray.end());
        occupied_keys.insert(reference.coordToKey(end));
      }
      batch.integrate(batched);
      for (const auto& key : free_keys)
        if (occupied_keys.find(key) == occupied_keys.end()) reference.updateNode(key, false);
      for (const auto& key : occupied_keys) reference.updateNode(key, true);
      free_keys.clear();
      occupied_keys.clear();
    }
    std::ostringstream got, want;
    batched.write(got);
    reference.write(want);
    EXPECT_GT(reference.size(), 10000u);
    EXPECT_EQ(batched.size(), reference.size()) << "pass " << pass;
    EXPECT_TRUE(got.str() == want.str()) << "pass " << pass;
  }
}

// ---- (d) orientation ----

TEST(SurfaceMapOrientation, NormalsFollowTheOriginSide) {
  std::mt19937 rng(6);
  const auto from_below = scanPlane(0.0, -0.1, true, rng);
  SurfaceMap below(SurfaceMapConfig{});
  insertAll(below, from_below);
  for (std::size_t i = 0; i < from_below.size(); i += 11) {
    const LocalSurface q = below.query(from_below[i].point_world, from_below[i].origin_world);
    ASSERT_TRUE(q.valid);
    EXPECT_LT(angleDeg(q.normal_world, -Eigen::Vector3d::UnitZ()), 1.0);
  }
  below.estimateNormals();
  for (const Eigen::Vector3d& n : below.normals())
    EXPECT_LT(angleDeg(n, -Eigen::Vector3d::UnitZ()), 1.0);

  // The same neighbourhood, asked from either side, answers with opposite normals.
  const Eigen::Vector3d p(0.01, -0.01, 0.0);
  const LocalSurface up = below.query(p, p + Eigen::Vector3d(0.05, 0.0, 0.1));
  const LocalSurface down = below.query(p, p + Eigen::Vector3d(0.05, 0.0, -0.1));
  ASSERT_TRUE(up.valid && down.valid);
  EXPECT_GT(up.normal_world.z(), 0.999);
  EXPECT_LT(down.normal_world.z(), -0.999);
  EXPECT_NEAR(up.plane[3], -down.plane[3], 1e-9);
  EXPECT_EQ(up.support, down.support);
}

TEST(SurfaceMapOrientation, EachEstimatedNormalFacesItsOwnOrigin) {
  // A sheet seen from both sides, the sides interleaved point by point.
  std::mt19937 rng(7);
  auto samples = scanPlane(0.0, 0.1, true, rng);
  for (std::size_t i = 0; i < samples.size(); i += 2) {
    MapSample& s = samples[i];
    s.origin_world.z() = s.point_world.z() - (s.origin_world.z() - s.point_world.z());
  }
  SurfaceMap map(SurfaceMapConfig{});
  insertAll(map, samples);
  map.estimateNormals();
  const auto first = map.normals();
  map.estimateNormals();
  const auto second = map.normals();
  const auto points = map.points();
  const auto origins = map.origins();
  for (std::size_t i = 0; i < first.size(); ++i) {
    EXPECT_GT(first[i].dot(origins[i] - points[i]), 0.0) << i;
    EXPECT_GT(std::abs(first[i].z()), 0.9998) << i;  // within 1.1 deg of +-z
    EXPECT_EQ(first[i], second[i]);
  }
}

// ---- (e) refused samples ----

TEST(SurfaceMapInsert, RefusesNonFiniteAndOutOfRangeSamples) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const Eigen::Vector3d o(0.0, 0.0, 0.1);
  SurfaceMap map(SurfaceMapConfig{});
  EXPECT_FALSE(map.insert({Eigen::Vector3d(nan, 0.0, 0.0), o, 0.0, 0}));
  EXPECT_FALSE(map.insert({Eigen::Vector3d(0.0, 0.0, 0.0), Eigen::Vector3d(0.0, inf, 0.1), 0, 0}));
  EXPECT_FALSE(map.insert({Eigen::Vector3d(0.0, -inf, 0.0), o, 0.0, 0}));
  EXPECT_FALSE(map.insert({Eigen::Vector3d(0.0, 0.0, -0.51), o, 0.0, 0}));  // 0.61 m
  EXPECT_FALSE(map.insert({o, o, 0.0, 0}));                                 // zero length
  EXPECT_FALSE(map.insert({Eigen::Vector3d(1e5, 0.0, 0.0), Eigen::Vector3d(1e5, 0.0, 0.1), 0, 0}));
  // Exactly max_range_m (both ends exact in binary).
  EXPECT_TRUE(
      map.insert({Eigen::Vector3d(0.0, 0.0, -0.25), Eigen::Vector3d(0.0, 0.0, 0.25), 0, 0}));
  map.integrate();
  const auto stats = map.stats();
  EXPECT_EQ(stats.refused_nonfinite, 3);
  EXPECT_EQ(stats.refused_range, 3);
  EXPECT_EQ(stats.inserted, 1);
  EXPECT_EQ(stats.rays_integrated, 1);
  ASSERT_EQ(map.size(), 1);
  EXPECT_NEAR(map.points()[0].z(), -0.25, 1e-7);
  EXPECT_EQ(map.occupancy(Eigen::Vector3d(0.0, 0.0, -0.25)), Occupancy::Occupied);
  EXPECT_EQ(map.occupancy(Eigen::Vector3d(0.0, 0.0, 0.0)), Occupancy::Free);
  // The refused too-long ray left no free space below the accepted hit.
  EXPECT_EQ(map.occupancy(Eigen::Vector3d(0.0, 0.0, -0.3)), Occupancy::Unknown);
  EXPECT_EQ(map.occupancy(Eigen::Vector3d(1e5, 0.0, 0.05)), Occupancy::Unknown);
}

// ---- (f) files ----

void expectSameCloud(const SurfaceMap& a, const SurfaceMap& b) {
  ASSERT_EQ(a.size(), b.size());
  const auto pa = a.points(), pb = b.points();
  const auto na = a.normals(), nb = b.normals();
  const auto oa = a.origins(), ob = b.origins();
  for (std::size_t i = 0; i < pa.size(); ++i) {
    EXPECT_LT((pa[i] - pb[i]).norm(), 1e-6) << i;
    EXPECT_LT((oa[i] - ob[i]).norm(), 1e-6) << i;
    if (na[i].allFinite()) {
      EXPECT_LT((na[i] - nb[i]).norm(), 1e-6) << i;
    } else {
      EXPECT_FALSE(nb[i].allFinite()) << i;
    }
  }
}

TEST_F(SurfaceMapFiles, RoundTripOfPointsAndOctree) {
  const SurfaceMapConfig config;
  std::mt19937 rng(8);
  SurfaceMap map(config);
  insertAll(map, scanPlane(0.0, 0.1, true, rng, 0.02));
  map.estimateNormals();
  map.savePcd(path("map.pcd"));
  map.savePly(path("map.ply"));
  map.saveOctree(path("map.bt"));
  for (const char* name : {"map.pcd", "map.ply", "map.bt"}) {
    EXPECT_TRUE(fs::exists(path(name))) << name;
    EXPECT_FALSE(fs::exists(path(name) + ".tmp")) << name;
  }

  for (const char* name : {"map.pcd", "map.ply"}) {
    SCOPED_TRACE(name);
    const SurfaceMap loaded = SurfaceMap::load(path(name), "", config);
    expectSameCloud(map, loaded);
    EXPECT_EQ(loaded.stats().inserted, map.size());
    // Not rebuilt from the rays: no octree file given.
    EXPECT_TRUE(loaded.occupiedVoxelCentres().empty());
    const Eigen::Vector3d p(0.001, 0.002, 0.0), view(0.0, 0.0, 0.1);
    const LocalSurface qa = map.query(p, view), qb = loaded.query(p, view);
    EXPECT_EQ(qa.support, qb.support);
    EXPECT_LT((qa.normal_world - qb.normal_world).norm(), 1e-6);
  }

  const SurfaceMap tree_only = SurfaceMap::load("", path("map.bt"), config);
  EXPECT_EQ(tree_only.size(), 0);
  const auto before = voxelSet(map.occupiedVoxelCentres(), config.resolution_m);
  const auto after = voxelSet(tree_only.occupiedVoxelCentres(), config.resolution_m);
  EXPECT_FALSE(before.empty());
  EXPECT_EQ(before, after);
  const Eigen::Vector3d mid = 0.5 * (map.points()[7] + map.origins()[7]);
  EXPECT_EQ(map.occupancy(mid), Occupancy::Free);
  EXPECT_EQ(tree_only.occupancy(mid), Occupancy::Free);

  // Both at once.
  const SurfaceMap both = SurfaceMap::load(path("map.pcd"), path("map.bt"), config);
  expectSameCloud(map, both);
  EXPECT_EQ(voxelSet(both.occupiedVoxelCentres(), config.resolution_m), before);
}

TEST_F(SurfaceMapFiles, NormalsNotYetEstimatedRoundTripAsNaN) {
  std::mt19937 rng(9);
  SurfaceMap map(SurfaceMapConfig{});
  insertAll(map, scanPlane(0.0, 0.1, true, rng, 0.01));
  map.savePcd(path("raw.pcd"));
  map.savePly(path("raw.ply"));
  expectSameCloud(map, SurfaceMap::load(path("raw.pcd"), "", SurfaceMapConfig{}));
  expectSameCloud(map, SurfaceMap::load(path("raw.ply"), "", SurfaceMapConfig{}));
}

// A continued session: the loaded points keep their estimated normals, the points added after
// have none until the next estimate, and a save in between writes both as they are.
TEST_F(SurfaceMapFiles, PointsAddedAfterAnEstimateHaveNoNormalUntilTheNext) {
  std::mt19937 rng(10);
  const auto first = scanPlane(0.0, 0.1, true, rng, 0.01);
  const auto later = scanPlane(0.0, 0.1, true, rng, 0.01);
  SurfaceMap map(SurfaceMapConfig{});
  insertAll(map, first);
  map.estimateNormals();
  map.savePcd(path("estimated.pcd"));
  SurfaceMap continued = SurfaceMap::load(path("estimated.pcd"), "", SurfaceMapConfig{});
  insertAll(continued, later);
  ASSERT_EQ(continued.size(), static_cast<long>(first.size() + later.size()));
  auto normals = continued.normals();
  ASSERT_EQ(normals.size(), first.size() + later.size());
  for (std::size_t i = 0; i < normals.size(); ++i)
    EXPECT_EQ(normals[i].allFinite(), i < first.size()) << i;
  continued.savePly(path("mixed.ply"));
  expectSameCloud(continued, SurfaceMap::load(path("mixed.ply"), "", SurfaceMapConfig{}));
  continued.estimateNormals();
  normals = continued.normals();
  for (std::size_t i = 0; i < normals.size(); ++i)
    EXPECT_LT(angleDeg(normals[i], Eigen::Vector3d::UnitZ()), 1.0) << i;
}

// The live controller asks for recent points only: each point sits off the surface by the
// odometry's drift since it was measured. An older pass that drift tilted by 20 deg lies across a
// newer level one; the bound leaves it out, and a loaded map's points are older than any bound.
TEST_F(SurfaceMapFiles, ANewerThanBoundLeavesOlderPointsOut) {
  const double tilt = std::tan(20.0 * kPi / 180.0);
  std::vector<MapSample> old_pass, new_pass;
  for (double y = -0.008; y <= 0.008 + 1e-9; y += 0.002)
    for (double x = -0.008; x <= 0.008 + 1e-9; x += 0.002) {
      const Eigen::Vector3d up(0.0, 0.0, 0.1);
      const Eigen::Vector3d tilted(x, y, tilt * x), level(x + 0.001, y + 0.001, 0.0);
      old_pass.push_back({tilted, tilted + up, 1.0, 0});
      new_pass.push_back({level, level + up, 10.0, 1});
    }
  SurfaceMap map(SurfaceMapConfig{});
  insertAll(map, old_pass);
  insertAll(map, new_pass);
  const Eigen::Vector3d p = Eigen::Vector3d::Zero(), view(0.0, 0.0, 0.1);
  const LocalSurface all = map.query(p, view);
  const LocalSurface recent = map.query(p, view, 5.0);
  ASSERT_TRUE(recent.valid);
  EXPECT_LT(angleDeg(recent.normal_world, Eigen::Vector3d::UnitZ()), 1e-3);
  EXPECT_GT(all.support, recent.support);
  // Both passes: the plane between them, or none.
  EXPECT_TRUE(!all.valid || angleDeg(all.normal_world, Eigen::Vector3d::UnitZ()) > 5.0);
  // A bound at a point's own time keeps it; NaN, like the default, keeps every point.
  EXPECT_EQ(map.query(p, view, 10.0).support, recent.support);
  EXPECT_EQ(map.query(p, view, 10.0 + 1e-9).support, 0);
  EXPECT_EQ(map.query(p, view, std::numeric_limits<double>::quiet_NaN()).support, all.support);

  // The old pass loaded from a file, the new one measured after: no bound reaches back to it.
  SurfaceMap first(SurfaceMapConfig{});
  insertAll(first, old_pass);
  first.savePcd(path("old.pcd"));
  SurfaceMap continued = SurfaceMap::load(path("old.pcd"), "", SurfaceMapConfig{});
  insertAll(continued, new_pass);
  EXPECT_EQ(continued.query(p, view).support, all.support);
  EXPECT_EQ(continued.query(p, view, -1e300).support, recent.support);
}

// PCL's readers allocate for the header's point count before reading: a small file declaring
// 4e8 points took gigabytes. The count must fit in the file's bytes; the files surfmap writes do.
// Clouds from other tools keep 64-bit fields (CloudCompare, Open3D): pcl::fromPCLPointCloud2 left
// such a field unread, so a PLY of 3000 points with double x, y, z loaded as 3000 points at the
// origin and double normals as zeros. They are narrowed to the map's 32-bit floats.
TEST_F(SurfaceMapFiles, DoubleFieldsAreReadAndOtherTypesRefused) {
  const std::string row = "0.1234567890123 -2.5 3.75 0 0 1 0.5 0.25 4\n";
  writeText(path("double.ply"),
            "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\nproperty double "
            "y\nproperty double z\nproperty double nx\nproperty double ny\nproperty double nz\n"
            "property float origin_x\nproperty float origin_y\nproperty float origin_z\n"
            "end_header\n" +
                row + "1 2 3 0 1 0 0 0 0\n");
  writeText(path("double.pcd"),
            "VERSION 0.7\nFIELDS x y z normal_x normal_y normal_z origin_x origin_y origin_z\n"
            "SIZE 8 8 8 8 8 8 8 8 8\nTYPE F F F F F F F F F\nCOUNT 1 1 1 1 1 1 1 1 1\n"
            "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n" +
                row + "1 2 3 0 1 0 0 0 0\n");
  for (const char* name : {"double.ply", "double.pcd"}) {
    const SurfaceMap m = SurfaceMap::load(path(name), "", SurfaceMapConfig{});
    ASSERT_EQ(m.size(), 2) << name;
    EXPECT_EQ(m.points()[0], Eigen::Vector3f(0.1234567890123f, -2.5f, 3.75f).cast<double>())
        << name;
    EXPECT_EQ(m.points()[1], Eigen::Vector3d(1, 2, 3)) << name;
    EXPECT_EQ(m.normals()[1], Eigen::Vector3d(0, 1, 0)) << name;
  }
  // Beyond float's range a double is inf (the cast itself would be undefined): not a point.
  writeText(path("huge.ply"),
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty double x\nproperty double "
            "y\nproperty double z\nproperty float origin_x\nproperty float origin_y\n"
            "property float origin_z\nend_header\n1e300 0 0 0 0 0\n");
  EXPECT_NE(loadError("huge.ply").find("point 0 or its origin is not finite"), std::string::npos)
      << loadError("huge.ply");
  writeText(path("int.pcd"),
            "VERSION 0.7\nFIELDS x y z origin_x origin_y origin_z\nSIZE 4 4 4 4 4 4\n"
            "TYPE I F F F F F\nCOUNT 1 1 1 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n"
            "1 2 3 0 0 0\n");
  EXPECT_NE(loadError("int.pcd").find("field 'x' is not a float or a double"), std::string::npos)
      << loadError("int.pcd");
}

// Found by probing the map's files: a compressed PCD's count edited up crashed or allocated 24 GB,
// edited down scrambled the fields; a binary PCD's count edited down dropped 16 KB of points; a
// corrupt .bt of 100000 levels overflowed the stack (a crash that left the run's hidden folder),
// one deeper than 16 levels was taken, bytes after the tree were ignored; a .ot was "not a
// readable .bt". Each is refused before PCL or OctoMap reads it.
TEST_F(SurfaceMapFiles, CountsAndTreesTheReadersWouldTrustAreChecked) {
  SurfaceMap map(SurfaceMapConfig{});
  for (int i = 0; i < 200; ++i)
    map.insert({Eigen::Vector3d(0.001 * (i % 20), 0.001 * (i / 20), 0.0),
                Eigen::Vector3d(0.0, 0.0, 0.1), 0.0, 0});
  map.integrate();
  map.savePcd(path("map.pcd"));
  map.saveOctree(path("map.bt"));
  const auto readAll = [](const std::string& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), {});
  };
  const auto edit = [&](const std::string& text, const std::string& from, const std::string& to) {
    std::string t = text;
    for (std::size_t at = t.find(from); at != std::string::npos; at = t.find(from, at + to.size()))
      t.replace(at, from.size(), to);
    return t;
  };
  const auto loadWith = [&](const std::string& points, const std::string& octree) {
    try {
      SurfaceMap::load(points.empty() ? "" : path(points), octree.empty() ? "" : path(octree),
                       SurfaceMapConfig{});
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("loaded");
  };
  // The saved files load.
  EXPECT_EQ(loadWith("map.pcd", "map.bt"), "loaded");
  // A compressed PCD as PCL lays it out: each field's values together, then LZF (here as literal
  // runs of at most 32 bytes, which LZF decodes as they are).
  std::string columns;
  for (int field = 0; field < 6; ++field)
    for (int i = 0; i < 200; ++i) {
      const float v = field == 0   ? 0.001f * (i % 20)
                      : field == 1 ? 0.001f * (i / 20)
                      : field == 5 ? 0.1f
                                   : 0.0f;
      columns.append(reinterpret_cast<const char*>(&v), sizeof v);
    }
  std::string lzf;
  for (std::size_t at = 0; at < columns.size(); at += 32) {
    const std::size_t n = std::min<std::size_t>(32, columns.size() - at);
    lzf += static_cast<char>(n - 1);
    lzf += columns.substr(at, n);
  }
  const std::uint32_t sizes[2] = {static_cast<std::uint32_t>(lzf.size()),
                                  static_cast<std::uint32_t>(columns.size())};
  const std::string comp =
      "VERSION 0.7\nFIELDS x y z origin_x origin_y origin_z\nSIZE 4 4 4 4 4 4\nTYPE F F F F F F\n"
      "COUNT 1 1 1 1 1 1\nWIDTH 200\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 200\n"
      "DATA binary_compressed\n" +
      std::string(reinterpret_cast<const char*>(sizes), sizeof sizes) + lzf;
  std::ofstream(path("comp.pcd"), std::ios::binary) << comp;
  EXPECT_EQ(loadWith("comp.pcd", ""), "loaded");
  for (const std::string n : {"100000", "150"}) {
    std::ofstream(path("comp_" + n + ".pcd"), std::ios::binary)
        << edit(edit(comp, "WIDTH 200", "WIDTH " + n), "POINTS 200", "POINTS " + n);
    EXPECT_NE(loadWith("comp_" + n + ".pcd", "").find("its header declares " + n + " points"),
              std::string::npos)
        << loadWith("comp_" + n + ".pcd", "");
  }
  const std::string binary = readAll(path("map.pcd"));
  ASSERT_NE(binary.find("DATA binary\n"), std::string::npos);
  std::ofstream(path("short.pcd"), std::ios::binary)
      << edit(edit(binary, "WIDTH 200", "WIDTH 100"), "POINTS 200", "POINTS 100");
  EXPECT_NE(loadWith("short.pcd", "").find("room for 100 points more than the header's 100"),
            std::string::npos)
      << loadWith("short.pcd", "");
  // The octree: deeper than 16 levels, with bytes after it, cut short, and a .ot.
  const std::string bt = readAll(path("map.bt"));
  const std::size_t data = bt.find("\ndata\n") + 6;
  std::ofstream(path("deep.bt"), std::ios::binary)
      << bt.substr(0, data) + std::string(200000, '\xFF');
  EXPECT_NE(loadWith("", "deep.bt").find("deeper than an OcTree's 16 levels"), std::string::npos)
      << loadWith("", "deep.bt");
  std::ofstream(path("trail.bt"), std::ios::binary) << bt + "extra";
  EXPECT_NE(loadWith("", "trail.bt").find("holds 5 bytes after its tree"), std::string::npos)
      << loadWith("", "trail.bt");
  std::ofstream(path("cut.bt"), std::ios::binary) << bt.substr(0, bt.size() - 3);
  EXPECT_NE(loadWith("", "cut.bt").find("its tree ends inside node data"), std::string::npos)
      << loadWith("", "cut.bt");
  std::ofstream(path("full.ot")) << "# Octomap OcTree file\nid OcTree\nsize 1\nres 0.002\ndata\n";
  EXPECT_NE(loadWith("", "full.ot").find("a full OcTree file (.ot)"), std::string::npos)
      << loadWith("", "full.ot");
}

// Normals named nx ny nz in a PCD (as PLY names them) loaded as none: read as normals.
TEST_F(SurfaceMapFiles, NormalsNamedNxNyNzAreRead) {
  writeText(path("nx.pcd"),
            "VERSION 0.7\nFIELDS x y z nx ny nz origin_x origin_y origin_z\n"
            "SIZE 4 4 4 4 4 4 4 4 4\nTYPE F F F F F F F F F\nCOUNT 1 1 1 1 1 1 1 1 1\n"
            "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n"
            "0 0 0 0 0 1 0 0 0.1\n0.001 0 0 0 0.6 0.8 0 0 0.1\n");
  const std::vector<Eigen::Vector3d> n =
      SurfaceMap::load(path("nx.pcd"), "", SurfaceMapConfig{}).normals();
  ASSERT_EQ(n.size(), 2u);
  EXPECT_LT((n[0] - Eigen::Vector3d(0, 0, 1)).norm(), 1e-6);
  EXPECT_LT((n[1] - Eigen::Vector3d(0, 0.6, 0.8)).norm(), 1e-6);
}

TEST_F(SurfaceMapFiles, AHeaderDeclaringMorePointsThanTheFileHoldsIsRefused) {
  const std::string fields =
      "FIELDS x y z origin_x origin_y origin_z\nSIZE 4 4 4 4 4 4\nTYPE F F F F F F\n"
      "COUNT 1 1 1 1 1 1\n";
  const std::string rows = "0 0 0 0 0 1\n1 0 0 1 0 1\n";
  writeText(path("huge.pcd"), "VERSION 0.7\n" + fields +
                                  "WIDTH 400000000\nHEIGHT 1\nPOINTS 400000000\nDATA ascii\n" +
                                  rows);
  writeText(path("huge.ply"),
            "ply\nformat ascii 1.0\nelement vertex 400000000\nproperty float x\nproperty float "
            "y\nproperty float z\nproperty float origin_x\nproperty float origin_y\nproperty "
            "float origin_z\nend_header\n" +
                rows);
  for (const char* name : {"huge.pcd", "huge.ply"}) {
    try {
      SurfaceMap::load(path(name), "", SurfaceMapConfig{});
      ADD_FAILURE() << name << " loaded";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("declares 400000000 points, more than its"),
                std::string::npos)
          << e.what();
    }
  }
  // A negative count: PCL allocated for it as for a huge one (std::bad_alloc, or a vector error).
  writeText(path("neg.pcd"),
            "VERSION 0.7\n" + fields + "WIDTH 2\nHEIGHT 1\nPOINTS -3\nDATA ascii\n" + rows);
  writeText(path("neg.ply"),
            "ply\nformat ascii 1.0\nelement vertex -5\nproperty float x\nproperty float "
            "y\nproperty float z\nproperty float origin_x\nproperty float origin_y\nproperty "
            "float origin_z\nend_header\n" +
                rows);
  for (const auto& [name, line] :
       {std::pair{"neg.pcd", "'POINTS -3'"}, std::pair{"neg.ply", "'element vertex -5'"}})
    EXPECT_NE(loadError(name).find(std::string(line) + " gives no count of 0 or more"),
              std::string::npos)
        << loadError(name);
  // The same rows with their true count load, as text and as the binary files a map writes.
  const std::string two = "VERSION 0.7\n" + fields + "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n";
  writeText(path("two.pcd"), two + rows);
  EXPECT_EQ(SurfaceMap::load(path("two.pcd"), "", SurfaceMapConfig{}).size(), 2);
  // A comment after the declared rows is not read (PCL stops there); a row of data there is a
  // count too low, whose rest PCL would drop without a word. Single-digit values with no line end
  // after the last are the fewest bytes a text file can hold.
  writeText(path("trailing.pcd"), two + rows + "# made by hand\n");
  EXPECT_EQ(SurfaceMap::load(path("trailing.pcd"), "", SurfaceMapConfig{}).size(), 2);
  writeText(path("more.pcd"), two + rows + "# made by hand\n1 2 3 0 0 1\n");
  EXPECT_NE(loadError("more.pcd")
                .find("its data hold 3 rows, more than the 2 points its header "
                      "declares"),
            std::string::npos)
      << loadError("more.pcd");
  // A grid that is not its count: PCL said "no valid header"; the numbers are named.
  writeText(path("grid.pcd"),
            "VERSION 0.7\n" + fields + "WIDTH 3\nHEIGHT 1\nPOINTS 2\nDATA ascii\n" + rows);
  EXPECT_NE(loadError("grid.pcd").find("WIDTH 3 x HEIGHT 1 make 3 points, and its POINTS 2"),
            std::string::npos)
      << loadError("grid.pcd");
  writeText(path("more.ply"),
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
            "property float z\nproperty float origin_x\nproperty float origin_y\nproperty float "
            "origin_z\nend_header\n0 0 0 0 0 1\n1 0 0 1 0 1\n");
  EXPECT_NE(loadError("more.ply").find("its data hold 2 rows, more than the 1 its header declares"),
            std::string::npos)
      << loadError("more.ply");
  {  // Binary: two points' bytes under a header of one.
    std::string bin =
        "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\nproperty "
        "float y\nproperty float z\nproperty float origin_x\nproperty float origin_y\nproperty "
        "float origin_z\nend_header\n";
    for (const float v : {0.f, 0.f, 0.f, 0.f, 0.f, 1.f, 1.f, 0.f, 0.f, 1.f, 0.f, 1.f})
      bin.append(reinterpret_cast<const char*>(&v), sizeof v);
    writeText(path("more_bin.ply"), bin);
    EXPECT_NE(loadError("more_bin.ply").find("room for 1 points more than the header's 1"),
              std::string::npos)
        << loadError("more_bin.ply");
    bin.resize(bin.size() - 24);  // as declared: loads
    writeText(path("one_bin.ply"), bin);
    EXPECT_EQ(SurfaceMap::load(path("one_bin.ply"), "", SurfaceMapConfig{}).size(), 1);
  }
  {  // A binary PCD padded with zeros, as PCL's PCLPointCloud2 writer pads it to a page: loads.
    SurfaceMap map(SurfaceMapConfig{});
    map.insert({Eigen::Vector3d(0.0, 0.0, 0.5), Eigen::Vector3d(0.1, 0.0, 0.5), 0, 0});
    map.savePcd(path("padded.pcd"));
    std::ofstream(path("padded.pcd"), std::ios::binary | std::ios::app) << std::string(4000, '\0');
    EXPECT_EQ(SurfaceMap::load(path("padded.pcd"), "", SurfaceMapConfig{}).size(), 1);
  }
  writeText(path("tight.ply"),
            "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
            "property float z\nproperty float origin_x\nproperty float origin_y\nproperty float "
            "origin_z\nend_header\n0 0 0 0 0 1\n1 0 0 1 0 1");
  EXPECT_EQ(SurfaceMap::load(path("tight.ply"), "", SurfaceMapConfig{}).size(), 2);
  // PCL read a text cell that is not a number as 0, and a short row as what it had.
  for (const auto& [data, why] :
       {std::pair<std::string, std::string>{"0 0 0 0 0 1\nabc 0 0 1 0 1\n",
                                            "row 2 of the data: 'abc' is not a number"},
        {"0 0 0 0 0 1\n0x10 0 0 1 0 1\n", "row 2 of the data: '0x10' is not a number"},
        {"0 0 0 0 0 1\n1 0 0\n",
         "row 2 of the data holds 3 values where its header's fields "
         "make 6"},
        {"0 0 0 0 0 1\n", "declares 2 points and the data hold 1: truncated"}}) {
    writeText(path("bad.pcd"), two + data);
    try {
      SurfaceMap::load(path("bad.pcd"), "", SurfaceMapConfig{});
      ADD_FAILURE() << why;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
  }
  // A point 1e8 m out aborted the process in PCL's neighbour index (its depth overflowed); past
  // 10 km the cloud's floats are a millimetre apart: refused. 1 km out still loads.
  for (const auto& [x, loads] :
       {std::pair<std::string, bool>{"1e8", false}, {"20000", false}, {"1000", true}}) {
    writeText(path("far.pcd"), two + "0 0 0 0 0 1\n" + x + " 0 0 " + x + " 0 1\n");
    try {
      EXPECT_EQ(SurfaceMap::load(path("far.pcd"), "", SurfaceMapConfig{}).size(), 2) << x;
      EXPECT_TRUE(loads) << x;
    } catch (const std::runtime_error& e) {
      EXPECT_FALSE(loads) << x << ": " << e.what();
      EXPECT_NE(std::string(e.what()).find("point 1 at (" + (x == "1e8" ? "1e+08" : x) +
                                           ", 0, 0) or its origin lies more than 10 km"),
                std::string::npos)
          << e.what();
    }
  }
  std::mt19937 rng(3);
  SurfaceMap map(SurfaceMapConfig{});
  insertAll(map, scanPlane(0.0, 0.1, true, rng, 0.01));
  map.savePcd(path("map.pcd"));
  map.savePly(path("map.ply"));
  EXPECT_EQ(SurfaceMap::load(path("map.pcd"), "", SurfaceMapConfig{}).size(), map.size());
  EXPECT_EQ(SurfaceMap::load(path("map.ply"), "", SurfaceMapConfig{}).size(), map.size());
}

TEST_F(SurfaceMapFiles, EmptyMapSavesAndLoads) {
  SurfaceMap map(SurfaceMapConfig{});
  map.savePcd(path("empty.pcd"));
  map.savePly(path("empty.ply"));
  map.saveOctree(path("empty.bt"));
  EXPECT_EQ(SurfaceMap::load(path("empty.pcd"), path("empty.bt"), SurfaceMapConfig{}).size(), 0);
  EXPECT_EQ(SurfaceMap::load(path("empty.ply"), "", SurfaceMapConfig{}).size(), 0);
}

TEST_F(SurfaceMapFiles, BadFilesThrowNamingThePath) {
  const SurfaceMapConfig config;
  auto expectThrowsNaming = [&](const std::string& points, const std::string& octree,
                                const std::string& also) {
    try {
      SurfaceMap::load(points, octree, config);
      ADD_FAILURE() << "no exception for '" << points << "' '" << octree << "'";
    } catch (const std::runtime_error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(points.empty() ? octree : points), std::string::npos) << what;
      EXPECT_NE(what.find(also), std::string::npos) << what;
    }
  };
  expectThrowsNaming(path("missing.pcd"), "", "no such file");
  expectThrowsNaming("", path("missing.bt"), "no such file");
  writeText(path("garbage.pcd"), "this is not a point cloud\n");
  writeText(path("garbage.ply"), "this is not a point cloud\n");
  writeText(path("garbage.bt"), "this is not an octree\n");
  expectThrowsNaming(path("garbage.pcd"), "", "not a readable");
  expectThrowsNaming(path("garbage.ply"), "", "not a readable");
  expectThrowsNaming("", path("garbage.bt"), "not a readable");
  writeText(path("cloud.xyz"), "0 0 0\n");
  expectThrowsNaming(path("cloud.xyz"), "", "extension");
  // A valid PCD, but without ray origins.
  writeText(path("xyz_only.pcd"),
            "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\n"
            "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA ascii\n0 0 0\n");
  expectThrowsNaming(path("xyz_only.pcd"), "", "origin_x");
  // An octree of another resolution.
  SurfaceMapConfig coarse;
  coarse.resolution_m = 0.01;
  SurfaceMap map(coarse);
  map.insert({Eigen::Vector3d(0.0, 0.0, 0.0), Eigen::Vector3d(0.0, 0.0, 0.1), 0.0, 0});
  map.saveOctree(path("coarse.bt"));
  // Named as the user sets it, with the value that would load it.
  expectThrowsNaming("", path("coarse.bt"), "map.resolution_m=0.01 continues it");
  // Unwritable destination.
  EXPECT_THROW(map.savePcd(path("no/such/dir/map.pcd")), std::runtime_error);
  try {
    map.saveOctree(path("no/such/dir/map.bt"));
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no/such/dir/map.bt"), std::string::npos) << e.what();
  }
}

// ---- (g) support and config ----

TEST(SurfaceMapQuery, TooFewNeighboursOrALineIsInvalid) {
  SurfaceMap map(SurfaceMapConfig{});
  const Eigen::Vector3d view(0.0, 0.0, 0.1);
  EXPECT_FALSE(map.query(Eigen::Vector3d::Zero(), view).valid);
  EXPECT_EQ(map.query(Eigen::Vector3d::Zero(), view).support, 0);
  // A ring of points 5 mm from the query point, in the plane z = 0.
  auto ring = [&](int i) {
    const double a = 2.0 * kPi * i / 8.0;
    return MapSample{Eigen::Vector3d(0.005 * std::cos(a), 0.005 * std::sin(a), 0.0), view, 0, 0};
  };
  for (int i = 0; i < 7; ++i) map.insert(ring(i));
  LocalSurface q = map.query(Eigen::Vector3d::Zero(), view);
  EXPECT_FALSE(q.valid);
  EXPECT_EQ(q.support, 7);
  map.insert(ring(7));
  q = map.query(Eigen::Vector3d::Zero(), view);
  EXPECT_TRUE(q.valid);
  EXPECT_EQ(q.support, 8);
  EXPECT_LT(angleDeg(q.normal_world, Eigen::Vector3d::UnitZ()), 1e-3);
  // Outside the radius of every point.
  EXPECT_EQ(map.query(Eigen::Vector3d(0.02, 0.0, 0.0), view).support, 0);

  // One scan line: plenty of support, but no plane.
  SurfaceMap line(SurfaceMapConfig{});
  for (int i = 0; i < 19; ++i)
    line.insert({Eigen::Vector3d(-0.009 + 0.001 * i, 0.0, 0.0), view, 0.0, 0});
  q = line.query(Eigen::Vector3d::Zero(), view);
  EXPECT_EQ(q.support, 19);
  EXPECT_FALSE(q.valid);
}

// One level pass on a drum (paper_barrel's): no plane, but the normal across the track, level,
// from the neighbours within twice the radius, taken halfway between the query point (the track's
// newest end) and their centroid. With the hits' 0.3 mm scatter across the track, within 1.5 deg
// of the drum's normal at the halfway point, 5 mm back (measured 0.9 deg; 1.9 from the normal at
// the newest hit, which has turned by 1 deg more); without the scatter, within 0.1 deg of it and
// more than 0.7 deg from the hit's and the centroid's. A rising track, a smear shorter than half
// the radius, two tracks 4 mm apart and a patch (which has its plane) give none.
TEST(SurfaceMapQuery, AScanLinesNormalIsLevelAndAcrossTheTrack) {
  std::mt19937 rng(7);
  std::normal_distribution<double> across(0.0, 3e-4);
  bool scatter = true;
  const double z = 0.45, step = 4.5e-4;  // the drum's hits at 100 Hz
  auto drum = [&](double arc_m, double rise, double offset_m) {
    const double a = arc_m / kRadius_m;
    const Eigen::Vector3d radial(std::cos(a), std::sin(a), 0.0);
    const Eigen::Vector3d hit = (kRadius_m + offset_m + (scatter ? across(rng) : 0.0)) * radial +
                                Eigen::Vector3d(0.0, 0.0, z + rise * arc_m);
    return MapSample{hit, hit + 0.164 * radial, 0.0, 0};
  };
  auto track = [&](SurfaceMap& map, double length_m, double rise, double offset_m) {
    for (double s = 0.0; s <= length_m + 1e-12; s += step) map.insert(drum(s, rise, offset_m));
    return drum(length_m, rise, offset_m);  // a sample at the newest hit's place
  };
  // The drum's normal at the newest hit and 5 and 10 mm back along the track (the neighbours
  // within 2 cm lie behind the hit, their centroid 1 cm back).
  const double length = 0.1;
  const auto radialBack = [&](double back_m) {
    const double a = (length - back_m) / kRadius_m;
    return Eigen::Vector3d(std::cos(a), std::sin(a), 0.0);
  };
  {
    // Without scatter the normal is the drum's halfway between the hit and the centroid: a line
    // through the neighbours would give the centroid's, the parabola's slope at the hit the hit's.
    scatter = false;
    SurfaceMap map(SurfaceMapConfig{});
    const MapSample end = track(map, length, 0.0, 0.0);
    scatter = true;
    const LocalSurface q = map.query(end.point_world, end.origin_world);
    EXPECT_FALSE(q.valid);
    ASSERT_TRUE(q.line_valid);
    EXPECT_LT(angleDeg(q.line_normal_world, radialBack(0.005)), 0.1);
    EXPECT_GT(angleDeg(q.line_normal_world, radialBack(0.0)), 0.7);
    EXPECT_GT(angleDeg(q.line_normal_world, radialBack(0.01)), 0.7);
  }
  {
    SurfaceMap map(SurfaceMapConfig{});
    const MapSample end = track(map, length, 0.0, 0.0);
    const LocalSurface q = map.query(end.point_world, end.origin_world);
    EXPECT_FALSE(q.valid);
    ASSERT_TRUE(q.line_valid);
    std::cout << "scan line: " << angleDeg(q.line_normal_world, radialBack(0.0))
              << " deg off the normal at the newest hit, "
              << angleDeg(q.line_normal_world, radialBack(0.005)) << " at 5 mm back\n";
    EXPECT_LT(angleDeg(q.line_normal_world, radialBack(0.005)), 1.5);
    EXPECT_LT(angleDeg(q.line_normal_world, radialBack(0.0)), 2.5);
    EXPECT_GT(q.line_normal_world.dot(end.origin_world - end.point_world), 0.0);
  }
  {
    SurfaceMap map(SurfaceMapConfig{});
    const MapSample end = track(map, 0.1, 1.0, 0.0);  // rising 45 deg along the drum
    EXPECT_FALSE(map.query(end.point_world, end.origin_world).line_valid);
  }
  {
    SurfaceMap map(SurfaceMapConfig{});
    const MapSample end = track(map, 0.004, 0.0, 0.0);  // 4 mm: a robot that barely moved
    const LocalSurface q = map.query(end.point_world, end.origin_world);
    EXPECT_GE(q.support, 8);
    EXPECT_FALSE(q.line_valid);
  }
  {
    SurfaceMap map(SurfaceMapConfig{});
    track(map, 0.1, 0.0, 0.0);
    const MapSample end = track(map, 0.1, 0.0, 0.004);  // the same pass again, 4 mm out
    EXPECT_FALSE(map.query(end.point_world, end.origin_world).line_valid);
  }
  {
    // Rows stacked 2 mm apart are a patch.
    SurfaceMap patch(SurfaceMapConfig{});
    for (double s = 0.0; s <= 0.1; s += 0.002)
      for (double dz = 0.0; dz <= 0.02 + 1e-12; dz += 0.002) {
        MapSample m = drum(s, 0.0, 0.0);
        m.point_world.z() += dz;
        m.origin_world.z() += dz;
        patch.insert(m);
      }
    const MapSample mid = drum(0.05, 0.0, 0.0);
    const LocalSurface q = patch.query(mid.point_world + Eigen::Vector3d(0, 0, 0.01),
                                       mid.origin_world + Eigen::Vector3d(0, 0, 0.01));
    EXPECT_TRUE(q.valid);
    EXPECT_FALSE(q.line_valid);
  }
}

// A level scan line on the wall x = 0, seen from +x: one row exact, one with +-1.5 mm of scatter
// across it, wide enough to pass as a patch (as SurfaceMapQuery.APlaneTheBeamCouldNotHaveSeen-
// IsInvalid) but whose plane is the horizontal one through the line. The plane through either
// is free to turn about the line, and pcl::NormalEstimation gave the exported normals straight
// up (paper_barrel's points.ply: 89.8 deg RMS off the truth with slip off, 0.4 deg now). Across
// the line, towards the sensor, is what the line and its rays fix.
TEST(SurfaceMapNormals, AScanLinesNormalsLieAcrossItTowardsTheSensor) {
  const Eigen::Vector3d view(0.1, 0.0, 0.5);
  for (const double scatter : {0.0, 0.0015}) {
    SCOPED_TRACE(scatter);
    SurfaceMap line(SurfaceMapConfig{});
    for (int i = -20; i <= 20; ++i)
      line.insert({Eigen::Vector3d(i % 2 == 0 ? scatter : -scatter, 0.001 * i, 0.5), view, 0.0, 0});
    line.estimateNormals();
    const auto normals = line.normals();
    ASSERT_EQ(normals.size(), 41u);
    // The wall's normal: the ray's direction without its part along the line.
    for (std::size_t i = 0; i < normals.size(); ++i)
      EXPECT_LT(angleDeg(normals[i], Eigen::Vector3d::UnitX()), 8.0) << i;  // 7 at the ends
  }
}

// Poisson is refused on points that span no surface (reconstruct, run). A sparse patch is one:
// query() finds too few neighbours within normal_radius_m on an 8 mm grid, spansASurface looks
// as far as 4 spacings. A scan line is not, straight or with 1.5 mm of scatter across it (its
// plane then faces away from the sensor), and neither is a thick line (thickness is not asked).
TEST(SurfaceMapQuery, SpansASurfaceTellsASparsePatchFromALine) {
  const Eigen::Vector3d view(0.0, 0.0, 0.1);
  SurfaceMap sparse(SurfaceMapConfig{});
  for (int i = -5; i <= 5; ++i)
    for (int j = -5; j <= 5; ++j)
      sparse.insert({Eigen::Vector3d(0.008 * i, 0.008 * j, 0.0), view, 0, 0});
  EXPECT_FALSE(sparse.query(Eigen::Vector3d::Zero(), view).valid);
  EXPECT_TRUE(sparse.spansASurface());

  const Eigen::Vector3d side(0.1, 0.0, 0.52);
  for (const double scatter : {0.0, 0.0015}) {
    SCOPED_TRACE(scatter);
    SurfaceMap line(SurfaceMapConfig{});
    for (int i = -100; i <= 100; ++i)
      line.insert({Eigen::Vector3d(scatter * ((i % 3) - 1) * 1.2247, 0.001 * i, 0.5), side, 0, 0});
    EXPECT_FALSE(line.spansASurface());
  }
  SurfaceMap empty(SurfaceMapConfig{});
  EXPECT_FALSE(empty.spansASurface());

  // Smaller than one neighbourhood, a cloud is judged by its own proportions: a sphere 1 mm in
  // radius is a surface (it read as a line, narrower than min_width_m), a 6 mm line is not, nor
  // one with 0.3 mm of scatter across it (the map's scan lines hold 0.6 mm).
  SurfaceMap tiny(SurfaceMapConfig{});
  SurfaceMap short_line(SurfaceMapConfig{}), noisy_line(SurfaceMapConfig{});
  for (int i = 0; i < 400; ++i) {
    const double z = -1.0 + (i + 0.5) / 200.0, a = 2.399963 * i;  // a Fibonacci sphere
    const Eigen::Vector3d u(std::sqrt(1.0 - z * z) * std::cos(a),
                            std::sqrt(1.0 - z * z) * std::sin(a), z);
    tiny.insert({0.001 * u, 0.05 * u, 0, 0});
    short_line.insert({Eigen::Vector3d(0.0, 0.000015 * i, 0.5), side, 0, 0});
    noisy_line.insert(
        {Eigen::Vector3d(0.0003 * ((i % 3) - 1) * 1.2247, 0.000015 * i, 0.5), side, 0, 0});
  }
  EXPECT_TRUE(tiny.spansASurface());
  EXPECT_FALSE(short_line.spansASurface());
  EXPECT_FALSE(noisy_line.spansASurface());
}

TEST(SurfaceMapQuery, TwoLayersThatDisagreeAreInvalid) {
  // A 3 x 3 cm patch of the plane z = 0 in 2 mm steps: one layer, a valid plane.
  const Eigen::Vector3d view(0.0, 0.0, 0.1);
  auto patch = [&](SurfaceMap& m, double z) {
    for (int i = -7; i <= 7; ++i)
      for (int j = -7; j <= 7; ++j)
        m.insert({Eigen::Vector3d(0.002 * i, 0.002 * j, z), view, 0, 0});
  };
  SurfaceMap one(SurfaceMapConfig{});
  patch(one, 0.0);
  EXPECT_TRUE(one.query(Eigen::Vector3d::Zero(), view).valid);
  // The same patch mapped again 4 mm higher (odometry drift between passes): two layers, whose
  // smallest standard deviation is 2 mm, above max_thickness_m (1.5 mm).
  SurfaceMap two(SurfaceMapConfig{});
  patch(two, 0.0);
  patch(two, 0.004);
  const LocalSurface q = two.query(Eigen::Vector3d(0.0, 0.0, 0.002), view);
  EXPECT_GE(q.support, 8);
  EXPECT_FALSE(q.valid);
  // 2 mm apart (1 mm standard deviation) is still one noisy surface.
  SurfaceMap near(SurfaceMapConfig{});
  patch(near, 0.0);
  patch(near, 0.002);
  EXPECT_TRUE(near.query(Eigen::Vector3d(0.0, 0.0, 0.001), view).valid);
}

TEST(SurfaceMapQuery, APlaneTheBeamCouldNotHaveSeenIsInvalid) {
  // One level scan line on a wall x = 0 seen from +x, with 1.5 mm of scatter across it (the
  // world points' horizontal noise): wide enough to pass as a patch, but its plane is the
  // horizontal one through the line, 79 degrees off the direction to the sensor slightly above.
  const Eigen::Vector3d view(0.1, 0.0, 0.52);
  SurfaceMapConfig config;
  SurfaceMap line(config);
  for (int i = -10; i <= 10; ++i)
    line.insert({Eigen::Vector3d(0.0015 * ((i % 3) - 1) * 1.2247, 0.001 * i, 0.5), view, 0, 0});
  const LocalSurface refused = line.query(Eigen::Vector3d(0.0, 0.0, 0.5), view);
  EXPECT_GE(refused.support, 8);
  EXPECT_FALSE(refused.valid);
  EXPECT_GT(std::abs(refused.normal_world.z()), 0.99);  // the horizontal plane
  config.max_view_angle_deg = 90.0;
  SurfaceMap lenient(config);
  for (int i = -10; i <= 10; ++i)
    lenient.insert({Eigen::Vector3d(0.0015 * ((i % 3) - 1) * 1.2247, 0.001 * i, 0.5), view, 0, 0});
  EXPECT_TRUE(lenient.query(Eigen::Vector3d(0.0, 0.0, 0.5), view).valid);
  // A wall patch facing the view is answered.
  SurfaceMap wall(SurfaceMapConfig{});
  for (int i = -7; i <= 7; ++i)
    for (int j = -7; j <= 7; ++j)
      wall.insert({Eigen::Vector3d(0.0, 0.002 * i, 0.5 + 0.002 * j), view, 0, 0});
  const LocalSurface ok = wall.query(Eigen::Vector3d(0.0, 0.0, 0.5), view);
  EXPECT_TRUE(ok.valid);
  EXPECT_GT(ok.normal_world.x(), 0.99);
}

TEST(SurfaceMapConfigTest, BadFieldsAreNamed) {
  struct Case {
    const char* field;
    void (*spoil)(SurfaceMapConfig&);
  };
  const Case cases[] = {
      {"resolution_m", [](SurfaceMapConfig& c) { c.resolution_m = 0.0; }},
      {"resolution_m", [](SurfaceMapConfig& c) { c.resolution_m = std::nan(""); }},
      {"max_range_m", [](SurfaceMapConfig& c) { c.max_range_m = -1.0; }},
      {"normal_radius_m", [](SurfaceMapConfig& c) { c.normal_radius_m = 0.0; }},
      {"min_support", [](SurfaceMapConfig& c) { c.min_support = 2; }},
      {"min_width_m", [](SurfaceMapConfig& c) { c.min_width_m = -0.001; }},
      {"max_thickness_m", [](SurfaceMapConfig& c) { c.max_thickness_m = 0.0; }},
      {"prob_hit", [](SurfaceMapConfig& c) { c.prob_hit = 0.5; }},
      {"prob_hit", [](SurfaceMapConfig& c) { c.prob_hit = 1.0; }},
      {"prob_miss", [](SurfaceMapConfig& c) { c.prob_miss = 0.5; }},
      {"prob_miss", [](SurfaceMapConfig& c) { c.prob_miss = 0.0; }},
  };
  for (const Case& c : cases) {
    SurfaceMapConfig config;
    c.spoil(config);
    try {
      SurfaceMap map(config);
      ADD_FAILURE() << "accepted a bad " << c.field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(c.field), std::string::npos) << e.what();
    }
  }
  EXPECT_NO_THROW(SurfaceMap(SurfaceMapConfig{}));
}

// Scan-to-map registration: recent points that drifted off the surface are moved back onto it
// along what the surface pins, and not along what it leaves open.
namespace {

std::vector<Eigen::Vector3d> moved(const std::vector<Eigen::Vector3d>& points,
                                   const Eigen::Isometry3d& T) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : points) out.push_back(T * p);
  return out;
}

double meanOffDrum(const std::vector<Eigen::Vector3d>& points) {
  double sum = 0.0;
  for (const auto& p : points) sum += std::abs(p.head<2>().norm() - kRadius_m);
  return sum / static_cast<double>(points.size());
}

}  // namespace

TEST(SurfaceMapAlign, ADrumLineMovedOffTheSurfaceIsMovedBack) {
  std::mt19937 rng(7);
  SurfaceMap map(SurfaceMapConfig{});
  insertAll(map, scanCylinder(rng));
  // A scan line at z = 21 mm over 40 degrees of the drum, then 3 mm and 1 mm off in x and y.
  std::vector<Eigen::Vector3d> line;
  for (double a = 0.0; a <= 40.0 * kPi / 180.0; a += 0.002 / kRadius_m)
    line.emplace_back(kRadius_m * std::cos(a), kRadius_m * std::sin(a), 0.021);
  const Eigen::Isometry3d drift(Eigen::Translation3d(0.003, 0.001, 0.0));
  const auto off = moved(line, drift);
  const PlanarAlignment a = map.alignPlanar(off, map.size());
  ASSERT_TRUE(a.valid);
  EXPECT_EQ(a.matched, static_cast<int>(line.size()));
  // Measured: 2.6 mm off the drum on average before, 0.05 mm after.
  EXPECT_GT(meanOffDrum(off), 2e-3);
  EXPECT_LT(meanOffDrum(moved(off, a.correction)), 0.3e-3);
  EXPECT_LT(a.rms_after_m, 0.2 * a.rms_before_m);
  // The same line turned 5 degrees about the drum's axis still lies on the drum: no correction.
  const auto turned =
      moved(line, Eigen::Isometry3d(Eigen::AngleAxisd(0.087, Eigen::Vector3d::UnitZ())));
  // (Whether fitting the map's noise passes the 30 % rule is the noise's business.)
  const PlanarAlignment b = map.alignPlanar(turned, map.size());
  EXPECT_EQ(b.matched, static_cast<int>(line.size()));
  EXPECT_LT(b.correction.translation().norm(), 0.5e-3);
  // Scattered 1 mm in and out by turns, the line's residual is its scatter: no rigid step lowers
  // it by the 30 % asked (min_improvement), so there is no answer; asked for nothing, there is one.
  std::vector<Eigen::Vector3d> rough;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const Eigen::Vector3d radial(line[i].x(), line[i].y(), 0.0);
    rough.push_back(line[i] + (i % 2 == 0 ? 1e-3 : -1e-3) * radial.normalized());
  }
  const PlanarAlignment c = map.alignPlanar(rough, map.size());
  EXPECT_FALSE(c.valid);
  EXPECT_TRUE(c.judged);
  EXPECT_GT(c.rms_before_m, 0.5e-3);
  EXPECT_TRUE(c.correction.isApprox(Eigen::Isometry3d::Identity()));
  PlanarAlignmentConfig any;
  any.min_improvement = 0.0;
  EXPECT_TRUE(map.alignPlanar(rough, map.size(), any).valid);
}

TEST(SurfaceMapAlign, AWallPinsOnlyItsNormal) {
  // The wall x = 0, 8 x 8 cm, seen from x = -0.1.
  SurfaceMap map(SurfaceMapConfig{});
  std::vector<MapSample> wall;
  for (double y = -0.04; y <= 0.04 + 1e-9; y += 0.002)
    for (double z = -0.04; z <= 0.04 + 1e-9; z += 0.002)
      wall.push_back({{0.0, y, z}, {-0.1, y, z}, 0.0, 0});
  insertAll(map, wall);
  std::vector<Eigen::Vector3d> line;
  for (double y = -0.03; y <= 0.03; y += 0.002) line.emplace_back(0.002, y + 0.005, 0.001);
  const PlanarAlignment a = map.alignPlanar(line, map.size());
  ASSERT_TRUE(a.valid);
  for (const auto& p : moved(line, a.correction)) EXPECT_NEAR(p.x(), 0.0, 0.1e-3);
  // Along the wall the points could be anywhere: they stay where they were.
  EXPECT_LT(std::abs(a.correction.translation().y()), 0.5e-3);
}

TEST(SurfaceMapAlign, NoReferenceOrNoMatchIsNoAnswer) {
  std::mt19937 rng(7);
  SurfaceMap map(SurfaceMapConfig{});
  insertAll(map, scanCylinder(rng));
  std::vector<Eigen::Vector3d> near_drum(30, Eigen::Vector3d(kRadius_m, 0.0, 0.02));
  EXPECT_FALSE(map.alignPlanar(near_drum, 0).valid);  // nothing older to align to
  std::vector<Eigen::Vector3d> far(30, Eigen::Vector3d(1.0, 1.0, 1.0));
  const PlanarAlignment a = map.alignPlanar(far, map.size());
  EXPECT_FALSE(a.valid);
  EXPECT_FALSE(a.judged);
  EXPECT_EQ(a.matched, 0);
  EXPECT_TRUE(a.correction.isApprox(Eigen::Isometry3d::Identity()));
  // Fewer matches than min_matched: no answer either.
  std::vector<Eigen::Vector3d> few(5, Eigen::Vector3d(kRadius_m + 0.001, 0.0, 0.02));
  EXPECT_FALSE(map.alignPlanar(few, map.size()).valid);
}

// ---- (h) the pooled octree ----

namespace {

octomap::point3d toOctoPoint(const Eigen::Vector3d& v) {
  return octomap::point3d(static_cast<float>(v.x()), static_cast<float>(v.y()),
                          static_cast<float>(v.z()));
}

std::string binaryOf(const octomap::AbstractOccupancyOcTree& tree) {
  std::ostringstream os;
  tree.writeBinaryConst(os);
  return os.str();
}

}  // namespace

// SurfaceMap keeps its voxels in a PooledOcTree: the same batches must leave it node for node the
// tree they leave in an octomap::OcTree (which the test above ties to OctoMap's own updates), its
// .bt bytes must be OcTree's and load into one, and trees created and destroyed beside it (the
// pool is shared) must not disturb it.
TEST(RayBatchTest, PooledTreeIdenticalToOcTreeAndItsFilesLoadIntoOcTree) {
  const SurfaceMapConfig config;
  std::mt19937 rng(11);
  auto samples = scanCylinder(rng);
  samples.resize(samples.size() / 3);  // a third of the drum is enough, and three times faster
  octomap::OcTree plain(config.resolution_m);
  surfmap::mapping::PooledOcTree pooled(config.resolution_m);
  plain.setProbHit(config.prob_hit);
  plain.setProbMiss(config.prob_miss);
  pooled.setProbHit(config.prob_hit);
  pooled.setProbMiss(config.prob_miss);
  surfmap::mapping::RayBatch plain_batch, pooled_batch;
  for (int pass = 0; pass < 3; ++pass) {
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const octomap::point3d o = toOctoPoint(samples[i].origin_world);
      const octomap::point3d p = toOctoPoint(samples[i].point_world);
      plain_batch.add(o, p);
      pooled_batch.add(o, p);
      if ((i + 1) % 10 == 0) {
        plain_batch.integrate(plain);
        pooled_batch.integrate(pooled);
      }
    }
    plain_batch.integrate(plain);
    pooled_batch.integrate(pooled);
    {
      // A second pooled tree lives and dies in between.
      surfmap::mapping::PooledOcTree other(config.resolution_m);
      surfmap::mapping::RayBatch other_batch;
      for (int i = 0; i < 50; ++i)
        other_batch.add(toOctoPoint(samples[i].origin_world), toOctoPoint(samples[i].point_world));
      other_batch.integrate(other);
      EXPECT_GT(other.size(), 1000u);
    }
    std::ostringstream got, want;
    pooled.write(got);
    plain.write(want);
    EXPECT_GT(plain.size(), 30000u);
    EXPECT_EQ(pooled.size(), plain.size()) << "pass " << pass;
    EXPECT_TRUE(got.str() == want.str()) << "pass " << pass;
  }

  const std::string bytes = binaryOf(pooled);
  EXPECT_TRUE(bytes == binaryOf(plain));
  EXPECT_NE(bytes.find("\nid OcTree\n"), std::string::npos);
  octomap::OcTree as_octree(0.1);
  std::istringstream in(bytes);
  ASSERT_TRUE(as_octree.readBinary(in));
  EXPECT_EQ(as_octree.size(), plain.size());
  EXPECT_TRUE(binaryOf(as_octree) == bytes);
  surfmap::mapping::PooledOcTree reloaded(0.1);
  std::istringstream in_again(bytes);
  ASSERT_TRUE(reloaded.readBinary(in_again));
  EXPECT_TRUE(binaryOf(reloaded) == bytes);
}

// The pools behind PooledOcTree start carving their kept blocks again once the last pooled tree is
// gone, and reuse freed nodes and child arrays while trees live (pruning frees both). A tree built
// after that restart, and one built while another is being torn down and pruned, must hold the
// same bytes as the plain OcTree fed the same rays.
TEST(RayBatchTest, PooledTreesRebuiltOverTheirPoolsFreedMemoryAreUnchanged) {
  const SurfaceMapConfig config;
  std::mt19937 rng(13);
  auto samples = scanCylinder(rng);
  samples.resize(samples.size() / 4);
  const auto feed = [&](auto& tree) {
    tree.setProbHit(config.prob_hit);
    tree.setProbMiss(config.prob_miss);
    surfmap::mapping::RayBatch batch;
    for (int pass = 0; pass < 2; ++pass)
      for (std::size_t i = 0; i < samples.size(); ++i) {
        batch.add(toOctoPoint(samples[i].origin_world), toOctoPoint(samples[i].point_world));
        if ((i + 1) % 10 == 0) batch.integrate(tree);
      }
    batch.integrate(tree);
    return binaryOf(tree);
  };
  octomap::OcTree plain(config.resolution_m);
  const std::string want = feed(plain);
  ASSERT_GT(plain.size(), 20000u);
  for (int round = 0; round < 2; ++round) {
    // The only pooled tree: its destruction restarts the pools.
    surfmap::mapping::PooledOcTree tree(config.resolution_m);
    EXPECT_TRUE(feed(tree) == want) << "round " << round;
  }
  auto first = std::make_unique<surfmap::mapping::PooledOcTree>(config.resolution_m);
  EXPECT_TRUE(feed(*first) == want);
  first->prune();
  first->clear();  // every chunk of the first tree back on the free lists, the pools still held
  surfmap::mapping::PooledOcTree second(config.resolution_m);
  EXPECT_TRUE(feed(second) == want);
  EXPECT_TRUE(feed(*first) == want);
  first.reset();
  EXPECT_EQ(second.size(), plain.size());
}

// OctoMap's own edits on a pooled tree (its node updates, expansion, deleting leaves down to a
// whole block, pruning) go through the specialised members that place children in their parent's
// group; a tree so edited, and one read back from its file, must go on as an octomap::OcTree read
// from that file does under the same batches.
TEST(RayBatchTest, PooledTreeTakesOctomapsOwnEditsAndReloadsLikeOcTree) {
  const SurfaceMapConfig config;
  std::mt19937 rng(17);
  auto samples = scanCylinder(rng);
  samples.resize(samples.size() / 4);
  const std::size_t half = samples.size() / 2;
  const auto feed = [&](auto& tree, std::size_t from, std::size_t to) {
    tree.setProbHit(config.prob_hit);
    tree.setProbMiss(config.prob_miss);
    surfmap::mapping::RayBatch batch;
    for (std::size_t i = from; i < to; ++i) {
      batch.add(toOctoPoint(samples[i].origin_world), toOctoPoint(samples[i].point_world));
      if ((i + 1) % 10 == 0) batch.integrate(tree);
    }
    batch.integrate(tree);
  };
  surfmap::mapping::PooledOcTree edited(config.resolution_m);
  feed(edited, 0, half);
  std::vector<octomap::OcTreeKey> leaves;
  for (auto it = edited.begin_leafs(), end = edited.end_leafs(); it != end; ++it)
    if (it.getDepth() == edited.getTreeDepth()) leaves.push_back(it.getKey());
  ASSERT_GT(leaves.size(), 1000u);
  for (std::size_t i = 0; i < 200; ++i) edited.updateNode(leaves[i * 5], i % 2 == 0);
  const auto size_before = edited.size();
  for (std::size_t i = 0; i < 20; ++i) {
    edited.deleteNode(leaves[1000 + i * 7]);
    EXPECT_EQ(edited.search(leaves[1000 + i * 7]), nullptr);
  }
  // Every voxel of one 2x2x2 block: the block node goes with its last leaf.
  const octomap::OcTreeKey block = edited.adjustKeyAtDepth(leaves[500], edited.getTreeDepth() - 1);
  for (unsigned c = 0; c < 8; ++c) {
    octomap::OcTreeKey k = block;
    for (unsigned axis = 0; axis < 3; ++axis) k[axis] = (k[axis] & ~1u) | ((c >> axis) & 1u);
    edited.deleteNode(k);
  }
  EXPECT_EQ(edited.search(leaves[500]), nullptr);
  // A node two levels above the leaves, with its whole subtree (OctoMap's own would leak it).
  edited.deleteNode(leaves[2000], edited.getTreeDepth() - 2);
  EXPECT_EQ(edited.search(leaves[2000]), nullptr);
  EXPECT_EQ(edited.size(), edited.calcNumNodes());
  EXPECT_LT(edited.size(), size_before);
  edited.expand();
  edited.prune();
  EXPECT_EQ(edited.size(), edited.calcNumNodes());

  // Its full data (log-odds and all, as .ot files hold it) read into an OcTree and into a fresh
  // pooled tree, and its .bt bytes (occupancy only) into both again.
  const auto dataOf = [](const octomap::AbstractOcTree& tree) {
    std::ostringstream os;
    tree.writeData(os);
    return os.str();
  };
  const std::string data = dataOf(edited), bytes = binaryOf(edited);
  octomap::OcTree plain(config.resolution_m), plain_bt(config.resolution_m);
  surfmap::mapping::PooledOcTree reloaded(config.resolution_m), reloaded_bt(config.resolution_m);
  std::istringstream d1(data), d2(data), b1(bytes), b2(bytes);
  plain.readData(d1);
  reloaded.readData(d2);
  ASSERT_TRUE(plain_bt.readBinary(b1));
  ASSERT_TRUE(reloaded_bt.readBinary(b2));
  ASSERT_TRUE(dataOf(plain) == data);
  for (auto* tree : {&plain, &plain_bt}) feed(*tree, half, samples.size());
  for (auto* tree : {&edited, &reloaded, &reloaded_bt}) feed(*tree, half, samples.size());
  const std::string want = dataOf(plain);
  EXPECT_TRUE(dataOf(edited) == want);
  EXPECT_TRUE(dataOf(reloaded) == want);
  EXPECT_TRUE(dataOf(reloaded_bt) == dataOf(plain_bt));
  EXPECT_EQ(edited.size(), plain.size());
}

// The file SurfaceMap writes is the one an octomap::OcTree fed the same batches writes, byte for
// byte, and OctoMap's own reader (octovis, OcTree::readBinary) takes it.
TEST_F(SurfaceMapFiles, SavedOctreeIsOctomapsOwnFile) {
  const SurfaceMapConfig config;
  std::mt19937 rng(12);
  const auto samples = scanPlane(0.0, 0.1, true, rng, 0.02);
  SurfaceMap map(config);
  octomap::OcTree plain(config.resolution_m);
  plain.setProbHit(config.prob_hit);
  plain.setProbMiss(config.prob_miss);
  surfmap::mapping::RayBatch batch;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    ASSERT_TRUE(map.insert(samples[i]));
    batch.add(toOctoPoint(samples[i].origin_world), toOctoPoint(samples[i].point_world));
    if ((i + 1) % 10 == 0) {
      map.integrate();
      batch.integrate(plain);
    }
  }
  batch.integrate(plain);
  map.saveOctree(path("map.bt"));
  std::ifstream file(path("map.bt"), std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  EXPECT_GT(plain.size(), 1000u);
  EXPECT_TRUE(bytes == binaryOf(plain));
  octomap::OcTree loaded(0.1);
  ASSERT_TRUE(loaded.readBinary(path("map.bt")));
  EXPECT_EQ(loaded.size(), plain.size());
  EXPECT_TRUE(binaryOf(loaded) == bytes);
}
