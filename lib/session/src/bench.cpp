#include "surfmap/session/bench.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

#include "surfmap/io/nearest.hpp"
#include "surfmap/session/planner.hpp"
#include "surfmap/session/products.hpp"
#include "surfmap/session/session.hpp"

namespace surfmap::session {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

// The thresholds whose precision, recall and F-score the bench reports.
const std::vector<double> kThresholdsMm = {1.0, 2.0, 5.0};

std::string thresholdSuffix(double mm) { return fmt::format("{:g}mm", mm); }

[[noreturn]] void fail(const std::string& where, const std::string& what) {
  throw std::runtime_error(where + ": " + what);
}

// "unknown metric 'fscore_2m' (did you mean fscore_2mm? available: ...)".
std::string unknownMetric(const std::string& metric, const std::vector<std::string>& keys) {
  const std::string near = io::nearestNames(metric, keys, 2);
  return "unknown metric '" + metric + "' (" + (near.empty() ? "" : "did you mean " + near + "? ") +
         "available: " + fmt::format("{}", fmt::join(keys, ", ")) + ")";
}

std::string absolutePath(const std::string& p, const fs::path& dir) {
  const fs::path path(p);
  return (path.is_absolute() ? path : dir / path).lexically_normal().string();
}

// The built-in base scenario of a mesh case: the paper's robot and noise, as `run --mesh`.
std::string defaultBase() {
  return (fs::path(SURFMAP_SOURCE_DIR) / "datasets/scenarios/paper_barrel.yaml").string();
}

std::string scalar(const YAML::Node& n, const std::string& where) {
  if (!n.IsScalar()) fail(where, "expected a single value");
  return n.as<std::string>();
}

// A scalar or a sequence of scalars.
std::vector<YAML::Node> oneOrMany(const YAML::Node& n, const std::string& where) {
  std::vector<YAML::Node> out;
  if (n.IsScalar()) {
    out.push_back(n);
  } else if (n.IsSequence()) {
    for (const auto& e : n) {
      if (!e.IsScalar()) fail(where, "expected a value or a list of values");
      out.push_back(e);
    }
    if (out.empty()) fail(where, "the list is empty");
  } else {
    fail(where, "expected a value or a list of values");
  }
  return out;
}

double number(const YAML::Node& n, const std::string& where) {
  try {
    const double v = n.as<double>();
    if (!std::isfinite(v)) fail(where, "must be a finite number");
    return v;
  } catch (const YAML::Exception&) {
    fail(where, "expected a number, got '" + (n.IsScalar() ? n.as<std::string>() : "?") + "'");
  }
}

BenchTarget parseTarget(const YAML::Node& n, const std::string& where) {
  if (!n.IsMap()) fail(where, "a target is a mapping {metric, at_least | at_most, note}");
  BenchTarget t;
  int bounds = 0;
  std::set<std::string> seen;  // yaml-cpp keeps a key given twice, and the last would win
  for (const auto& kv : n) {
    const std::string key = kv.first.as<std::string>();
    if (!seen.insert(key).second) fail(where, "'" + key + "' is given twice; keep one");
    if (key == "metric") {
      t.metric = scalar(kv.second, where + ": metric");
    } else if (key == "at_least" || key == "at_most") {
      t.at_least = key == "at_least";
      t.value = number(kv.second, where + ": " + key);
      ++bounds;
    } else if (key == "note") {
      t.note = scalar(kv.second, where + ": note");
    } else {
      fail(where, "unknown key '" + key + "' (a target has metric, at_least or at_most, note)");
    }
  }
  if (t.metric.empty()) fail(where, "the target names no metric");
  const std::vector<std::string> keys = benchMetricKeys();
  if (std::find(keys.begin(), keys.end(), t.metric) == keys.end())
    fail(where, unknownMetric(t.metric, keys));
  if (bounds != 1) fail(where, "a target needs exactly one of at_least and at_most");
  return t;
}

BenchCase parseCase(const YAML::Node& n, const std::string& where, const fs::path& dir,
                    const std::string& suite_base) {
  if (!n.IsMap()) fail(where, "a case is a mapping");
  BenchCase c;
  c.base = suite_base;
  c.dir = dir.string();
  std::set<std::string> seen;  // mode and modes are one key, as are seed and seeds
  for (const auto& kv : n) {
    const std::string key = kv.first.as<std::string>();
    const std::string at = where + ": " + key;
    const std::string one = key == "modes" ? "mode" : key == "seeds" ? "seed" : key;
    if (!seen.insert(one).second)
      fail(where, one == key ? "'" + key + "' is given twice; keep one"
                             : "'" + one + "' and '" + key + "' are both given; keep one");
    if (key == "name") {
      c.name = scalar(kv.second, at);
    } else if (key == "scenario") {
      c.scenario = absolutePath(scalar(kv.second, at), dir);
    } else if (key == "mesh") {
      c.mesh = absolutePath(scalar(kv.second, at), dir);
    } else if (key == "base") {
      c.base = absolutePath(scalar(kv.second, at), dir);
    } else if (key == "mode" || key == "modes") {
      for (const auto& m : oneOrMany(kv.second, at)) {
        const std::string mode = m.as<std::string>();
        if (mode != "paper" && mode != "decoupled" && mode != "map")
          fail(at, "unknown controller mode '" + mode + "' (available: paper, decoupled, map)");
        if (std::find(c.modes.begin(), c.modes.end(), mode) != c.modes.end())
          fail(at, "mode '" + mode + "' is listed twice (its runs would repeat each other)");
        c.modes.push_back(mode);
      }
    } else if (key == "seed" || key == "seeds") {
      for (const auto& s : oneOrMany(kv.second, at)) {
        // Every seed `run --seed` takes, up to 2^64 - 1; read as decimal digits only, since
        // yaml-cpp would read "010" as octal 8.
        // A sign is taken, as `run --seed +3` and a scenario's `seed: +3` take it.
        const std::string given = s.Scalar();
        const std::string text = given.size() > 1 && given[0] == '+' &&
                                         std::isdigit(static_cast<unsigned char>(given[1]))
                                     ? given.substr(1)
                                     : given;
        std::uint64_t v = 0;
        const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
        if (ec == std::errc::result_out_of_range)
          fail(at, "expected a seed below 2^64, got '" + given + "'");
        if (text.empty() || ec != std::errc() || end != text.data() + text.size())
          fail(at, "expected a non-negative integer, got '" + given + "'");
        if (text.size() > 1 && text[0] == '0')
          fail(at, "expected a non-negative integer, got '" + given +
                       "' (a leading 0 reads as octal elsewhere in YAML: write it without)");
        if (std::find(c.seeds.begin(), c.seeds.end(), v) != c.seeds.end())
          fail(at,
               "seed " + std::to_string(v) + " is listed twice (its runs would repeat each other)");
        c.seeds.push_back(v);
      }
    } else if (key == "set") {
      for (const auto& s : oneOrMany(kv.second, at)) {
        const std::string a = s.as<std::string>();
        if (a.find('=') == std::string::npos || a.find('=') == 0)
          fail(at, "'" + a + "': expected key=value, as `run --set` takes");
        const std::string k = a.substr(0, a.find('='));
        // The run's label says its mode and seed: they come from the case's own keys only.
        if (k == "mode" || k == "seed")
          fail(at, "'" + a + "': give the case's " + k + " with its own key, not in set");
        c.set.push_back(a);
      }
    } else if (key == "targets") {
      if (!kv.second.IsSequence()) fail(at, "expected a list of targets");
      int i = 0;
      for (const auto& t : kv.second)
        c.targets.push_back(parseTarget(t, at + "[" + std::to_string(i++) + "]"));
    } else if (key == "tolerances") {
      if (!kv.second.IsMap()) fail(at, "expected a mapping {metric: {abs: A, rel: R}}");
      const std::vector<std::string> keys = benchMetricKeys();
      std::set<std::string> metrics;
      for (const auto& m : kv.second) {
        const std::string metric = m.first.as<std::string>();
        const std::string tat = at + ": " + metric;
        if (!metrics.insert(metric).second) fail(at, "'" + metric + "' is given twice; keep one");
        if (std::find(keys.begin(), keys.end(), metric) == keys.end())
          fail(tat, unknownMetric(metric, keys));
        if (!m.second.IsMap()) fail(tat, "expected {abs: A, rel: R}");
        Tolerance t;
        std::set<std::string> given;
        for (const auto& e : m.second) {
          const std::string k = e.first.as<std::string>();
          if (!given.insert(k).second) fail(tat, "'" + k + "' is given twice; keep one");
          if (k != "abs" && k != "rel")
            fail(tat, "unknown key '" + k + "' (a tolerance has abs and rel)");
          const double v = number(e.second, tat + ": " + k);
          if (v < 0.0) fail(tat + ": " + k, "must not be negative");
          (k == "abs" ? t.abs : t.rel) = v;
        }
        c.tolerances.emplace_back(metric, t);
      }
    } else {
      fail(where, "unknown key '" + key +
                      "' (a case has name, scenario or mesh, base, mode, seeds, set, targets, "
                      "tolerances)");
    }
  }
  if (c.scenario.empty() == c.mesh.empty())
    fail(where, "a case names exactly one of scenario and mesh");
  // A mesh case's object is its mesh: planned for it, a second one in set would be simulated.
  if (!c.mesh.empty())
    for (const std::string& a : c.set)
      if (a.substr(0, a.find('=')) == "object.mesh")
        fail(where, "'" + a + "': the case's mesh is its object; give it once, as mesh");
  if (seen.count("base") != 0 && c.mesh.empty())
    fail(where, "'base' (the scenario a mesh is planned from) applies to a mesh case only");
  if (c.name.empty()) c.name = fs::path(c.scenario.empty() ? c.mesh : c.scenario).stem().string();
  return c;
}

std::optional<double> finiteOr(double v) {
  return std::isfinite(v) ? std::optional<double>(v) : std::nullopt;
}

Json optionalJson(const std::optional<double>& v) { return v ? Json(*v) : Json(nullptr); }

// Markdown and CSV cells.
std::string cell(const std::optional<double>& v, const char* format) {
  return v ? fmt::format(fmt::runtime(format), *v) : "-";
}

}  // namespace

