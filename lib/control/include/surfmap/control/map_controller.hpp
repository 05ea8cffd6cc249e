// The `map` controller: 3-D surface following from the live map's normal (roll, pitch and yaw),
// with the paper's mu/delta smoothing kept as options.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

namespace surfmap::control {

struct MapControllerConfig {
  double mu = 1.0;          // eq. (9) on the beam direction; 1 = no averaging
  double delta_rad = 0.05;  // eq. (10): largest turn of the beam per 10 Hz cycle
  double D_g_m = 0.102;     // desired distance
  double L_m = 0.062;       // sensor length
  double max_z_shift_m =
      0.02;  // largest move of the hit along the surface towards z_target, per cycle
  // With no return for search_after_s, the session searches (see search()): the beam aims at a
  // point search_depth_m behind the last hit, along its normal.
  double search_after_s = 0.5;
  double search_depth_m = 0.03;
  // A search that has found nothing after search_sweep_after_s sweeps: the beam's aim circles the
  // search's point on a spiral across the beam, one turn per search_sweep_period_s, widening by
  // at most search_sweep_pitch_m a turn (whole turns) out to search_sweep_m, then back in.
  // The platform's motion sweeps the beam onto a face beyond an edge, but circling a small object
  // turns the platform's frame rigidly about it, and a beam that odometry's drift has moved off
  // the object then stays off it. Only the radius is a scenario key; 0 turns the sweep off.
  double search_sweep_after_s = 1.0;
  double search_sweep_m = 0.05;
  double search_sweep_period_s = 2.0;
  double search_sweep_pitch_m = 0.01;
  // The turn about a convex edge (startEdgeTurn(), edgeTurn(), finishEdgeTurn()). A cycle without
  // a return, with the last measured beam within edge_max_off_rad of the normal and a track that
  // has a direction, is the beam run off an edge ahead of the hit (a grazing dropout comes with
  // the beam far off the normal). The beam then turns by edge_turn_rad a cycle (0: no turn, the
  // search alone; the session scales map.edge_turn_rad, a turn per 0.1 s, to its cycle) about the
  // point edge_depth_m behind the last hit. Only edge_turn_rad is a scenario key.
  double edge_turn_rad = 0.1;
  double edge_max_off_rad = 0.35;
  double edge_depth_m = 0.01;
  double edge_past_m = 0.003;
  double edge_back_m = 0.01;
  double edge_new_face_rad = 0.35;
  double cycle_s = 0.1;  // the controller's cycle, which search() counts in
  // The map's answer is fitted to the points measured in the last max_age_s only (0: all). Each
  // point sits off the surface by the odometry's drift since it was measured, so neighbours from
  // a pass long ago tilt the plane: passes 3 mm apart whose drift differs by 1 mm tilt it 18 deg.
  // The session asks the map (SurfaceMap::query's newer_than_s); the controller only holds it.
  double max_age_s = 5.0;
  // Integral action on the measured stand-off: each cycle with returns adds this share of the
  // cycle's mean D - D_g to a trim that brings the goal's hand nearer (0 turns it off). The goal
  // places the hand from the hit's geometry alone, so what that geometry leaves out stays as a
  // steady error the range sensor sees: the aim slid along the tangent plane departs a curved
  // surface, the fitted plane sits inside it. Bounded by range_trim_max_m; a cycle whose mean
  // |D - D_g| exceeds range_skip_m (a tenth of D_g) is left out, as a transient the goal is already
  // taking out (a surface found again 5-15 cm out after a search), not a steady error: integrated,
  // it would wind the trim up to its bound and then drive the hand too near. Neither is a scenario
  // key.
  double range_gain = 0.1;
  double range_trim_max_m = 0.02;
  double range_skip_m = 0.01;
  // The fall-back's track constraint (not scenario keys): chords of the hit's own track between
  // min and max length are tangents of the surface; their outer products decay by track_memory
  // per cycle, and the last slope is kept with weight track_prior where they leave it open.
  double track_min_chord_m = 0.004;
  double track_max_chord_m = 0.05;
  double track_memory = 0.5;
  double track_prior = 0.05;
  // The slope is taken from the chords only when this share of their scatter is vertical
  // (0.05: chords rising ~13 deg on average); below, the last slope is kept.
  double track_min_rise = 0.05;
};

// What the session hands over from the map for the current surface point (control never sees the
// map itself): the point, the map's normal pointing towards the sensor, and its support.
struct SurfaceEstimate {
  bool valid = false;
  Eigen::Vector3d point_world{0, 0, 0};   // on the map's local plane
  Eigen::Vector3d normal_world{0, 0, 1};  // unit, towards the sensor
  int support = 0;
};

// How a turn about an edge stands after a cycle (MapController::finishEdgeTurn).
enum class EdgeTurnEnd { Turning, NoEdge, FaceBeyond };

struct MapGoal {
  Eigen::Vector3d hand_world{0, 0, 0};
  Eigen::Vector3d beam_world{1, 0, 0};  // unit, from the hand into the surface
};

class MapController {
 public:
  // Throws std::invalid_argument naming the key for mu outside (0, 1], delta <= 0, etc.
  explicit MapController(const MapControllerConfig& config);
  // The beam direction the filters start from.
  void reset(const Eigen::Vector3d& beam_world);
  // One 10 Hz cycle: a new goal from a valid estimate, moving the hit towards z_target_m along
  // the surface. Call only with estimate.valid.
  MapGoal update(const SurfaceEstimate& estimate, double z_target_m);
  // The fall-back when the map cannot answer (too few neighbours, or one scan line whose plane is
  // undetermined across it). The paper's line fit gives the normal's heading (yaw_world, the
  // beam's heading in the world); its slope comes from the hit's own recent track, whose chords
  // are tangents of the surface: a rastering track pins the pitch, a level track keeps the last
  // one. Before the track has any chord, the elevation is held. cycle_points are the hits since
  // the last cycle (point_world among them): the goal aims at the mean distance along the normal
  // of those within 1 cm of point_world and 2 mm of its tangent plane, rather than at the last
  // hit's alone, since each hit is off by the arm's compliance when it was measured, which no
  // encoder sees.
  MapGoal fallBack(const Eigen::Vector3d& point_world, double yaw_world, double z_target_m,
                   const std::vector<Eigen::Vector3d>& cycle_points = {});
  // The search for a surface the beam has lost (run off a convex edge, or the end of a wall): the
  // beam from hand_world towards the point search_depth_m behind the last hit, along the last
  // normal. Whatever lies beyond the hit, the surface there is between that point and the sensor,
  // so as the platform carries the hand on (the session holds it in the arm's frame) the beam
  // sweeps onto the continuation, or, at a wall's end, stays aimed at it for the way back. The
  // filters and the track restart from this beam when returns resume. After search_sweep_after_s
  // without a return the aim spirals about that point (search_sweep_m). Call only after
  // update() or fallBack().
  MapGoal search(const Eigen::Vector3d& hand_world);
  // After a cycle without a return: whether the beam ran off a convex edge and the turn about it
  // starts; false where edge_turn_rad is 0, the track has no direction, or the last return's
  // measured beam (unit, from the sensor into the surface) was more than edge_max_off_rad off the
  // normal the controller last steered by (a grazing dropout, not an edge). Call only after
  // update() or fallBack().
  bool startEdgeTurn(const Eigen::Vector3d& measured_beam_world);
  // One cycle of the turn about the edge. Past a convex edge the face beyond faces along the
  // track, so the beam turns to look back along it (for a right angle, onto that face's normal)
  // about the point edge_depth_m behind the last hit, starting from where the measured hand
  // (hand_world) sees that point. The hand is placed D_g + L from that point and further by
  // edge_depth_m times the beam's share along the face left's normal: D_g from that face at the
  // start, about D_g from a face at a right angle to it at the end.
  MapGoal edgeTurn(const Eigen::Vector3d& hand_world);
  // Whether the beam has turned all the way (to look back along the track).
  bool edgeTurned() const { return beam_c_.dot(edge_dir_) > 1.0 - 1e-9; }
  // Whether the turn goes on, from this cycle's returns (`points`) and the map's normal at the
  // latest: its plane's (plane_normal) or, where it has none, the level normal across a scan line
  // (line_normal, compared in plan); null where the map gives neither.
  // - NoEdge where the returns show there was none: one on the face left, farther along the track
  //   than the last hit before the edge or edge_back_m back from it, or all of them on that face.
  //   The beam, its normal and the track are as before the turn.
  // - FaceBeyond where one lies beyond the face left by more than edge_past_m and the map sees a
  //   face there edge_new_face_rad or more off it, or the beam has turned all the way. The track
  //   and the trim restart, for the new face.
  // - Turning otherwise, and without a return.
  EdgeTurnEnd finishEdgeTurn(const std::vector<Eigen::Vector3d>& points,
                             const Eigen::Vector3d* plane_normal,
                             const Eigen::Vector3d* line_normal);
  // The turn is given up for the search: the search aims behind the last hit along the face's
  // normal, not along the turned beam.
  void abandonEdgeTurn() { normal_ = edge_normal_; }
  // The cycle's mean measured D - D_g, before update() or fallBack() of a cycle with returns: the
  // trim (see range_gain) that their goal applies; an error beyond range_skip_m is left out.
  // search() clears it, for the surface found next.
  void observeStandoff(double mean_error_m);
  double rangeTrim() const { return range_trim_m_; }
  // The world (map) frame was corrected by `correction` (scan-to-map registration): the points
  // the controller holds (its track, the search's aim) move with it.
  void correctFrame(const Eigen::Isometry3d& correction);
  const Eigen::Vector3d& beamTarget() const { return beam_c_; }
  // The normal (towards the sensor) the last cycle used: the map's, or the track's estimate.
  const Eigen::Vector3d& normalEstimate() const { return normal_; }

