// `surfmap bench`: a suite of sessions (scenario or mesh x controller mode x seed), each
// simulated, reconstructed and scored against its truth, tabulated with targets and totals, and
// compared with a committed reference result.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "surfmap/io/run_folder.hpp"
#include "surfmap/io/scenario.hpp"

namespace surfmap::session {

// A bound on one metric of a run: `metric >= value` (at_least) or `metric <= value` (at_most).
struct BenchTarget {
  std::string metric;  // a key of BenchRun::metrics, e.g. fscore_2mm, chamfer_l1_mm
  bool at_least = true;
  double value = 0.0;
  std::string note;  // optional: why the target is what it is, or why it is missed
};

// How far a metric may move from its reference: |x - ref| <= max(abs, rel * |ref|).
struct Tolerance {
  double abs = 0.0, rel = 0.0;
};

// One case of a suite: a scenario file or a mesh (planned as `surfmap run --mesh` plans it, from
// `base`), run under each mode and seed, with `--set`-style overrides applied last.
struct BenchCase {
  std::string name;
  std::string scenario;  // absolute path, or empty when `mesh` is given
  std::string mesh;      // absolute path, or empty
  std::string base;      // the scenario a mesh is planned from (absolute; default paper_barrel)
  std::vector<std::string> modes;    // paper | map; empty: the scenario's (or plan's) own mode
  std::vector<std::uint64_t> seeds;  // empty: the scenario's seed
  std::vector<std::string> set;      // key=value, as `surfmap run --set`
  std::string dir;                   // the suite's folder: what relative paths in `set` are in
  std::vector<BenchTarget> targets;  // checked on every run of the case
  // Per-metric tolerances for this case's runs in a reference, where they must differ from
  // defaultTolerance (e.g. a reconstruction that moves more between runs than most).
  std::vector<std::pair<std::string, Tolerance>> tolerances;
};

struct BenchSuite {
  std::string name;
  std::string description;
  std::string path;  // the suite file (absolute)
  std::vector<BenchCase> cases;
};

// Reads a suite file. Relative paths in it are relative to the file. Throws std::runtime_error
// naming the file (and the case and key) for a missing or malformed file, an unknown key, a
// value of the wrong type, a case with neither or both of scenario and mesh, an unknown mode,
// a duplicate case name, or a target on an unknown metric.
BenchSuite loadSuite(const std::string& path);
// The same from YAML text; `path` names it in messages and anchors relative paths.
BenchSuite parseSuite(const std::string& yaml, const std::string& path);

// One run's scenario: the case's scenario (or its mesh planned from `base`), then the mode (empty:
// the scenario's own), the overrides and the seed (nullopt: the scenario's own); validated.
// Throws std::runtime_error prefixed with the case's name.
io::ScenarioConfig caseConfig(const BenchCase& c, const std::string& mode,
                              std::optional<std::uint64_t> seed);
// The files a case reads, which its outputs must not replace: its scenario, mesh and base, and
// what the scenario names in turn with the case's `set` applied as caseConfig applies it (the
// mesh, the robot, a starting map). Not planned: a scenario that does not load gives only the
// case's own paths, its error left to the run that reads it. Paths as the suite and the scenario
// resolve them; empty ones left out.
std::vector<std::string> caseInputs(const BenchCase& c);

// Every metric key a run reports (and a target may name), in table order; lengths in mm, angles
// in degrees. Reconstruction metrics are those of the swept region.
std::vector<std::string> benchMetricKeys();

// A target checked against a measured value (nullopt: the run has no such value, e.g. the
// reconstruction failed).
struct TargetResult {
  BenchTarget target;
  std::optional<double> actual;
  bool met = false;
  double by = 0.0;   // distance from the bound: margin when met, shortfall when missed (>= 0)
  std::string text;  // e.g. "fscore_2mm 0.912 < 0.95: missed by 0.038"
};
TargetResult checkTarget(const BenchTarget& target, std::optional<double> actual);

// Wall times: not deterministic, so kept apart from everything that is compared.
struct BenchWall {
  double simulation_s = 0.0, reconstruction_s = 0.0, evaluation_s = 0.0;
  double real_time_factor = 0.0;  // simulated seconds per wall second of the simulation
};

struct BenchRun {
  std::string case_name, mode, scenario_name;
  std::uint64_t seed = 0;
  double simulated_s = 0.0;
  std::string reconstruction_method;
  bool reconstruction_enabled = true;  // the run's reconstruction.enabled
  bool reconstruction_ok = false;
  std::string reconstruction_message;  // why not ok, or the method's notes
  // Where the run's truth was too large for the scenario's evaluation.sample_density_per_m2
  // (SurfaceProducts::sample_density_lowered): the density it was scored at; nullopt otherwise.
  std::optional<double> truth_density_lowered_per_m2;
  // benchMetricKeys() order; nullopt where the run has no value (no mesh, no map answer).
  std::vector<std::pair<std::string, std::optional<double>>> metrics;
  std::vector<TargetResult> targets;
  std::vector<std::pair<std::string, Tolerance>> tolerances;  // the case's, for referenceJson
  BenchWall wall;
  // Why the run could not go (runSuite: a surface the sensor never sees, an object out of reach);
  // empty for a run that went. A failed run has no metric values and misses its targets.
  std::string error;