std::vector<std::string> benchMetricKeys() {
  std::vector<std::string> k = {"standoff_rms_mm",     "orientation_rms_deg", "map_normal_rms_deg",
                                "world_error_mean_mm", "drift_final_mm",      "map_points",
                                "accuracy_mm",         "completeness_mm",     "chamfer_l1_mm"};
  for (double mm : kThresholdsMm)
    for (const char* s : {"precision_", "recall_", "fscore_"}) k.push_back(s + thresholdSuffix(mm));
  k.push_back("vertices");
  k.push_back("faces");
  return k;
}

BenchSuite parseSuite(const std::string& yaml, const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    fail(path, std::string("not valid YAML: ") + e.what());
  }
  if (!root.IsMap()) fail(path, "a suite must be a YAML mapping with a list of cases");
  BenchSuite s;
  s.path = fs::absolute(path).lexically_normal().string();
  const fs::path dir = fs::path(s.path).parent_path();
  s.name = fs::path(path).stem().string();
  std::string base = defaultBase();
  const YAML::Node* cases = nullptr;
  std::set<std::string> seen;
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>();
    if (!seen.insert(key).second) fail(path, "'" + key + "' is given twice; keep one");
    if (key == "name") {
      s.name = scalar(kv.second, path + ": name");
    } else if (key == "description") {
      s.description = scalar(kv.second, path + ": description");
    } else if (key == "base") {
      base = absolutePath(scalar(kv.second, path + ": base"), dir);
    } else if (key == "cases") {
      cases = &kv.second;
    } else {
      fail(path, "unknown key '" + key + "' (a suite has name, description, base, cases)");
    }
  }
  // `base` may come after `cases` in the file: parse the cases once every top-level key is read.
  if (cases == nullptr) fail(path, "the suite has no cases");
  if (!cases->IsSequence() || cases->size() == 0)
    fail(path + ": cases", "expected a non-empty list of cases");
  std::set<std::string> names;
  int i = 0;
  for (const auto& n : *cases) {
    const std::string where = path + ": cases[" + std::to_string(i++) + "]";
    BenchCase c = parseCase(n, where, dir, base);
    if (!names.insert(c.name).second)
      fail(where, "duplicate case name '" + c.name + "' (give each case its own name)");
    s.cases.push_back(std::move(c));
  }
  return s;
}

