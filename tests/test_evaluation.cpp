// Time-series statistics used by the run metrics, and the reconstruction metrics.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <stdexcept>
#include <thread>

#ifdef __linux__
#include <sched.h>
#endif

#include "scratch.hpp"
#include "surfmap/evaluation/parallel.hpp"
#include "surfmap/evaluation/reconstruction_metrics.hpp"
#include "surfmap/evaluation/series.hpp"

using namespace surfmap::evaluation;

TEST(Series, Summary) {
  const ErrorStats s = summarize({1.0, -3.0, 2.0});
  EXPECT_EQ(s.count, 3);
  EXPECT_NEAR(s.mean, 0.0, 1e-12);
  EXPECT_NEAR(s.rms, std::sqrt(14.0 / 3.0), 1e-12);
  EXPECT_DOUBLE_EQ(s.max_abs, 3.0);
  EXPECT_EQ(summarize({}).count, 0);
  EXPECT_DOUBLE_EQ(fractionWithin({0.5, 1.0, 1.5, -2.0}, 1.0), 0.5);
  EXPECT_DOUBLE_EQ(fractionWithin({}, 1.0), 0.0);
}

TEST(Series, HighFrequencySplit) {
  // A slow sine plus an alternating +/-1: the high-pass keeps the alternation only. An 11-sample
  // average of the alternation leaves -/+1/11, so the residual is +/-(1 + 1/11).
  std::vector<double> v;
  for (int i = 0; i < 2000; ++i) v.push_back(5.0 * std::sin(2e-3 * i) + (i % 2 ? 1.0 : -1.0));
  EXPECT_NEAR(highFrequencyStd(v, 11), 12.0 / 11.0, 0.01);
  const std::vector<double> low = movingAverage(v, 11);
  EXPECT_NEAR(low[1000], 5.0 * std::sin(2.0), 0.15);
}

TEST(Series, LagOfADelayedCopy) {
  std::vector<double> target, measured;
  for (int i = 0; i < 400; ++i) target.push_back(std::sin(0.05 * i) + 0.002 * i * i / 400.0);
  // measured(t) = target(t - 1.5)
  for (int i = 0; i < 400; ++i) {
    const double x = i - 1.5;
    measured.push_back(std::sin(0.05 * x) + 0.002 * x * x / 400.0);
  }
  EXPECT_NEAR(estimateLag(target, measured, 5.0), 1.5, 0.05);
  EXPECT_NEAR(estimateLag(target, target, 5.0), 0.0, 1e-12);
}

// ---- Reconstruction metrics: exact answers on planes, where every distance is known. ----

namespace {

using surfmap::scene::TriangleMesh;

// The rectangle [x0, x1] x [y0, y1] at height z, as two triangles facing +z.
TriangleMesh rectangle(double x0, double x1, double y0, double y1, double z = 0.0) {
  TriangleMesh m;
  m.vertices = {{x0, y0, z}, {x1, y0, z}, {x1, y1, z}, {x0, y1, z}};
  m.faces = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

// A grid of points over the rectangle, `step` apart, both ends included.
std::vector<Eigen::Vector3d> grid(double x0, double x1, double y0, double y1, double step) {
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; x0 + i * step <= x1 + 1e-12; ++i)
    for (int j = 0; y0 + j * step <= y1 + 1e-12; ++j)
      p.emplace_back(x0 + i * step, y0 + j * step, 0);
  return p;
}

// 1e6 points/m² on a 10 cm square: 10 000 samples a side, enough for the 1 % tolerances below.
ReconstructionMetricsConfig planeConfig() { return ReconstructionMetricsConfig{}; }

}  // namespace

