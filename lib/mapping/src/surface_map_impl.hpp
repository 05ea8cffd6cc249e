// SurfaceMap's private state, shared by its core and I/O translation units (not installed).
#pragma once

#include <octomap/OcTree.h>
#include <pcl/octree/octree_search.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <vector>

#include "ray_batch.hpp"
#include "surfmap/mapping/surface_map.hpp"

namespace surfmap::mapping {

struct SurfaceMap::Impl {
  explicit Impl(const SurfaceMapConfig& c);

  // Appends one point that already passed insert()'s checks (also used by load()); a NaN normal
  // (not yet estimated) is not stored. t_s: when it was measured (-inf for a loaded point).
  void addPoint(const pcl::PointXYZ& p, const Eigen::Vector3f& origin, const pcl::Normal& normal,
                double t_s);
  // Point i's normal: NaN where it has none yet.
  pcl::Normal normalAt(std::size_t i) const;

  SurfaceMapConfig config;
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud;
  // An octree grows leaf by leaf with addPointToCloud, so a query sees a point the moment it is
  // inserted; a kd-tree (FLANN/nanoflann) would need a full rebuild after every insert, i.e.
  // O(n log n) per 10 Hz query instead of O(log n) per point.
  pcl::octree::OctreePointCloudSearch<pcl::PointXYZ> index;
  std::vector<Eigen::Vector3f> origins;  // ray origin of cloud point i
  // When cloud point i was measured (MapSample::t_s); a loaded map's points have -inf, older than
  // anything this session measures. Only query()'s newer_than_s reads it.
  std::vector<double> times;
  // Whether `times` never decreases (every point inserted no earlier than the one before, as a
  // session inserts them): the points measured after a time are then the cloud's last ones.
  bool times_ordered = true;
  // The first normals->size() points' normals; every later point has none (NaN) until
  // estimateNormals(). Inserting a point stores no NaN normal for it: 32 bytes a point that a live
  // session never reads, and a ninth of a revisited map's insert time in their writing.
  pcl::PointCloud<pcl::Normal>::Ptr normals;
  PooledOcTree tree;
  RayBatch batch;  // rays inserted since the last integrate()
  MapStats stats;
};

}  // namespace surfmap::mapping
