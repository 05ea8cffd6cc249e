// Reconstruction metrics: area-weighted surface sampling, AABB distances to meshes (scene::Scene)
// and a CGAL kd-tree for distances to point sets (clouds and the swept region).
#include "surfmap/evaluation/reconstruction_metrics.hpp"

#include <CGAL/Fuzzy_sphere.h>
#include <CGAL/Orthogonal_k_neighbor_search.h>
#include <CGAL/Search_traits_3.h>
#include <CGAL/Simple_cartesian.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "surfmap/evaluation/parallel.hpp"
#include "surfmap/geometry/text_formats.hpp"
#include "surfmap/scene/scene.hpp"

namespace surfmap::evaluation {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using Traits = CGAL::Search_traits_3<Kernel>;
using Search = CGAL::Orthogonal_k_neighbor_search<Traits>;
using Sphere = CGAL::Fuzzy_sphere<Traits>;

// Nearest-point distances to a fixed point set. A kd-tree rather than a hash grid: the swept
// region and the clouds have no natural cell size, and the tree needs none.
class NearestPoint {
 public:
  explicit NearestPoint(const std::vector<Eigen::Vector3d>& points) {
    std::vector<Kernel::Point_3> pts;
    pts.reserve(points.size());
    for (const auto& p : points) pts.emplace_back(p.x(), p.y(), p.z());
    tree_.insert(pts.begin(), pts.end());
    tree_.build();
  }
  double distance(const Eigen::Vector3d& q) const {
    const Search search(tree_, Kernel::Point_3(q.x(), q.y(), q.z()), 1);
    return std::sqrt(search.begin()->second);
  }
  // Every point within `radius` of q.
  void within(const Eigen::Vector3d& q, double radius, std::vector<Kernel::Point_3>* out) const {
    out->clear();
    tree_.search(std::back_inserter(*out), Sphere(Kernel::Point_3(q.x(), q.y(), q.z()), radius));
  }

