#include "surfmap/io/scenario.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#include "surfmap/control/clock.hpp"
#include "surfmap/io/nearest.hpp"

namespace surfmap::io {
namespace fs = std::filesystem;
namespace {

// One scenario key bound to a field: how to set it from YAML and how to write it back.
struct Field {
  std::string key;
  std::function<void(const YAML::Node&)> set;
  std::function<YAML::Node()> get;
};

template <typename T>
T scalar(const YAML::Node& n, const char* expected) {
  if (!n.IsScalar()) {
    // `--set name=...` or `name: ~` is YAML's empty value; only a string can be quoted into one.
    const std::string got = n.IsSequence() ? "a list"
                            : n.IsMap()    ? "a mapping"
                            : std::string(expected) == "a string"
                                ? "no value (YAML reads nothing, ~ and null as none: quote "
                                  "text that it would, e.g. name: \"null\")"
                                : "no value";
    throw std::runtime_error(std::string("expected ") + expected + ", got " + got);
  }
  // yaml-cpp reads an integer's "010" as octal 8 and "0x10" as 16, where a scenario means ten.
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    const std::string& t = n.Scalar();
    const std::size_t digits = t.find_first_not_of("+-");
    if (digits != std::string::npos && t.size() > digits + 1 && t[digits] == '0')
      throw std::runtime_error(std::string("expected ") + expected + ", got '" + t +
                               "' (a leading 0 reads as octal or hexadecimal: write it without)");
  }
  try {
    return n.as<T>();
  } catch (const YAML::Exception&) {
    // A whole number too large for the key is out of range, not of the wrong kind.
    if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
      const std::string& t = n.Scalar();
      const std::size_t digits = t.find_first_not_of("+-") == 0 ? 0 : 1;
      if (t.size() > digits && t.find_first_not_of("0123456789", digits) == std::string::npos)
        throw std::runtime_error(std::string("expected ") + expected + " from " +
                                 std::to_string(std::numeric_limits<T>::min()) + " to " +
                                 std::to_string(std::numeric_limits<T>::max()) + ", got '" + t +
                                 "'");
    }
    throw std::runtime_error(std::string("expected ") + expected + ", got '" + n.Scalar() + "'");
  }
}

// Numbers are written as the shortest text that reads back to the same double.
YAML::Node number(double v) { return YAML::Node(fmt::format("{}", v)); }

template <typename T>
Field bindScalar(std::string key, T& field, const char* expected) {
  return {std::move(key),
          [&field, expected](const YAML::Node& n) { field = scalar<T>(n, expected); },
          [&field] { return YAML::Node(field); }};
}
// A finite number: YAML's .nan and .inf are refused here, once, for every key.
double finiteNumber(const YAML::Node& n) {
  const double v = scalar<double>(n, "a number");
  if (!std::isfinite(v))
    throw std::runtime_error("expected a finite number, got '" + n.Scalar() + "'");
  return v;
}