 private:
  MapControllerConfig config_;
  MapGoal goalFrom(Eigen::Vector3d aim, const Eigen::Vector3d& normal, double z_target_m) const;
  // Adds the chords from the previous hits to this one (a repeated point, no new measurement,
  // adds nothing) and decays the older ones; returns whether a chord was added.
  bool addTrackPoint(const Eigen::Vector3d& p);
  Eigen::Vector3d beam_g_{1, 0, 0}, beam_c_{1, 0, 0};
  Eigen::Vector3d normal_{-1, 0, 0};
  static constexpr int kTrackPoints = 3;  // chords from each hit to the previous ones
  Eigen::Vector3d track_[kTrackPoints];
  int track_count_ = 0;
  Eigen::Matrix3d chords_ = Eigen::Matrix3d::Zero();  // decayed sum of unit chord outer products
  bool searching_ = false;
  int search_cycles_ = 0;                   // cycles since the search started
  Eigen::Vector3d search_u_{0, 1, 0};       // the sweep's first axis across the beam
  double range_trim_m_ = 0.0;               // subtracted from D_g + L in the goal
  Eigen::Vector3d search_target_{0, 0, 0};  // what search() aims at, fixed when it starts
  // The turn about an edge: the last hit before it, that face's normal, and the direction the beam
  // turns towards (the track's, reversed).
  Eigen::Vector3d edge_point_{0, 0, 0}, edge_normal_{0, 0, 1}, edge_dir_{1, 0, 0};
  Eigen::Vector3d edge_beam_{1, 0, 0};  // the beam target before the turn
};

// Turns unit vector `from` towards unit vector `to` by at most max_angle_rad.
Eigen::Vector3d rotateTowards(const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                              double max_angle_rad);

}  // namespace surfmap::control