 private:
  Search::Tree tree_;
};

// Spread bits of a 21-bit integer three apart (for a Morton code).
std::uint64_t spreadBits(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffull;
  v = (v | v << 16) & 0x1f0000ff0000ffull;
  v = (v | v << 8) & 0x100f00f00f00f00full;
  v = (v | v << 4) & 0x10c30c30c30c30c3ull;
  v = (v | v << 2) & 0x1249249249249249ull;
  return v;
}

// The points' indices in Morton (Z-curve) order of their positions. The surface samples are drawn
// in random order over the mesh; queried in this order, consecutive queries walk the same branches
// of the AABB and kd-trees, which stay in cache: the sphere's evaluation at 10^6 samples/m² took
// 4.6 s of CPU instead of 8.6 s. Each result is still written to its point's own slot.
std::vector<std::size_t> spatialOrder(const std::vector<Eigen::Vector3d>& points) {
  Eigen::AlignedBox3d box;
  for (const auto& p : points) box.extend(p);
  const Eigen::Vector3d scale =
      (2097151.0 / box.diagonal().cwiseMax(Eigen::Vector3d::Constant(1e-12)).array()).matrix();
  std::vector<std::pair<std::uint64_t, std::size_t>> keys(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d q = (points[i] - box.min()).cwiseProduct(scale);
    keys[i] = {spreadBits(static_cast<std::uint64_t>(q.x())) |
                   spreadBits(static_cast<std::uint64_t>(q.y())) << 1 |
                   spreadBits(static_cast<std::uint64_t>(q.z())) << 2,
               i};
  }
  std::sort(keys.begin(), keys.end());
  std::vector<std::size_t> order(points.size());
  for (std::size_t i = 0; i < keys.size(); ++i) order[i] = keys[i].second;
  return order;
}

// The distance of each point to `to` (a scene::Scene or a NearestPoint), in the points' order,
// computed in `order` (spatialOrder of the points; made here when null).
template <typename Target>
std::vector<double> distances(const Target& to, const std::vector<Eigen::Vector3d>& points,
                              unsigned threads, const std::vector<std::size_t>* order = nullptr) {
  std::vector<std::size_t> own;
  if (!order) order = &(own = spatialOrder(points));
  std::vector<double> d(points.size());
  parallelFor(points.size(), threads, [&](std::size_t begin, std::size_t end) {
    for (std::size_t k = begin; k < end; ++k) {
      const std::size_t i = (*order)[k];
      d[i] = to.distance(points[i]);
    }
  });
  return d;
}

void checkConfig(const ReconstructionMetricsConfig& c) {
  if (!(c.sample_density_per_m2 > 0.0) || !std::isfinite(c.sample_density_per_m2))
    throw std::invalid_argument("sample density must be positive and finite");
  if (!(c.truth_sample_density_per_m2 >= 0.0) || !std::isfinite(c.truth_sample_density_per_m2))
    throw std::invalid_argument("the truth's sample density must be finite and not negative");
  if (c.min_samples == 0 || c.min_samples > 50000000)
    throw std::invalid_argument("minimum sample count must be from 1 to 5e7");
  if (!(c.swept_radius_m > 0.0) || !std::isfinite(c.swept_radius_m))
    throw std::invalid_argument("swept radius must be positive and finite");
  if (!(c.swept_min_spread_m > 0.0) ||
      (c.swept_local_hull && !(c.swept_min_spread_m < 0.5 * c.swept_radius_m)))
    throw std::invalid_argument(
        "the swept minimum spread must be positive and below half the swept radius (points "
        "filling the radius spread half of it)");
  for (double t : c.thresholds_m)
    if (!(t > 0.0) || !std::isfinite(t))
      throw std::invalid_argument("thresholds must be positive and finite");
}

double mean(const std::vector<double>& v) {
  if (v.empty()) return 0.0;
  double s = 0.0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

double shareBelow(const std::vector<double>& v, double tau) {
  if (v.empty()) return 0.0;
  const auto n = std::count_if(v.begin(), v.end(), [&](double x) { return x < tau; });
  return static_cast<double>(n) / static_cast<double>(v.size());
}

// Linear interpolation between order statistics (the usual "type 7" definition).
double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

double triangleArea(const scene::TriangleMesh& m, const Eigen::Vector3i& f) {
  const Eigen::Vector3d& a = m.vertices[f[0]];
  return 0.5 * (m.vertices[f[1]] - a).cross(m.vertices[f[2]] - a).norm();
}

// The truth samples and their areas are drawn first, from the run's one generator, so that the
// truth side is the same for any reconstruction compared with the same seed.
struct TruthSide {
  double area_m2 = 0.0;
  std::vector<Eigen::Vector3d> samples;
  std::vector<Eigen::Vector3d> normals;  // unit normal of the face each sample lies on
  std::vector<std::size_t> order;        // spatialOrder(samples), the order they are queried in
};

// sampleSurface, also naming the face of each sample (the same draws from rng).
std::vector<Eigen::Vector3d> sampleFaces(const scene::TriangleMesh& mesh, std::size_t count,
                                         std::mt19937_64& rng, std::vector<std::size_t>* faces);

// Whether g is inside the swept points' local hull: the points within `radius`, projected on
// the tangent plane (unit normal n) at g, spread across their main direction by at least
// `min_spread` (standard deviation), and leave no angular gap above 180 deg around g. The gap is
// the angle criterion of boundary-point detection (as in PCL's BoundaryEstimation) applied to the
// query point; written here because the query is a truth sample, not a cloud point. The spread
// keeps a single scan line out: its hits scatter across it (0.6 mm in z on paper_barrel's drum),
// so the truth samples within that scatter are surrounded, yet the scan is one curve. Two passes
// 3 mm apart spread 1.5 mm, and a raster's crossing lines more.
bool insideLocalHull(const NearestPoint& swept, const Eigen::Vector3d& g, const Eigen::Vector3d& n,
                     double radius, double min_spread, std::vector<Kernel::Point_3>* scratch,
                     std::vector<double>* angles) {
  swept.within(g, radius, scratch);
  if (scratch->size() < 3) return false;
  const Eigen::Vector3d e1 = n.unitOrthogonal(), e2 = n.cross(e1);
  angles->clear();
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  Eigen::Matrix2d outer = Eigen::Matrix2d::Zero();
  bool on_a_point = false;
  for (const auto& q : *scratch) {
    const Eigen::Vector3d d(q.x() - g.x(), q.y() - g.y(), q.z() - g.z());
    const Eigen::Vector2d uv(d.dot(e1), d.dot(e2));
    sum += uv;
    outer += uv * uv.transpose();
    if (uv.squaredNorm() < 1e-24) {
      on_a_point = true;  // g is a swept point (seen along the normal): no direction to it
      continue;
    }
    angles->push_back(std::atan2(uv.y(), uv.x()));
  }
  const double count = static_cast<double>(scratch->size());
  const Eigen::Matrix2d cov = outer / count - (sum / count) * (sum / count).transpose();
  const double least = 0.5 * (cov.trace() - std::hypot(cov(0, 0) - cov(1, 1), 2.0 * cov(0, 1)));
  if (!(least >= min_spread * min_spread)) return false;
  if (on_a_point) return true;
  std::sort(angles->begin(), angles->end());
  double gap = angles->front() + 2.0 * M_PI - angles->back();  // the wrap-around gap
  for (std::size_t i = 1; i < angles->size(); ++i)
    gap = std::max(gap, (*angles)[i] - (*angles)[i - 1]);
  return gap <= M_PI;
}

TruthSide sampleTruth(const scene::TriangleMesh& truth, const ReconstructionMetricsConfig& config,
                      std::mt19937_64& rng) {
  TruthSide t;
  t.area_m2 = surfaceArea(truth);
  if (!(t.area_m2 > 0.0)) throw std::invalid_argument("the truth mesh has no area");
  std::vector<std::size_t> faces;
  ReconstructionMetricsConfig own = config;
  if (config.truth_sample_density_per_m2 > 0.0)
    own.sample_density_per_m2 = config.truth_sample_density_per_m2;
  t.samples = sampleFaces(truth, sampleCount(t.area_m2, own), rng, &faces);
  t.normals.reserve(faces.size());
  for (std::size_t f : faces) {
    const Eigen::Vector3i& face = truth.faces[f];
    const Eigen::Vector3d& a = truth.vertices[face[0]];
    t.normals.push_back(
        (truth.vertices[face[1]] - a).cross(truth.vertices[face[2]] - a).normalized());
  }
  t.order = spatialOrder(t.samples);
  return t;
}

ReconstructionEvaluation finish(std::vector<double> d_rg, const TruthSide& truth,
                                const std::vector<double>& d_gr,
                                const std::vector<Eigen::Vector3d>& swept,
                                const ReconstructionMetricsConfig& config) {
  ReconstructionEvaluation e;
  e.truth_area_m2 = truth.area_m2;
  e.unrestricted = metricsFromDistances(d_rg, d_gr, config.thresholds_m);
  e.swept_points = swept.size();
  if (!swept.empty()) {
    const NearestPoint near_swept(swept);
    std::vector<char> in_swept(truth.samples.size(), 0);
    parallelFor(truth.samples.size(), config.threads, [&](std::size_t begin, std::size_t end) {
      std::vector<Kernel::Point_3> scratch;
      std::vector<double> angles;
      for (std::size_t k = begin; k < end; ++k) {
        const std::size_t i = truth.order[k];
        const Eigen::Vector3d& g = truth.samples[i];
        if (near_swept.distance(g) > config.swept_radius_m) continue;
        in_swept[i] = !config.swept_local_hull ||
                      insideLocalHull(near_swept, g, truth.normals[i], config.swept_radius_m,
                                      config.swept_min_spread_m, &scratch, &angles);
      }
    });
    std::vector<double> d_gr_swept;
    for (std::size_t i = 0; i < truth.samples.size(); ++i)
      if (in_swept[i]) d_gr_swept.push_back(d_gr[i]);
    // A region smaller than one disc of the swept radius is no region: a single scan line passes
    // the hull test only where a truth sample happens to lie on it, and scored on those few
    // samples its recall would be 1. Expected samples in such a disc, at this sampling density:
    const double disc_samples = M_PI * config.swept_radius_m * config.swept_radius_m *
                                static_cast<double>(truth.samples.size()) / truth.area_m2;
    if (static_cast<double>(d_gr_swept.size()) < disc_samples) {
      e.swept_below_disc_m2 = truth.area_m2 * static_cast<double>(d_gr_swept.size()) /
                              static_cast<double>(truth.samples.size());
      d_gr_swept.clear();
    }
    e.swept_truth_area_m2 = truth.area_m2 * static_cast<double>(d_gr_swept.size()) /
                            static_cast<double>(truth.samples.size());
    e.swept = metricsFromDistances(d_rg, d_gr_swept, config.thresholds_m);
    e.swept_truth_to_reconstruction_m = std::move(d_gr_swept);
  }
  e.reconstruction_to_truth_m = std::move(d_rg);
  e.truth_to_reconstruction_m = d_gr;
  return e;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::vector<std::string> splitComma(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ' || cell.back() == '\t'))
      cell.pop_back();
    while (!cell.empty() && (cell.front() == ' ' || cell.front() == '\t')) cell.erase(cell.begin());
    out.push_back(cell);
  }
  return out;
}

// The points of a CSV in one pass: the measured columns (xs_m.. or x_m.. or x..) of every row,
// and with true_hits_first a simulated log's true hits (true_xs_m..) of the rows that are a new
// sample with a return, as the map takes them: a log writes the true hit also where the sensor
// gave none (D_m nan, 0 or negative: too oblique, out of range), and a log faster than the
// sensor holds a reading over rows without its beam (beam_x nan). The true hits are returned
// where there are any (*used_true_hits says so), else the measured points.
scene::TriangleMesh loadCsvPoints(const std::string& path, bool true_hits_first,
                                  bool* used_true_hits, std::size_t* rows_skipped) {
  std::ifstream in(path);
  std::string line;
  if (!in || !std::getline(in, line))
    throw std::runtime_error("cannot read point file '" + path + "'");
  const std::vector<std::string> header = splitComma(line);
  const auto find = [&](const std::string& name) {
    // A column it reads named twice: which one is meant cannot be known (replay refuses it too).
    if (std::count(header.begin(), header.end(), name) > 1)
      throw std::runtime_error("point file '" + path + "' names the column '" + name + "' twice");
    const auto it = std::find(header.begin(), header.end(), name);
    return it == header.end() ? -1 : static_cast<int>(it - header.begin());
  };
  const auto columns = [&](const char* x, const char* y, const char* z) {
    return std::array<int, 3>{find(x), find(y), find(z)};
  };
  const auto present = [](const std::array<int, 3>& c) {
    return c[0] >= 0 && c[1] >= 0 && c[2] >= 0;
  };
  std::array<int, 3> measured = columns("xs_m", "ys_m", "zs_m");
  if (!present(measured)) measured = columns("x_m", "y_m", "z_m");
  if (!present(measured)) measured = columns("x", "y", "z");
  const std::array<int, 3> truth = columns("true_xs_m", "true_ys_m", "true_zs_m");
  const bool want_truth = true_hits_first && present(truth);
  if (!present(measured) && !want_truth)
    throw std::runtime_error("point file '" + path +
                             "' has no xs_m,ys_m,zs_m (or x_m,y_m,z_m or x,y,z) columns");
  const int d_col = find("D_m"), beam_col = find("beam_x");

  scene::TriangleMesh points, hits;
  std::size_t points_skipped = 0, hits_skipped = 0;
  int row = 1;
  while (std::getline(in, line)) {
    ++row;
    if (line.empty() || line == "\r") continue;
    const std::vector<std::string> cells = splitComma(line);
    const auto number = [&](int col) {
      const std::size_t c = static_cast<std::size_t>(col);
      if (c >= cells.size())
        throw std::runtime_error("point file '" + path + "' row " + std::to_string(row) +
                                 " is short");
      double v = 0.0;
      if (!parseDecimal(cells[c], v))
        throw std::runtime_error("point file '" + path + "' row " + std::to_string(row) + ": '" +
                                 cells[c] + "' is not a number");
      return v;
    };
    // A cell that only qualifies a row: missing or empty reads as nan, as replay reads it.
    const auto optional = [&](int col) {
      const std::size_t c = static_cast<std::size_t>(col);
      if (col < 0 || c >= cells.size() || cells[c].empty()) return std::nan("");
      return number(col);
    };
    // nan is a row without a point (a log's dropout); an infinite coordinate is no point at all.
    const auto point = [&](const std::array<int, 3>& c) {
      Eigen::Vector3d p;
      for (int k = 0; k < 3; ++k) p[k] = number(c[static_cast<std::size_t>(k)]);  // x, y, z
      if (p.array().isInf().any())
        throw std::runtime_error("point file '" + path + "' row " + std::to_string(row) +
                                 " holds an infinite coordinate");
      // Beyond the 32-bit range a mesh is read in, the squared distances overflow to inf.
      if (p.cwiseAbs().maxCoeff() > std::numeric_limits<float>::max()) {
        std::ostringstream m;
        m << "point file '" << path << "' row " << row << " holds a coordinate of "
          << p.cwiseAbs().maxCoeff()
          << " m, beyond the 32-bit float range (3.4e38) every mesh and cloud is read in";
        throw std::runtime_error(m.str());
      }
      return p;
    };
    if (present(measured)) {
      const Eigen::Vector3d p = point(measured);
      if (p.allFinite())
        points.vertices.push_back(p);
      else
        ++points_skipped;
    }
    if (want_truth) {
      const double d = d_col >= 0 ? optional(d_col) : 1.0;
      const bool sample =
          std::isfinite(d) && d > 0.0 && !(beam_col >= 0 && std::isnan(optional(beam_col)));
      const Eigen::Vector3d p = point(truth);
      // A row holding an earlier reading (beam_x nan, the distance finite) is no sample: not one
      // without a point either.
      const bool held = std::isfinite(d) && d > 0.0 && !sample;
      if (sample && p.allFinite())
        hits.vertices.push_back(p);
      else if (!held)
        ++hits_skipped;
    }
  }
  const bool use_truth = !hits.vertices.empty();
  if (used_true_hits) *used_true_hits = use_truth;
  if (rows_skipped) *rows_skipped = use_truth ? hits_skipped : points_skipped;
  return use_truth ? hits : points;
}

}  // namespace

double surfaceArea(const scene::TriangleMesh& mesh) {
  double a = 0.0;
  for (const auto& f : mesh.faces) a += triangleArea(mesh, f);
  return a;
}

std::size_t sampleCount(double area_m2, const ReconstructionMetricsConfig& config) {
  // The small shrink keeps an exact product such as 0.01 m² x 1e6 from rounding up to 10001.
  const double n = std::ceil(area_m2 * config.sample_density_per_m2 * (1.0 - 1e-12));
  // 5e7 samples hold about 3 GB with their normals, distances and kd-tree: 25 times the
  // drum's 2e6 at the default density. More would run the machine out of memory first.
  if (!(n <= 5e7)) {
    std::ostringstream m;
    m << "the sample density " << config.sample_density_per_m2 << " per m² asks for " << n
      << " samples on " << area_m2
      << " m², more than 5e7: lower the density (evaluation.sample_density_per_m2, evaluate's "
         "--density) or, for a mesh in millimetres, give it in metres (evaluate reads files in "
         "metres; a run scales its object with object.scale=0.001)";
    throw std::invalid_argument(m.str());
  }
  return std::max(config.min_samples, static_cast<std::size_t>(n));
}

std::vector<Eigen::Vector3d> sampleSurface(const scene::TriangleMesh& mesh, std::size_t count,
                                           std::mt19937_64& rng) {
  return sampleFaces(mesh, count, rng, nullptr);
}

namespace {

std::vector<Eigen::Vector3d> sampleFaces(const scene::TriangleMesh& mesh, std::size_t count,
                                         std::mt19937_64& rng, std::vector<std::size_t>* faces) {
  std::vector<double> cumulative;
  cumulative.reserve(mesh.faces.size());
  double total = 0.0;
  for (const auto& f : mesh.faces) cumulative.push_back(total += triangleArea(mesh, f));
  if (!(total > 0.0)) throw std::invalid_argument("cannot sample a mesh without area");

  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Eigen::Vector3d> out;
  out.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    const double pick = unit(rng) * total;
    const auto it = std::upper_bound(cumulative.begin(), cumulative.end(), pick);
    const std::size_t fi =
        std::min(static_cast<std::size_t>(it - cumulative.begin()), cumulative.size() - 1);
    const Eigen::Vector3i& f = mesh.faces[fi];
    // The square root makes the point uniform in the triangle rather than crowded at vertex a.
    const double s = std::sqrt(unit(rng)), t = unit(rng);
    const Eigen::Vector3d& a = mesh.vertices[f[0]];
    const Eigen::Vector3d& b = mesh.vertices[f[1]];
    const Eigen::Vector3d& c = mesh.vertices[f[2]];
    out.push_back((1.0 - s) * a + s * (1.0 - t) * b + s * t * c);
    if (faces) faces->push_back(fi);
  }
  return out;
}

}  // namespace