TEST(ReconstructionMetrics, SamplingIsUniformByArea) {
  // Two triangles of areas 1 and 3 (m²): a quarter of the samples fall in the first.
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}, {3, 0, 5}, {3, 2, 5}, {6, 0, 5}};
  m.faces = {{0, 1, 2}, {3, 5, 4}};
  EXPECT_DOUBLE_EQ(surfaceArea(m), 4.0);
  std::mt19937_64 rng(3);
  const auto s = sampleSurface(m, 40000, rng);
  ASSERT_EQ(s.size(), 40000u);
  int first = 0;
  double mx = 0.0, my = 0.0;
  for (const auto& p : s) {
    if (p.z() < 1.0) {
      ++first;
      mx += p.x();
      my += p.y();
      EXPECT_GE(p.x(), -1e-12);
      EXPECT_LE(p.x() / 1.0 + p.y() / 2.0, 1.0 + 1e-12);  // inside the first triangle
    }
  }
  EXPECT_NEAR(first / 40000.0, 0.25, 0.01);
  // Uniform in a triangle puts the mean at the centroid (1/3, 2/3).
  EXPECT_NEAR(mx / first, 1.0 / 3.0, 0.01);
  EXPECT_NEAR(my / first, 2.0 / 3.0, 0.02);
  // The count follows the density, with the minimum for tiny meshes.
  ReconstructionMetricsConfig c;
  c.sample_density_per_m2 = 1000.0;
  EXPECT_EQ(sampleCount(4.0, c), 4000u);
  EXPECT_EQ(sampleCount(1e-6, c), c.min_samples);
  // A density that would take more memory than the machine has is refused, naming it.
  c.sample_density_per_m2 = 1e8;
  EXPECT_EQ(sampleCount(0.5, c), 50000000u);
  try {
    sampleCount(2.0, c);
    ADD_FAILURE() << "2e8 samples accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("asks for 2e+08 samples"), std::string::npos) << e.what();
  }
}

TEST(ReconstructionMetrics, PlaneOffsetByOneMillimetre) {
  // Same extent, 1 mm apart: every sample of either side projects inside the other, so both
  // directions' distances are exactly 1 mm.
  const TriangleMesh truth = rectangle(0, 0.1, 0, 0.1);
  const TriangleMesh recon = rectangle(0, 0.1, 0, 0.1, 0.001);
  std::vector<double> vertex_distance;
  const auto e = evaluateReconstruction(recon, truth, {}, planeConfig(), &vertex_distance);
  // Each vertex of the mesh, 1 mm above the truth (what mesh_error.ply colours).
  ASSERT_EQ(vertex_distance.size(), recon.vertices.size());
  for (double d : vertex_distance) EXPECT_NEAR(d, 0.001, 1e-9);
  const ReconstructionMetrics& m = e.unrestricted;
  EXPECT_NEAR(m.accuracy_m, 0.001, 0.00002);
  EXPECT_NEAR(m.completeness_m, 0.001, 0.00002);
  EXPECT_NEAR(m.chamfer_l1_m, 0.001, 0.00002);
  EXPECT_NEAR(m.hausdorff_m, 0.001, 1e-9);
  EXPECT_NEAR(m.p95_m, 0.001, 1e-9);
  EXPECT_EQ(m.reconstruction_samples, 10000u);
  EXPECT_EQ(m.truth_samples, 10000u);
  ASSERT_EQ(m.scores.size(), 3u);
  // 1 mm is not below tau = 1 mm (strict), but below 2 and 5 mm.
  EXPECT_NEAR(m.scores[1].fscore, 1.0, 1e-12);
  EXPECT_NEAR(m.scores[2].fscore, 1.0, 1e-12);
  EXPECT_FALSE(e.swept.has_value());
  EXPECT_NEAR(e.truth_area_m2, 0.01, 1e-15);

  // A truth larger by 2 cm on every side: accuracy stays 1 mm, and completeness gains the
  // border, whose mean distance is computed here from the geometry.
  const TriangleMesh big = rectangle(-0.02, 0.12, -0.02, 0.12);
  const auto e2 = evaluateReconstruction(recon, big, {}, planeConfig());
  EXPECT_NEAR(e2.unrestricted.accuracy_m, 0.001, 0.00002);
  EXPECT_GT(e2.unrestricted.completeness_m, 0.005);
  EXPECT_NEAR(e2.unrestricted.scores[1].precision, 1.0, 1e-12);
  // Recall at 2 mm: the part of the big square within sqrt(2² - 1²) mm of the small one.
  const double reach = std::sqrt(0.002 * 0.002 - 0.001 * 0.001);
  const double inner =
      (0.1 + 2 * reach) * (0.1 + 2 * reach) - (4 - std::acos(-1.0)) * reach * reach;
  EXPECT_NEAR(e2.unrestricted.scores[1].recall, inner / (0.14 * 0.14), 0.015);
}

