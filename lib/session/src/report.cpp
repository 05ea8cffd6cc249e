#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <vector>

#include "session_internal.hpp"
#include "surfmap/evaluation/reconstruction_metrics.hpp"
#include "surfmap/geometry/types.hpp"
#include "surfmap/scene/mesh.hpp"
#include "surfmap/session/session.hpp"

namespace surfmap::session {

namespace {

// The figures the map and paper modes are compared on.
nlohmann::ordered_json comparable(const Metrics& m) {
  // A normal neither the map nor a line fit ever gave is null, not the 0 of a theta_s never moved.
  const auto normal = [&](double map_value, double fit_value) {
    return m.map_cycles_used > 0  ? nlohmann::ordered_json(map_value)
           : m.normals_fitted > 0 ? nlohmann::ordered_json(fit_value)
                                  : nlohmann::ordered_json(nullptr);
  };
  return {{"standoff_rms_m", m.standoff_rms_m},
          {"standoff_max_abs_m", m.standoff_max_abs_m},
          {"standoff_lowfreq_peak_m", m.standoff_lowfreq_peak_m},
          {"orientation_rms_deg", m.orientation_rms_deg},
          {"normal_highfreq_std_deg",
           normal(m.map_normal_highfreq_std_deg, m.theta_s_highfreq_std_deg)},
          {"normal_rms_error_deg", normal(m.map_normal_rms_deg, m.normal_theta_s_rms_deg)}};
}

// A comparable's normal figure for the summary: "none" where no normal was measured.
std::string degrees(const nlohmann::ordered_json& v) {
  return v.is_number() ? fmt::format("{:.2f} deg", v.get<double>()) : std::string("none");
}

struct Fingerprint {
  std::size_t vertices = 0, faces = 0;
  double area_m2 = 0.0;
  Eigen::Vector3d lo{0, 0, 0}, hi{0, 0, 0};
};

Fingerprint fingerprintOf(const scene::TriangleMesh& mesh) {
  Fingerprint f;
  f.vertices = mesh.vertices.size();
  f.faces = mesh.faces.size();
  f.area_m2 = evaluation::surfaceArea(mesh);
  if (mesh.vertices.empty()) return f;
  const Eigen::AlignedBox3d box = scene::bounds(mesh);
  f.lo = box.min();
  f.hi = box.max();
  return f;
}

// The lag is found on the instants the log shares with the controller (metrics.cpp): a log rate
// the controller's does not divide shares few (12 Hz against 10 Hz: 2 Hz, and 1.65 cycles where
// every other rate gave 1.35), which is said.
std::string sparseLagNote(const io::ScenarioConfig& cfg) {
  const double shared_hz = sharedInstants(cfg).shared_hz;
  if (!(shared_hz < 0.5 * cfg.controller.rate_hz)) return {};
  return fmt::format(
      " (found on the {:.3g} Hz of instants the {:.3g} Hz log shares with the controller: a log "
      "rate the controller's divides, or one it divides, gives a finer figure)",
      shared_hz, cfg.rates.log_hz);
}

}  // namespace

std::string objectJson(const io::ScenarioConfig& cfg, const scene::TriangleMesh& placed) {
  const Fingerprint f = fingerprintOf(placed);
  nlohmann::ordered_json j = {{"mesh", io::resolvePath(cfg, cfg.object.mesh)},
                              {"vertices", f.vertices},
                              {"faces", f.faces},
                              {"area_m2", f.area_m2},
                              {"bounds_min_m", {f.lo.x(), f.lo.y(), f.lo.z()}},
                              {"bounds_max_m", {f.hi.x(), f.hi.y(), f.hi.z()}}};
  return j.dump();
}

std::string unknownObjectJson(const std::string& why) {
  return nlohmann::ordered_json({{"unknown", why}}).dump();
}

std::optional<std::string> objectDifference(const std::string& metrics_json,
                                            const scene::TriangleMesh& placed) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(metrics_json);
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("its metrics.json is not JSON: ") + e.what());
  }
  if (!j.is_object() || !j.contains("object") || !j["object"].is_object()) return std::nullopt;
  const nlohmann::json& o = j["object"];
  if (o.contains("unknown") && o["unknown"].is_string())
    return "its object is not known: " + o["unknown"].get<std::string>();
  const Fingerprint now = fingerprintOf(placed);
  try {
    const auto vertices = o.at("vertices").get<std::size_t>();
    const auto faces = o.at("faces").get<std::size_t>();
    if (vertices != now.vertices || faces != now.faces)
      return fmt::format("{} vertices and {} faces then, {} and {} now", vertices, faces,
                         now.vertices, now.faces);
    const auto area = o.at("area_m2").get<double>();
    const auto lo = o.at("bounds_min_m").get<std::vector<double>>();
    const auto hi = o.at("bounds_max_m").get<std::vector<double>>();
    // Written with 17 digits, read back exactly; the tolerance is for another platform's rounding
    // of the same arithmetic.
    const double size = std::max(1.0, (now.hi - now.lo).norm());
    bool same = std::abs(area - now.area_m2) <= 1e-9 * std::max(1.0, now.area_m2) &&
                lo.size() == 3 && hi.size() == 3;
    for (int k = 0; same && k < 3; ++k)
      same =
          std::abs(lo[k] - now.lo[k]) <= 1e-9 * size && std::abs(hi[k] - now.hi[k]) <= 1e-9 * size;
    // The same area elsewhere: the mesh moved, turned or was placed otherwise.
    if (!same && std::abs(area - now.area_m2) <= 1e-9 * std::max(1.0, now.area_m2))
      return fmt::format(
          "placed differently: from ({:.4g}, {:.4g}, {:.4g}) to ({:.4g}, {:.4g}, {:.4g}) m then, "
          "from ({:.4g}, {:.4g}, {:.4g}) to ({:.4g}, {:.4g}, {:.4g}) m now; see object.position_m "
          "and object.rpy_deg in its config.yaml",
          lo.at(0), lo.at(1), lo.at(2), hi.at(0), hi.at(1), hi.at(2), now.lo.x(), now.lo.y(),
          now.lo.z(), now.hi.x(), now.hi.y(), now.hi.z());
    if (!same)
      return fmt::format(
          "{:.4g} m² from ({:.4g}, {:.4g}, {:.4g}) to ({:.4g}, {:.4g}, {:.4g}) m "
          "then, {:.4g} m² from ({:.4g}, {:.4g}, {:.4g}) to ({:.4g}, {:.4g}, {:.4g}) "
          "m now",
          area, lo.at(0), lo.at(1), lo.at(2), hi.at(0), hi.at(1), hi.at(2), now.area_m2, now.lo.x(),
          now.lo.y(), now.lo.z(), now.hi.x(), now.hi.y(), now.hi.z());
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(std::string("its metrics.json's object record is not one: ") +
                             e.what());
  }
  return std::string();
}