ReconstructionMetrics metricsFromDistances(const std::vector<double>& d_rg,
                                           const std::vector<double>& d_gr,
                                           const std::vector<double>& thresholds_m) {
  ReconstructionMetrics m;
  m.reconstruction_samples = d_rg.size();
  m.truth_samples = d_gr.size();
  m.accuracy_m = mean(d_rg);
  m.completeness_m = mean(d_gr);
  m.chamfer_l1_m = 0.5 * (m.accuracy_m + m.completeness_m);
  std::vector<double> both(d_rg);
  both.insert(both.end(), d_gr.begin(), d_gr.end());
  m.hausdorff_m = both.empty() ? 0.0 : *std::max_element(both.begin(), both.end());
  m.p95_m = percentile(std::move(both), 0.95);
  for (double tau : thresholds_m) {
    ThresholdScore s;
    s.tau_m = tau;
    s.precision = shareBelow(d_rg, tau);
    s.recall = shareBelow(d_gr, tau);
    s.fscore = s.precision + s.recall > 0.0
                   ? 2.0 * s.precision * s.recall / (s.precision + s.recall)
                   : 0.0;
    m.scores.push_back(s);
  }
  return m;
}

ReconstructionEvaluation evaluateReconstruction(const scene::TriangleMesh& reconstruction,
                                                const scene::TriangleMesh& truth,
                                                const std::vector<Eigen::Vector3d>& swept,
                                                const ReconstructionMetricsConfig& config,
                                                std::vector<double>* vertex_distance_m) {
  checkConfig(config);
  std::mt19937_64 rng(config.seed);
  const TruthSide g = sampleTruth(truth, config, rng);
  const double area_r = surfaceArea(reconstruction);
  if (!(area_r > 0.0)) throw std::invalid_argument("the reconstruction mesh has no area");
  const std::vector<Eigen::Vector3d> r =
      sampleSurface(reconstruction, sampleCount(area_r, config), rng);

  const scene::Scene truth_scene(truth), recon_scene(reconstruction);
  std::vector<double> d_rg = distances(truth_scene, r, config.threads);
  const std::vector<double> d_gr = distances(recon_scene, g.samples, config.threads, &g.order);
  if (vertex_distance_m)
    *vertex_distance_m = distances(truth_scene, reconstruction.vertices, config.threads);
  ReconstructionEvaluation e = finish(std::move(d_rg), g, d_gr, swept, config);
  e.reconstruction_area_m2 = area_r;
  return e;
}