BenchSuite loadSuite(const std::string& path) {
  if (!fs::exists(path)) throw std::runtime_error("suite file '" + path + "' does not exist");
  if (!fs::is_regular_file(path)) throw std::runtime_error("suite '" + path + "' is not a file");
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  if (!in) throw std::runtime_error("suite file '" + path + "' cannot be read");
  return parseSuite(text.str(), path);
}

namespace {

// The case's scenario as named (its own, or the mesh's base) with its `set` applied.
io::ScenarioConfig namedWithSet(const BenchCase& c) {
  io::ScenarioConfig cfg = io::loadScenario(c.mesh.empty() ? c.scenario : c.base);
  io::applyOverrides(cfg, c.set, c.dir, "set");
  return cfg;
}

}  // namespace

std::vector<std::string> caseInputs(const BenchCase& c) {
  std::vector<std::string> inputs;
  for (const std::string* p : {&c.scenario, &c.mesh, &c.base})
    if (!p->empty()) inputs.push_back(*p);
  if ((c.mesh.empty() ? c.scenario : c.base).empty()) return inputs;
  try {
    const io::ScenarioConfig sc = namedWithSet(c);
    for (const std::string* p : {&sc.object.mesh, &sc.robot.urdf, &sc.map_initial_points,
                                 &sc.map_initial_octree, &sc.map_initial_swept})
      if (!p->empty()) inputs.push_back(io::resolvePath(sc, *p));
  } catch (const std::exception&) {
  }
  return inputs;
}

io::ScenarioConfig caseConfig(const BenchCase& c, const std::string& mode,
                              std::optional<std::uint64_t> seed) {
  try {
    io::ScenarioConfig cfg;
    if (c.mesh.empty()) {
      cfg = io::loadScenario(c.scenario);
    } else {
      // As `surfmap run --mesh`: the overrides place the object before the plan, and win after.
      cfg = namedWithSet(c);
      io::validate(cfg);  // a bad value named, not planned with
      cfg = planForMesh(c.mesh, cfg);
    }
    if (!mode.empty()) cfg.mode = mode;
    io::applyOverrides(cfg, c.set, c.dir, "set");
    if (seed) cfg.seed = *seed;
    // The table's precision, recall and F-score columns (and targets on them) need their
    // thresholds scored, whatever else a case's evaluation.thresholds_mm asks for.
    std::vector<double>& taus = cfg.evaluation.thresholds_m;
    for (const double mm : kThresholdsMm)
      if (std::none_of(taus.begin(), taus.end(),
                       [mm](double t) { return std::abs(1e3 * t - mm) < 1e-9; }))
        taus.push_back(mm * 1e-3);
    io::validate(cfg);
    // Before any case runs, as a bad key is: a mesh named in `set` is read only when its case runs.
    const std::string mesh = io::resolvePath(cfg, cfg.object.mesh);
    if (!fs::is_regular_file(mesh))
      throw std::runtime_error("object.mesh '" + mesh + "' does not exist");
    return cfg;
  } catch (const std::exception& e) {
    throw std::runtime_error("case '" + c.name + "': " + e.what());
  }
}

std::optional<double> BenchRun::metric(const std::string& key) const {
  for (const auto& [k, v] : metrics)
    if (k == key) return v;
  return std::nullopt;
}