std::string metricsJson(const io::ScenarioConfig& cfg, const Metrics& m,
                        const std::optional<Metrics>& paper, const std::string& reconstruction,
                        const std::string& object) {
  nlohmann::ordered_json j;
  j["scenario"] = cfg.name;
  j["seed"] = cfg.seed;
  j["mode"] = cfg.mode;
  if (!object.empty()) j["object"] = nlohmann::ordered_json::parse(object);
  j["standoff"] = {
      {"D_g_m", cfg.controller.D_g_m},
      {"mean_m", m.standoff_mean_m},
      {"rms_m", m.standoff_rms_m},
      {"max_abs_m", m.standoff_max_abs_m},
      {"max_abs_pct_of_D_g", 100.0 * m.standoff_max_abs_m / cfg.controller.D_g_m},
      {"lowfreq_peak_m", m.standoff_lowfreq_peak_m},
      {"lowfreq_peak_pct_of_D_g", 100.0 * m.standoff_lowfreq_peak_m / cfg.controller.D_g_m},
      {"highfreq_std_m", m.standoff_highfreq_std_m},
      {"within_20pct", m.standoff_within_20pct},
      {"within_1mm", m.standoff_within_1mm}};
  j["orientation_deg"] = {{"mean", m.orientation_mean_deg},
                          {"rms", m.orientation_rms_deg},
                          {"max", m.orientation_max_deg}};
  j["normal"] = {{"theta_s_rms_error_deg", m.normal_theta_s_rms_deg},
                 {"theta_c_rms_error_deg", m.normal_theta_c_rms_deg},
                 {"theta_s_highfreq_std_deg", m.theta_s_highfreq_std_deg},
                 {"theta_c_highfreq_std_deg", m.theta_c_highfreq_std_deg},
                 {"fits", m.normals_fitted},
                 {"cycles", m.cycles}};
  j["yaw_lag_cycles"] = m.yaw_lag_cycles;
  j["yaw_lag_at_limit"] = m.yaw_lag_at_limit;
  j["yaw_lag_measured"] = m.yaw_lag_measured;
  // Of a target that never turned there is nothing to have followed: null, not true.
  j["yaw_followed"] = !m.yaw_lag_measured && m.yaw_followed
                          ? nlohmann::ordered_json()
                          : nlohmann::ordered_json(m.yaw_followed);
  j["world_points"] = {{"mean_error_m", m.world_error_mean_m},
                       {"rms_error_m", m.world_error_rms_m},
                       {"max_error_m", m.world_error_max_m},
                       {"lowfreq_rms_m", m.world_error_lowfreq_rms_m},
                       {"highfreq_std_m", m.world_error_highfreq_std_m}};
  j["platform_drift"] = {{"final_m", m.drift_final_m},
                         {"max_m", m.drift_max_m},
                         {"final_heading_deg", m.drift_heading_final_deg}};
  j["map"] = {
      {"points", m.map_points},
      {"refused_samples", m.map_refused},
      // null where the map never answered (one scan line): no error, not a zero one
      {"normal_rms_error_deg", m.map_answers > 0 ? nlohmann::ordered_json(m.map_normal_rms_deg)
                                                 : nlohmann::ordered_json(nullptr)},
      {"normal_highfreq_std_deg", m.map_answers > 0
                                      ? nlohmann::ordered_json(m.map_normal_highfreq_std_deg)
                                      : nlohmann::ordered_json(nullptr)},
      {"cycles_answered", m.map_answers},
      {"cycles_driving_the_arm", m.map_cycles_used},
      {"cycles_scan_line", m.map_line_cycles},
      {"cycles_turning_at_edges", m.map_edge_turn_cycles},
      {"cycles_searching", m.map_search_cycles}};
  if (cfg.registration.enabled)
    j["map"]["registration"] = {{"updates", m.registration_updates},
                                {"attempts", m.registration_attempts},
                                {"final_shift_at_robot_m", m.registration_shift_m},
                                {"final_yaw_deg", m.registration_yaw_deg},
                                {"rms_before_m", m.registration_rms_before_m},
                                {"rms_after_m", m.registration_rms_after_m}};
  if (paper) j["comparison"] = {{cfg.mode, comparable(m)}, {"paper", comparable(*paper)}};
  j["samples"] = {{"valid", m.samples}, {"dropouts", m.dropouts}};
  if (!reconstruction.empty()) j["reconstruction"] = nlohmann::ordered_json::parse(reconstruction);
  j["time"] = {{"simulated_s", m.simulated_s},
               {"wall_s", m.wall_s},
               {"real_time_factor", m.real_time_factor}};
  return j.dump(2) + "\n";
}