ReconstructionEvaluation evaluateReconstruction(const std::vector<Eigen::Vector3d>& cloud,
                                                const scene::TriangleMesh& truth,
                                                const std::vector<Eigen::Vector3d>& swept,
                                                const ReconstructionMetricsConfig& config) {
  checkConfig(config);
  if (cloud.empty()) throw std::invalid_argument("the reconstruction point cloud is empty");
  std::mt19937_64 rng(config.seed);
  const TruthSide g = sampleTruth(truth, config, rng);

  const scene::Scene truth_scene(truth);
  const NearestPoint near_cloud(cloud);
  std::vector<double> d_rg = distances(truth_scene, cloud, config.threads);
  const std::vector<double> d_gr = distances(near_cloud, g.samples, config.threads, &g.order);
  ReconstructionEvaluation e = finish(std::move(d_rg), g, d_gr, swept, config);
  e.reconstruction_is_cloud = true;
  return e;
}

scene::TriangleMesh loadMeshOrPoints(const std::string& path, bool true_hits_first,
                                     bool* used_true_hits, std::size_t* rows_skipped) {
  if (used_true_hits) *used_true_hits = false;
  if (rows_skipped) *rows_skipped = 0;
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw std::runtime_error("file '" + path + "' does not exist");
  if (fs::is_regular_file(path, ec) && fs::file_size(path, ec) == 0)
    throw std::runtime_error("file '" + path + "' is empty");
  const std::string ext = lower(fs::path(path).extension().string());
  if (ext == ".pcd")
    throw std::runtime_error("cannot read '" + path +
                             "': .pcd is not read here; use the run's points.ply or log.csv");

  scene::TriangleMesh out;
  if (ext == ".csv") {
    out = loadCsvPoints(path, true_hits_first, used_true_hits, rows_skipped);
  } else {
    out = scene::loadPointsOrMesh(path);
  }
  if (out.vertices.empty()) throw std::runtime_error("'" + path + "' holds no points");
  for (const auto& v : out.vertices)
    if (!v.allFinite()) throw std::runtime_error("'" + path + "' holds a non-finite point");
  return out;
}