TEST(ReconstructionMetrics, HalfReconstructionCompletenessAndRecallMatchTheGeometry) {
  // The reconstruction is the left half of the truth square (side L = 10 cm). A truth sample at
  // x > L/2 is x - L/2 from it: mean completeness = (1/2) (L/4) = L/8 = 12.5 mm; recall at tau
  // = share with x < L/2 + tau = 1/2 + tau/L; precision is 1.
  const double L = 0.1;
  const TriangleMesh truth = rectangle(0, L, 0, L);
  const TriangleMesh half = rectangle(0, L / 2, 0, L);
  const auto check = [&](const ReconstructionEvaluation& e, double completeness_tol) {
    const ReconstructionMetrics& m = e.unrestricted;
    EXPECT_NEAR(m.accuracy_m, 0.0, 1e-9);
    EXPECT_NEAR(m.completeness_m, L / 8, 0.05 * L / 8 + completeness_tol);
    EXPECT_NEAR(m.hausdorff_m, L / 2, 0.002);
    for (const ThresholdScore& s : m.scores) {
      EXPECT_NEAR(s.precision, 1.0, 1e-12);
      EXPECT_NEAR(s.recall, 0.5 + s.tau_m / L, 0.015) << s.tau_m;
      EXPECT_NEAR(s.fscore, 2 * s.recall / (1 + s.recall), 1e-12);
    }
  };
  check(evaluateReconstruction(half, truth, {}, planeConfig()), 0.0);
  // The same half as a point cloud 0.5 mm apart: nearest-point distances, within 0.36 mm.
  check(evaluateReconstruction(grid(0, L / 2, 0, L, 0.0005), truth, {}, planeConfig()), 0.0004);
}

TEST(ReconstructionMetrics, IdenticalMeshesScoreOne) {
  const TriangleMesh barrel = surfmap::scene::loadMesh(SURFMAP_SOURCE_DIR "/meshes/barrel.ply");
  ReconstructionMetricsConfig c;
  c.sample_density_per_m2 = 1e5;
  const auto e = evaluateReconstruction(barrel, barrel, {}, c);
  EXPECT_LT(e.unrestricted.accuracy_m, 1e-9);
  EXPECT_LT(e.unrestricted.completeness_m, 1e-9);
  EXPECT_DOUBLE_EQ(e.unrestricted.scores[0].fscore, 1.0);
  EXPECT_NEAR(e.reconstruction_area_m2, e.truth_area_m2, 1e-12);
}

TEST(ReconstructionMetrics, SweptRegionRestrictsTheTruth) {
  // Swept points cover x <= 4 cm; with the 1 cm radius the swept truth is x < 5 cm, exactly
  // the half that was reconstructed: completeness 0 there, 12.5 mm unrestricted.
  const double L = 0.1;
  const TriangleMesh truth = rectangle(0, L, 0, L);
  const TriangleMesh half = rectangle(0, L / 2, 0, L);
  ReconstructionMetricsConfig ball = planeConfig();
  ball.swept_local_hull = false;
  ball.swept_radius_m = 0.01;
  const auto e = evaluateReconstruction(half, truth, grid(0, 0.04, 0, L, 0.002), ball);
  ASSERT_TRUE(e.swept.has_value());
  EXPECT_NEAR(e.swept->completeness_m, 0.0, 1e-9);
  EXPECT_NEAR(e.swept->scores[0].recall, 1.0, 1e-12);
  EXPECT_NEAR(e.swept->scores[0].fscore, 1.0, 1e-12);
  EXPECT_NEAR(static_cast<double>(e.swept->truth_samples) / e.unrestricted.truth_samples, 0.5,
              0.015);
  EXPECT_EQ(e.swept->reconstruction_samples, e.unrestricted.reconstruction_samples);
  EXPECT_NEAR(e.unrestricted.completeness_m, L / 8, 0.05 * L / 8);
  EXPECT_NE(toJson(e, ball).find("\"swept\": {"), std::string::npos);
}