TargetResult checkTarget(const BenchTarget& t, std::optional<double> actual) {
  TargetResult r;
  r.target = t;
  r.actual = actual;
  if (!actual) {
    r.text =
        fmt::format("{} {} {:g}: no value: missed", t.metric, t.at_least ? ">=" : "<=", t.value);
    return r;
  }
  const double a = *actual;
  r.met = t.at_least ? a >= t.value : a <= t.value;
  r.by = std::abs(a - t.value);
  const char* op = t.at_least ? (r.met ? ">=" : "<") : (r.met ? "<=" : ">");
  r.text = fmt::format("{} {:.4g} {} {:g}: {} by {:.3g}", t.metric, a, op, t.value,
                       r.met ? "met" : "missed", r.by);
  return r;
}

namespace {

double seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

BenchRun runConfigured(const BenchCase& c, const io::ScenarioConfig& cfg) {
  BenchRun run;
  run.case_name = c.name;
  run.mode = cfg.mode;
  run.seed = cfg.seed;
  run.scenario_name = cfg.name;
  RunResult r = simulate(cfg);
  const Metrics& m = r.metrics;
  run.simulated_s = m.simulated_s;
  run.wall.simulation_s = m.wall_s;
  run.wall.real_time_factor = m.real_time_factor;

  const auto start = std::chrono::steady_clock::now();
  r.map->estimateNormals();
  const SurfaceProducts p =
      makeSurfaceProducts(*r.map, cfg, &r.truth_world, &r.swept_world, r.swept_measured);
  run.wall.evaluation_s = p.evaluation_seconds;
  run.wall.reconstruction_s = std::max(0.0, seconds(start) - p.evaluation_seconds);
  run.reconstruction_method = p.method;
  run.reconstruction_enabled = cfg.reconstruction.enabled;
  run.reconstruction_ok = p.ok;
  if (p.sample_density_lowered) run.truth_density_lowered_per_m2 = p.sample_density_per_m2;
  run.reconstruction_message = p.attempted ? p.message : "off (reconstruction.enabled is false)";

  const auto mm = [](double v) { return finiteOr(1e3 * v); };
  auto& out = run.metrics;
  out.emplace_back("standoff_rms_mm", mm(m.standoff_rms_m));
  out.emplace_back("orientation_rms_deg", finiteOr(m.orientation_rms_deg));
  // Without a single answer from the map its normal error is not a number, not zero.
  out.emplace_back("map_normal_rms_deg",
                   m.map_answers > 0 ? finiteOr(m.map_normal_rms_deg) : std::nullopt);
  out.emplace_back("world_error_mean_mm", mm(m.world_error_mean_m));
  out.emplace_back("drift_final_mm", mm(m.drift_final_m));
  out.emplace_back("map_points", static_cast<double>(m.map_points));
  const evaluation::ReconstructionMetrics* rm =
      p.evaluation && p.evaluation->swept ? &*p.evaluation->swept : nullptr;
  // A side without samples has no mean and no share (a single scan line has no truth side).
  const bool has_r = rm && rm->hasReconstructionSide(), has_g = rm && rm->hasTruthSide();
  out.emplace_back("accuracy_mm", has_r ? mm(rm->accuracy_m) : std::nullopt);
  out.emplace_back("completeness_mm", has_g ? mm(rm->completeness_m) : std::nullopt);
  out.emplace_back("chamfer_l1_mm", has_r && has_g ? mm(rm->chamfer_l1_m) : std::nullopt);
  for (double tau : kThresholdsMm) {
    const evaluation::ThresholdScore* score = nullptr;
    if (rm)
      for (const auto& s : rm->scores)
        if (std::abs(1e3 * s.tau_m - tau) < 1e-9) score = &s;
    const std::string suffix = thresholdSuffix(tau);
    out.emplace_back("precision_" + suffix,
                     score && has_r ? finiteOr(score->precision) : std::nullopt);
    out.emplace_back("recall_" + suffix, score && has_g ? finiteOr(score->recall) : std::nullopt);
    out.emplace_back("fscore_" + suffix,
                     score && has_r && has_g ? finiteOr(score->fscore) : std::nullopt);
  }
  out.emplace_back("vertices",
                   p.ok ? std::optional<double>(p.result.mesh.vertices.size()) : std::nullopt);
  out.emplace_back("faces",
                   p.ok ? std::optional<double>(p.result.mesh.faces.size()) : std::nullopt);
  for (const BenchTarget& t : c.targets)
    run.targets.push_back(checkTarget(t, run.metric(t.metric)));
  run.tolerances = c.tolerances;
  return run;
}

// The row of a run that could not go: named, every value missing, every target missed.
BenchRun failedRun(const BenchCase& c, const io::ScenarioConfig& cfg, const std::string& why) {
  BenchRun run;
  run.case_name = c.name;
  run.mode = cfg.mode;
  run.seed = cfg.seed;
  run.scenario_name = cfg.name;
  run.error = why.empty() ? "failed without a reason given" : why;
  run.reconstruction_method = cfg.reconstruction.method;
  run.reconstruction_enabled = cfg.reconstruction.enabled;
  run.reconstruction_message = "not attempted: the run failed";
  for (const std::string& k : benchMetricKeys()) run.metrics.emplace_back(k, std::nullopt);
  for (const BenchTarget& t : c.targets) run.targets.push_back(checkTarget(t, std::nullopt));
  run.tolerances = c.tolerances;
  return run;
}

}  // namespace

