// SurfaceMap core: insertion, batched ray integration, plane queries and normal estimation.
#include <pcl/common/centroid.h>
#include <pcl/common/eigen.h>
#include <pcl/features/normal_3d.h>
#include <pcl/search/kdtree.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "surface_map_impl.hpp"

namespace surfmap::mapping {
namespace {

[[noreturn]] void badConfig(const std::string& field, const std::string& rule, double value) {
  std::ostringstream os;
  os << "SurfaceMapConfig." << field << " must be " << rule << " (got " << value << ")";
  throw std::invalid_argument(os.str());
}

void validate(const SurfaceMapConfig& c) {
  // Written as !(x > 0) so that NaN is refused too.
  if (!(c.resolution_m > 0.0) || !std::isfinite(c.resolution_m))
    badConfig("resolution_m", "> 0", c.resolution_m);
  if (!(c.max_range_m > 0.0) || !std::isfinite(c.max_range_m))
    badConfig("max_range_m", "> 0", c.max_range_m);
  if (!(c.normal_radius_m > 0.0) || !std::isfinite(c.normal_radius_m))
    badConfig("normal_radius_m", "> 0", c.normal_radius_m);
  // A plane needs three points.
  if (c.min_support < 3) badConfig("min_support", ">= 3", c.min_support);
  if (!(c.min_width_m >= 0.0) || !std::isfinite(c.min_width_m))
    badConfig("min_width_m", ">= 0", c.min_width_m);
  if (!(c.max_thickness_m > 0.0)) badConfig("max_thickness_m", "> 0", c.max_thickness_m);
  if (!(c.max_view_angle_deg > 0.0 && c.max_view_angle_deg <= 90.0))
    badConfig("max_view_angle_deg", "in (0, 90]", c.max_view_angle_deg);
  // Outside these intervals a hit would not raise, or a miss not lower, the log-odds.
  if (!(c.prob_hit > 0.5 && c.prob_hit < 1.0)) badConfig("prob_hit", "in (0.5, 1)", c.prob_hit);
  if (!(c.prob_miss > 0.0 && c.prob_miss < 0.5)) badConfig("prob_miss", "in (0, 0.5)", c.prob_miss);
}

pcl::Normal nanNormal() {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  return pcl::Normal(nan, nan, nan, nan);
}

octomap::point3d toOcto(const Eigen::Vector3d& v) {
  return octomap::point3d(static_cast<float>(v.x()), static_cast<float>(v.y()),
                          static_cast<float>(v.z()));
}

}  // namespace

SurfaceMap::Impl::Impl(const SurfaceMapConfig& c)
    : config(c),
      cloud(new pcl::PointCloud<pcl::PointXYZ>),
      // Leaves as large as the query radius: a radius search then visits a handful of leaves.
      index(c.normal_radius_m),
      normals(new pcl::PointCloud<pcl::Normal>),
      tree(c.resolution_m) {
  index.setInputCloud(cloud);
  tree.setProbHit(c.prob_hit);
  tree.setProbMiss(c.prob_miss);
}

void SurfaceMap::Impl::addPoint(const pcl::PointXYZ& p, const Eigen::Vector3f& origin,
                                const pcl::Normal& normal, double t_s) {
  index.addPointToCloud(p, cloud);
  origins.push_back(origin);
  if (!times.empty() && !(t_s >= times.back())) times_ordered = false;
  times.push_back(t_s);
  const bool known = !std::isnan(normal.normal_x) || !std::isnan(normal.normal_y) ||
                     !std::isnan(normal.normal_z) || !std::isnan(normal.curvature);
  if (known) {
    normals->resize(cloud->size() - 1, nanNormal());
    normals->push_back(normal);
  }
}

pcl::Normal SurfaceMap::Impl::normalAt(std::size_t i) const {
  return i < normals->size() ? (*normals)[i] : nanNormal();
}

SurfaceMap::SurfaceMap(const SurfaceMapConfig& config) {
  validate(config);
  impl_ = std::make_unique<Impl>(config);
}

SurfaceMap::~SurfaceMap() = default;
SurfaceMap::SurfaceMap(SurfaceMap&&) noexcept = default;
SurfaceMap& SurfaceMap::operator=(SurfaceMap&&) noexcept = default;

bool SurfaceMap::insert(const MapSample& sample) {
  Impl& m = *impl_;
  if (!sample.point_world.allFinite() || !sample.origin_world.allFinite()) {
    ++m.stats.refused_nonfinite;
    return false;
  }
  const double length_m = (sample.point_world - sample.origin_world).norm();
  octomap::OcTreeKey key;
  const octomap::point3d origin = toOcto(sample.origin_world);
  const octomap::point3d end = toOcto(sample.point_world);
  // The octree spans +-2^15 voxels about 0: a ray leaving it could not be integrated.
  if (!(length_m > 0.0) || length_m > m.config.max_range_m ||
      !m.tree.coordToKeyChecked(origin, key) || !m.tree.coordToKeyChecked(end, key)) {
    ++m.stats.refused_range;
    return false;
  }
  m.addPoint(pcl::PointXYZ(end.x(), end.y(), end.z()), sample.origin_world.cast<float>(),
             nanNormal(), sample.t_s);
  m.batch.add(origin, end);
  ++m.stats.inserted;
  return true;
}

// Per-ray insertRay walks root-to-leaf and back up for every voxel of every ray (16 levels,
// recomputing each inner node and trying to prune it on the way up), although the rays of one
// cycle come from nearly the same sensor pose and share many voxels, and consecutive voxels of a
// ray share most of their path. One batch per cycle updates each voxel once and each node on the
// touched paths once (see RayBatch).
void SurfaceMap::integrate() {
  Impl& m = *impl_;
  m.stats.rays_integrated += static_cast<long>(m.batch.size());
  m.batch.integrate(m.tree);
}

namespace {

// The plane of the neighbours' covariance and centroid (pcl::computePointNormal's fit, spelled
// out because the centroid and the eigenvalues are wanted too), its normal turned toward `view`;
// the principal
// standard deviations across the main direction (width) and off the plane (thickness), and whether
// the plane faces `view` within max_view_angle_deg. False when no plane can be fitted.
bool fitPlane(const Eigen::Matrix3f& covariance, const Eigen::Vector4f& centroid,
              const Eigen::Vector3d& view, double max_view_angle_deg, LocalSurface& out,
              double& width_m, double& thickness_m, bool& facing) {
  Eigen::Vector4f plane;
  float curvature = 0.0f;
  pcl::solvePlaneParameters(covariance, centroid, plane, curvature);
  Eigen::Vector3f eigenvalues;  // ascending
  pcl::eigen33(covariance, eigenvalues);
  const pcl::PointXYZ c(centroid.x(), centroid.y(), centroid.z());
  pcl::flipNormalTowardsViewpoint(c, static_cast<float>(view.x()), static_cast<float>(view.y()),
                                  static_cast<float>(view.z()), plane);
  // flipNormalTowardsViewpoint only recomputes d when it flips; keep it through the centroid.
  plane[3] = -plane.head<3>().dot(centroid.head<3>());

  out.normal_world = plane.head<3>().cast<double>();
  out.centroid_world = centroid.head<3>().cast<double>();
  out.plane = plane.cast<double>();
  out.curvature = curvature;
  width_m = std::sqrt(std::max(0.0f, eigenvalues[1]));
  thickness_m = std::sqrt(std::max(0.0f, eigenvalues[0]));
  const Eigen::Vector3d to_view = view - out.centroid_world;
  facing = out.normal_world.dot(to_view) >=
           std::cos(max_view_angle_deg * M_PI / 180.0) * to_view.norm() * out.normal_world.norm();
  return out.normal_world.allFinite();
}

// LocalSurface's line_normal_world and line_valid from the neighbours of p (see there). The
// track's direction in plan is the neighbours' main axis; across it, their offset is fitted as a
// parabola of the distance along it, and the normal is taken halfway between p and the
// neighbours' centroid. p is the track's newest end, so the centroid lies about half the
// neighbourhood behind it, where a drum's normal has turned by a degree or two; the parabola's
// slope at p itself is four times as noisy as the line's. paper_barrel, seed 1, the beam off the
// normal / the normal's high-frequency scatter: at the centroid 1.8 / 0.58 deg, at p 0.49 / 2.4,
// halfway 0.97 / 1.28 (the paper's fit of the last M points: 1.2 / 4.0). Eigen's solvers: the
// plan's main axis is a 2-D principal axis, which no PCL call gives, and the parabola is a
// 3-parameter least-squares fit.
void fitScanLine(const pcl::PointCloud<pcl::PointXYZ>& cloud, const pcl::Indices& neighbours,
                 const Eigen::Matrix3f& covariance, const Eigen::Vector4f& centroid,
                 const Eigen::Vector3d& p, const Eigen::Vector3d& view, double radius_m,
                 double max_thickness_m, LocalSurface& out) {
  constexpr double kMaxRise = 0.2588;  // sin 15 deg
  // A track from the query point that fills half the radius, uniformly: (r / 2) / sqrt(12).
  constexpr double kMinSpread = 0.1443;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> space(covariance);
  if (space.info() != Eigen::Success || std::abs(space.eigenvectors()(2, 2)) > kMaxRise) return;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2f> plan(covariance.topLeftCorner<2, 2>());
  if (plan.info() != Eigen::Success) return;
  const double along = std::sqrt(std::max(0.0f, plan.eigenvalues()(1)));
  const double across = std::sqrt(std::max(0.0f, plan.eigenvalues()(0)));
  if (along < kMinSpread * radius_m || across > max_thickness_m) return;
  const Eigen::Vector2d u = plan.eigenvectors().col(1).cast<double>();
  const Eigen::Vector2d v(-u.y(), u.x());
  // Across = a + b along + c along^2, along and across measured from p, scaled by the radius.
  Eigen::Matrix3d normal_eq = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  for (const pcl::index_t k : neighbours) {
    const Eigen::Vector2d d =
        (cloud[static_cast<std::size_t>(k)].getVector3fMap().cast<double>() - p).head<2>() /
        radius_m;
    const double a = d.dot(u);
    const Eigen::Vector3d row(1.0, a, a * a);
    normal_eq += row * row.transpose();
    rhs += row * d.dot(v);
  }
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(normal_eq);
  if (ldlt.info() != Eigen::Success) return;
  const Eigen::Vector3d abc = ldlt.solve(rhs);
  const double at = 0.5 * normal_eq(0, 1) / normal_eq(0, 0);  // halfway to the centroid
  const double slope = abc(1) + 2.0 * abc(2) * at;
  if (!std::isfinite(slope)) return;
  const Eigen::Vector2d n2 = (v - slope * u).normalized();
  Eigen::Vector3d n(n2.x(), n2.y(), 0.0);
  const Eigen::Vector3d to_view = view - centroid.head<3>().cast<double>();
  if (n.dot(to_view) < 0.0) n.head<2>() = -n.head<2>();  // z stays +0, not -0 in the log
  if (!n.allFinite()) return;
  out.line_normal_world = n;
  out.line_valid = true;
}

pcl::PointXYZ toPcl(const Eigen::Vector3d& p) {
  return pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()),
                       static_cast<float>(p.z()));
}