Field num(std::string key, double& f) {
  return {std::move(key), [&f](const YAML::Node& n) { f = finiteNumber(n); },
          [&f] { return number(f); }};
}
// A whole number that an int holds: beyond it yaml-cpp's "not an integer" would be the wrong
// reason, so the range is named.
Field integer(std::string key, int& f) {
  return {std::move(key),
          [&f](const YAML::Node& n) {
            const auto range = [&n] {
              return std::runtime_error("expected an integer from " +
                                        std::to_string(std::numeric_limits<int>::min()) + " to " +
                                        std::to_string(std::numeric_limits<int>::max()) +
                                        ", got '" + n.Scalar() + "'");
            };
            long long v = 0;
            try {
              v = scalar<long long>(n, "an integer");
            } catch (const std::runtime_error& e) {
              // Beyond a long long too: the int's range is the one to name.
              if (std::string(e.what()).find(" from ") != std::string::npos) throw range();
              throw;
            }
            if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
              throw range();
            f = static_cast<int>(v);
          },
          [&f] { return YAML::Node(f); }};
}
Field flag(std::string key, bool& f) { return bindScalar(std::move(key), f, "true or false"); }
// Whether `t` is well-formed UTF-8 (no overlong forms or surrogates): the run's config.yaml and
// metrics.json are UTF-8, and a name or path that is not failed only when they were written, after
// the whole run, with the JSON library's message.
bool isUtf8(const std::string& t) {
  const auto* p = reinterpret_cast<const unsigned char*>(t.data());
  const auto* end = p + t.size();
  while (p < end) {
    const unsigned char c = *p++;
    if (c < 0x80) continue;
    int more = 0;
    unsigned long cp = 0;
    if ((c & 0xE0) == 0xC0)
      more = 1, cp = c & 0x1F;
    else if ((c & 0xF0) == 0xE0)
      more = 2, cp = c & 0x0F;
    else if ((c & 0xF8) == 0xF0)
      more = 3, cp = c & 0x07;
    else
      return false;
    if (end - p < more) return false;
    for (int k = 0; k < more; ++k, ++p) {
      if ((*p & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (*p & 0x3F);
    }
    static const unsigned long least[] = {0, 0x80, 0x800, 0x10000};
    if (cp < least[more] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
  }
  return true;
}

std::string utf8Text(const YAML::Node& n) {
  std::string t = scalar<std::string>(n, "a string");
  if (!isUtf8(t))
    throw std::runtime_error("'" + t +
                             "' is not UTF-8 text, which config.yaml and metrics.json "
                             "hold: rename the file, or give the text in UTF-8");
  return t;
}

Field text(std::string key, std::string& f) {
  return {std::move(key), [&f](const YAML::Node& n) { f = utf8Text(n); },
          [&f] { return YAML::Node(f); }};
}

// Angles are stored in radians and written in degrees where the key says _deg.
// The degrees written must read back to the same radians, bit for bit, or a replayed run would
// start a rounding away from the original: try the neighbours of rad2deg(rad) until one does.
YAML::Node degreesFor(double rad) {
  double d = rad2deg(rad);
  for (int i = 0; i < 8 && deg2rad(d) != rad; ++i)
    d = std::nextafter(d, deg2rad(d) < rad ? HUGE_VAL : -HUGE_VAL);
  if (deg2rad(d) == rad) return number(d);
  return YAML::Node(fmt::format("{:.17g}", rad2deg(rad)));
}

// At most a million degrees either way (2778 turns): 1e308 became an infinite angle in radians,
// and the run died of a floating-point exception without a word.
constexpr double kMaxDegrees = 1e6;
Field degrees(std::string key, double& rad) {
  return {std::move(key),
          [&rad](const YAML::Node& n) {
            const double d = finiteNumber(n);
            if (std::abs(d) > kMaxDegrees)
              throw std::runtime_error(
                  fmt::format("expected an angle in degrees from -{0:g} to {0:g}, got '{1}'",
                              kMaxDegrees, n.Scalar()));
            rad = deg2rad(d);
          },
          [&rad] { return degreesFor(rad); }};
}

template <int N>
Field vec(std::string key, Eigen::Matrix<double, N, 1>& v) {
  return {std::move(key),
          [&v](const YAML::Node& n) {
            if (!n.IsSequence() || n.size() != static_cast<size_t>(N))
              throw std::runtime_error("expected a list of " + std::to_string(N) + " numbers");
            for (int i = 0; i < N; ++i) v[i] = finiteNumber(n[i]);
          },
          [&v] {
            YAML::Node n(YAML::NodeType::Sequence);
            for (int i = 0; i < N; ++i) n.push_back(number(v[i]));
            n.SetStyle(YAML::EmitterStyle::Flow);
            return n;
          }};
}

// A list of strings, e.g. reconstruction.formats: [ply, obj].
Field textList(std::string key, std::vector<std::string>& v) {
  return {std::move(key),
          [&v](const YAML::Node& n) {
            if (!n.IsSequence()) throw std::runtime_error("expected a list, e.g. [ply, obj]");
            v.clear();
            for (const auto& item : n) v.push_back(scalar<std::string>(item, "a string"));
          },
          [&v] {
            YAML::Node n(YAML::NodeType::Sequence);
            for (const auto& item : v) n.push_back(item);
            n.SetStyle(YAML::EmitterStyle::Flow);
            return n;
          }};
}

// Lengths listed in millimetres in the file, kept in metres.
Field millimetreList(std::string key, std::vector<double>& metres) {
  return {std::move(key),
          [&metres](const YAML::Node& n) {
            if (!n.IsSequence())
              throw std::runtime_error("expected a list of numbers, e.g. [1, 2]");
            metres.clear();
            for (const auto& item : n) metres.push_back(finiteNumber(item) / 1000.0);
          },
          [&metres] {
            YAML::Node n(YAML::NodeType::Sequence);
            for (double m : metres) n.push_back(number(m * 1000.0));
            n.SetStyle(YAML::EmitterStyle::Flow);
            return n;
          }};
}

std::vector<Field> fields(ScenarioConfig& c) {
  return {
      text("name", c.name),
      bindScalar("seed", c.seed, "a non-negative integer"),
      num("duration_s", c.duration_s),
      text("mode", c.mode),
      text("object.mesh", c.object.mesh),
      num("object.scale", c.object.scale),
      vec<3>("object.position_m", c.object.position_m),
      vec<3>("object.rpy_deg", c.object.rpy_deg),
      text("robot.urdf", c.robot.urdf),
      num("robot.start.x_m", c.robot.start_world.x),
      num("robot.start.y_m", c.robot.start_world.y),
      degrees("robot.start.heading_deg", c.robot.start_world.theta),
      num("robot.arm_base_x_m", c.controller.B_m),
      num("robot.arm_base_height_m", c.robot.arm_base_height_m),
      num("robot.home.x_b_m", c.robot.home_arm.x),
      num("robot.home.y_b_m", c.robot.home_arm.y),
      degrees("robot.home.theta_b_deg", c.robot.home_arm.theta),
      num("robot.home.z_b_m", c.robot.home_z_m),
      vec<2>("platform.wheel_left_m", c.platform.wheel_positions_m[0]),
      vec<2>("platform.wheel_right_m", c.platform.wheel_positions_m[1]),
      num("platform.wheel_radius_m", c.platform.wheel_radius_m),
      num("platform.wheel_width_m", c.platform.wheel_width_m),
      num("platform.max_wheel_speed_mps", c.platform.max_wheel_speed_mps),
      num("platform.contact_wander_m", c.platform.contact_wander_m),
      num("platform.rolling_radius_noise", c.platform.rolling_radius_noise),
      num("platform.slip_correlation_s", c.platform.slip_correlation_s),
      num("platform_control.rate_hz", c.platform_control.rate_hz),
      num("platform_control.gain_position_per_s", c.platform_control.gain_position_per_s),
      num("platform_control.gain_heading_per_s", c.platform_control.gain_heading_per_s),
      num("ik.rate_hz", c.ik.rate_hz),
      num("ik.gain", c.ik.gain),
      num("ik.damping", c.ik.damping),
      num("ik.max_joint_speed_rad_s", c.ik.max_joint_speed_rad_s),
      num("arm.servo_time_constant_s", c.arm.servo_time_constant_s),
      num("arm.servo_delay_s", c.arm.servo_delay_s),
      num("arm.wrist_backlash_rad", c.arm.wrist_backlash_rad),
      num("arm.cable_compliance_rad", c.arm.cable_compliance_rad),
      num("arm.compliance_bandwidth_hz", c.arm.compliance_bandwidth_hz),
      num("sensor.rate_hz", c.sensor.rate_hz),
      num("sensor.noise_sigma_m", c.sensor.noise_sigma_m),
      num("sensor.min_range_m", c.sensor.min_range_m),
      num("sensor.max_range_m", c.sensor.max_range_m),
      num("sensor.max_incidence_deg", c.sensor.max_incidence_deg),
      num("sensor.length_m", c.sensor.length_m),
      vec<2>("trajectory.center_m", c.trajectory.center_m),
      num("trajectory.sweep_deg", c.trajectory.sweep_deg),
      num("trajectory.speed_mps", c.trajectory.speed_mps),
      num("trajectory.accel_mps2", c.trajectory.accel_mps2),
      num("trajectory.start_delay_s", c.trajectory.start_delay_s),
      num("trajectory.end_dwell_s", c.trajectory.end_dwell_s),
      flag("trajectory.return_to_start", c.trajectory.return_to_start),
      integer("coverage.passes", c.coverage.passes),
      num("coverage.z_step_m", c.coverage.z_step_m),
      num("coverage.raster_amplitude_m", c.coverage.raster_amplitude_m),
      num("coverage.raster_period_s", c.coverage.raster_period_s),
      integer("controller.M", c.controller.M),
      num("controller.mu", c.controller.mu),
      num("controller.delta_rad", c.controller.delta_rad),
      num("controller.min_spread_m", c.controller.min_spread_m),
      num("controller.D_g_m", c.controller.D_g_m),
      num("controller.rate_hz", c.controller.rate_hz),
      num("map.resolution_m", c.map.resolution_m),
      num("map.max_range_m", c.map.max_range_m),
      num("map.normal_radius_m", c.map.normal_radius_m),
      integer("map.min_support", c.map.min_support),
      num("map.min_width_m", c.map.min_width_m),
      num("map.max_thickness_m", c.map.max_thickness_m),
      num("map.max_view_angle_deg", c.map.max_view_angle_deg),
      num("map.mu", c.map_control.mu),
      num("map.delta_rad", c.map_control.delta_rad),
      num("map.max_z_shift_m", c.map_control.max_z_shift_m),
      num("map.search_after_s", c.map_control.search_after_s),
      num("map.search_depth_m", c.map_control.search_depth_m),
      num("map.search_sweep_m", c.map_control.search_sweep_m),
      num("map.edge_turn_rad", c.map_control.edge_turn_rad),
      num("map.max_age_s", c.map_control.max_age_s),
      num("map.range_gain", c.map_control.range_gain),
      text("map.initial_points", c.map_initial_points),
      text("map.initial_octree", c.map_initial_octree),
      text("map.initial_swept", c.map_initial_swept),
      flag("map.register", c.registration.enabled),
      num("map.register_every_s", c.registration.every_s),
      num("map.register_window_s", c.registration.window_s),
      num("map.register_min_age_s", c.registration.min_age_s),
      num("map.register_max_residual_m", c.registration.align.max_residual_m),
      num("map.register_gain", c.registration.align.gain),
      num("map.register_min_improvement", c.registration.align.min_improvement),
      flag("reconstruction.enabled", c.reconstruction.enabled),
      text("reconstruction.method", c.reconstruction.method),
      textList("reconstruction.formats", c.reconstruction.formats),
      num("reconstruction.error_scale_m", c.reconstruction.error_scale_m),
      num("reconstruction.time_limit_s", c.reconstruction.params.time_limit_s),
      num("reconstruction.afsr_radius_ratio_bound",
          c.reconstruction.params.afsr_radius_ratio_bound),
      num("reconstruction.afsr_beta_rad", c.reconstruction.params.afsr_beta_rad),
      num("reconstruction.afsr_max_edge_factor", c.reconstruction.params.afsr_max_edge_factor),
      num("reconstruction.afsr_jitter_factor", c.reconstruction.params.afsr_jitter_factor),
      num("reconstruction.merge_distance_m", c.reconstruction.params.merge_distance_m),
      num("reconstruction.poisson_spacing_factor", c.reconstruction.params.poisson_spacing_factor),
      num("reconstruction.poisson_angle_deg", c.reconstruction.params.poisson_angle_deg),
      num("reconstruction.poisson_radius_factor", c.reconstruction.params.poisson_radius_factor),
      num("reconstruction.poisson_distance_factor",
          c.reconstruction.params.poisson_distance_factor),
      num("reconstruction.trim_distance_m", c.reconstruction.params.trim_distance_m),
      integer("reconstruction.scale_space_iterations",
              c.reconstruction.params.scale_space_iterations),
      integer("reconstruction.scale_space_neighbors",
              c.reconstruction.params.scale_space_neighbors),
      num("evaluation.sample_density_per_m2", c.evaluation.sample_density_per_m2),
      bindScalar("evaluation.min_samples", c.evaluation.min_samples, "a non-negative integer"),
      millimetreList("evaluation.thresholds_mm", c.evaluation.thresholds_m),
      num("evaluation.swept_radius_m", c.evaluation.swept_radius_m),
      flag("evaluation.swept_local_hull", c.evaluation.swept_local_hull),
      num("evaluation.swept_min_spread_m", c.evaluation.swept_min_spread_m),
      bindScalar("evaluation.threads", c.evaluation.threads, "a non-negative integer"),
      flag("noise.sensor", c.noise.sensor),
      flag("noise.slip", c.noise.slip),
      flag("noise.backlash", c.noise.backlash),
      flag("noise.compliance", c.noise.compliance),
      flag("noise.servo", c.noise.servo),
      num("rates.clock_hz", c.rates.clock_hz),
      num("rates.fk_hz", c.rates.fk_hz),
      num("rates.odometry_hz", c.rates.odometry_hz),
      num("rates.log_hz", c.rates.log_hz),
  };
}

void flatten(const YAML::Node& node, const std::string& prefix,
             std::vector<std::pair<std::string, YAML::Node>>& out) {
  for (const auto& kv : node) {
    // A key is a name: YAML allows a list or a mapping as one ("? [a, b]"), which names nothing.
    if (!kv.first.IsScalar())
      throw std::runtime_error("a key " +
                               (prefix.empty() ? std::string("at the top")
                                               : "in " + prefix.substr(0, prefix.size() - 1)) +
                               " is a list or a mapping, not a name");
    const std::string key = prefix + kv.first.as<std::string>();
    // An empty mapping ({}) is a value like any other: a key's, refused as one, or an unknown
    // key's, refused by name. Without this it held nothing to set, and `bogus: {}` passed.
    if (kv.second.IsMap() && kv.second.size() > 0)
      flatten(kv.second, key + ".", out);
    else
      out.emplace_back(key, kv.second);
  }
}

void setKey(ScenarioConfig& c, const std::string& where, const std::string& key,
            const YAML::Node& value) {
  for (auto& f : fields(c)) {
    if (f.key != key) continue;
    try {
      f.set(value);
    } catch (const std::exception& e) {
      throw std::runtime_error(where + ": " + key + ": " + e.what());
    }
    return;
  }
  // A section given a value (`controller: 5`) is not a misspelt key.
  std::vector<std::string> inside;
  for (const std::string& k : scenarioKeys())
    if (k.rfind(key + ".", 0) == 0) inside.push_back(k);
  if (!inside.empty() && value.IsMap() && value.size() == 0) return;  // `noise: {}` sets nothing
  if (!inside.empty())
    throw std::runtime_error(where + ": " + key + " is a section, not a value: give its keys (" +
                             inside.front() + (inside.size() > 1 ? ", ..." : "") +
                             "; see `surfmap run --list-keys`)");
  // A key given without its section (`slip`) gets the keys it ends (noise.slip); a typo the
  // nearest keys: a quarter of the key's letters, at least 2, may differ.
  std::string near;
  for (const std::string& k : scenarioKeys())
    if (k.size() > key.size() + 1 && k.compare(k.size() - key.size(), key.size(), key) == 0 &&
        k[k.size() - key.size() - 1] == '.')
      near += (near.empty() ? "" : " or ") + k;
  if (near.empty())
    near = nearestNames(key, scenarioKeys(), std::max<std::size_t>(2, key.size() / 4));
  throw std::runtime_error(where + ": unknown key '" + key + "' (" +
                           (near.empty() ? "" : "did you mean " + near + "? ") +
                           "see `surfmap run --list-keys`)");
}

// A scenario file's one YAML document: a second one after `---` would be ignored.
YAML::Node loadOneDocument(const std::string& path) {
  std::vector<YAML::Node> documents;
  try {
    documents = YAML::LoadAllFromFile(path);
  } catch (const YAML::Exception& e) {
    // yaml-cpp names a tab in the indentation only before a top-level key ("illegal tab"); deeper
    // it says "illegal map value" or "end of map not found", which do not tell the fix.
    std::ifstream in(path);
    int number = 0, tab_line = 0;
    for (std::string line; tab_line == 0 && std::getline(in, line);) {
      ++number;
      const std::size_t text = line.find_first_not_of(" \t");
      if (text != std::string::npos && line[text] != '#' && line.find('\t') < text)
        tab_line = number;
    }
    throw std::runtime_error(path + ": not valid YAML: " + e.what() +
                             (tab_line > 0
                                  ? " (line " + std::to_string(tab_line) +
                                        " is indented with a tab: YAML indents with spaces only)"
                                  : std::string()));
  }
  // An empty one (a trailing ---) holds nothing to ignore.
  documents.erase(std::remove_if(documents.begin(), documents.end(),
                                 [](const YAML::Node& d) { return d.IsNull(); }),
                  documents.end());
  if (documents.size() > 1)
    throw std::runtime_error(path + ": holds " + std::to_string(documents.size()) +
                             " YAML documents (separated by ---); a scenario is one");
  return documents.empty() ? YAML::Node() : documents.front();
}

[[noreturn]] void outOfRange(const std::string& key, double v, const std::string& rule) {
  // The value as given, in full ({} is the shortest text that reads back the same): 6 digits
  // wrote 1000.0000001 as "1000" beside "must be at most 1000".
  throw std::runtime_error(fmt::format("{} = {}: {}", key, v, rule));
}

void positive(const std::string& key, double v) {
  if (!(v > 0.0)) outOfRange(key, v, "must be positive");
}
void nonNegative(const std::string& key, double v) {
  if (!(v >= 0.0)) outOfRange(key, v, "must not be negative");
}
// Upper bounds far beyond any robot, sensor or map this simulates: a slip of the exponent (1e3
// for 1e-3) is then an error instead of a run of nonsense, and nothing later overflows (a delay
// line of 1e300 s, a voxel key of 1e300 m).
void atMost(const std::string& key, double v, double max, const char* unit) {
  if (v > max) {
    std::ostringstream rule;
    rule << "must be at most " << max << " " << unit;
    outOfRange(key, v, rule.str());
  }
}
constexpr double kLongest_s = 36000.0;  // the longest a run may take (duration_s)

}  // namespace

ScenarioConfig::ScenarioConfig() {
  // Built-in defaults name files in the source tree, so a scenario anywhere may leave them out.
  object.mesh = SURFMAP_DATA_DIR "/meshes/barrel.ply";
  robot.urdf = SURFMAP_DATA_DIR "/datasets/robots/hermies3.urdf";
  // Calibrated so that paper_barrel shows the paper's Figs. 3, 6 and 7 (README, "Calibration").
  platform.contact_wander_m = 0.02;      // a quarter of the 8 cm tyre width
  platform.rolling_radius_noise = 0.01;  // 1.5 mm of a 150 mm radius
  arm.wrist_backlash_rad = 0.004;        // 0.23 degrees of gear play in each wrist joint
  arm.cable_compliance_rad = 0.0004;     // cable stretch, per joint
  // A run scores its mesh at a tenth of `surfmap evaluate`'s density: 3 mm between samples is
  // ample for means and shares, and keeps the scoring of a whole drum near a second.
  evaluation.sample_density_per_m2 = 1e5;
}

ScenarioConfig loadScenario(const std::string& path) {
  if (!fs::exists(path)) throw std::runtime_error("scenario file '" + path + "' does not exist");
  if (!fs::is_regular_file(path)) throw std::runtime_error("scenario '" + path + "' is not a file");
  const YAML::Node root = loadOneDocument(path);
  ScenarioConfig c;
  c.source_path = fs::absolute(path).lexically_normal().string();
  if (root.IsNull()) return c;
  if (!root.IsMap()) throw std::runtime_error(path + ": a scenario must be a YAML mapping");
  std::vector<std::pair<std::string, YAML::Node>> leaves;
  try {
    flatten(root, "", leaves);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  // yaml-cpp keeps both of a key given twice, and the second would silently win.
  std::set<std::string> seen;
  for (const auto& [key, value] : leaves)
    if (!seen.insert(key).second)
      throw std::runtime_error(path + ": " + key + " is given twice; keep one");
  for (const auto& [key, value] : leaves) {
    setKey(c, path, key, value);
    c.key_origins[key] = "in " + path;
  }
  return c;
}

ScenarioConfig loadObjectOnly(const std::string& path) {
  ScenarioConfig c;
  c.source_path = fs::absolute(path).lexically_normal().string();
  const YAML::Node root = loadOneDocument(path);
  if (!root.IsMap()) throw std::runtime_error(path + ": not a YAML mapping");
  std::vector<std::pair<std::string, YAML::Node>> leaves;
  flatten(root, "", leaves);
  for (const auto& [key, value] : leaves)
    if (key.rfind("object.", 0) == 0) setKey(c, path, key, value);
  return c;
}

void applyOverrides(ScenarioConfig& c, const std::vector<std::string>& assignments,
                    const std::string& relative_to, const std::string& origin) {
  // A path given here is the user's, relative to where they are (or to the suite that lists it),
  // not to the scenario file's folder as the scenario's own paths are.
  const fs::path dir = relative_to.empty() ? fs::current_path() : fs::path(relative_to);
  const std::pair<const char*, std::string*> paths[] = {
      {"object.mesh", &c.object.mesh},
      {"robot.urdf", &c.robot.urdf},
      {"map.initial_points", &c.map_initial_points},
      {"map.initial_octree", &c.map_initial_octree},
      {"map.initial_swept", &c.map_initial_swept}};
  for (const auto& a : assignments) {
    const auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0)
      throw std::runtime_error(origin + " '" + a + "': expected key=value");
    YAML::Node value;
    const std::string text = a.substr(eq + 1);
    try {
      value = YAML::Load(text);
    } catch (const YAML::Exception& e) {
      throw std::runtime_error(origin + " '" + a + "': value is not valid YAML");
    }
    // YAML reads " #" (or a leading "#") as the start of a comment, and the value was cut there
    // without a word (`name=a #b` ran as `a`). Quoted, the # is the value's.
    for (std::size_t h = text.find('#'); h != std::string::npos; h = text.find('#', h + 1)) {
      if (!(h == 0 || text[h - 1] == ' ' || text[h - 1] == '\t')) continue;
      // Kept where the value holds the text from the # on (a quoted value: less its quote).
      std::string rest = text.substr(h);
      while (!rest.empty() && (rest.back() == '\'' || rest.back() == '"' || rest.back() == ' '))
        rest.pop_back();
      if (value.IsScalar() && value.Scalar().find(rest) != std::string::npos) continue;
      // YAML's single quotes take every character as it is (a Windows path's \ too); a quote
      // inside is doubled.
      std::string quoted;
      for (const char ch : text) quoted += ch == '\'' ? std::string("''") : std::string(1, ch);
      throw std::runtime_error(origin + " '" + a +
                               "': YAML reads the ' #' on as a comment: quote the value to keep "
                               "it, e.g. --set \"" +
                               a.substr(0, eq) + "='" + quoted + "'\"");
    }
    const std::string key = a.substr(0, eq);
    setKey(c, origin, key, value);
    c.key_origins[key] = origin == "--set" ? "from --set" : "from its " + origin;
    for (const auto& [name, path] : paths)
      if (key == name && !path->empty() && fs::path(*path).is_relative())
        *path = (dir / *path).lexically_normal().string();
  }
}

void noteChanges(const ScenarioConfig& before, ScenarioConfig& after, const std::string& origin) {
  ScenarioConfig copy = before;  // fields() takes a configuration it may set
  const auto was = fields(copy);
  const auto now = fields(after);
  for (std::size_t i = 0; i < now.size() && i < was.size(); ++i)
    if (YAML::Dump(now[i].get()) != YAML::Dump(was[i].get()))
      after.key_origins[now[i].key] = origin;
}

namespace {
void validateValues(const ScenarioConfig& c, Use use);
}  // namespace

void validate(const ScenarioConfig& c, Use use) {
  try {
    validateValues(c, use);
  } catch (const std::runtime_error& e) {
    // Each message leads with its key ("controller.mu = 2: ..."): said where that key was set,
    // so that a value from a file, a --set or a bench case is found where it was written.
    // A rule on two keys names both ("controller.D_g_m = 0.102: must lie inside the sensor's
    // range window ... sensor.max_range_m = 0.05"), and the one set may be the second: each key
    // the message names is said with where it was set.
    const std::string what = e.what();
    const auto keyChar = [](char ch) {
      return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '.';
    };
    std::vector<std::pair<std::size_t, std::string>> named;  // position, "key origin"
    std::set<std::string> origins;
    for (const auto& [key, origin] : c.key_origins)
      for (std::size_t at = what.find(key); at != std::string::npos; at = what.find(key, at + 1)) {
        const std::size_t end = at + key.size();
        // A whole key: not part of a longer one, nor followed by a sentence's full stop's letters.
        if ((at > 0 && keyChar(what[at - 1])) ||
            (end < what.size() && keyChar(what[end]) &&
             !(what[end] == '.' && (end + 1 == what.size() || !keyChar(what[end + 1])))))
          continue;
        named.emplace_back(at, key + " " + origin);
        origins.insert(origin);
        break;
      }
    if (named.empty()) throw;
    std::sort(named.begin(), named.end());
    if (origins.size() == 1 && named.front().first == 0)
      throw std::runtime_error(what + " (" + *origins.begin() + ")");
    std::string where;
    for (const auto& [at, text] : named) where += (where.empty() ? "" : "; ") + text;
    throw std::runtime_error(what + " (" + where + ")");
  }
}

namespace {

void validateValues(const ScenarioConfig& c, Use use) {
  if (c.mode != "paper" && c.mode != "map" && c.mode != "decoupled")
    throw std::runtime_error("mode = '" + c.mode +
                             "': unknown controller mode (available: paper, decoupled, map)");
  // The summary, the run folder's default name and bench's table lead with it.
  if (c.name.find_first_not_of(" \t") == std::string::npos)
    throw std::runtime_error("name: empty; give the scenario a name (e.g. name: my_part)");
  nonNegative("duration_s", c.duration_s);
  // The angles kept in degrees, bounded as those read into radians are (kMaxDegrees).
  for (int k = 0; k < 3; ++k)
    if (std::abs(c.object.rpy_deg[k]) > kMaxDegrees)
      outOfRange("object.rpy_deg", c.object.rpy_deg[k],
                 fmt::format("each angle must lie within +-{:g} degrees", kMaxDegrees));
  if (std::abs(c.trajectory.sweep_deg) > kMaxDegrees)
    outOfRange("trajectory.sweep_deg", c.trajectory.sweep_deg,
               fmt::format("must lie within +-{:g} degrees", kMaxDegrees));
  // Upper bounds so that a typo cannot ask for hours of simulation or gigabytes of buffers.
  if (c.duration_s > 36000.0) outOfRange("duration_s", c.duration_s, "must be at most 36000 s");
  if (c.coverage.passes > 1000)
    outOfRange("coverage.passes", c.coverage.passes, "must be at most 1000");
  if (c.controller.M > 100000) outOfRange("controller.M", c.controller.M, "must be at most 100000");
  if (c.rates.clock_hz > 100000.0)
    outOfRange("rates.clock_hz", c.rates.clock_hz, "must be at most 100000 Hz");
  positive("object.scale", c.object.scale);
  // Far beyond any object, and beyond what the geometry's exact arithmetic takes: the squared
  // distances of coordinates near 1e200 overflow, and CGAL's exact fall-back then aborts.
  if (c.object.scale > 1e6)
    outOfRange("object.scale", c.object.scale, "must be at most 1e6 (a mesh's units times it)");
  for (int i = 0; i < 3; ++i)
    if (!(std::abs(c.object.position_m[i]) <= 1e6))
      outOfRange("object.position_m", c.object.position_m[i],
                 "each coordinate must be finite and within 1e6 m of the origin");
  if (c.object.mesh.empty()) throw std::runtime_error("object.mesh: no mesh file given");
  positive("robot.arm_base_height_m", c.robot.arm_base_height_m);
  atMost("robot.arm_base_height_m", c.robot.arm_base_height_m, 10.0, "m");
  positive("platform.wheel_radius_m", c.platform.wheel_radius_m);
  atMost("platform.wheel_radius_m", c.platform.wheel_radius_m, 10.0, "m");
  positive("platform.wheel_width_m", c.platform.wheel_width_m);
  atMost("platform.wheel_width_m", c.platform.wheel_width_m, 10.0, "m");
  positive("platform.max_wheel_speed_mps", c.platform.max_wheel_speed_mps);
  atMost("platform.max_wheel_speed_mps", c.platform.max_wheel_speed_mps, 100.0, "m/s");
  nonNegative("platform.contact_wander_m", c.platform.contact_wander_m);
  if (c.platform.contact_wander_m > c.platform.wheel_width_m)
    outOfRange("platform.contact_wander_m", c.platform.contact_wander_m,
               fmt::format("must be at most platform.wheel_width_m = {} (the contact wanders "
                           "across the tyre)",
                           c.platform.wheel_width_m));
  nonNegative("platform.rolling_radius_noise", c.platform.rolling_radius_noise);
  atMost("platform.rolling_radius_noise", c.platform.rolling_radius_noise, 0.5,
         "(a share of the wheel radius)");
  positive("platform.slip_correlation_s", c.platform.slip_correlation_s);
  atMost("platform.slip_correlation_s", c.platform.slip_correlation_s, kLongest_s, "s");
  if ((c.platform.wheel_positions_m[0] - c.platform.wheel_positions_m[1]).norm() < 1e-3)
    throw std::runtime_error("platform.wheel_left_m and wheel_right_m must be apart");
  positive("platform_control.rate_hz", c.platform_control.rate_hz);
  nonNegative("platform_control.gain_position_per_s", c.platform_control.gain_position_per_s);
  atMost("platform_control.gain_position_per_s", c.platform_control.gain_position_per_s, 1000.0,
         "per s");
  nonNegative("platform_control.gain_heading_per_s", c.platform_control.gain_heading_per_s);
  atMost("platform_control.gain_heading_per_s", c.platform_control.gain_heading_per_s, 1000.0,
         "per s");
  positive("ik.rate_hz", c.ik.rate_hz);
  if (!(c.ik.gain > 0.0 && c.ik.gain <= 1.0))
    outOfRange("ik.gain", c.ik.gain, "must lie in (0, 1]");
  nonNegative("ik.damping", c.ik.damping);
  atMost("ik.damping", c.ik.damping, 10.0, "(the damped least squares' lambda)");
  positive("ik.max_joint_speed_rad_s", c.ik.max_joint_speed_rad_s);
  atMost("ik.max_joint_speed_rad_s", c.ik.max_joint_speed_rad_s, 1000.0, "rad/s");
  positive("arm.servo_time_constant_s", c.arm.servo_time_constant_s);
  atMost("arm.servo_time_constant_s", c.arm.servo_time_constant_s, 10.0, "s");
  nonNegative("arm.servo_delay_s", c.arm.servo_delay_s);
  atMost("arm.servo_delay_s", c.arm.servo_delay_s, 10.0, "s");
  nonNegative("arm.wrist_backlash_rad", c.arm.wrist_backlash_rad);
  atMost("arm.wrist_backlash_rad", c.arm.wrist_backlash_rad, 0.5, "rad");
  nonNegative("arm.cable_compliance_rad", c.arm.cable_compliance_rad);
  atMost("arm.cable_compliance_rad", c.arm.cable_compliance_rad, 0.5, "rad");
  positive("arm.compliance_bandwidth_hz", c.arm.compliance_bandwidth_hz);
  atMost("arm.compliance_bandwidth_hz", c.arm.compliance_bandwidth_hz, 100000.0, "Hz");
  positive("sensor.rate_hz", c.sensor.rate_hz);
  nonNegative("sensor.noise_sigma_m", c.sensor.noise_sigma_m);
  atMost("sensor.noise_sigma_m", c.sensor.noise_sigma_m, 1.0, "m");
  nonNegative("sensor.min_range_m", c.sensor.min_range_m);
  positive("sensor.max_range_m", c.sensor.max_range_m);
  atMost("sensor.max_range_m", c.sensor.max_range_m, 1000.0, "m");
  if (c.sensor.max_range_m <= c.sensor.min_range_m)
    throw std::runtime_error(fmt::format(
        "sensor.min_range_m = {} must be below sensor.max_range_m = {} (the range window)",
        c.sensor.min_range_m, c.sensor.max_range_m));
  if (!(c.sensor.max_incidence_deg > 0.0 && c.sensor.max_incidence_deg <= 90.0))
    outOfRange("sensor.max_incidence_deg", c.sensor.max_incidence_deg, "must lie in (0, 90]");
  nonNegative("sensor.length_m", c.sensor.length_m);
  atMost("sensor.length_m", c.sensor.length_m, 10.0, "m");
  positive("trajectory.speed_mps", c.trajectory.speed_mps);
  positive("trajectory.accel_mps2", c.trajectory.accel_mps2);
  atMost("trajectory.accel_mps2", c.trajectory.accel_mps2, 1000.0, "m/s²");
  nonNegative("trajectory.start_delay_s", c.trajectory.start_delay_s);
  atMost("trajectory.start_delay_s", c.trajectory.start_delay_s, kLongest_s, "s");
  nonNegative("trajectory.end_dwell_s", c.trajectory.end_dwell_s);
  atMost("trajectory.end_dwell_s", c.trajectory.end_dwell_s, kLongest_s, "s");
  if (c.controller.D_g_m <= c.sensor.min_range_m || c.controller.D_g_m >= c.sensor.max_range_m)
    outOfRange("controller.D_g_m", c.controller.D_g_m,
               fmt::format("must lie inside the sensor's range window, sensor.min_range_m = {} "
                           "to sensor.max_range_m = {}",
                           c.sensor.min_range_m, c.sensor.max_range_m));
  atMost("controller.min_spread_m", c.controller.min_spread_m, 10.0, "m");
  control::PaperControllerConfig pc = c.controller;
  pc.L_m = c.sensor.length_m;
  try {
    control::validate(pc);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
  if (c.coverage.passes < 1) outOfRange("coverage.passes", c.coverage.passes, "must be at least 1");
  if (!(std::abs(c.coverage.z_step_m) <= 100.0))
    outOfRange("coverage.z_step_m", c.coverage.z_step_m, "must lie within +-100 m");
  nonNegative("coverage.raster_amplitude_m", c.coverage.raster_amplitude_m);
  atMost("coverage.raster_amplitude_m", c.coverage.raster_amplitude_m, 100.0, "m");
  positive("coverage.raster_period_s", c.coverage.raster_period_s);
  atMost("coverage.raster_period_s", c.coverage.raster_period_s, kLongest_s, "s");
  positive("map.resolution_m", c.map.resolution_m);
  atMost("map.resolution_m", c.map.resolution_m, 1.0, "m");
  positive("map.max_range_m", c.map.max_range_m);
  atMost("map.max_range_m", c.map.max_range_m, 1000.0, "m");
  // Below the stand-off the map refuses every sample the controller brings it.
  if (!(c.map.max_range_m > c.controller.D_g_m))
    outOfRange("map.max_range_m", c.map.max_range_m,
               fmt::format("must exceed controller.D_g_m = {} (a sample farther than it is "
                           "refused, and the sensor is held at D_g)",
                           c.controller.D_g_m));
  // PCL's octree asserts (and aborts) below about 1e-8 m; a tenth of a millimetre is finer than
  // any neighbourhood the map's points could fill.
  if (!(c.map.normal_radius_m >= 1e-4))
    outOfRange("map.normal_radius_m", c.map.normal_radius_m, "must be at least 1e-4 m (0.1 mm)");
  atMost("map.normal_radius_m", c.map.normal_radius_m, 10.0, "m");
  nonNegative("map.min_width_m", c.map.min_width_m);
  atMost("map.min_width_m", c.map.min_width_m, 10.0, "m");
  positive("map.max_thickness_m", c.map.max_thickness_m);
  atMost("map.max_thickness_m", c.map.max_thickness_m, 10.0, "m");
  if (!(c.map.max_view_angle_deg > 0.0 && c.map.max_view_angle_deg <= 90.0))
    outOfRange("map.max_view_angle_deg", c.map.max_view_angle_deg, "must lie in (0, 90]");
  if (c.map.min_support < 3)
    outOfRange("map.min_support", c.map.min_support, "a plane needs at least 3 points");
  if (!(c.map_control.mu > 0.0 && c.map_control.mu <= 1.0))
    outOfRange("map.mu", c.map_control.mu, "must lie in (0, 1]");
  positive("map.delta_rad", c.map_control.delta_rad);
  atMost("map.delta_rad", c.map_control.delta_rad, surfmap::kPi, "rad (a half turn per cycle)");
  nonNegative("map.max_z_shift_m", c.map_control.max_z_shift_m);
  atMost("map.max_z_shift_m", c.map_control.max_z_shift_m, 10.0, "m");
  // 0 holds the hit at its height: the map controller would follow one line however many passes
  // or however wide a raster the scenario asks for.
  if (use == Use::Run && c.mode == "map" && c.map_control.max_z_shift_m == 0.0 &&
      ((c.coverage.passes > 1 && c.coverage.z_step_m != 0.0) ||
       c.coverage.raster_amplitude_m > 0.0))
    outOfRange("map.max_z_shift_m", 0.0,
               "holds the hit at one height, so the coverage's passes or raster cannot move it: "
               "give it a positive value (or coverage.passes=1 and "
               "coverage.raster_amplitude_m=0)");
  positive("map.search_after_s", c.map_control.search_after_s);
  atMost("map.search_after_s", c.map_control.search_after_s, kLongest_s, "s");
  positive("map.search_depth_m", c.map_control.search_depth_m);
  atMost("map.search_depth_m", c.map_control.search_depth_m, 10.0, "m");
  nonNegative("map.search_sweep_m", c.map_control.search_sweep_m);
  nonNegative("map.edge_turn_rad", c.map_control.edge_turn_rad);
  atMost("map.edge_turn_rad", c.map_control.edge_turn_rad, M_PI / 2.0,
         "rad per 0.1 s (0: no turn)");
  atMost("map.search_sweep_m", c.map_control.search_sweep_m, 1.0, "m");
  nonNegative("map.max_age_s", c.map_control.max_age_s);
  atMost("map.max_age_s", c.map_control.max_age_s, kLongest_s, "s (0 takes every point)");
  if (!(c.map_control.range_gain >= 0.0 && c.map_control.range_gain <= 1.0))
    outOfRange("map.range_gain", c.map_control.range_gain, "must lie in [0, 1]");
  positive("map.register_every_s", c.registration.every_s);
  atMost("map.register_every_s", c.registration.every_s, kLongest_s, "s");
  positive("map.register_window_s", c.registration.window_s);
  atMost("map.register_window_s", c.registration.window_s, kLongest_s, "s");
  atMost("map.register_min_age_s", c.registration.min_age_s, kLongest_s, "s");
  positive("map.register_max_residual_m", c.registration.align.max_residual_m);
  atMost("map.register_max_residual_m", c.registration.align.max_residual_m, 10.0, "m");
  if (!(c.registration.align.gain > 0.0 && c.registration.align.gain <= 1.0))
    outOfRange("map.register_gain", c.registration.align.gain, "must lie in (0, 1]");
  if (!(c.registration.align.min_improvement >= 0.0 && c.registration.align.min_improvement < 1.0))
    outOfRange("map.register_min_improvement", c.registration.align.min_improvement,
               "must lie in [0, 1)");
  if (!(c.registration.min_age_s >= c.registration.window_s))
    outOfRange("map.register_min_age_s", c.registration.min_age_s,
               "must be at least map.register_window_s (the window must not align to itself)");
  try {
    (void)reconstruction::parseMethod(c.reconstruction.method);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error("reconstruction.method: " + std::string(e.what()));
  }
  for (std::size_t i = 0; i < c.reconstruction.formats.size(); ++i) {
    const std::string& f = c.reconstruction.formats[i];
    bool known = false;
    for (const char* ok : {"ply", "obj", "stl", "glb", "gltf", "off"}) known = known || f == ok;
    if (!known)
      throw std::runtime_error("reconstruction.formats: unknown format '" + f +
                               "' (available: ply, obj, stl, glb, gltf, off)");
    for (std::size_t j = 0; j < i; ++j)
      if (c.reconstruction.formats[j] == f)
        throw std::runtime_error("reconstruction.formats: '" + f + "' is listed twice");
  }
  positive("reconstruction.error_scale_m", c.reconstruction.error_scale_m);
  atMost("reconstruction.error_scale_m", c.reconstruction.error_scale_m, 10.0, "m");
  atMost("reconstruction.trim_distance_m", c.reconstruction.params.trim_distance_m, 10.0,
         "m (0: twice the point spacing)");
  try {
    reconstruction::validate(c.reconstruction.params);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
  positive("evaluation.sample_density_per_m2", c.evaluation.sample_density_per_m2);
  if (c.evaluation.sample_density_per_m2 > 1e8)
    outOfRange("evaluation.sample_density_per_m2", c.evaluation.sample_density_per_m2,
               "must be at most 1e8 per m² (0.1 mm between samples)");
  // A floor per mesh; the run scores its truth with at most 2e6 samples (measured: 2.5e7 samples
  // took 3 GB and 79 s for a 5 s run), which a floor above it would get around.
  if (c.evaluation.min_samples < 1 || c.evaluation.min_samples > 2000000)
    outOfRange("evaluation.min_samples", static_cast<double>(c.evaluation.min_samples),
               "must be from 1 to 2e6 (the most a run's truth is sampled with)");
  if (c.evaluation.thresholds_m.empty())
    throw std::runtime_error("evaluation.thresholds_mm: give at least one threshold");
  for (double tau : c.evaluation.thresholds_m) {
    positive("evaluation.thresholds_mm", tau * 1000.0);
    atMost("evaluation.thresholds_mm", tau * 1000.0, 1e4, "mm");
  }
  for (std::size_t i = 0; i < c.evaluation.thresholds_m.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (c.evaluation.thresholds_m[i] == c.evaluation.thresholds_m[j])
        outOfRange("evaluation.thresholds_mm", c.evaluation.thresholds_m[i] * 1000.0,
                   "is listed twice; give each once");
  positive("evaluation.swept_radius_m", c.evaluation.swept_radius_m);
  atMost("evaluation.swept_radius_m", c.evaluation.swept_radius_m, 10.0, "m");
  positive("evaluation.swept_min_spread_m", c.evaluation.swept_min_spread_m);
  if (c.evaluation.swept_local_hull &&
      !(c.evaluation.swept_min_spread_m < 0.5 * c.evaluation.swept_radius_m))
    outOfRange("evaluation.swept_min_spread_m", c.evaluation.swept_min_spread_m,
               fmt::format("must be below half evaluation.swept_radius_m = {} (points filling the "
                           "radius spread half of it)",
                           c.evaluation.swept_radius_m));
  if (c.evaluation.threads > 1024)
    outOfRange("evaluation.threads", c.evaluation.threads,
               "must be at most 1024 (0 uses one per processor it may use)");
  positive("rates.clock_hz", c.rates.clock_hz);
  positive("rates.fk_hz", c.rates.fk_hz);
  positive("rates.odometry_hz", c.rates.odometry_hz);
  positive("rates.log_hz", c.rates.log_hz);
  // A rate that fires less than once in the longest run is a slipped exponent; below about 6e-7 Hz
  // the clock's "divides" test could no longer tell, and its tick count overflowed an int.
  const std::pair<const char*, double> rates[] = {
      {"sensor.rate_hz", c.sensor.rate_hz},
      {"controller.rate_hz", c.controller.rate_hz},
      {"ik.rate_hz", c.ik.rate_hz},
      {"rates.fk_hz", c.rates.fk_hz},
      {"rates.odometry_hz", c.rates.odometry_hz},
      {"platform_control.rate_hz", c.platform_control.rate_hz},
      {"rates.log_hz", c.rates.log_hz}};
  const std::string seldom =
      fmt::format("must be at least 1/{:.0f} Hz (once in the longest run)", kLongest_s);
  if (c.rates.clock_hz < 1.0 / kLongest_s) outOfRange("rates.clock_hz", c.rates.clock_hz, seldom);
  for (const auto& [key, hz] : rates)
    if (hz < 1.0 / kLongest_s) outOfRange(key, hz, seldom);
  // Each rate a whole divisor of the clock's, checked here rather than when the run starts: a
  // bench case then fails before any case runs, and the message says where the rate was set.
  try {
    const control::Clock clock(c.rates.clock_hz);
    for (const auto& [key, hz] : rates) clock.divisor(hz, key);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
}

}  // namespace

std::string resolvePath(const ScenarioConfig& c, const std::string& path) {
  fs::path p(path);
  if (p.is_absolute() || c.source_path.empty()) return p.lexically_normal().string();
  return (fs::path(c.source_path).parent_path() / p).lexically_normal().string();
}

std::string toYaml(const ScenarioConfig& config) {
  ScenarioConfig c = config;
  c.object.mesh = fs::absolute(resolvePath(config, config.object.mesh)).lexically_normal().string();
  c.robot.urdf = fs::absolute(resolvePath(config, config.robot.urdf)).lexically_normal().string();
  for (std::string* path : {&c.map_initial_points, &c.map_initial_octree, &c.map_initial_swept})
    if (!path->empty())
      *path = fs::absolute(resolvePath(config, *path)).lexically_normal().string();
  YAML::Node root(YAML::NodeType::Map);
  for (auto& f : fields(c)) {
    // Walk down the dotted key, creating the nested maps in file order.
    std::vector<std::string> parts;
    std::stringstream ss(f.key);
    for (std::string part; std::getline(ss, part, '.');) parts.push_back(part);
    std::vector<YAML::Node> chain{root};
    for (size_t i = 0; i + 1 < parts.size(); ++i) chain.push_back(chain.back()[parts[i]]);
    chain.back()[parts.back()] = f.get();
  }
  YAML::Emitter out;
  out << YAML::Comment(
             "surfmap effective configuration: run it again with `surfmap run <this file>`")
      << YAML::Newline << root;
  return std::string(out.c_str()) + "\n";
}

std::string describeKeys(const ScenarioConfig& config) {
  // Paths as the run will read them, as toYaml writes them (the scenario's are relative to it).
  ScenarioConfig c = config;
  for (std::string* path : {&c.object.mesh, &c.robot.urdf, &c.map_initial_points,
                            &c.map_initial_octree, &c.map_initial_swept})
    if (!path->empty())
      *path = fs::absolute(resolvePath(config, *path)).lexically_normal().string();
  std::string out;
  for (auto& f : fields(c)) {
    YAML::Emitter value;
    value << YAML::Flow << f.get();
    out += f.key + " = " + value.c_str() + "\n";
  }
  return out;
}

std::vector<std::string> scenarioKeys() {
  ScenarioConfig c;
  std::vector<std::string> keys;
  for (const auto& f : fields(c)) keys.push_back(f.key);
  return keys;
}

}  // namespace surfmap::io
