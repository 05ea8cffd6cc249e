// Benchmarks for reconstruction and evaluation: each method on a synthetic barrel band of 25k,
// 50k and 100k points with normals, and the evaluation of a mesh and of a cloud against the
// committed barrel at the default sample density. No session: the band is made here, the same
// for every run.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "surfmap/evaluation/reconstruction_metrics.hpp"
#include "surfmap/reconstruction/reconstruction.hpp"
#include "surfmap/scene/mesh.hpp"

namespace {

namespace rec = surfmap::reconstruction;
namespace eval = surfmap::evaluation;

constexpr double kPi = 3.14159265358979323846;
constexpr double kRadius_m = 0.286;           // meshes/barrel.ply
constexpr double kArc_rad = 2.0 * kPi / 3.0;  // 120 degrees, as paper_barrel sweeps
constexpr double kAlong_m = 0.001;            // spacing along a line
constexpr double kBetween_m = 0.003;          // between lines (the pass step of barrel_band.yaml)
constexpr double kZ0_m = 0.40;

// `n` points on the barrel in lines of constant z, kAlong_m apart along each line and kBetween_m
// between lines, each moved by up to 0.1 mm along the surface (seed 1) so that no four are
// exactly cocircular; normals outward, exact.
rec::OrientedPoints band(int n) {
  const int cols = static_cast<int>(kArc_rad * kRadius_m / kAlong_m);
  const int rows = (n + cols - 1) / cols;
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> jitter(-1e-4, 1e-4);
  rec::OrientedPoints s;
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols && static_cast<int>(s.points.size()) < n; ++j) {
      const double a = -kArc_rad / 2.0 + (j * kAlong_m + jitter(rng)) / kRadius_m;
      const double z = kZ0_m + i * kBetween_m + jitter(rng);
      const Eigen::Vector3d normal(std::cos(a), std::sin(a), 0.0);
      s.points.emplace_back(kRadius_m * normal.x(), kRadius_m * normal.y(), z);
      s.normals.push_back(normal);
    }
  return s;
}

void reconstructBand(benchmark::State& state, rec::Method method) {
  const rec::OrientedPoints points = band(static_cast<int>(state.range(0)));
  rec::ReconstructionConfig config;
  config.time_limit_s = 300.0;
  std::size_t faces = 0;
  for (auto _ : state) {
    const rec::ReconstructionResult r = rec::reconstruct(points, method, config);
    if (!r.ok) {
      state.SkipWithError(r.message.c_str());
      return;
    }
    faces = r.mesh.faces.size();
  }
  state.counters["points"] = static_cast<double>(points.points.size());
  state.counters["faces"] = static_cast<double>(faces);
  state.counters["points_per_s"] = benchmark::Counter(
      static_cast<double>(points.points.size()) * state.iterations(), benchmark::Counter::kIsRate);
}

void BM_ReconstructAfsr(benchmark::State& s) { reconstructBand(s, rec::Method::AdvancingFront); }
void BM_ReconstructPoisson(benchmark::State& s) { reconstructBand(s, rec::Method::Poisson); }
void BM_ReconstructScaleSpace(benchmark::State& s) { reconstructBand(s, rec::Method::ScaleSpace); }

const surfmap::scene::TriangleMesh& barrel() {
  static const surfmap::scene::TriangleMesh truth =
      surfmap::scene::loadMesh(std::string(SURFMAP_SOURCE_DIR) + "/meshes/barrel.ply");
  return truth;
}

// The advancing-front mesh of the 25k band, made once.
const surfmap::scene::TriangleMesh& bandMesh() {
  static const surfmap::scene::TriangleMesh mesh =
      rec::reconstruct(band(25000), rec::Method::AdvancingFront, {}).mesh;
  return mesh;
}

// Mesh vs truth at the default density (both meshes sampled), the band's points as the swept
// region. The argument is evaluation.threads (0: one per processor it may use); wall time.
void BM_EvaluateMesh(benchmark::State& state) {
  const auto& truth = barrel();
  const auto& mesh = bandMesh();
  const std::vector<Eigen::Vector3d> swept = band(25000).points;
  eval::ReconstructionMetricsConfig config;
  config.threads = static_cast<unsigned>(state.range(0));
  double f1 = 0.0;
  for (auto _ : state) {
    const eval::ReconstructionEvaluation e =
        eval::evaluateReconstruction(mesh, truth, swept, config);
    f1 = e.swept ? e.swept->scores.at(0).fscore : -1.0;
    benchmark::DoNotOptimize(f1);
  }
  state.counters["swept_F_1mm"] = f1;
}

// The band's points as a cloud vs the truth, same swept region.
void BM_EvaluateCloud(benchmark::State& state) {
  const auto& truth = barrel();
  const std::vector<Eigen::Vector3d> cloud = band(25000).points;
  eval::ReconstructionMetricsConfig config;
  config.threads = static_cast<unsigned>(state.range(0));
  double f1 = 0.0;
  for (auto _ : state) {
    const eval::ReconstructionEvaluation e =
        eval::evaluateReconstruction(cloud, truth, cloud, config);
    f1 = e.swept ? e.swept->scores.at(0).fscore : -1.0;
    benchmark::DoNotOptimize(f1);
  }
  state.counters["swept_F_1mm"] = f1;
}

}  // namespace

// Each method at 25k, 50k and 100k points, once each. It runs in a forked child, so the
// parent's CPU time is not its work: wall time.
void pointCounts(benchmark::internal::Benchmark* b) {
  b->Arg(25000)->Arg(50000)->Arg(100000)->Iterations(1)->UseRealTime()->Unit(
      benchmark::kMillisecond);
}
BENCHMARK(BM_ReconstructAfsr)->Apply(pointCounts);
BENCHMARK(BM_ReconstructPoisson)->Apply(pointCounts);
BENCHMARK(BM_ReconstructScaleSpace)->Apply(pointCounts);
BENCHMARK(BM_EvaluateMesh)
    ->Arg(1)
    ->Arg(0)
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EvaluateCloud)
    ->Arg(1)
    ->Arg(0)
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