// The neighbours within radius_m of p_world measured at or after newer_than_s (query()'s).
void recentNeighbours(const SurfaceMap::Impl& m, const Eigen::Vector3d& p_world, double radius_m,
                      double newer_than_s, pcl::Indices& neighbours) {
  std::vector<float> sqr_distances;
  // At most kMaxQueryNeighbours: a robot scanning one spot for long makes every point there a
  // neighbour, and the 10 Hz query grew with the points (parked 4000 s: 40 s of simulation, the
  // allowed 36000 s about an hour). The committed sessions' largest neighbourhood is 1278 points
  // (barrel_band), far below the cap, and unchanged by it.
  constexpr unsigned kMaxQueryNeighbours = 20000;
  const std::size_t found = static_cast<std::size_t>(m.index.radiusSearch(
      toPcl(p_world), radius_m, neighbours, sqr_distances, kMaxQueryNeighbours));
  // A NaN bound, like the default -inf, keeps every neighbour.
  if (newer_than_s > -std::numeric_limits<double>::infinity()) {
    if (found >= kMaxQueryNeighbours && m.times_ordered) {
      // The cap cut the neighbourhood short, perhaps before its recent points: the points
      // measured since newer_than_s are the cloud's last ones, so they are looked at directly,
      // newest first, up to the same cap (a long-parked robot's own recent scans are a few
      // hundred points; the octree's 20000 could all have been old ones).
      neighbours.clear();
      const Eigen::Vector3f q = p_world.cast<float>();
      const auto r2 = static_cast<float>(radius_m * radius_m);
      // At most kMaxScanned points are looked at (2000 s of 100 Hz samples): a long
      // map.max_age_s may make the recent points most of a large map.
      constexpr std::size_t kMaxScanned = 200000;
      const std::size_t n = m.cloud->size();
      const std::size_t stop = n > kMaxScanned ? n - kMaxScanned : 0;
      for (std::size_t i = n;
           i-- > stop && m.times[i] >= newer_than_s && neighbours.size() < kMaxQueryNeighbours;)
        if (((*m.cloud)[i].getVector3fMap() - q).squaredNorm() <= r2)
          neighbours.push_back(static_cast<pcl::index_t>(i));
    } else {
      neighbours.erase(std::remove_if(neighbours.begin(), neighbours.end(),
                                      [&](pcl::index_t i) {
                                        return m.times[static_cast<std::size_t>(i)] < newer_than_s;
                                      }),
                       neighbours.end());
    }
  }
}

}  // namespace