std::string toJson(const ReconstructionEvaluation& e, const ReconstructionMetricsConfig& config) {
  const auto metrics = [](const ReconstructionMetrics& m) {
    nlohmann::ordered_json j;
    const bool truth = m.hasTruthSide();  // null where it does not exist
    const auto orNull = [truth](double v) {
      return truth ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
    };
    j["accuracy_m"] = m.accuracy_m;
    j["completeness_m"] = orNull(m.completeness_m);
    j["chamfer_l1_m"] = orNull(m.chamfer_l1_m);
    j["hausdorff_m"] = m.hausdorff_m;
    j["p95_m"] = m.p95_m;
    j["reconstruction_samples"] = m.reconstruction_samples;
    j["truth_samples"] = m.truth_samples;
    nlohmann::ordered_json scores = nlohmann::ordered_json::array();
    for (const auto& s : m.scores)
      scores.push_back({{"tau_m", s.tau_m},
                        {"precision", s.precision},
                        {"recall", orNull(s.recall)},
                        {"fscore", orNull(s.fscore)}});
    j["scores"] = scores;
    return j;
  };
  nlohmann::ordered_json j;
  j["config"] = {{"sample_density_per_m2", config.sample_density_per_m2},
                 {"min_samples", config.min_samples},
                 {"thresholds_m", config.thresholds_m},
                 {"seed", config.seed},
                 {"swept_radius_m", config.swept_radius_m},
                 {"swept_local_hull", config.swept_local_hull},
                 {"swept_min_spread_m", config.swept_min_spread_m}};
  if (config.truth_sample_density_per_m2 > 0.0)
    j["config"]["truth_sample_density_per_m2"] = config.truth_sample_density_per_m2;
  j["reconstruction_is_cloud"] = e.reconstruction_is_cloud;
  j["reconstruction_area_m2"] = e.reconstruction_area_m2;
  j["truth_area_m2"] = e.truth_area_m2;
  j["swept_points"] = e.swept_points;
  j["swept_truth_area_m2"] = e.swept_truth_area_m2;
  j["unrestricted"] = metrics(e.unrestricted);
  j["swept"] = e.swept ? metrics(*e.swept) : nlohmann::ordered_json(nullptr);
  return j.dump(2) + "\n";
}

}  // namespace surfmap::evaluation