  std::optional<double> metric(const std::string& key) const;
};

struct BenchResult {
  std::string suite_name, suite_description;
  int cases = 0;
  std::vector<BenchRun> runs;
  int targets_met = 0, targets_missed = 0;
  int runs_failed = 0;  // runs with an error (BenchRun::error)
  double wall_s = 0.0;  // the whole suite
};

// Called before each run (index from 0, of `total`) with its label, e.g. "box paper seed 1".
using BenchProgress = std::function<void(int index, int total, const std::string& label)>;

// Runs one case's mode and seed: simulate, estimate normals, reconstruct, score, check targets.
BenchRun runCase(const BenchCase& c, const std::string& mode, std::optional<std::uint64_t> seed);

// Runs every case x mode x seed. Every run's configuration is built and validated before the
// first simulation, so a bad case fails before any time is spent (std::runtime_error naming
// it). A run that cannot go once started (e.g. a surface the sensor never sees) is kept as a
// failed run (BenchRun::error, counted in runs_failed) and the others still run: an hour's suite
// is not lost to its last case.
BenchResult runSuite(const BenchSuite& suite, const BenchProgress& progress = {});

// The outputs. Everything but the wall times is a function of the suite and its seeds only:
// with with_wall = false, bench.json holds no wall time and is byte-identical across runs.
std::string benchMarkdown(const BenchResult& result);
std::string benchCsv(const BenchResult& result);  // wall-time columns last
std::string benchJson(const BenchResult& result, bool with_wall = true);

// Writes bench.md, bench.csv and bench.json into the folder (the caller commits it, so a suite
// that fails leaves nothing).
void writeBench(const BenchResult& result, const io::RunFolder& folder);

// The reference result: every run's metrics and the tolerances they are held to, as JSON.
std::string referenceJson(const BenchResult& result);

// The tolerance written into a new reference for each metric (referenceJson).
Tolerance defaultTolerance(const std::string& metric);

// Compares a result with a reference (referenceJson text; its tolerances apply). Returns one
// line per violation: a reference run that is missing, a metric outside its tolerance, a value
// that appeared or vanished. Empty: within the reference. Throws std::runtime_error for a
// reference that is not valid JSON or lacks runs or tolerances.
std::vector<std::string> compareToReference(const BenchResult& result,
                                            const std::string& reference_json);

// compareToReference's lines, counted by what they say.
struct ReferenceComparison {
  std::vector<std::string> lines;
  int outside = 0;       // a value outside its tolerance
  int one_sided = 0;     // a value or a mesh that one of the run and the reference has
  int missing = 0;       // a run the reference does not hold (a new case, mode or seed)
  int no_tolerance = 0;  // a value the reference states no tolerance for
  int not_run = 0;       // a run of the reference that this result lacks
  int failed = 0;        // a run of the reference that failed this time (BenchRun::error)
  // The counts that are not zero, e.g. "2 value(s) outside the tolerance, 60 run(s) missing from
  // the reference"; empty when there are none.
  std::string summary() const;
};
ReferenceComparison compareWithReference(const BenchResult& result,
                                         const std::string& reference_json);

// The suite a reference was saved from (its "suite"; empty when it names none). Throws as
// compareToReference does for text that is not a reference, so that a command can refuse a
// reference before its runs.
std::string referenceSuite(const std::string& reference_json);

}  // namespace surfmap::session