LocalSurface SurfaceMap::query(const Eigen::Vector3d& p_world,
                               const Eigen::Vector3d& view_origin_world,
                               double newer_than_s) const {
  const Impl& m = *impl_;
  LocalSurface out;
  if (m.cloud->empty() || !p_world.allFinite() || !view_origin_world.allFinite()) return out;
  pcl::Indices neighbours;
  recentNeighbours(m, p_world, m.config.normal_radius_m, newer_than_s, neighbours);
  out.support = static_cast<int>(neighbours.size());
  double width_m = 0.0, thickness_m = 0.0;
  bool facing = false;
  EIGEN_ALIGN16 Eigen::Matrix3f covariance;
  Eigen::Vector4f centroid;
  if (out.support >= m.config.min_support &&
      pcl::computeMeanAndCovarianceMatrix(*m.cloud, neighbours, covariance, centroid) >= 3 &&
      fitPlane(covariance, centroid, view_origin_world, m.config.max_view_angle_deg, out, width_m,
               thickness_m, facing))
    out.valid =
        width_m >= m.config.min_width_m && thickness_m <= m.config.max_thickness_m && facing;
  if (out.valid) return out;
  // No plane: perhaps a scan line. Its neighbourhood is twice the plane's radius, since a line
  // holds fewer points than a patch within one, and the query point is the track's newest end,
  // so it has neighbours on one side only (paper_barrel's one pass: 22 within 1 cm, whose line
  // scattered 1.9 deg over cycles; 45 within 2 cm, 0.75 deg).
  const double line_radius = 2.0 * m.config.normal_radius_m;
  recentNeighbours(m, p_world, line_radius, newer_than_s, neighbours);
  if (static_cast<int>(neighbours.size()) >= m.config.min_support &&
      pcl::computeMeanAndCovarianceMatrix(*m.cloud, neighbours, covariance, centroid) >= 3)
    fitScanLine(*m.cloud, neighbours, covariance, centroid, p_world, view_origin_world, line_radius,
                m.config.max_thickness_m, out);
  return out;
}