BenchRun runCase(const BenchCase& c, const std::string& mode, std::optional<std::uint64_t> seed) {
  const io::ScenarioConfig cfg = caseConfig(c, mode, seed);
  try {
    return runConfigured(c, cfg);
  } catch (const std::exception& e) {
    throw std::runtime_error("case '" + c.name + "' (" + cfg.mode + ", seed " +
                             std::to_string(cfg.seed) + "): " + e.what());
  }
}

BenchResult runSuite(const BenchSuite& suite, const BenchProgress& progress) {
  const auto start = std::chrono::steady_clock::now();
  // Every configuration first: a bad scenario, key or mesh fails before any simulation.
  std::vector<std::pair<const BenchCase*, io::ScenarioConfig>> planned;
  for (const BenchCase& c : suite.cases) {
    const std::vector<std::string> modes = c.modes.empty() ? std::vector<std::string>{""} : c.modes;
    for (const std::string& mode : modes) {
      if (c.seeds.empty()) planned.emplace_back(&c, caseConfig(c, mode, std::nullopt));
      for (std::uint64_t seed : c.seeds) planned.emplace_back(&c, caseConfig(c, mode, seed));
    }
  }
  BenchResult result;
  result.suite_name = suite.name;
  result.suite_description = suite.description;
  result.cases = static_cast<int>(suite.cases.size());
  const int total = static_cast<int>(planned.size());
  for (int i = 0; i < total; ++i) {
    const auto& [c, cfg] = planned[static_cast<std::size_t>(i)];
    if (progress) progress(i, total, fmt::format("{} {} seed {}", c->name, cfg.mode, cfg.seed));
    try {
      result.runs.push_back(runConfigured(*c, cfg));
    } catch (const std::exception& e) {
      result.runs.push_back(failedRun(*c, cfg, e.what()));
      ++result.runs_failed;
    }
    for (const TargetResult& t : result.runs.back().targets)
      (t.met ? result.targets_met : result.targets_missed)++;
  }
  result.wall_s = seconds(start);
  return result;
}

}  // namespace surfmap::session

