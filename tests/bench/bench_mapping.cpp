// Benchmarks for the mapping module: samples/s into SurfaceMap (insert + a 10 Hz integrate) next
// to plain per-ray OcTree::insertRay on the same rays, plus queries and normal estimation.
#include <benchmark/benchmark.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "surfmap/mapping/surface_map.hpp"

namespace {

using surfmap::mapping::MapSample;
using surfmap::mapping::SurfaceMap;
using surfmap::mapping::SurfaceMapConfig;

constexpr double kPi = 3.14159265358979323846;
constexpr double kRadius_m = 0.286;
constexpr double kStandoff_m = 0.16;
constexpr double kSpacing_m = 0.001;  // along the surface per 100 Hz sample (0.1 m/s)

// A sensor circling the cylinder 0.16 m out, rising 5 mm a turn, its beam wobbling a few
// degrees about the inward radial as an arm would; each point is the exact beam hit plus
// 0.02 mm range noise. The same seed gives the same rays for every benchmark.
const std::vector<MapSample>& cylinderSweep(int n) {
  static std::vector<MapSample> samples;
  if (static_cast<int>(samples.size()) >= n) return samples;
  samples.clear();
  std::mt19937 rng(42);
  std::normal_distribution<double> noise(0.0, 2e-5);
  const double step_rad = kSpacing_m / kRadius_m;
  const double rise_m = 0.005 / (2.0 * kPi / step_rad);
  for (int i = 0; i < n; ++i) {
    const double a = i * step_rad;
    const Eigen::Vector3d radial(std::cos(a), std::sin(a), 0.0);
    const Eigen::Vector3d tangent(-std::sin(a), std::cos(a), 0.0);
    const Eigen::Vector3d origin =
        (kRadius_m + kStandoff_m) * radial + Eigen::Vector3d(0.0, 0.0, i * rise_m);
    const double yaw = 0.05 * std::sin(0.37 * i), pitch = 0.03 * std::sin(0.11 * i);
    const Eigen::Vector3d beam =
        (-radial + yaw * tangent + pitch * Eigen::Vector3d::UnitZ()).normalized();
    // |origin_xy + t beam_xy| = R, nearer root.
    const Eigen::Vector2d o = origin.head<2>(), d = beam.head<2>();
    const double qa = d.squaredNorm(), qb = 2.0 * o.dot(d),
                 qc = o.squaredNorm() - kRadius_m * kRadius_m;
    const double t = (-qb - std::sqrt(qb * qb - 4.0 * qa * qc)) / (2.0 * qa) + noise(rng);
    samples.push_back(MapSample{origin + t * beam, origin, 0.01 * i, 0});
  }
  return samples;
}

octomap::point3d toOcto(const Eigen::Vector3d& v) {
  return octomap::point3d(static_cast<float>(v.x()), static_cast<float>(v.y()),
                          static_cast<float>(v.z()));
}

// Feeds samples [0, n) like the session: insert at 100 Hz, integrate at 10 Hz.
void feed(SurfaceMap& map, const std::vector<MapSample>& samples, int n) {
  for (int i = 0; i < n; ++i) {
    map.insert(samples[i]);
    if (i % 10 == 9) map.integrate();
  }
  map.integrate();
}

void feed(octomap::OcTree& tree, const std::vector<MapSample>& samples, int n) {
  for (int i = 0; i < n; ++i)
    tree.insertRay(toOcto(samples[i].origin_world), toOcto(samples[i].point_world));
}

std::unique_ptr<octomap::OcTree> makeTree() {
  const SurfaceMapConfig config;
  auto tree = std::make_unique<octomap::OcTree>(config.resolution_m);
  tree->setProbHit(config.prob_hit);
  tree->setProbMiss(config.prob_miss);
  return tree;
}

// range(0): samples; range(1): 0 = a fresh map (every ray explores new space, so node allocation
// is a large share), 1 = the same sweep again over the map it built (revisited space). Building
// the first sweep and tearing the map down are not timed.
void BM_SurfaceMap(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const bool revisit = state.range(1) != 0;
  const auto& samples = cylinderSweep(n);
  for (auto _ : state) {
    state.PauseTiming();
    auto map = std::make_unique<SurfaceMap>(SurfaceMapConfig{});
    if (revisit) feed(*map, samples, n);
    state.ResumeTiming();
    feed(*map, samples, n);
    state.PauseTiming();
    map.reset();
    state.ResumeTiming();
  }
  state.SetItemsProcessed(state.iterations() * n);
}

void BM_OcTreeInsertRay(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const bool revisit = state.range(1) != 0;
  const auto& samples = cylinderSweep(n);
  for (auto _ : state) {
    state.PauseTiming();
    auto tree = makeTree();
    if (revisit) feed(*tree, samples, n);
    state.ResumeTiming();
    feed(*tree, samples, n);
    state.PauseTiming();
    tree.reset();
    state.ResumeTiming();
  }
  state.SetItemsProcessed(state.iterations() * n);
}

// The two above in one loop, each iteration timing SurfaceMap and then insertRay on the same
// rays: the machine's speed drifts (tens of per cent over minutes on a shared VM) but not within
// one iteration, so the ratio of the two, the figure the aim is stated in, is steadier than the
// ratio of two separate benchmarks. Reports the median ratio as `speedup`; the iteration time is
// SurfaceMap's.
void BM_SurfaceMapSpeedupOverInsertRay(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const bool revisit = state.range(1) != 0;
  const auto& samples = cylinderSweep(n);
  using Clock = std::chrono::steady_clock;
  std::vector<double> ratios;
  for (auto _ : state) {
    auto map = std::make_unique<SurfaceMap>(SurfaceMapConfig{});
    if (revisit) feed(*map, samples, n);
    const auto t0 = Clock::now();
    feed(*map, samples, n);
    const auto t1 = Clock::now();
    map.reset();
    auto tree = makeTree();
    if (revisit) feed(*tree, samples, n);
    const auto t2 = Clock::now();
    feed(*tree, samples, n);
    const auto t3 = Clock::now();
    tree.reset();
    const double map_s = std::chrono::duration<double>(t1 - t0).count();
    ratios.push_back(std::chrono::duration<double>(t3 - t2).count() / map_s);
    state.SetIterationTime(map_s);
  }
  std::sort(ratios.begin(), ratios.end());
  const std::size_t k = ratios.size();
  state.counters["speedup"] =
      k % 2 != 0 ? ratios[k / 2] : 0.5 * (ratios[k / 2 - 1] + ratios[k / 2]);
  state.SetItemsProcessed(state.iterations() * n);
}

// Batching as SurfaceMap does it but with OcTree::updateInnerOccupancy() (the whole tree) at the
// end of every cycle: shows why SurfaceMap updates only the touched paths.
void BM_OcTreeBatchFullInnerUpdate(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const auto& samples = cylinderSweep(n);
  for (auto _ : state) {
    auto tree_ptr = makeTree();
    octomap::OcTree& tree = *tree_ptr;
    octomap::KeyRay ray;
    octomap::KeySet free_keys, occupied_keys;
    for (int start = 0; start < n; start += 10) {
      free_keys.clear();
      occupied_keys.clear();
      for (int i = start; i < std::min(n, start + 10); ++i) {
        const octomap::point3d o = toOcto(samples[i].origin_world);
        const octomap::point3d p = toOcto(samples[i].point_world);
        if (tree.computeRayKeys(o, p, ray)) free_keys.insert(ray.begin(), ray.end());
        occupied_keys.insert(tree.coordToKey(p));
      }
      for (const auto& key : free_keys)
        if (occupied_keys.find(key) == occupied_keys.end()) tree.updateNode(key, false, true);
      for (const auto& key : occupied_keys) tree.updateNode(key, true, true);
      tree.updateInnerOccupancy();
    }
    benchmark::DoNotOptimize(tree.size());
    state.PauseTiming();
    tree_ptr.reset();
    state.ResumeTiming();
  }
  state.SetItemsProcessed(state.iterations() * n);
}

void BM_SurfaceMapQuery(benchmark::State& state) {
  const int n = 20000;
  const auto& samples = cylinderSweep(n);
  SurfaceMap map(SurfaceMapConfig{});
  for (int i = 0; i < n; ++i) map.insert(samples[i]);
  int i = 0;
  for (auto _ : state) {
    const MapSample& s = samples[(i += 7919) % n];
    benchmark::DoNotOptimize(map.query(s.point_world, s.origin_world));
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_SurfaceMapEstimateNormals(benchmark::State& state) {
  const int n = 20000;
  const auto& samples = cylinderSweep(n);
  SurfaceMap map(SurfaceMapConfig{});
  for (int i = 0; i < n; ++i) map.insert(samples[i]);
  for (auto _ : state) map.estimateNormals();
  state.SetItemsProcessed(state.iterations() * n);
}

}  // namespace

BENCHMARK(BM_SurfaceMap)
    ->ArgsProduct({{2000, 20000}, {0, 1}})
    ->ArgNames({"samples", "revisit"})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OcTreeInsertRay)
    ->ArgsProduct({{2000, 20000}, {0, 1}})
    ->ArgNames({"samples", "revisit"})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SurfaceMapSpeedupOverInsertRay)
    ->ArgsProduct({{20000}, {0, 1}})
    ->ArgNames({"samples", "revisit"})
    ->UseManualTime()
    ->Iterations(7)
    ->Unit(benchmark::kMillisecond);
// Only the small case: the full inner update grows with the tree (20000 samples took 30 s).
BENCHMARK(BM_OcTreeBatchFullInnerUpdate)->Arg(2000)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SurfaceMapQuery)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_SurfaceMapEstimateNormals)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