bool SurfaceMap::spansASurface(int probes) const {
  const Impl& m = *impl_;
  const std::size_t n = m.cloud->size();
  if (n < 3 || probes < 1) return false;
  const std::size_t stride = std::max<std::size_t>(1, (n + probes - 1) / probes);
  // The octree's k-nearest search is not const; a kd-tree of the cloud is a few ms.
  pcl::search::KdTree<pcl::PointXYZ> tree(false);
  tree.setInputCloud(m.cloud);
  // The spacing: the mean distance from a probe to its nearest other point.
  pcl::Indices nearest;
  std::vector<float> sqr_distances;
  double spacing_sum = 0.0;
  int spacings = 0;
  for (std::size_t i = 0; i < n; i += stride)
    if (tree.nearestKSearch((*m.cloud)[i], 2, nearest, sqr_distances) == 2) {
      spacing_sum += std::sqrt(sqr_distances[1]);
      ++spacings;
    }
  const double spacing = spacings > 0 ? spacing_sum / spacings : 0.0;
  // Wide enough to hold a sparse scan's neighbours across its rows as well as along them.
  const double radius = std::max(m.config.normal_radius_m, 4.0 * spacing);
  // A cloud that one neighbourhood holds whole (an object a few millimetres across) is judged
  // whole, by its own proportions: the map's millimetre thresholds are for surfaces larger than
  // the neighbourhood, and a 1 mm sphere read as "a line" by min_width_m. Narrower across than
  // 0.3 of its length is a curve: a scan line 6 mm long with 0.6 mm of scatter across it is 0.17.
  Eigen::AlignedBox3f box;
  for (const pcl::PointXYZ& p : *m.cloud) box.extend(p.getVector3fMap());
  if (box.diagonal().norm() < radius) {
    EIGEN_ALIGN16 Eigen::Matrix3f covariance;
    Eigen::Vector4f centroid;
    if (pcl::computeMeanAndCovarianceMatrix(*m.cloud, covariance, centroid) == 0) return false;
    Eigen::Vector3f eigenvalues;  // ascending
    pcl::eigen33(covariance, eigenvalues);
    return eigenvalues[2] > 0.0f &&
           std::sqrt(std::max(0.0f, eigenvalues[1])) >= 0.3f * std::sqrt(eigenvalues[2]);
  }
  pcl::Indices neighbours;
  for (std::size_t i = 0; i < n; i += stride) {
    tree.radiusSearch((*m.cloud)[i], radius, neighbours, sqr_distances);
    LocalSurface fit;
    double width_m = 0.0, thickness_m = 0.0;
    bool facing = false;
    const Eigen::Vector3d origin = m.origins[i].cast<double>();
    EIGEN_ALIGN16 Eigen::Matrix3f covariance;
    Eigen::Vector4f centroid;
    if (pcl::computeMeanAndCovarianceMatrix(*m.cloud, neighbours, covariance, centroid) >= 3 &&
        fitPlane(covariance, centroid, origin, m.config.max_view_angle_deg, fit, width_m,
                 thickness_m, facing) &&
        width_m >= m.config.min_width_m && facing)
      return true;
  }
  return false;
}