TEST(ReconstructionMetrics, SweptRegionIsTheScannedRectangle) {
  // Stacked passes on the plane: lines y = 3, 3.4, ..., 7 cm, each sampled every 0.5 mm over
  // 2 <= x <= 6 cm. The scanned area is that rectangle exactly (4 x 4 cm, 16 % of the 10 cm
  // square): every point inside it is surrounded by the corners of its 0.5 x 4 mm cell, all
  // within the 5 mm radius; every point outside has all swept points on one side of it.
  std::vector<Eigen::Vector3d> passes;
  for (int i = 0; i <= 10; ++i)
    for (int j = 0; j <= 80; ++j) passes.emplace_back(0.02 + 0.0005 * j, 0.03 + 0.004 * i, 0.0);
  const TriangleMesh truth = rectangle(0, 0.1, 0, 0.1);
  const TriangleMesh scanned = rectangle(0.02, 0.06, 0.03, 0.07);
  ReconstructionMetricsConfig c = planeConfig();
  ASSERT_TRUE(c.swept_local_hull);  // the default
  ASSERT_DOUBLE_EQ(c.swept_radius_m, 0.005);
  const auto e = evaluateReconstruction(scanned, truth, passes, c);
  ASSERT_TRUE(e.swept.has_value());
  // 10 000 truth samples: the binomial standard deviation of a 16 % share is 0.37 %.
  const double share = static_cast<double>(e.swept->truth_samples) /
                       static_cast<double>(e.unrestricted.truth_samples);
  EXPECT_NEAR(share, 0.16, 0.012);
  EXPECT_NEAR(e.swept_truth_area_m2, 0.01 * share, 1e-15);
  // A reconstruction of exactly the scanned rectangle is complete there.
  EXPECT_NEAR(e.swept->completeness_m, 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(e.swept->scores[0].recall, 1.0);
  EXPECT_DOUBLE_EQ(e.swept->scores[0].fscore, 1.0);

  // The ball definition adds the 5 mm strip around the rectangle that no beam hit:
  // (0.04² + 4 x 0.04 x 0.005 + pi 0.005²) / 0.1² = 24.8 %, and the strip misses the recall.
  c.swept_local_hull = false;
  const auto b = evaluateReconstruction(scanned, truth, passes, c);
  const double ball_share = static_cast<double>(b.swept->truth_samples) /
                            static_cast<double>(b.unrestricted.truth_samples);
  EXPECT_NEAR(ball_share, (0.0016 + 4 * 0.04 * 0.005 + M_PI * 0.005 * 0.005) / 0.01, 0.013);
  // Recall at 1 mm: the rectangle grown by 1 mm over the ball region.
  const double within_1mm = (0.0016 + 4 * 0.04 * 0.001 + M_PI * 0.001 * 0.001) / 0.01;
  EXPECT_NEAR(b.swept->scores[0].recall, within_1mm / ball_share, 0.03);
  EXPECT_NE(toJson(e, c).find("\"swept_local_hull\": false"), std::string::npos);
}

TEST(ReconstructionMetrics, AScanLineSweepsNoArea) {
  // One pass along y = 5 cm, its samples 0.5 mm apart zig-zagging 0.1 mm about the line: the
  // few truth samples inside the zig-zag (about 8 of the square's 10 000) pass the hull test, and
  // scored on them alone the recall was 1 at every tau. Less than one 5 mm disc (78 samples) of
  // truth is no region: no swept metrics with a truth side.
  std::vector<Eigen::Vector3d> line;
  for (int j = 0; j <= 80; ++j)
    line.emplace_back(0.02 + 0.0005 * j, 0.05 + (j % 2 == 0 ? 1e-4 : -1e-4), 0.0);
  const TriangleMesh truth = rectangle(0, 0.1, 0, 0.1);
  const auto e = evaluateReconstruction(truth, truth, line, planeConfig());
  ASSERT_TRUE(e.swept.has_value());
  EXPECT_FALSE(e.swept->hasTruthSide());
  EXPECT_EQ(e.swept_truth_area_m2, 0.0);
  // Two such passes 4 mm apart sweep the strip between them (4 cm x 4 mm, 160 samples).
  std::vector<Eigen::Vector3d> two = line;
  for (const Eigen::Vector3d& p : line) two.push_back(p + Eigen::Vector3d(0.0, 0.004, 0.0));
  const auto strip = evaluateReconstruction(truth, truth, two, planeConfig());
  ASSERT_TRUE(strip.swept->hasTruthSide());
  EXPECT_NEAR(strip.swept_truth_area_m2, 0.04 * 0.004, 0.4 * 0.04 * 0.004);
}

TEST(ReconstructionMetrics, AScatteredScanLineSweepsNoAreaButTwoPassesDo) {
  // One pass along y = 5 cm over 1 <= x <= 9 cm, its samples 0.5 mm apart and scattered across
  // it by +-0.6 mm (a saw-tooth of period 5), as a run's true hits scatter in z about one level
  // pass. The truth within the scatter band (8 cm x 1.2 mm, about 96 samples: more than one
  // 5 mm disc, 78) is surrounded at the scatter's scale, but the points spread 0.4 mm across
  // the line, less than a fifth of the 5 mm radius: no area.
  const auto pass = [](double y) {
    std::vector<Eigen::Vector3d> line;
    for (int j = 0; j <= 160; ++j)
      line.emplace_back(0.01 + 0.0005 * j, y + 0.0003 * ((j % 5) - 2), 0.0);
    return line;
  };
  const TriangleMesh truth = rectangle(0, 0.1, 0, 0.1);
  const auto one = evaluateReconstruction(truth, truth, pass(0.05), planeConfig());
  ASSERT_TRUE(one.swept.has_value());
  EXPECT_FALSE(one.swept->hasTruthSide());
  // Asked for less spread than the line's 0.42 mm, its scatter band counts (8 cm x 1.2 mm).
  ReconstructionMetricsConfig loose = planeConfig();
  loose.swept_min_spread_m = 0.0003;
  const auto band = evaluateReconstruction(truth, truth, pass(0.05), loose);
  ASSERT_TRUE(band.swept->hasTruthSide());
  EXPECT_NEAR(band.swept_truth_area_m2, 0.08 * 0.0012, 0.5 * 0.08 * 0.0012);
  EXPECT_NE(toJson(band, loose).find("\"swept_min_spread_m\": 0.0003"), std::string::npos);
  // Two such passes 3 mm apart (barrel_band's step) sweep the strip between them and their own
  // scatter bands: 8 cm x 4.2 mm (377 samples were counted, 336 expected without the ends).
  std::vector<Eigen::Vector3d> two = pass(0.05);
  for (const Eigen::Vector3d& p : pass(0.053)) two.push_back(p);
  const auto strip = evaluateReconstruction(truth, truth, two, planeConfig());
  ASSERT_TRUE(strip.swept->hasTruthSide());
  EXPECT_NEAR(strip.swept_truth_area_m2, 0.08 * 0.0042, 0.15 * 0.08 * 0.0042);
}

TEST(ReconstructionMetrics, TheThreadCountDoesNotChangeAnyFigure) {
  // A half reconstruction 1 mm above the truth, with a swept region: every distance is computed
  // in its own slot, so one thread and seven give the same vectors, bit for bit.
  const TriangleMesh truth = rectangle(0, 0.1, 0, 0.1);
  TriangleMesh half = rectangle(0, 0.05, 0, 0.1, 0.001);
  std::vector<Eigen::Vector3d> swept;
  for (int i = 0; i <= 20; ++i)
    for (int j = 0; j <= 20; ++j) swept.emplace_back(0.002 * i, 0.002 * j + 0.03, 0.0);
  ReconstructionMetricsConfig c;
  c.sample_density_per_m2 = 4e6;  // 40 000 truth samples
  c.threads = 1;
  std::vector<double> va, vb;
  const auto a = evaluateReconstruction(half, truth, swept, c, &va);
  c.threads = 7;
  const auto b = evaluateReconstruction(half, truth, swept, c, &vb);
  ASSERT_GT(a.truth_to_reconstruction_m.size(), 7u * 4096u);  // enough for seven slices
  EXPECT_EQ(a.truth_to_reconstruction_m, b.truth_to_reconstruction_m);
  EXPECT_EQ(a.reconstruction_to_truth_m, b.reconstruction_to_truth_m);
  EXPECT_EQ(a.swept_truth_to_reconstruction_m, b.swept_truth_to_reconstruction_m);
  EXPECT_FALSE(a.swept_truth_to_reconstruction_m.empty());
  EXPECT_EQ(va, vb);
  EXPECT_EQ(toJson(a, c), toJson(b, c));
}

TEST(Parallel, SplitsEveryIndexOnceAndRethrowsASlicesError) {
  // Below kItemsPerThread items a thread is not worth starting; 0 asks for every processor.
  EXPECT_EQ(threadCount(8, kItemsPerThread - 1), 1u);
  EXPECT_EQ(threadCount(3, 100 * kItemsPerThread), 3u);
#ifdef __linux__
  // The default follows the process's CPU affinity (a container's cpuset), not the machine's.
  cpu_set_t all, one;
  ASSERT_EQ(sched_getaffinity(0, sizeof all, &all), 0);
  CPU_ZERO(&one);
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &all)) {
      CPU_SET(c, &one);
      break;
    }
  ASSERT_EQ(sched_setaffinity(0, sizeof one, &one), 0);
  EXPECT_EQ(availableProcessors(), 1u);
  EXPECT_EQ(threadCount(0, 1000 * kItemsPerThread), 1u);
  ASSERT_EQ(sched_setaffinity(0, sizeof all, &all), 0);
  EXPECT_EQ(availableProcessors(), static_cast<unsigned>(CPU_COUNT(&all)));