std::string percentText(double fraction) {
  const double p = 100.0 * fraction;
  if (!std::isfinite(p)) return fmt::format("{}", p);
  const bool edge = (p > 0.0 && p < 1.0) || (p > 99.0 && p < 100.0);
  // Two decimals, but never shown as 0.00 or 100.00 when it is neither.
  return edge ? fmt::format("{:.2f}", std::clamp(p, 0.01, 99.99)) : fmt::format("{:.0f}", p);
}

std::string summary(const io::ScenarioConfig& cfg, const Metrics& m,
                    const std::optional<Metrics>& paper) {
  const double Dg = cfg.controller.D_g_m;
  std::string s;
  // Whole above 10x; below, two digits (a run slower than real time read "0x").
  const double rtf = m.real_time_factor;
  s += fmt::format("{} (mode {}, seed {}): {:.1f} s simulated in {:.2f} s ({}x real time)\n",
                   cfg.name, cfg.mode, cfg.seed, m.simulated_s, m.wall_s,
                   rtf >= 10.0 ? fmt::format("{:.0f}", rtf) : fmt::format("{:.2g}", rtf));
  s += fmt::format(
      "  standoff D - D_g: RMS {:.1f} mm, peak {:.1f} mm ({:.0f} % of D_g), low-frequency peak "
      "{:.1f} mm; {} % within +/-20 %\n",
      1e3 * m.standoff_rms_m, 1e3 * m.standoff_max_abs_m, 100 * m.standoff_max_abs_m / Dg,
      1e3 * m.standoff_lowfreq_peak_m, percentText(m.standoff_within_20pct));
  // What was not measured is not printed as a value: without a line fit theta_s never moved
  // (M larger than the track, a spread never reached), and a lag at the search's end is a bound.
  const std::string theta =
      m.normals_fitted > 0 ? fmt::format("theta_s high-frequency {:.2f} deg, theta_c {:.2f} deg",
                                         m.theta_s_highfreq_std_deg, m.theta_c_highfreq_std_deg)
                           : std::string("no line fit (theta_s never measured)");
  const std::string lag =
      !m.yaw_lag_measured
          ? std::string(m.yaw_followed ? "not measured (the target never turned)"
                                       : "not measured (the arm's yaw did not follow its target)")
          : std::string(m.yaw_lag_at_limit ? "at least " : "") +
                fmt::format("{:.2f} cycles of {:.0f} Hz", m.yaw_lag_cycles,
                            cfg.controller.rate_hz) +
                sparseLagNote(cfg);
  s += fmt::format("  normal: {}; beam off the true normal {:.1f} deg RMS; yaw lag {}\n", theta,
                   m.orientation_rms_deg, lag);
  s += fmt::format(
      "  world points off the mesh: mean {:.2f} mm, max {:.2f} mm; platform drift {:.1f} mm "
      "(max {:.1f} mm)\n",
      1e3 * m.world_error_mean_m, 1e3 * m.world_error_max_m, 1e3 * m.drift_final_m,
      1e3 * m.drift_max_m);
  std::string searched =
      m.map_edge_turn_cycles > 0
          ? fmt::format("; turned about an edge in {} cycles", m.map_edge_turn_cycles)
          : std::string();
  if (m.map_search_cycles > 0)
    searched += fmt::format("; searched for a lost surface in {} cycles", m.map_search_cycles);
  const std::string through_line =
      m.map_line_cycles > 0
          ? fmt::format(" ({} of them by its level normal across the scan line)", m.map_line_cycles)
          : std::string();
  if (m.map_answers > 0)
    s += fmt::format(
        "  map: {} points ({} refused), normal {:.2f} deg RMS off the truth; drove the arm "
        "in {} of {} cycles{}{}\n",
        m.map_points, m.map_refused, m.map_normal_rms_deg, m.map_cycles_used, m.cycles,
        through_line, searched);
  else if (m.map_points == 0)
    s += fmt::format("  map: no points ({} refused: beyond map.max_range_m, or not finite){}\n",
                     m.map_refused, searched);
  else
    s += fmt::format(
        "  map: {} points ({} refused); no local plane anywhere (one scan line has no 3-D "
        "normal){}\n",
        m.map_points, m.map_refused, searched);
  if (cfg.registration.enabled)
    s += fmt::format(
        "  registration: {} corrections of {} tried, the map frame {:.1f} mm and {:.2f} deg off "
        "odometry at the end; point-to-plane RMS of those taken {:.2f} -> {:.2f} mm\n",
        m.registration_updates, m.registration_attempts, 1e3 * m.registration_shift_m,
        m.registration_yaw_deg, 1e3 * m.registration_rms_before_m,
        1e3 * m.registration_rms_after_m);
  if (paper) {
    const auto a = comparable(m), b = comparable(*paper);
    s += fmt::format(
        "  {} vs paper: standoff RMS {:.2f} vs {:.2f} mm, normal high-frequency {} vs "
        "{}, beam off the normal {:.1f} vs {:.1f} deg RMS\n",
        cfg.mode, 1e3 * a["standoff_rms_m"].get<double>(), 1e3 * b["standoff_rms_m"].get<double>(),
        degrees(a["normal_highfreq_std_deg"]), degrees(b["normal_highfreq_std_deg"]),
        a["orientation_rms_deg"].get<double>(), b["orientation_rms_deg"].get<double>());
  }
  s += fmt::format("  samples: {} valid, {} without a return\n", m.samples, m.dropouts);
  // Said, not only counted: the figures above then describe a small part of the path.
  const double lost =
      static_cast<double>(m.dropouts) / std::max(1.0, static_cast<double>(m.samples + m.dropouts));
  if (m.dropouts > m.samples)
    s += fmt::format(
        "  warning: {:.0f} % of the samples saw no surface: the path kept the beam off the object "
        "(is the object within the arm's heights and reach along the whole path?)\n",
        100.0 * lost);
  else if (lost > 0.2)
    // A half or a third lost read as a clean run: the figures above are of the samples with a
    // return (a 2 cm pole lost 47 %, "99.83 % within +/-20 %").
    s += fmt::format(
        "  warning: {:.0f} % of the samples saw no surface: the figures above are of the others "
        "(the beam lost the surface along the way: at edges, or on an object not much larger "
        "than the odometry's drift)\n",
        100.0 * lost);
  // The map keeps 32-bit floats (PCL's clouds, and what its files hold): 0.12 mm apart past 1 km,
  // 0.98 mm past 8 km, where the map's points and their error carry the rounding.
  const double spacing_m = float32Spacing(m.farthest_hit_m);
  if (spacing_m > 1e-4)
    s += fmt::format(
        "  warning: the surface lies {:.0f} m from the world origin, where the map's 32-bit "
        "points are {:.2f} mm apart: its points and their errors carry that rounding (place the "
        "object and the robot nearer the origin)\n",
        m.farthest_hit_m, 1e3 * spacing_m);
  // The mesh file's own coordinates far out (a mesh in UTM, placed back at the origin with
  // object.position_m): read as 32-bit floats, its shape is that coarse (a 0.4 m box exported
  // 500 km out was read 0.375 m wide), whatever the placement.
  const double file_spacing_m = float32Spacing(m.mesh_file_farthest_m);
  if (file_spacing_m > 1e-4)
    s += fmt::format(
        "  warning: the mesh file's coordinates reach {:.0f} m, where the reader's 32-bit floats "
        "are {:.2f} mm apart: the object's shape is that coarse (export it nearer its own "
        "origin)\n",
        m.mesh_file_farthest_m, 1e3 * file_spacing_m);
  // Passes or a raster wider than the arm reaches (coverage.z_step_m=1) were clamped, and the
  // plan's line still echoed them: said where the hits span under half the heights asked for.
  const double asked = m.z_asked_hi_m - m.z_asked_lo_m, hit = m.z_hit_hi_m - m.z_hit_lo_m;
  if (asked > 0.01 && hit >= 0.0 && hit < 0.5 * asked)
    s += fmt::format(
        "  warning: the coverage asked for the beam at z {:.3f} to {:.3f} m, and it met the "
        "surface at z {:.3f} to {:.3f} m only: the arm, or the surface, does not reach the rest "
        "(coverage.z_step_m, coverage.passes, coverage.raster_amplitude_m)\n",
        m.z_asked_lo_m, m.z_asked_hi_m, m.z_hit_lo_m, m.z_hit_hi_m);
  return s;
}

}  // namespace surfmap::session