void SurfaceMap::estimateNormals() {
  Impl& m = *impl_;
  if (m.cloud->empty()) return;
  // pcl::NormalEstimation's fit point by point (one kd-tree for the whole cloud is cheaper than n
  // octree radius searches; unsorted, as NormalEstimation searches), with one case it cannot see:
  // neighbours along a line (one scan line) leave the plane's normal free to turn about the line,
  // and its smallest eigenvector then points anywhere across it, on a level line straight up. The
  // normal there is the one the line and the ray that saw the point fix: across the line's main
  // direction, towards the ray's origin.
  pcl::search::KdTree<pcl::PointXYZ> tree(false);
  tree.setInputCloud(m.cloud);
  // A plane is fitted to at most this many of a point's neighbours (those the search finds
  // first): a robot parked at the end of its path scans one spot, where every point is a
  // neighbour of every other, and the fit grew with the square of the time parked (480 s: 27 s
  // of normals). A sweep's neighbourhoods hold far fewer.
  constexpr int kMaxNormalNeighbours = 1000;
  const std::size_t n = m.cloud->size();
  m.normals->resize(n);
  pcl::Indices neighbours;
  std::vector<float> sqr_distances;
  for (std::size_t i = 0; i < n; ++i) {
    pcl::Normal& normal = (*m.normals)[i];
    normal = nanNormal();
    const pcl::PointXYZ& p = (*m.cloud)[i];
    if (tree.radiusSearch(p, m.config.normal_radius_m, neighbours, sqr_distances,
                          kMaxNormalNeighbours) < 3)
      continue;
    EIGEN_ALIGN16 Eigen::Matrix3f covariance;
    Eigen::Vector4f centroid;
    if (pcl::computeMeanAndCovarianceMatrix(*m.cloud, neighbours, covariance, centroid) == 0)
      continue;
    pcl::solvePlaneParameters(covariance, normal.normal_x, normal.normal_y, normal.normal_z,
                              normal.curvature);
    const Eigen::Vector3f& o = m.origins[i];
    const Eigen::Vector3f to_origin = o - p.getVector3fMap();
    Eigen::Vector3f eigenvalues;  // ascending
    pcl::eigen33(covariance, eigenvalues);
    // As query() judges a plane: narrower than min_width_m is a line; one whose normal is farther
    // than max_view_angle_deg from the ray is a noisy line's (its scatter across the track made a
    // "plane" through it, on a level line the horizontal one), which no beam could have seen.
    const bool line = std::sqrt(std::max(0.0f, eigenvalues[1])) < m.config.min_width_m;
    const bool unseen = std::abs(normal.getNormalVector3fMap().dot(to_origin)) <
                        std::cos(m.config.max_view_angle_deg * M_PI / 180.0) * to_origin.norm();
    if (line || unseen) {
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> solver(covariance);
      const Eigen::Vector3f along = solver.eigenvectors().col(2);
      const Eigen::Vector3f across = to_origin - to_origin.dot(along) * along;
      if (across.norm() > 0.0f) {
        normal.getNormalVector3fMap() = across.normalized();
        continue;
      }
    }
    pcl::flipNormalTowardsViewpoint(p, o.x(), o.y(), o.z(), normal.normal_x, normal.normal_y,
                                    normal.normal_z);
  }
}