namespace surfmap::session {
namespace {

std::string runLabel(const BenchRun& r) {
  return fmt::format("{} {} seed {}", r.case_name, r.mode, r.seed);
}

}  // namespace

std::string benchMarkdown(const BenchResult& res) {
  std::string s = fmt::format("# surfmap bench: {}\n\n", res.suite_name);
  if (!res.suite_description.empty()) s += res.suite_description + "\n\n";
  s += "| case | mode | seed | simulated s | stand-off RMS mm | orientation RMS deg | map normal "
       "RMS deg | world error mm | drift mm | points | accuracy mm | completeness mm | "
       "Chamfer-L1 mm | F@1mm | F@2mm | F@5mm | vertices | faces | simulation s | "
       "reconstruction s | evaluation s | real time x |\n";
  s += "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
       "---:|---:|---:|---:|\n";
  for (const BenchRun& r : res.runs) {
    // A '|' in a case's name would end its table cell: escaped, as Markdown tables want it.
    std::string name;
    for (const char ch : r.case_name) name += ch == '|' ? std::string("\\|") : std::string(1, ch);
    const bool went = r.error.empty();  // a failed run measured nothing, its times included
    s += fmt::format("| {} | {} | {} | {} ", name, r.mode, r.seed,
                     went ? fmt::format("{:.1f}", r.simulated_s) : "-");
    for (const char* k : {"standoff_rms_mm", "orientation_rms_deg", "map_normal_rms_deg",
                          "world_error_mean_mm", "drift_final_mm"})
      s += "| " + cell(r.metric(k), "{:.2f}") + " ";
    s += "| " + cell(r.metric("map_points"), "{:.0f}") + " ";
    for (const char* k : {"accuracy_mm", "completeness_mm", "chamfer_l1_mm"})
      s += "| " + cell(r.metric(k), "{:.3f}") + " ";
    for (const char* k : {"fscore_1mm", "fscore_2mm", "fscore_5mm"})
      s += "| " + cell(r.metric(k), "{:.3f}") + " ";
    for (const char* k : {"vertices", "faces"}) s += "| " + cell(r.metric(k), "{:.0f}") + " ";
    if (went)
      s += fmt::format("| {:.2f} | {:.2f} | {:.2f} | {:.0f} |\n", r.wall.simulation_s,
                       r.wall.reconstruction_s, r.wall.evaluation_s, r.wall.real_time_factor);
    else
      s += "| - | - | - | - |\n";
  }
  // A run with the reconstruction off has no mesh on purpose: only a failure is a note.
  std::string notes;
  for (const BenchRun& r : res.runs)
    if (r.error.empty() && r.reconstruction_enabled && !r.reconstruction_ok)
      notes += fmt::format("- {}: reconstruction ({}) gave no mesh: {}\n", runLabel(r),
                           r.reconstruction_method, r.reconstruction_message);
  // Scored more coarsely than the case asks (a large object): its figures are not those of the
  // case's density, and a reader comparing runs should know.
  std::string coarse;
  for (const BenchRun& r : res.runs)
    if (r.truth_density_lowered_per_m2)
      coarse += fmt::format(
          "- {}: the truth sampled at {:.0f} per m², lowered from "
          "evaluation.sample_density_per_m2 for a truth that large\n",
          runLabel(r), *r.truth_density_lowered_per_m2);
  s += fmt::format(
      "\nLengths in mm, angles in degrees. Reconstruction metrics (accuracy to F-scores) are those "
      "of the swept region: the truth the beam scanned. `-`: no value: no mesh (the "
      "reconstruction is off{}), no truth swept (a single scan line has no completeness or "
      "recall), or no answer from the map (no map normal error). Wall times are not "
      "deterministic; everything else is a function of the suite and its seeds.\n",
      notes.empty() ? "" : ", or failed: see Reconstruction below");
  if (!notes.empty()) s += "\n## Reconstruction\n\n" + notes;
  if (!coarse.empty()) s += "\n## Truth sampled coarsely\n\n" + coarse;
  std::string failed;
  for (const BenchRun& r : res.runs)
    if (!r.error.empty()) failed += fmt::format("- {}: {}\n", runLabel(r), r.error);
  if (!failed.empty()) s += "\n## Failed runs\n\n" + failed;
  std::string targets;
  for (const BenchRun& r : res.runs)
    for (const TargetResult& t : r.targets)
      targets += fmt::format("- {}: {}{}\n", runLabel(r), t.text,
                             t.target.note.empty() ? "" : " (" + t.target.note + ")");
  if (!targets.empty()) s += "\n## Targets\n\n" + targets;
  s += fmt::format(
      "\n## Totals\n\n{} cases, {} runs{} in {:.1f} s wall; targets: {} met, {} missed\n",
      res.cases, res.runs.size(),
      res.runs_failed > 0 ? fmt::format(" ({} failed)", res.runs_failed) : "", res.wall_s,
      res.targets_met, res.targets_missed);
  return s;
}

namespace {
// A text field as RFC 4180 has it: quoted, inner quotes doubled, when it holds , " or a newline.
std::string csvText(const std::string& v) {
  if (v.find_first_of(",\"\n\r") == std::string::npos) return v;
  std::string q = "\"";
  for (char c : v) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}
}  // namespace

std::string benchCsv(const BenchResult& res) {
  std::string s = "case,mode,seed,scenario,simulated_s,reconstruction_method,reconstruction_ok";
  for (const std::string& k : benchMetricKeys()) s += "," + k;
  s += ",targets_met,targets_missed,error,simulation_wall_s,reconstruction_wall_s,"
       "evaluation_wall_s,real_time_factor\n";
  for (const BenchRun& r : res.runs) {
    // A failed run measured nothing, its times included: empty cells.
    const bool went = r.error.empty();
    const auto measured = [went](double v) { return went ? fmt::format("{}", v) : std::string(); };
    s += fmt::format("{},{},{},{},{},{},{}", csvText(r.case_name), csvText(r.mode), r.seed,
                     csvText(r.scenario_name), measured(r.simulated_s),
                     csvText(r.reconstruction_method), r.reconstruction_ok ? 1 : 0);
    for (const auto& [k, v] : r.metrics) s += "," + (v ? fmt::format("{}", *v) : std::string());
    int met = 0;
    for (const TargetResult& t : r.targets) met += t.met ? 1 : 0;
    s += fmt::format(",{},{},{},{},{},{},{}\n", met, static_cast<int>(r.targets.size()) - met,
                     csvText(r.error), measured(r.wall.simulation_s),
                     measured(r.wall.reconstruction_s), measured(r.wall.evaluation_s),
                     measured(r.wall.real_time_factor));
  }
  return s;
}

std::string benchJson(const BenchResult& res, bool with_wall) {
  Json j;
  j["suite"] = res.suite_name;
  j["description"] = res.suite_description;
  j["units"] =
      "lengths in mm, angles in degrees; reconstruction metrics in the swept region; null: no "
      "value";
  Json runs = Json::array();
  for (const BenchRun& r : res.runs) {
    Json run;
    run["case"] = r.case_name;
    run["mode"] = r.mode;
    run["seed"] = r.seed;
    run["scenario"] = r.scenario_name;
    const bool went = r.error.empty();  // a failed run measured nothing: null
    run["simulated_s"] = went ? Json(r.simulated_s) : Json();
    run["reconstruction"] = {{"method", r.reconstruction_method},
                             {"enabled", r.reconstruction_enabled},
                             {"ok", r.reconstruction_ok},
                             {"message", r.reconstruction_message}};
    if (r.truth_density_lowered_per_m2)
      run["reconstruction"]["truth_density_lowered_per_m2"] = *r.truth_density_lowered_per_m2;
    Json metrics = Json::object();
    for (const auto& [k, v] : r.metrics) metrics[k] = optionalJson(v);
    run["metrics"] = metrics;
    Json targets = Json::array();
    for (const TargetResult& t : r.targets)
      targets.push_back({{"metric", t.target.metric},
                         {"bound", t.target.at_least ? "at_least" : "at_most"},
                         {"value", t.target.value},
                         {"actual", optionalJson(t.actual)},
                         {"met", t.met},
                         {"by", t.by},
                         {"text", t.text},
                         {"note", t.target.note}});
    run["targets"] = targets;
    if (!r.error.empty()) run["error"] = r.error;
    if (with_wall && !went) run["wall"] = Json();
    if (with_wall && went)
      run["wall"] = {{"simulation_s", r.wall.simulation_s},
                     {"reconstruction_s", r.wall.reconstruction_s},
                     {"evaluation_s", r.wall.evaluation_s},
                     {"real_time_factor", r.wall.real_time_factor}};
    runs.push_back(run);
  }
  j["runs"] = runs;
  Json totals = {{"cases", res.cases},
                 {"runs", res.runs.size()},
                 {"targets_met", res.targets_met},
                 {"targets_missed", res.targets_missed},
                 {"runs_failed", res.runs_failed}};
  if (with_wall) totals["wall_s"] = res.wall_s;
  j["totals"] = totals;
  return j.dump(2) + "\n";
}

void writeBench(const BenchResult& result, const io::RunFolder& folder) {
  folder.write("bench.md", benchMarkdown(result));
  folder.write("bench.csv", benchCsv(result));
  folder.write("bench.json", benchJson(result));
}

Tolerance defaultTolerance(const std::string& metric) {
  // Wide enough for a change in the last digits (a compiler, a library's rounding) to pass,
  // narrow enough that a real regression fails: a stand-off or error 25 % larger, an F-score,
  // precision or recall 0.01 lower, a tenth of the mesh gone.
  // At 1 mm the shares move by up to 0.02 between processes on a noisy scan (CGAL's advancing
  // front breaks ties by handle address, so the address layout can swap faces): 0.03 there.
  const bool share = metric.rfind("fscore_", 0) == 0 || metric.rfind("precision_", 0) == 0 ||
                     metric.rfind("recall_", 0) == 0;
  if (share)
    return {metric.size() > 4 && metric.substr(metric.size() - 4) == "_1mm" ? 0.03 : 0.01, 0.0};
  if (metric == "standoff_rms_mm") return {0.05, 0.25};
  if (metric == "orientation_rms_deg") return {0.1, 0.25};
  if (metric == "map_normal_rms_deg") return {0.2, 0.25};
  if (metric == "world_error_mean_mm") return {0.1, 0.2};
  if (metric == "drift_final_mm") return {2.0, 0.25};
  if (metric == "map_points") return {5.0, 0.02};
  if (metric == "accuracy_mm" || metric == "completeness_mm" || metric == "chamfer_l1_mm")
    return {0.02, 0.2};
  if (metric == "vertices" || metric == "faces") return {10.0, 0.1};
  return {0.0, 0.1};
}

std::string referenceJson(const BenchResult& res) {
  Json j;
  j["suite"] = res.suite_name;
  j["about"] =
      "Reference result of `surfmap bench`: each run's metrics (lengths in mm, angles in "
      "degrees, reconstruction in the swept region; null: no value). tests/test_bench.cpp and "
      "`surfmap bench --reference` require |value - reference| <= max(abs, rel * |reference|) "
      "per metric (a run's own tolerances first: its case's in the suite). Refresh with `surfmap "
      "bench SUITE --save-reference FILE` (Release build) after "
      "a change that is meant to move the numbers, and say why in the commit.";
  Json tol;
  for (const std::string& k : benchMetricKeys()) {
    const Tolerance t = defaultTolerance(k);
    tol[k] = {{"abs", t.abs}, {"rel", t.rel}};
  }
  j["tolerances"] = tol;
  Json runs = Json::array();
  for (const BenchRun& r : res.runs) {
    Json metrics = Json::object();
    for (const auto& [k, v] : r.metrics) metrics[k] = optionalJson(v);
    Json run = {{"case", r.case_name},
                {"mode", r.mode},
                {"seed", r.seed},
                {"reconstruction_ok", r.reconstruction_ok},
                {"metrics", metrics}};
    if (!r.tolerances.empty()) {
      Json t;
      for (const auto& [k, v] : r.tolerances) t[k] = {{"abs", v.abs}, {"rel", v.rel}};
      run["tolerances"] = t;  // the case's own, ahead of the suite-wide ones
    }
    runs.push_back(run);
  }
  j["runs"] = runs;
  return j.dump(2) + "\n";
}

namespace {

Json parseReference(const std::string& text) {
  Json ref;
  try {
    ref = Json::parse(text);
  } catch (const Json::exception& e) {
    throw std::runtime_error(std::string("the reference is not valid JSON: ") + e.what());
  }
  if (!ref.is_object() || !ref.contains("runs") || !ref["runs"].is_array() ||
      !ref.contains("tolerances") || !ref["tolerances"].is_object())
    throw std::runtime_error("the reference has no 'runs' list or no 'tolerances'");
  if (ref.contains("suite") && !ref["suite"].is_string())
    throw std::runtime_error("the reference's 'suite' is not a name");
  // Every value compareWithReference reads, with its type, so that a reference that is not one is
  // refused before the first run, not after the last.
  const auto tolerances = [](const Json& t, const std::string& where) {
    if (!t.is_object()) throw std::runtime_error("the reference's " + where + " is not a mapping");
    for (const auto& [key, v] : t.items())
      if (!v.is_object() || !v.contains("abs") || !v["abs"].is_number() || !v.contains("rel") ||
          !v["rel"].is_number())
        throw std::runtime_error("the reference's " + where + " '" + key +
                                 "' has no numbers 'abs' and 'rel'");
  };
  tolerances(ref["tolerances"], "tolerance");
  for (std::size_t i = 0; i < ref["runs"].size(); ++i) {
    const Json& r = ref["runs"][i];
    const std::string where = "run " + std::to_string(i + 1);
    const auto bad = [&where](const char* what) {
      return std::runtime_error("the reference's " + where + " " + what);
    };
    if (!r.is_object()) throw bad("is not a mapping");
    if (!r.contains("case") || !r["case"].is_string() || !r.contains("mode") ||
        !r["mode"].is_string())
      throw bad("has no 'case' or 'mode' name");
    if (!r.contains("seed") || !r["seed"].is_number_unsigned()) throw bad("has no whole 'seed'");
    if (!r.contains("reconstruction_ok") || !r["reconstruction_ok"].is_boolean())
      throw bad("has no true/false 'reconstruction_ok'");
    if (!r.contains("metrics") || !r["metrics"].is_object()) throw bad("has no 'metrics'");
    for (const auto& [key, v] : r["metrics"].items())
      if (!v.is_number() && !v.is_null())
        throw bad(("metric '" + key + "' is neither a number nor null").c_str());
    if (r.contains("tolerances")) tolerances(r["tolerances"], where + " tolerance");
  }
  return ref;
}

}  // namespace

std::string referenceSuite(const std::string& text) {
  const Json ref = parseReference(text);
  return ref.contains("suite") ? ref["suite"].get<std::string>() : std::string();
}

std::string ReferenceComparison::summary() const {
  std::vector<std::string> parts;
  const auto add = [&parts](int n, const char* what) {
    if (n > 0) parts.push_back(fmt::format("{} {}", n, what));
  };
  add(outside, "value(s) outside the tolerance");
  add(one_sided, "value(s) or mesh(es) on one side only");
  add(missing, "run(s) missing from the reference");
  add(no_tolerance, "value(s) without a tolerance in the reference");
  add(not_run, "run(s) of the reference not run");
  add(failed, "run(s) failed");
  return fmt::format("{}", fmt::join(parts, ", "));
}

std::vector<std::string> compareToReference(const BenchResult& res, const std::string& text) {
  return compareWithReference(res, text).lines;
}

ReferenceComparison compareWithReference(const BenchResult& res, const std::string& text) {
  const Json ref = parseReference(text);
  ReferenceComparison cmp;
  std::vector<std::string>& out = cmp.lines;
  std::set<std::string> seen;
  try {
    for (const Json& rr : ref["runs"]) {
      const std::string label =
          fmt::format("{} {} seed {}", rr.at("case").get<std::string>(),
                      rr.at("mode").get<std::string>(), rr.at("seed").get<std::uint64_t>());
      seen.insert(label);
      const BenchRun* run = nullptr;
      for (const BenchRun& r : res.runs)
        if (runLabel(r) == label) run = &r;
      if (run == nullptr) {
        out.push_back(label + ": in the reference but not run");
        ++cmp.not_run;
        continue;
      }
      if (!run->error.empty()) {
        out.push_back(label + ": failed: " + run->error);
        ++cmp.failed;
        continue;
      }
      if (rr.at("reconstruction_ok").get<bool>() != run->reconstruction_ok) {
        ++cmp.one_sided;
        out.push_back(fmt::format("{}: reconstruction {} (reference: {}): {}", label,
                                  run->reconstruction_ok ? "succeeded" : "failed",
                                  run->reconstruction_ok ? "failed" : "succeeded",
                                  run->reconstruction_message));
      }
      for (const auto& [key, value] : rr.at("metrics").items()) {
        const std::optional<double> now = run->metric(key);
        if (value.is_null() != !now.has_value()) {
          ++cmp.one_sided;
          out.push_back(fmt::format(
              "{}: {} is {} (reference: {})", label, key,
              now ? fmt::format("{:.6g}", *now) : "no value",
              value.is_null() ? "no value" : fmt::format("{:.6g}", value.get<double>())));
          continue;
        }
        if (value.is_null()) continue;
        const bool own = rr.contains("tolerances") && rr["tolerances"].contains(key);
        if (!own && !ref["tolerances"].contains(key)) {
          ++cmp.no_tolerance;
          out.push_back(fmt::format("{}: {}: the reference states no tolerance", label, key));
          continue;
        }
        const Json& t = own ? rr["tolerances"][key] : ref["tolerances"][key];
        const double r = value.get<double>();
        const double allowed =
            std::max(t.at("abs").get<double>(), t.at("rel").get<double>() * std::abs(r));
        const double d = *now - r;
        if (!(std::abs(d) <= allowed)) {
          ++cmp.outside;
          out.push_back(
              fmt::format("{}: {} {:.6g}, reference {:.6g}: off by {:+.3g}, tolerance "
                          "{:.3g}",
                          label, key, *now, r, d, allowed));
        }
      }
    }
  } catch (const Json::exception& e) {
    throw std::runtime_error(std::string("the reference is malformed: ") + e.what());
  }
  for (const BenchRun& r : res.runs)
    if (seen.count(runLabel(r)) == 0) {
      ++cmp.missing;
      out.push_back(runLabel(r) + ": not in the reference (refresh it)");
    }
  return cmp;
}

}  // namespace surfmap::session