#endif
  const std::size_t n = 5 * kItemsPerThread + 7;
  std::vector<int> hits(n, 0);
  std::vector<std::thread::id> who(n);
  parallelFor(n, 5, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      ++hits[i];
      who[i] = std::this_thread::get_id();
    }
  });
  EXPECT_EQ(std::count(hits.begin(), hits.end(), 1), static_cast<long>(n));
  EXPECT_NE(who.front(), who.back());  // the slices ran on different threads
  // The slice that throws is named by what it threw, after every slice has run.
  std::vector<int> done(n, 0);
  try {
    parallelFor(n, 5, [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) done[i] = 1;
      if (begin > 0) throw std::runtime_error("slice from " + std::to_string(begin));
    });
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "slice from " + std::to_string(n / 5));
  }
  EXPECT_EQ(std::count(done.begin(), done.end(), 1), static_cast<long>(n));
}

TEST(ReconstructionMetrics, SameSeedSameNumbers) {
  const TriangleMesh truth = rectangle(0, 0.1, 0, 0.1);
  const TriangleMesh half = rectangle(0, 0.05, 0, 0.1, 0.0005);
  ReconstructionMetricsConfig c;
  const auto a = evaluateReconstruction(half, truth, {}, c);
  const auto b = evaluateReconstruction(half, truth, {}, c);
  EXPECT_EQ(a.unrestricted.completeness_m, b.unrestricted.completeness_m);
  EXPECT_EQ(a.unrestricted.p95_m, b.unrestricted.p95_m);
  EXPECT_EQ(a.unrestricted.scores[0].recall, b.unrestricted.scores[0].recall);
  EXPECT_EQ(toJson(a, c), toJson(b, c));
  c.seed = 2;
  const auto other = evaluateReconstruction(half, truth, {}, c);
  EXPECT_NE(a.unrestricted.completeness_m, other.unrestricted.completeness_m);
}

