// The live surface map: measured world points with their ray origins (PCL cloud + incremental
// neighbour index), free/occupied space (OctoMap), normals and local plane queries, file I/O.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace surfmap::mapping {

struct SurfaceMapConfig {
  double resolution_m = 0.002;    // OctoMap voxel edge
  double max_range_m = 0.5;       // a ray longer than this is refused
  double normal_radius_m = 0.01;  // neighbourhood radius for normals and queries
  int min_support = 8;            // fewer neighbours than this: no answer (and at least 3)
  // A neighbourhood whose second principal standard deviation is below this is a line, not a
  // patch (one scan line): its plane is undetermined, so the query says invalid.
  double min_width_m = 0.001;
  // A neighbourhood whose smallest principal standard deviation exceeds this is not one surface
  // but several layers that disagree (passes mapped with odometry that drifted in between): its
  // plane tilts towards the layers' offset, so the query says invalid.
  double max_thickness_m = 0.0015;
  // A plane whose normal is farther than this from the direction to the view origin cannot be
  // what the beam saw (the sensor returns nothing beyond ~75 deg of incidence). A single noisy
  // scan line at one height passes the width test with its scatter across the track, and its
  // plane is then the horizontal one through the line: this refuses it.
  double max_view_angle_deg = 75.0;
  double prob_hit = 0.7;   // OctoMap hit probability, in (0.5, 1)
  double prob_miss = 0.4;  // OctoMap miss probability, in (0, 0.5)
};

// One measured surface point with the sensor position that saw it (both world frame). pass is
// not stored; t_s is, for query()'s newer_than_s only: normals use every pass.
struct MapSample {
  Eigen::Vector3d point_world{0.0, 0.0, 0.0};
  Eigen::Vector3d origin_world{0.0, 0.0, 0.0};
  double t_s = 0.0;
  int pass = 0;
};

// The plane fitted to the map around a query point.
struct LocalSurface {
  bool valid = false;  // support >= min_support, a patch (not a line) and one layer (not several)
  Eigen::Vector3d normal_world{0.0, 0.0, 0.0};    // unit, oriented toward the view origin given
  Eigen::Vector3d centroid_world{0.0, 0.0, 0.0};  // mean of the neighbours
  Eigen::Vector4d plane{0.0, 0.0, 0.0, 0.0};      // n.x + d = 0 with n = normal_world
  int support = 0;                                // neighbours within normal_radius_m
  double curvature = 0.0;  // lambda_min / (lambda_0 + lambda_1 + lambda_2), 0 for a plane
  // Where there is no plane (valid false), the normal across a level scan line: one pass at one
  // height, whose plane is undetermined. Level, perpendicular in plan to the track through the
  // neighbours within 2 x normal_radius_m, taken halfway between the query point and their
  // centroid (fitScanLine), towards the view origin. This is the paper's assumption of a surface
  // that does not vary in z, applied to the map's neighbourhood in space rather than to the last
  // M samples in time. line_valid where those neighbours are at least min_support, their main
  // direction rises less than 15 deg, and in plan they spread along it with a standard deviation
  // of at least 0.144 of that radius (a track filling half of it: a robot at rest or turning
  // back leaves a short smear whose direction is its noise) and across it by at most
  // max_thickness_m (one track, not two that odometry drifted apart). Not computed where valid.
  bool line_valid = false;
  Eigen::Vector3d line_normal_world{0.0, 0.0, 0.0};
};

struct MapStats {
  long inserted = 0;
  long refused_nonfinite = 0;  // NaN or inf in the point or the origin
  long refused_range = 0;      // zero length, longer than max_range_m, or outside the octree
  long rays_integrated = 0;    // rays flushed into the octree by integrate()
};

enum class Occupancy { Unknown, Free, Occupied };

// Scan-to-map registration in the plane: the drift a platform's odometry cannot see is a rigid
// motion in x, y and yaw, so recent points are moved onto the surface the map already holds.
struct PlanarAlignmentConfig {
  int min_matched = 20;          // fewer matched points: no answer
  double max_residual_m = 0.01;  // a point farther than this from its reference plane is skipped
  // The step is taken only along directions the surface pins with at least this share of a
  // matched point's information (x, y in m; yaw in rad times 0.1 m): the ones it leaves open
  // (along a wall, about a drum's axis) do not wander with the noise.
  double min_information = 0.5;
  double gain = 1.0;  // the share of the solved step returned as the correction, in (0, 1]
  // The solved step (before `gain`) must lower the matched points' point-to-plane RMS by at least
  // this share, else there is no answer: a step that barely helps fits the noise or a wrong
  // match, and taken second after second it lets the frame wander or lock onto a wrong fit. 0
  // still refuses a step that raises it. In [0, 1).
  double min_improvement = 0.3;
};

struct PlanarAlignment {
  // At least min_matched points matched a reference plane, and the solved step lowers their RMS
  // by min_improvement. When not, the correction is the identity (matched and rms_before_m still
  // say what was tried).
  bool valid = false;
  // Enough matches and a finite step: the step was judged against min_improvement (and taken when
  // valid). What a caller counts as an attempt.
  bool judged = false;
  // Moves the points onto the reference surface: a turn about z and a shift in x and y.
  Eigen::Isometry3d correction = Eigen::Isometry3d::Identity();
  int matched = 0;
  double rms_before_m = 0.0;  // point-to-plane residual of the matched points, before and after
  double rms_after_m = 0.0;
};