const SurfaceMapConfig& SurfaceMap::config() const { return impl_->config; }
long SurfaceMap::size() const { return static_cast<long>(impl_->cloud->size()); }
MapStats SurfaceMap::stats() const { return impl_->stats; }

std::vector<Eigen::Vector3d> SurfaceMap::points() const {
  std::vector<Eigen::Vector3d> out;
  out.reserve(impl_->cloud->size());
  for (const pcl::PointXYZ& p : *impl_->cloud) out.push_back(p.getVector3fMap().cast<double>());
  return out;
}

std::vector<Eigen::Vector3d> SurfaceMap::normals() const {
  std::vector<Eigen::Vector3d> out;
  out.reserve(impl_->cloud->size());
  for (std::size_t i = 0; i < impl_->cloud->size(); ++i)
    out.push_back(impl_->normalAt(i).getNormalVector3fMap().cast<double>());
  return out;
}

std::vector<Eigen::Vector3d> SurfaceMap::origins() const {
  std::vector<Eigen::Vector3d> out;
  out.reserve(impl_->origins.size());
  for (const Eigen::Vector3f& o : impl_->origins) out.push_back(o.cast<double>());
  return out;
}

Occupancy SurfaceMap::occupancy(const Eigen::Vector3d& p_world) const {
  const Impl& m = *impl_;
  octomap::OcTreeKey key;
  if (!p_world.allFinite() || !m.tree.coordToKeyChecked(toOcto(p_world), key))
    return Occupancy::Unknown;
  const octomap::OcTreeNode* node = m.tree.search(key);
  if (node == nullptr) return Occupancy::Unknown;
  return m.tree.isNodeOccupied(node) ? Occupancy::Occupied : Occupancy::Free;
}

std::vector<Eigen::Vector3d> SurfaceMap::occupiedVoxelCentres() const {
  const PooledOcTree& tree = impl_->tree;
  std::vector<Eigen::Vector3d> out;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    // A pruned leaf (possible in a loaded file) stands for several voxels of the finest level.
    const int n = static_cast<int>(std::lround(it.getSize() / tree.getResolution()));
    const octomap::point3d c = it.getCoordinate();
    const double first = -0.5 * it.getSize() + 0.5 * tree.getResolution();
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        for (int k = 0; k < n; ++k)
          out.emplace_back(c.x() + first + i * tree.getResolution(),
                           c.y() + first + j * tree.getResolution(),
                           c.z() + first + k * tree.getResolution());
  }
  return out;
}

}  // namespace surfmap::mapping