TEST(ReconstructionMetrics, BadInput) {
  const TriangleMesh truth = rectangle(0, 0.1, 0, 0.1);
  ReconstructionMetricsConfig c;
  EXPECT_THROW(evaluateReconstruction(std::vector<Eigen::Vector3d>{}, truth, {}, c),
               std::invalid_argument);
  EXPECT_THROW(evaluateReconstruction(truth, TriangleMesh{}, {}, c), std::invalid_argument);
  TriangleMesh flat = truth;
  flat.vertices[2] = flat.vertices[1];
  flat.vertices[3] = flat.vertices[0];  // every face degenerate: no area
  EXPECT_THROW(evaluateReconstruction(flat, truth, {}, c), std::invalid_argument);
  c.thresholds_m = {0.001, -1.0};
  EXPECT_THROW(evaluateReconstruction(truth, truth, {}, c), std::invalid_argument);
  const ReconstructionMetrics empty = metricsFromDistances({}, {}, {0.001});
  EXPECT_EQ(empty.scores[0].fscore, 0.0);
  EXPECT_THROW(loadMeshOrPoints("/nonexistent/points.ply"), std::runtime_error);
}

TEST(ReconstructionMetrics, PointFiles) {
  const auto dir = surfmap_test::scratchDir("evaluation_points");
  // log.csv style: nan rows (beam missed) are skipped.
  std::ofstream(dir / "log.csv") << "t_s,xs_m,ys_m,zs_m\n0,1,2,3\n0.1,nan,nan,nan\n0.2,4,5,6\n";
  std::size_t skipped = 0;
  const TriangleMesh csv = loadMeshOrPoints((dir / "log.csv").string(), false, nullptr, &skipped);
  ASSERT_EQ(csv.vertices.size(), 2u);
  EXPECT_EQ(skipped, 1u);  // counted, for evaluate to say
  EXPECT_TRUE(csv.faces.empty());
  EXPECT_EQ(csv.vertices[1], Eigen::Vector3d(4, 5, 6));
  // A simulated log's true hits, taken first when asked (evaluate's --swept), else ignored.
  std::ofstream(dir / "sim.csv") << "t_s,xs_m,ys_m,zs_m,true_xs_m,true_ys_m,true_zs_m\n"
                                 << "0,1,2,3,1.5,2,3\n0.1,nan,nan,nan,nan,nan,nan\n";
  EXPECT_EQ(loadMeshOrPoints((dir / "sim.csv").string()).vertices.at(0), Eigen::Vector3d(1, 2, 3));
  const TriangleMesh hits = loadMeshOrPoints((dir / "sim.csv").string(), true);
  ASSERT_EQ(hits.vertices.size(), 1u);
  EXPECT_EQ(hits.vertices[0], Eigen::Vector3d(1.5, 2, 3));
  EXPECT_EQ(loadMeshOrPoints((dir / "log.csv").string(), true).vertices.size(), 2u);
  // The true hits of samples only: a row without a return (D_m nan) or holding an earlier
  // reading (beam_x nan) is left out. Where no row has a true hit, the measured points stand.
  std::ofstream(dir / "rows.csv") << "D_m,beam_x,xs_m,ys_m,zs_m,true_xs_m,true_ys_m,true_zs_m\n"
                                  << "0.1,1,1,2,3,1.5,2,3\n"
                                  << "nan,nan,nan,nan,nan,7,7,7\n"
                                  << "0.1,nan,1,2,3,1.5,2,3\n";
  const TriangleMesh sampled =
      loadMeshOrPoints((dir / "rows.csv").string(), true, nullptr, &skipped);
  ASSERT_EQ(sampled.vertices.size(), 1u);
  EXPECT_EQ(skipped, 1u);  // the dropout; the held reading (beam_x nan) is no sample at all
  EXPECT_EQ(sampled.vertices[0], Eigen::Vector3d(1.5, 2, 3));
  bool used = true;
  loadMeshOrPoints((dir / "rows.csv").string(), true, &used);
  EXPECT_TRUE(used);
  // An empty or missing D_m cell reads as no return, as replay reads it.
  std::ofstream(dir / "cells.csv") << "xs_m,ys_m,zs_m,true_xs_m,true_ys_m,true_zs_m,D_m\n"
                                   << "1,2,3,4,5,6,\n1,2,3,4,5,6\n";
  EXPECT_EQ(loadMeshOrPoints((dir / "cells.csv").string(), true, &used).vertices.size(), 2u);
  EXPECT_FALSE(used);  // the measured points, every true hit being of no return
  std::ofstream(dir / "none.csv") << "xs_m,ys_m,zs_m,true_xs_m,true_ys_m,true_zs_m\n"
                                  << "1,2,3,nan,nan,nan\n";
  EXPECT_EQ(loadMeshOrPoints((dir / "none.csv").string(), true).vertices.at(0),
            Eigen::Vector3d(1, 2, 3));
  // A PLY with vertices only is a point cloud.
  std::ofstream(dir / "p.ply") << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                  "property float y\nproperty float z\nend_header\n"
                                  "0 0 0\n1 0 0\n0 1 0.5\n";
  const TriangleMesh ply = loadMeshOrPoints((dir / "p.ply").string());
  ASSERT_EQ(ply.vertices.size(), 3u);
  EXPECT_TRUE(ply.faces.empty());
  EXPECT_NEAR(ply.vertices[2].z(), 0.5, 1e-7);
  std::ofstream(dir / "bad.csv") << "a,b,c\n1,2,3\n";
  EXPECT_THROW(loadMeshOrPoints((dir / "bad.csv").string()), std::runtime_error);
  // A column named twice was read from its first: refused, as replay refuses it.
  std::ofstream(dir / "twice.csv") << "xs_m,ys_m,zs_m,zs_m\n1,2,3,4\n";
  try {
    loadMeshOrPoints((dir / "twice.csv").string());
    ADD_FAILURE() << "a doubled column was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("names the column 'zs_m' twice"), std::string::npos)
        << e.what();
  }
  // A bad row is named by its first bad cell, x before y before z, and a short one as short.
  const auto error = [&](const std::string& text) {
    std::ofstream(dir / "row.csv") << "x,y,z\n" << text;
    try {
      loadMeshOrPoints((dir / "row.csv").string());
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error("1,2,3\na,b,c\n").find("row 3: 'a' is not a number"), std::string::npos);
  EXPECT_NE(error("a,2\n").find("row 2: 'a' is not a number"), std::string::npos);
  // Read whole, as decimals: strtod took "0x10" for 16 and the 2 of "2mm".
  EXPECT_NE(error("0x10,2,3\n").find("row 2: '0x10' is not a number"), std::string::npos);
  EXPECT_NE(error("1,2mm,3\n").find("row 2: '2mm' is not a number"), std::string::npos);
  EXPECT_EQ(error("1,\t2 ,3\n"), "no error");  // blanks and tabs around a cell are layout
  EXPECT_NE(error("1,2\n").find("row 2 is short"), std::string::npos);
  // nan is a row without a point (a dropout); inf was dropped with it, silently.
  EXPECT_NE(error("1,2,3\n1,inf,3\n").find("row 3 holds an infinite coordinate"),
            std::string::npos);
  EXPECT_EQ(error("1,2,3\nnan,nan,nan\n"), "no error");
  // Beyond float's range the distances overflowed: "accuracy inf mm" and exit 0.
  EXPECT_NE(error("1,2,3\n1e300,0,0\n").find("row 3 holds a coordinate of 1e+300 m, beyond"),
            std::string::npos);
  EXPECT_EQ(error("1e30,0,0\n"), "no error");  // far, but within it: the figures are right

  std::filesystem::remove_all(dir);
}