class SurfaceMap {
 public:
  // Throws std::invalid_argument naming the field for a bad config.
  explicit SurfaceMap(const SurfaceMapConfig& config);
  ~SurfaceMap();
  SurfaceMap(SurfaceMap&&) noexcept;
  SurfaceMap& operator=(SurfaceMap&&) noexcept;
  SurfaceMap(const SurfaceMap&) = delete;
  SurfaceMap& operator=(const SurfaceMap&) = delete;

  // Adds the point to the cloud (queries see it at once) and queues its ray for integrate().
  // Returns false, counts, and stores nothing for a non-finite point or origin, or a ray of zero
  // length, longer than max_range_m, or leaving the octree's extent.
  bool insert(const MapSample& sample);
  // Flushes the queued rays into the octree in one batch (once per 10 Hz cycle).
  void integrate();
  // Plane fit to every point within normal_radius_m of p_world (all passes) measured at or after
  // newer_than_s, its normal turned toward view_origin_world; support counts those points. A
  // loaded map's points (load()) are older than any bound. A platform's odometry drifts, so a
  // point measured long ago sits off the surface by the drift since then: the live controller
  // asks for recent points only (the scenario key map.max_age_s). At most 20000 neighbours are
  // fitted; where a spot holds more, a bounded query takes the newest of them. Where no plane is
  // valid, the same points within twice the radius give the scan line's normal (line_valid).
  LocalSurface query(const Eigen::Vector3d& p_world, const Eigen::Vector3d& view_origin_world,
                     double newer_than_s = -std::numeric_limits<double>::infinity()) const;
  // Whether the points are a surface somewhere rather than only curves (one scan line, whose
  // neighbours are a line): at one of up to `probes` evenly spread points, the neighbours within
  // max(normal_radius_m, 4 x the points' mean spacing) are wider than min_width_m across their
  // main direction and their plane faces the point's own ray origin within max_view_angle_deg
  // (query()'s rules for a line). Neither min_support nor max_thickness_m applies: a sparse or a
  // thick patch is still a surface. A cloud smaller than that neighbourhood is judged whole: a
  // surface where it is at least 0.3 as wide across its main direction as along it.
  bool spansASurface(int probes = 200) const;
  // The planar rigid motion (x, y and yaw about the points' centroid) that best puts `points` on
  // the surface made of the map's first `reference_count` points (in insertion order, so: the
  // points older than some time). Point-to-plane, one Gauss-Newton step (the step is small and
  // the planes are fixed): each point against the plane of its reference neighbours within
  // normal_radius_m, skipped when they are fewer than min_support, a line (narrower than
  // min_width_m) or farther than max_residual_m from it.
  PlanarAlignment alignPlanar(const std::vector<Eigen::Vector3d>& points, long reference_count,
                              const PlanarAlignmentConfig& config = {}) const;
  // Normals of the whole cloud, each turned toward its own ray origin: the plane fitted to the
  // neighbours within normal_radius_m, or where they are a line (one scan line), the ray's
  // direction across it. Points inserted later, or with fewer than 3 neighbours, have NaN normals.
  void estimateNormals();

  const SurfaceMapConfig& config() const;
  long size() const;
  MapStats stats() const;
  // Copies, in insertion order (points as stored: single precision).
  std::vector<Eigen::Vector3d> points() const;
  std::vector<Eigen::Vector3d> normals() const;
  std::vector<Eigen::Vector3d> origins() const;
  // Octree state at a point, from the rays integrated so far (queued rays are not yet seen).
  Occupancy occupancy(const Eigen::Vector3d& p_world) const;
  // Centres of all occupied leaf voxels (for export, plots and tests).
  std::vector<Eigen::Vector3d> occupiedVoxelCentres() const;

  // Cloud with x y z normal_x normal_y normal_z curvature origin_x origin_y origin_z (binary; PLY
  // names the normals nx ny nz, as MeshLab and CloudCompare expect).
  // Each write goes to `path`.tmp first and is renamed, so a reader never sees half a file.
  // Throws std::runtime_error naming the file when it cannot be written.
  void savePly(const std::string& path) const;
  void savePcd(const std::string& path) const;
  // OctoMap binary (.bt); integrates the queued rays first so the file holds every ray.
  void saveOctree(const std::string& path);
  // How load() takes a point file.
  struct LoadOptions {
    // A cloud from elsewhere with normals but no ray origins (MeshLab's and CloudCompare's x y z
    // nx ny nz): each point's ray is taken to come in along its normal, the origin 0.1 m out (a
    // point without a usable normal gets its own position), and points that are not finite (an
    // organised cloud's placeholders for no return) are left out, counted in
    // stats().refused_nonfinite. For `surfmap reconstruct`, which needs the normals alone; a
    // session's map (`--continue`) needs the measured rays, and refuses both.
    bool origins_optional = false;
  };
  // A map from a .pcd/.ply written by savePcd/savePly and a .bt from saveOctree; either path may
  // be empty. The octree is not rebuilt from the points' rays. Throws std::runtime_error naming
  // the file when it is missing, unreadable or of the wrong format (or resolution).
  static SurfaceMap load(const std::string& points_path, const std::string& octree_path,
                         const SurfaceMapConfig& config);
  static SurfaceMap load(const std::string& points_path, const std::string& octree_path,
                         const SurfaceMapConfig& config, const LoadOptions& options);

  struct Impl;  // opaque: PCL and OctoMap state, defined in src/

 private:
  std::unique_ptr<Impl> impl_;
};

// Points alone (x y z, binary PLY), written as savePly writes: through `path`.tmp, renamed.
// Throws std::runtime_error naming the file when it cannot be written.
void savePointsPly(const std::vector<Eigen::Vector3d>& points, const std::string& path);

}  // namespace surfmap::mapping
