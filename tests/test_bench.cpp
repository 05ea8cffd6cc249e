// surfmap bench: the suite parser's errors, target reporting and the reference comparison on
// hand-made numbers; the short suite against its committed reference (so accuracy regressions
// fail CI); the simulation's determinism; and the command through the executable.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

#include "run_surfmap.hpp"
#include "scratch.hpp"
#include "surfmap/session/bench.hpp"

namespace fs = std::filesystem;
using namespace surfmap;
using session::BenchResult;
using session::BenchRun;
using session::BenchTarget;

namespace {

const fs::path kSource = SURFMAP_SOURCE_DIR;
const std::string kSuiteName = (kSource / "datasets/bench/mine.yaml").string();

std::string readFile(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The message runSuite throws for the suite, which must come before any case has run.
std::string errorBeforeAnyRun(const session::BenchSuite& s) {
  int runs = 0;
  std::string message;
  try {
    session::runSuite(s, [&runs](int, int, const std::string&) { ++runs; });
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    message = e.what();
  }
  EXPECT_EQ(runs, 0);
  return message;
}

// The message parseSuite throws for the text (empty when it parses).
std::string suiteError(const std::string& yaml) {
  try {
    session::parseSuite(yaml, kSuiteName);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return {};
}

#define EXPECT_CONTAINS(haystack, needle) \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) << (haystack)

const char* kCase = "cases:\n  - {name: a, scenario: ../scenarios/box.yaml, mode: paper}\n";

// A run with the given metrics, all other keys without a value.
BenchRun handMadeRun(const std::string& name,
                     const std::vector<std::pair<std::string, double>>& values) {
  BenchRun r;
  r.case_name = name;
  r.mode = "map";
  r.seed = 1;
  r.reconstruction_ok = true;
  for (const std::string& k : session::benchMetricKeys()) {
    std::optional<double> v;
    for (const auto& [key, value] : values)
      if (key == k) v = value;
    r.metrics.emplace_back(k, v);
  }
  return r;
}

using surfmap_test::Result;
using surfmap_test::runSurfmap;

fs::path scratch(const std::string& name) {
  const std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
  return surfmap_test::scratchDir(test + "_" + name);
}

}  // namespace

// ---- the suite file

TEST(BenchSuite, ParsesCasesWithPathsRelativeToTheFile) {
  const session::BenchSuite s = session::parseSuite(
      "name: mine\n"
      "cases:\n"
      "  - name: a\n"
      "    scenario: ../scenarios/box.yaml\n"
      "    modes: [paper, map]\n"
      "    seeds: [1, 7]\n"
      "    set: [duration_s=3]\n"
      "    targets:\n"
      "      - {metric: fscore_2mm, at_least: 0.95, note: issue 4}\n"
      "      - {metric: chamfer_l1_mm, at_most: 1.0}\n"
      "    tolerances: {fscore_1mm: {abs: 0.04}, faces: {rel: 0.2, abs: 3}}\n"
      "  - mesh: /abs/sphere.ply\n"
      "    mode: map\n"
      "    seed: 3\n",
      kSuiteName);
  EXPECT_EQ(s.name, "mine");
  ASSERT_EQ(s.cases.size(), 2u);
  const session::BenchCase& a = s.cases[0];
  EXPECT_EQ(a.scenario, (kSource / "datasets/scenarios/box.yaml").string());
  EXPECT_EQ(a.modes, (std::vector<std::string>{"paper", "map"}));
  EXPECT_EQ(a.seeds, (std::vector<std::uint64_t>{1, 7}));
  EXPECT_EQ(a.set, (std::vector<std::string>{"duration_s=3"}));
  ASSERT_EQ(a.targets.size(), 2u);
  EXPECT_EQ(a.targets[0].metric, "fscore_2mm");
  EXPECT_TRUE(a.targets[0].at_least);
  EXPECT_DOUBLE_EQ(a.targets[0].value, 0.95);
  EXPECT_EQ(a.targets[0].note, "issue 4");
  EXPECT_FALSE(a.targets[1].at_least);
  ASSERT_EQ(a.tolerances.size(), 2u);
  EXPECT_EQ(a.tolerances[0].first, "fscore_1mm");
  EXPECT_DOUBLE_EQ(a.tolerances[0].second.abs, 0.04);
  EXPECT_DOUBLE_EQ(a.tolerances[0].second.rel, 0.0);
  EXPECT_DOUBLE_EQ(a.tolerances[1].second.rel, 0.2);
  // A case without a name is named after its mesh; the default base is paper_barrel.
  EXPECT_EQ(s.cases[1].name, "sphere");
  EXPECT_EQ(s.cases[1].mesh, "/abs/sphere.ply");
  EXPECT_EQ(s.cases[1].base, (kSource / "datasets/scenarios/paper_barrel.yaml").string());
  EXPECT_EQ(s.cases[1].seeds, (std::vector<std::uint64_t>{3}));
}

TEST(BenchSuite, UnknownKeysAreErrorsNamingTheKeyAndTheFile) {
  std::string e = suiteError(std::string("nmae: x\n") + kCase);
  EXPECT_CONTAINS(e, "mine.yaml");
  EXPECT_CONTAINS(e, "unknown key 'nmae'");
  e = suiteError("cases:\n  - {name: a, scenario: s.yaml, sedds: [1]}\n");
  EXPECT_CONTAINS(e, "mine.yaml: cases[0]");
  EXPECT_CONTAINS(e, "unknown key 'sedds'");
  e = suiteError(
      "cases:\n  - {name: a, scenario: s.yaml, targets: [{metric: faces, at_most: 1, by: 2}]}\n");
  EXPECT_CONTAINS(e, "cases[0]: targets[0]");
  EXPECT_CONTAINS(e, "unknown key 'by'");
}

TEST(BenchSuite, MalformedCasesAreErrorsNamingTheCase) {
  EXPECT_CONTAINS(suiteError("name: x\n"), "no cases");
  EXPECT_CONTAINS(suiteError("cases: []\n"), "non-empty list");
  EXPECT_CONTAINS(suiteError("cases: [\n"), "not valid YAML");
  EXPECT_CONTAINS(suiteError("- a\n- b\n"), "a suite must be a YAML mapping");
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a}\n"), "exactly one of scenario and mesh");
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, scenario: s.yaml, mesh: m.ply}\n"),
                  "exactly one of scenario and mesh");
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, scenario: s.yaml, mode: both}\n"),
                  "unknown controller mode 'both'");
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, scenario: s.yaml, seeds: [1, -2]}\n"),
                  "non-negative integer");
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, scenario: s.yaml, seeds: [one]}\n"),
                  "non-negative integer, got 'one'");
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, scenario: s.yaml, set: [seed=2]}\n"),
                  "give the case's seed with its own key");
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, mesh: m.ply, set: [object.mesh=other.ply]}\n"),
                  "'object.mesh=other.ply': the case's mesh is its object; give it once, as mesh");
  // A set entry without '=' is named where it is, not as a `--set` of the command line.
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, scenario: s.yaml, set: [duration_s]}\n"),
                  "cases[0]: set: 'duration_s': expected key=value");
  // A seed is read as `run --seed` reads it: every 64-bit value, decimal digits only.
  EXPECT_CONTAINS(
      suiteError("cases:\n  - {name: a, scenario: s.yaml, seeds: [18446744073709551616]}\n"),
      "a seed below 2^64, got '18446744073709551616'");
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, scenario: s.yaml, seeds: [010]}\n"),
                  "got '010' (a leading 0");
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, scenario: s.yaml}\n"
                             "  - {name: a, scenario: t.yaml}\n"),
                  "cases[1]: duplicate case name 'a'");
  // What yaml-cpp takes without a word: a key twice (the last won), mode and modes (merged),
  // repeated seeds (identical runs, stored twice in a reference), base on a scenario case.
  EXPECT_CONTAINS(suiteError("name: x\nname: y\ncases:\n  - {name: a, scenario: s.yaml}\n"),
                  "'name' is given twice");
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, scenario: s.yaml, set: [a=1], set: [b=2]}\n"),
                  "cases[0]: 'set' is given twice");
  EXPECT_CONTAINS(
      suiteError("cases:\n  - {name: a, scenario: s.yaml, mode: map, modes: [paper]}\n"),
      "'mode' and 'modes' are both given");
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, scenario: s.yaml, seeds: [1, 2, 1]}\n"),
                  "seed 1 is listed twice");
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, scenario: s.yaml, mode: [map, map]}\n"),
                  "mode 'map' is listed twice");
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, scenario: s.yaml, base: b.yaml}\n"),
                  "'base' (the scenario a mesh is planned from) applies to a mesh case only");
  const std::string e = suiteError(
      "cases:\n  - {name: a, scenario: s.yaml, targets: [{metric: f2, at_least: 0.9}]}\n");
  EXPECT_CONTAINS(e, "unknown metric 'f2'");
  EXPECT_CONTAINS(e, "fscore_2mm");  // the message lists the metrics there are
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, scenario: s.yaml, targets: [{metric: faces, "
                             "at_least: 1, at_most: 2}]}\n"),
                  "exactly one of at_least and at_most");
  EXPECT_CONTAINS(
      suiteError("cases:\n  - {name: a, scenario: s.yaml, tolerances: {faces: {ab: 1}}}\n"),
      "tolerances: faces: unknown key 'ab'");
  EXPECT_CONTAINS(
      suiteError("cases:\n  - {name: a, scenario: s.yaml, tolerances: {fs: {abs: 1}}}\n"),
      "unknown metric 'fs'");
  // A typo of a metric gets the nearest ones, in a target and in a tolerance alike.
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, scenario: s.yaml, targets: [{metric: "
                             "fscore_2m, at_least: 0.9}]}\n"),
                  "unknown metric 'fscore_2m' (did you mean fscore_2mm? available: ");
  EXPECT_CONTAINS(
      suiteError("cases:\n  - {name: a, scenario: s.yaml, tolerances: {verticse: {abs: 1}}}\n"),
      "unknown metric 'verticse' (did you mean vertices? available: ");
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, scenario: s.yaml, targets: [{metric: faces, "
                             "at_least: lots}]}\n"),
                  "expected a number, got 'lots'");
  // A key given twice inside a target or a tolerance: the last silently won (and two at_least
  // were "exactly one of at_least and at_most").
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, scenario: s.yaml, targets: [{metric: faces, "
                             "at_least: 1, at_least: 2}]}\n"),
                  "'at_least' is given twice");
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, scenario: s.yaml, tolerances: {faces: {abs: "
                             "1, abs: 7}}}\n"),
                  "tolerances: faces: 'abs' is given twice");
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, scenario: s.yaml, tolerances: {faces: {abs: "
                             "1}, faces: {rel: 0.1}}}\n"),
                  "'faces' is given twice");
}

TEST(BenchSuite, MissingFileIsAnError) {
  try {
    session::loadSuite("/nonexistent/suite.yaml");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_CONTAINS(e.what(), "suite file '/nonexistent/suite.yaml' does not exist");
  }
}

TEST(BenchSuite, TakesEverySeedThatRunTakes) {
  const session::BenchSuite s = session::parseSuite(
      "cases:\n  - {name: a, scenario: ../scenarios/paper_barrel.yaml, seeds: [0, "
      "18446744073709551615, +3]}\n",
      kSuiteName);
  ASSERT_EQ(s.cases.size(), 1u);
  EXPECT_EQ(s.cases[0].seeds, (std::vector<std::uint64_t>{0, 18446744073709551615ull, 3}));
  // A sign before a leading 0 is still said as written.
  EXPECT_CONTAINS(suiteError("cases:\n  - {name: a, scenario: s.yaml, seeds: [+010]}\n"),
                  "got '+010' (a leading 0");
}

TEST(BenchSuite, ABadCaseFailsBeforeAnySimulation) {
  // The first case is valid and long; the second sets an unknown key. Nothing may run.
  const session::BenchSuite s = session::parseSuite(
      "cases:\n"
      "  - {name: long, scenario: ../scenarios/paper_barrel.yaml, mode: paper}\n"
      "  - {name: typo, scenario: ../scenarios/box.yaml, set: [controler.mu=0.2]}\n",
      kSuiteName);
  const std::string e = errorBeforeAnyRun(s);
  EXPECT_CONTAINS(e, "case 'typo': set: unknown key 'controler.mu'");
  // So does a rate that does not divide the clock, said where it was set (it was found only when
  // its case ran, and failed that case alone).
  const session::BenchSuite r = session::parseSuite(
      "cases:\n"
      "  - {name: long, scenario: ../scenarios/paper_barrel.yaml, mode: paper}\n"
      "  - {name: seven, scenario: ../scenarios/box.yaml, set: [controller.rate_hz=7]}\n",
      kSuiteName);
  EXPECT_CONTAINS(errorBeforeAnyRun(r),
                  "case 'seven': controller.rate_hz = 7 Hz does not divide the 300 Hz simulation "
                  "clock; use 6 or 10 Hz (from its set)");
}

// A path in a case's `set` is relative to the suite, as its scenario is; and a mesh it names that
// is not there stops the suite before the first case runs, as a bad key does.
TEST(BenchSuite, PathsInSetAreTheSuitesAndAMissingMeshFailsFirst) {
  const session::BenchSuite s = session::parseSuite(
      "cases:\n"
      "  - {name: long, scenario: ../scenarios/paper_barrel.yaml, mode: paper}\n"
      "  - {name: boxed, scenario: ../scenarios/paper_barrel.yaml, "
      "set: [object.mesh=../../meshes/box.ply]}\n"
      "  - {name: gone, scenario: ../scenarios/paper_barrel.yaml, set: [object.mesh=gone.ply]}\n",
      kSuiteName);
  EXPECT_EQ(session::caseConfig(s.cases[1], "", std::nullopt).object.mesh,
            (kSource / "meshes/box.ply").lexically_normal().string());
  const std::string e = errorBeforeAnyRun(s);
  EXPECT_CONTAINS(e, "case 'gone'");
  EXPECT_CONTAINS(
      e, (kSource / "datasets/bench/gone.ply").lexically_normal().string() + "' does not exist");
}

// A case's own thresholds are scored, and the table's 1, 2 and 5 mm as well: with [3] alone its
// F@2mm column was '-' and a target on fscore_2mm 'no value: missed'.
TEST(BenchSuite, TheTablesThresholdsAreAlwaysScored) {
  const session::BenchSuite s = session::parseSuite(
      "cases:\n"
      "  - {name: three, scenario: ../scenarios/paper_barrel.yaml, "
      "set: ['evaluation.thresholds_mm=[3]']}\n",
      kSuiteName);
  const auto taus = session::caseConfig(s.cases[0], "", std::nullopt).evaluation.thresholds_m;
  ASSERT_EQ(taus.size(), 4u);
  EXPECT_DOUBLE_EQ(taus[0], 0.003);
  EXPECT_DOUBLE_EQ(taus[1], 0.001);
  EXPECT_DOUBLE_EQ(taus[2], 0.002);
  EXPECT_DOUBLE_EQ(taus[3], 0.005);
}

TEST(BenchSuite, CommittedSuitesParseAndHaveTheIssuesTargets) {
  for (const char* f : {"suite.yaml", "short.yaml", "controller_params.yaml"}) {
    const session::BenchSuite s = session::loadSuite((kSource / "datasets/bench" / f).string());
    EXPECT_FALSE(s.cases.empty()) << f;
    for (const auto& c : s.cases)
      for (std::uint64_t seed : c.seeds)
        for (const std::string& mode : c.modes) EXPECT_NO_THROW(session::caseConfig(c, mode, seed));
  }
  // Issue 4, Deliver 8: on the drum band in map mode, F@2mm >= 0.95 and Chamfer-L1 <= 1 mm with
  // the default noise; F@1mm >= 0.99 with the noise off.
  const session::BenchSuite full =
      session::loadSuite((kSource / "datasets/bench/suite.yaml").string());
  std::set<std::string> targets;
  for (const auto& c : full.cases)
    for (const auto& t : c.targets)
      targets.insert(c.name + " " + t.metric + (t.at_least ? " >= " : " <= ") +
                     std::to_string(t.value));
  EXPECT_EQ(targets.count("barrel_band fscore_2mm >= 0.950000"), 1u);
  EXPECT_EQ(targets.count("barrel_band chamfer_l1_mm <= 1.000000"), 1u);
  EXPECT_EQ(targets.count("barrel_band_noiseless fscore_1mm >= 0.990000"), 1u);
}

// ---- targets

TEST(BenchTargets, MetAndMissedWithTheMargin) {
  const session::TargetResult missed = session::checkTarget({"fscore_2mm", true, 0.95, ""}, 0.912);
  EXPECT_FALSE(missed.met);
  EXPECT_NEAR(missed.by, 0.038, 1e-12);
  EXPECT_EQ(missed.text, "fscore_2mm 0.912 < 0.95: missed by 0.038");

  const session::TargetResult met = session::checkTarget({"fscore_2mm", true, 0.95, ""}, 0.973);
  EXPECT_TRUE(met.met);
  EXPECT_NEAR(met.by, 0.023, 1e-12);
  EXPECT_EQ(met.text, "fscore_2mm 0.973 >= 0.95: met by 0.023");

  const session::TargetResult over = session::checkTarget({"chamfer_l1_mm", false, 1.0, ""}, 1.25);
  EXPECT_FALSE(over.met);
  EXPECT_NEAR(over.by, 0.25, 1e-12);
  EXPECT_EQ(over.text, "chamfer_l1_mm 1.25 > 1: missed by 0.25");

  const session::TargetResult under = session::checkTarget({"chamfer_l1_mm", false, 1.0, ""}, 0.4);
  EXPECT_TRUE(under.met);
  EXPECT_EQ(under.text, "chamfer_l1_mm 0.4 <= 1: met by 0.6");

  // Exactly on the bound is met, by nothing.
  const session::TargetResult edge = session::checkTarget({"fscore_1mm", true, 0.99, ""}, 0.99);
  EXPECT_TRUE(edge.met);
  EXPECT_EQ(edge.by, 0.0);

  // No value (e.g. the reconstruction failed) is a miss, said as such.
  const session::TargetResult none =
      session::checkTarget({"fscore_1mm", true, 0.99, ""}, std::nullopt);
  EXPECT_FALSE(none.met);
  EXPECT_EQ(none.text, "fscore_1mm >= 0.99: no value: missed");
}

TEST(BenchTargets, OnlyAFailedReconstructionIsANote) {
  BenchResult res;
  res.suite_name = "mine";
  res.cases = 1;
  BenchRun off = handMadeRun("off", {{"standoff_rms_mm", 0.4}});
  off.reconstruction_enabled = false;
  off.reconstruction_ok = false;
  off.reconstruction_method = "afsr";
  off.reconstruction_message = "off (reconstruction.enabled is false)";
  res.runs.push_back(off);
  // Switched off on purpose: no note, and the legend points at no section.
  std::string md = session::benchMarkdown(res);
  EXPECT_EQ(md.find("gave no mesh"), std::string::npos) << md;
  EXPECT_EQ(md.find("## Reconstruction"), std::string::npos) << md;
  EXPECT_EQ(md.find("below"), std::string::npos) << md;
  EXPECT_CONTAINS(md, "`-`: no value: no mesh (the reconstruction is off)");
  // On and failed: the note, and the legend says where it is.
  BenchRun failed = off;
  failed.case_name = "failed";
  failed.reconstruction_enabled = true;
  failed.reconstruction_message = "too few points";
  res.runs.push_back(failed);
  md = session::benchMarkdown(res);
  EXPECT_CONTAINS(md, "- failed map seed 1: reconstruction (afsr) gave no mesh: too few points");
  EXPECT_EQ(md.find("- off map seed 1: reconstruction"), std::string::npos) << md;
  EXPECT_CONTAINS(md, "or failed: see Reconstruction below");
  EXPECT_CONTAINS(md, "\n## Reconstruction\n");
}

TEST(BenchTargets, TheTableStatesEachTargetAndTheTotals) {
  BenchResult res;
  res.suite_name = "mine";
  res.cases = 1;
  BenchRun r = handMadeRun("band", {{"fscore_2mm", 0.912}, {"chamfer_l1_mm", 0.8}});
  r.targets.push_back(session::checkTarget({"fscore_2mm", true, 0.95, "slip"}, 0.912));
  r.targets.push_back(session::checkTarget({"chamfer_l1_mm", false, 1.0, ""}, 0.8));
  res.runs.push_back(r);
  res.targets_met = 1;
  res.targets_missed = 1;
  const std::string md = session::benchMarkdown(res);
  EXPECT_CONTAINS(md, "- band map seed 1: fscore_2mm 0.912 < 0.95: missed by 0.038 (slip)");
  EXPECT_CONTAINS(md, "- band map seed 1: chamfer_l1_mm 0.8 <= 1: met by 0.2");
  EXPECT_CONTAINS(md, "1 cases, 1 runs");
  EXPECT_CONTAINS(md, "targets: 1 met, 1 missed");
  EXPECT_CONTAINS(md, "| 0.912 |");
  // A '|' in a case's name is escaped, not a cell's end.
  res.runs[0].case_name = "a|b";
  EXPECT_CONTAINS(session::benchMarkdown(res), "| a\\|b | map | 1 |");
  const nlohmann::json j = nlohmann::json::parse(session::benchJson(res));
  EXPECT_EQ(j["totals"]["targets_missed"], 1);
  EXPECT_EQ(j["runs"][0]["targets"][0]["met"], false);
  EXPECT_NEAR(j["runs"][0]["targets"][0]["by"].get<double>(), 0.038, 1e-12);
  EXPECT_TRUE(j["runs"][0]["metrics"]["standoff_rms_mm"].is_null());
  // The CSV has a header and one row of the same number of fields.
  const std::string csv = session::benchCsv(res);
  const std::string header = csv.substr(0, csv.find('\n'));
  const std::string row =
      csv.substr(header.size() + 1, csv.find('\n', header.size() + 1) - header.size() - 1);
  EXPECT_EQ(std::count(header.begin(), header.end(), ','), std::count(row.begin(), row.end(), ','));
  // A name with a comma or a quote is quoted, so the row keeps its field count.
  session::BenchResult named = res;
  named.runs[0].case_name = "drum, \"big\"";
  const std::string quoted = session::benchCsv(named);
  EXPECT_NE(quoted.find("\"drum, \"\"big\"\"\""), std::string::npos) << quoted;
}

// ---- the reference comparison, on hand-made numbers

TEST(BenchReference, CatchesARegressionButNotTheLastDigits) {
  BenchResult ref;
  ref.suite_name = "mine";
  ref.runs.push_back(handMadeRun(
      "band",
      {{"standoff_rms_mm", 0.40}, {"fscore_2mm", 0.97}, {"chamfer_l1_mm", 0.60}, {"faces", 4000}}));
  const std::string reference = session::referenceJson(ref);
  EXPECT_TRUE(session::compareToReference(ref, reference).empty());

  BenchResult last_digits = ref;
  for (auto& [k, v] : last_digits.runs[0].metrics)
    if (v) *v *= 1.0 + 1e-9;
  EXPECT_TRUE(session::compareToReference(last_digits, reference).empty());

  BenchResult doubled = ref;
  for (auto& [k, v] : doubled.runs[0].metrics)
    if (k == "standoff_rms_mm") *v = 0.80;
  auto off = session::compareToReference(doubled, reference);
  ASSERT_EQ(off.size(), 1u);
  EXPECT_CONTAINS(off[0], "band map seed 1: standoff_rms_mm 0.8, reference 0.4");

  BenchResult f_drop = ref;
  for (auto& [k, v] : f_drop.runs[0].metrics)
    if (k == "fscore_2mm") *v = 0.95;
  off = session::compareToReference(f_drop, reference);
  ASSERT_EQ(off.size(), 1u);
  EXPECT_CONTAINS(off[0], "fscore_2mm 0.95, reference 0.97");

  BenchResult no_mesh = ref;
  no_mesh.runs[0].reconstruction_ok = false;
  for (auto& [k, v] : no_mesh.runs[0].metrics)
    if (k == "faces" || k == "chamfer_l1_mm" || k == "fscore_2mm") v.reset();
  off = session::compareToReference(no_mesh, reference);
  EXPECT_EQ(off.size(), 4u);  // the failure and the three values that vanished

  // A case's own tolerance goes into the reference and wins over the suite-wide one.
  BenchResult loose = ref;
  loose.runs[0].tolerances = {{"fscore_2mm", {0.04, 0.0}}};
  EXPECT_TRUE(session::compareToReference(f_drop, session::referenceJson(loose)).empty());

  BenchResult renamed = ref;
  renamed.runs[0].case_name = "other";
  off = session::compareToReference(renamed, reference);
  ASSERT_EQ(off.size(), 2u);
  EXPECT_CONTAINS(off[0], "band map seed 1: in the reference but not run");
  EXPECT_CONTAINS(off[1], "other map seed 1: not in the reference");

  // The counts say what kind of difference each line is.
  session::ReferenceComparison cmp = session::compareWithReference(renamed, reference);
  EXPECT_EQ(cmp.missing, 1);
  EXPECT_EQ(cmp.not_run, 1);
  EXPECT_EQ(cmp.outside, 0);
  EXPECT_EQ(cmp.summary(),
            "1 run(s) missing from the reference, 1 run(s) of the reference not run");
  cmp = session::compareWithReference(doubled, reference);
  EXPECT_EQ(cmp.summary(), "1 value(s) outside the tolerance");
  cmp = session::compareWithReference(no_mesh, reference);
  EXPECT_EQ(cmp.one_sided, 4);
  EXPECT_EQ(cmp.outside, 0);
  EXPECT_TRUE(session::compareWithReference(ref, reference).summary().empty());

  EXPECT_EQ(session::referenceSuite(reference), "mine");
  EXPECT_EQ(session::referenceSuite("{\"runs\": [], \"tolerances\": {}}"), "");
  EXPECT_THROW(session::referenceSuite("{\"x\": 1}"), std::runtime_error);

  EXPECT_THROW(session::compareToReference(ref, "{"), std::runtime_error);
  EXPECT_THROW(session::compareToReference(ref, "{\"runs\": []}"), std::runtime_error);

  // Every value is checked by referenceSuite, which runs before the first simulation: a metric
  // given as a string was found only after the last one.
  const auto refused = [](const std::string& runs, const std::string& tolerances) {
    try {
      session::referenceSuite("{\"runs\": [" + runs + "], \"tolerances\": {" + tolerances + "}}");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const std::string run =
      R"({"case": "band", "mode": "map", "seed": 1, "reconstruction_ok": true, "metrics": )";
  EXPECT_EQ(refused(run + R"({"standoff_rms_mm": 0.3, "accuracy_mm": null}})", ""), "accepted");
  EXPECT_CONTAINS(refused(run + R"({"standoff_rms_mm": "0.3"}})", ""),
                  "run 1 metric 'standoff_rms_mm' is neither a number nor null");
  EXPECT_CONTAINS(refused(R"({"case": "band", "mode": "map", "seed": -1})", ""),
                  "run 1 has no whole 'seed'");
  EXPECT_CONTAINS(refused("", R"("standoff_rms_mm": {"abs": "0.1", "rel": 0})"),
                  "tolerance 'standoff_rms_mm' has no numbers 'abs' and 'rel'");
  EXPECT_CONTAINS(refused(run + R"({}, "tolerances": {"x": 1}})", ""),
                  "run 1 tolerance 'x' has no numbers");
}

TEST(BenchReference, TolerancesCatchTheIssuesExamples) {
  // A doubled stand-off RMS and an F-score 0.02 lower are regressions by every tolerance.
  for (const std::string& k : session::benchMetricKeys()) {
    const session::Tolerance t = session::defaultTolerance(k);
    EXPECT_GT(t.abs + t.rel, 0.0) << k;
    EXPECT_LT(t.rel, 0.5) << k;  // a doubling (or halving) of any value is caught
  }
  const session::Tolerance f = session::defaultTolerance("fscore_2mm");
  EXPECT_LT(std::max(f.abs, f.rel * 1.0), 0.02);
}

// ---- the short suite against its committed reference

TEST(BenchShortSuite, StaysWithinTheToleranceOfTheReference) {
  const session::BenchSuite suite =
      session::loadSuite((kSource / "datasets/bench/short.yaml").string());
  const BenchResult res = session::runSuite(suite);
  const std::vector<std::string> off =
      session::compareToReference(res, readFile(kSource / "datasets/bench/short_reference.json"));
  std::string all;
  for (const std::string& line : off) all += line + "\n";
  EXPECT_TRUE(off.empty()) << all << "\n(refresh the reference only for an intended change: "
                           << "surfmap bench datasets/bench/short.yaml --save-reference "
                              "datasets/bench/short_reference.json)\n"
                           << session::benchMarkdown(res);
  // Every run is scored and its targets are stated met or missed with the margin.
  for (const BenchRun& r : res.runs)
    for (const auto& t : r.targets) EXPECT_CONTAINS(t.text, t.met ? ": met by " : ": missed by ");
}

session::BenchSuite boxSuite(std::uint64_t seed) {
  session::BenchSuite suite;
  suite.name = "det";
  session::BenchCase c;
  c.name = "box";
  c.scenario = (kSource / "datasets/scenarios/box.yaml").string();
  c.modes = {"paper"};
  c.seeds = {seed};
  c.set = {"duration_s=4"};
  suite.cases.push_back(c);
  return suite;
}

TEST(BenchShortSuite, SameSeedSameSimulationOtherSeedOtherRun) {
  const BenchResult a = session::runSuite(boxSuite(2)), b = session::runSuite(boxSuite(2));
  EXPECT_EQ(session::benchJson(a, false).find("wall"), std::string::npos);
  // The simulation's metrics are bit for bit the same. The reconstruction's may move in the
  // last digits: CGAL's advancing front orders equal candidates by handle address, so the
  // address-space layout can swap a face; the reference's tolerances cover that.
  for (const char* k : {"standoff_rms_mm", "orientation_rms_deg", "world_error_mean_mm",
                        "drift_final_mm", "map_points"}) {
    ASSERT_TRUE(a.runs[0].metric(k).has_value()) << k;
    EXPECT_EQ(*a.runs[0].metric(k), *b.runs[0].metric(k)) << k;
  }
  EXPECT_TRUE(session::compareToReference(b, session::referenceJson(a)).empty());
  const BenchResult c = session::runSuite(boxSuite(3));
  EXPECT_NE(*c.runs[0].metric("drift_final_mm"), *a.runs[0].metric("drift_final_mm"));
}

// ---- the command

TEST(BenchCli, WritesTheTableAndRefusesBadInput) {
  const fs::path dir = scratch("cli");
  {
    std::ofstream f(dir / "tiny.yaml");
    f << "name: tiny\ncases:\n  - {name: box, scenario: "
      << (kSource / "datasets/scenarios/box.yaml").string()
      << ", mode: paper, seeds: [1], set: [duration_s=3],\n"
         "     targets: [{metric: standoff_rms_mm, at_most: 100}]}\n";
  }
  const fs::path out = dir / "out";
  Result r = runSurfmap("bench '" + (dir / "tiny.yaml").string() + "' --out '" + out.string() +
                        "' --save-reference '" + (dir / "ref.json").string() + "'");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_CONTAINS(r.output, "| box | paper | 1 |");
  EXPECT_CONTAINS(r.output, "standoff_rms_mm");
  EXPECT_CONTAINS(r.output, ": met by ");
  for (const char* f : {"bench.md", "bench.csv", "bench.json"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  EXPECT_TRUE(fs::exists(dir / "ref.json"));
  // The reference's folder is made, as every output's is ("folder does not exist" before); a file
  // in its path is named as such.
  std::ofstream(dir / "a_file") << "x";
  r = runSurfmap("bench '" + (dir / "tiny.yaml").string() + "' --out '" + (dir / "made").string() +
                 "' --save-reference '" + (dir / "a_file" / "ref.json").string() + "'");
  EXPECT_NE(r.code, 0);
  EXPECT_CONTAINS(r.output, (dir / "a_file").string() + "' is not a folder");
  EXPECT_FALSE(fs::exists(dir / "made"));
  r = runSurfmap("bench '" + (dir / "tiny.yaml").string() + "' --out '" + (dir / "made").string() +
                 "' --save-reference '" + (dir / "new" / "ref.json").string() + "'");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / "new" / "ref.json"));
  // Nor does it replace a file a case reads: the mesh it maps (before, a JSON file took its place).
  fs::copy_file(kSource / "meshes/box.ply", dir / "case_box.ply");
  {
    std::ofstream f(dir / "meshed.yaml");
    f << "name: meshed\ncases:\n  - {name: box, mesh: case_box.ply, set: [duration_s=1]}\n";
  }
  r = runSurfmap("bench '" + (dir / "meshed.yaml").string() + "' --out '" +
                 (dir / "meshed").string() + "' --save-reference '" +
                 (dir / "case_box.ply").string() + "'");
  EXPECT_NE(r.code, 0);
  EXPECT_CONTAINS(r.output, "is this command's input");
  EXPECT_EQ(readFile(dir / "case_box.ply"), readFile(kSource / "meshes/box.ply"));
  EXPECT_FALSE(fs::exists(dir / "meshed"));
  // Nor one a case's `set` names, read as the run reads it: relative to the suite, its value YAML
  // (quoted here, for the space in its name).
  fs::copy_file(kSource / "meshes/box.ply", dir / "case box.ply");
  {
    std::ofstream f(dir / "set.yaml");
    f << "name: set\ncases:\n  - {name: box, scenario: "
      << (kSource / "datasets/scenarios/paper_barrel.yaml").string()
      << ", set: [\"object.mesh='case box.ply'\", duration_s=1]}\n";
  }
  r = runSurfmap("bench '" + (dir / "set.yaml").string() + "' --out '" + (dir / "set").string() +
                 "' --save-reference '" + (dir / "case box.ply").string() + "'");
  EXPECT_NE(r.code, 0);
  EXPECT_CONTAINS(r.output, "is this command's input");
  EXPECT_EQ(readFile(dir / "case box.ply"), readFile(kSource / "meshes/box.ply"));

  // The same run is within its own reference; an existing folder needs --force.
  r = runSurfmap("bench '" + (dir / "tiny.yaml").string() + "' --out '" + out.string() +
                 "' --reference '" + (dir / "ref.json").string() + "'");
  EXPECT_NE(r.code, 0);
  EXPECT_CONTAINS(r.output, "exists");
  r = runSurfmap("bench '" + (dir / "tiny.yaml").string() + "' --out '" + out.string() +
                 "' --force --reference '" + (dir / "ref.json").string() + "'");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_CONTAINS(r.output, "within the tolerances of the reference");

  // A reference the run is far from: exit 3 (not 1, an error) and the metric named.
  {
    nlohmann::json ref = nlohmann::json::parse(readFile(dir / "ref.json"));
    ref["runs"][0]["metrics"]["standoff_rms_mm"] = 10.0;
    std::ofstream(dir / "bad_ref.json") << ref.dump();
  }
  r = runSurfmap("bench '" + (dir / "tiny.yaml").string() + "' --out '" + (dir / "out2").string() +
                 "' --reference '" + (dir / "bad_ref.json").string() + "'");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_CONTAINS(r.output, "reference: box paper seed 1: standoff_rms_mm");
  EXPECT_CONTAINS(r.output, ": 1 value(s) outside the tolerance\n");

  // A run the reference lacks is counted as missing, not as out of tolerance.
  {
    nlohmann::json ref = nlohmann::json::parse(readFile(dir / "ref.json"));
    ref["runs"][0]["seed"] = 7;
    std::ofstream(dir / "other_seed.json") << ref.dump();
  }
  r = runSurfmap("bench '" + (dir / "tiny.yaml").string() + "' --out '" + (dir / "out3").string() +
                 "' --reference '" + (dir / "other_seed.json").string() + "'");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_CONTAINS(r.output,
                  ": 1 run(s) missing from the reference, 1 run(s) of the reference not run\n");
  EXPECT_EQ(r.output.find("outside the tolerance"), std::string::npos) << r.output;

  // Another suite's reference is refused before the first run: one line, no folder.
  {
    nlohmann::json ref = nlohmann::json::parse(readFile(dir / "ref.json"));
    ref["suite"] = "short";
    std::ofstream(dir / "short_ref.json") << ref.dump();
  }
  const fs::path not_made = dir / "not_made";
  r = runSurfmap("bench '" + (dir / "tiny.yaml").string() + "' --out '" + not_made.string() +
                 "' --reference '" + (dir / "short_ref.json").string() + "'");
  EXPECT_NE(r.code, 0);
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  EXPECT_CONTAINS(r.output, "is a reference of the suite 'short', not of 'tiny'");
  EXPECT_FALSE(fs::exists(not_made));

  // A bad suite: one line naming the key and the file, non-zero, no output folder.
  {
    std::ofstream f(dir / "bad.yaml");
    f << "cases:\n  - {name: box, scenario: x.yaml, mdoe: paper}\n";
  }
  const fs::path none = dir / "none";
  r = runSurfmap("bench '" + (dir / "bad.yaml").string() + "' --out '" + none.string() + "'");
  EXPECT_NE(r.code, 0);
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  EXPECT_CONTAINS(r.output, "bad.yaml: cases[0]: unknown key 'mdoe'");
  EXPECT_FALSE(fs::exists(none));
  r = runSurfmap("bench '" + (dir / "missing.yaml").string() + "' --out '" + none.string() + "'");
  EXPECT_NE(r.code, 0);
  EXPECT_CONTAINS(r.output, "does not exist");
  EXPECT_FALSE(fs::exists(none));
  // A reference that is not one is refused before the first run: one line, no folder.
  std::ofstream(dir / "not_a_ref.json") << "{\"x\": 1}";
  r = runSurfmap("bench '" + (dir / "tiny.yaml").string() + "' --reference '" +
                 (dir / "not_a_ref.json").string() + "' --out '" + none.string() + "'");
  EXPECT_NE(r.code, 0);
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  EXPECT_CONTAINS(r.output, "no 'runs' list");
  EXPECT_FALSE(fs::exists(none));
  // Nor is an empty file or a folder, which were skipped, so a CI gate passed comparing nothing.
  std::ofstream(dir / "empty.json") << "";
  for (const auto& [ref, why] : {std::pair{dir / "empty.json", "is empty"}, {dir, "is a folder"}}) {
    r = runSurfmap("bench '" + (dir / "tiny.yaml").string() + "' --reference '" + ref.string() +
                   "' --out '" + none.string() + "'");
    EXPECT_NE(r.code, 0);
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_CONTAINS(r.output, why);
    EXPECT_FALSE(fs::exists(none));
  }
}

// A run that cannot go once started (here an object out of the arm's reach, found when the run
// starts) is a failed row: the runs after it still run and are written, the targets of the
// failed one are missed, a reference comparison names it, and the command exits 1 without
// writing a reference.
TEST(BenchSuite, AFailedRunKeepsTheOthers) {
  const session::BenchSuite s = session::parseSuite(
      "name: two\ncases:\n"
      "  - {name: far, scenario: ../scenarios/paper_barrel.yaml, "
      "set: ['object.position_m=[5, 0, 0.4]'], targets: [{metric: standoff_rms_mm, at_most: 9}]}\n"
      "  - {name: short, scenario: ../scenarios/paper_barrel.yaml, "
      "set: [duration_s=2, reconstruction.enabled=false]}\n",
      kSuiteName);
  int started = 0;
  const BenchResult res = session::runSuite(s, [&](int, int, const std::string&) { ++started; });
  EXPECT_EQ(started, 2);
  ASSERT_EQ(res.runs.size(), 2u);
  EXPECT_EQ(res.runs_failed, 1);
  EXPECT_CONTAINS(res.runs[0].error, "out of the arm's reach");
  EXPECT_FALSE(res.runs[0].metric("standoff_rms_mm").has_value());
  ASSERT_EQ(res.runs[0].targets.size(), 1u);
  EXPECT_FALSE(res.runs[0].targets[0].met);
  EXPECT_EQ(res.targets_missed, 1);
  EXPECT_TRUE(res.runs[1].error.empty());
  EXPECT_TRUE(res.runs[1].metric("standoff_rms_mm").has_value());
  const std::string md = session::benchMarkdown(res);
  EXPECT_CONTAINS(md, "## Failed runs\n\n- far paper seed 1: the object is out of the arm's reach");
  EXPECT_CONTAINS(md, "2 runs (1 failed)");
  // It measured nothing, its times included.
  EXPECT_CONTAINS(md, "| far | paper | 1 | - | - |");
  EXPECT_CONTAINS(md, "| - | - | - | - |\n| short |");
  // Not also a reconstruction that "gave no mesh".
  EXPECT_EQ(md.find("## Reconstruction"), std::string::npos) << md;
  const nlohmann::json j = nlohmann::json::parse(session::benchJson(res, false));
  EXPECT_EQ(j["totals"]["runs_failed"], 1);
  EXPECT_CONTAINS(j["runs"][0]["error"].get<std::string>(), "out of the arm's reach");
  EXPECT_FALSE(j["runs"][1].contains("error"));
  EXPECT_TRUE(j["runs"][0]["simulated_s"].is_null());
  EXPECT_TRUE(nlohmann::json::parse(session::benchJson(res, true))["runs"][0]["wall"].is_null());
  EXPECT_CONTAINS(session::benchCsv(res), ",\"the object is out of the arm's reach");

  // Against a reference in which the run went: named as failed, not as 20 missing values.
  BenchResult went = res;
  went.runs[0] = handMadeRun("far", {{"standoff_rms_mm", 0.3}});
  went.runs[0].mode = "paper";
  const session::ReferenceComparison cmp =
      session::compareWithReference(res, session::referenceJson(went));
  EXPECT_EQ(cmp.failed, 1);
  EXPECT_EQ(cmp.outside + cmp.one_sided, 0) << cmp.summary();
  EXPECT_CONTAINS(cmp.summary(), "1 run(s) failed");

  const fs::path dir = scratch("cli");
  const auto suite = [&](const std::string& file, const std::string& far_set) {
    std::ofstream f(dir / file);
    f << "name: two\ncases:\n  - {name: far, scenario: "
      << (kSource / "datasets/scenarios/paper_barrel.yaml").string() << ", set: [" << far_set
      << "]}\n  - {name: short, scenario: "
      << (kSource / "datasets/scenarios/paper_barrel.yaml").string()
      << ", set: [duration_s=2, reconstruction.enabled=false]}\n";
  };
  suite("two.yaml", "'object.position_m=[5, 0, 0.4]'");
  suite("two_ok.yaml", "duration_s=2, reconstruction.enabled=false");
  const Result r =
      runSurfmap("bench '" + (dir / "two.yaml").string() + "' --out '" + (dir / "out").string() +
                 "' --save-reference '" + (dir / "ref.json").string() + "'");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_CONTAINS(r.output, "surfmap: error: 1 of 2 runs failed (the first, far paper seed 1: ");
  EXPECT_CONTAINS(r.output, "no reference written");
  EXPECT_CONTAINS(readFile(dir / "out" / "bench.md"), "| short | paper | 1 | 2.0 |");
  EXPECT_FALSE(fs::exists(dir / "ref.json"));

  // With a reference: the runs that went are still compared, and the failure is the exit (1).
  ASSERT_EQ(
      runSurfmap("bench '" + (dir / "two_ok.yaml").string() + "' --out '" + (dir / "ok").string() +
                 "' --save-reference '" + (dir / "ok.json").string() + "'")
          .code,
      0);
  const Result c =
      runSurfmap("bench '" + (dir / "two.yaml").string() + "' --out '" + (dir / "out2").string() +
                 "' --reference '" + (dir / "ok.json").string() + "'");
  EXPECT_EQ(c.code, 1) << c.output;
  EXPECT_CONTAINS(c.output, "reference: far paper seed 1: failed: the object is out of");
  EXPECT_CONTAINS(c.output,
                  "; against the reference " + (dir / "ok.json").string() + ": 1 run(s) failed\n");
}

TEST(BenchSuite, ARunWhoseTruthWasSampledCoarselySaysSo) {
  // A density the run's 2e6 truth samples cannot hold on the drum's 2 m²: lowered, and said.
  const session::BenchSuite s = session::parseSuite(
      "name: coarse\ncases:\n"
      "  - {name: dense, scenario: ../scenarios/paper_barrel.yaml, "
      "set: [duration_s=2, evaluation.sample_density_per_m2=1e8]}\n"
      "  - {name: plain, scenario: ../scenarios/paper_barrel.yaml, set: [duration_s=2]}\n",
      kSuiteName);
  const BenchResult res = session::runSuite(s);
  ASSERT_EQ(res.runs.size(), 2u);
  ASSERT_TRUE(res.runs[0].truth_density_lowered_per_m2.has_value());
  EXPECT_GT(*res.runs[0].truth_density_lowered_per_m2, 5e5);
  EXPECT_LT(*res.runs[0].truth_density_lowered_per_m2, 1e8);
  EXPECT_FALSE(res.runs[1].truth_density_lowered_per_m2.has_value());
  const std::string md = session::benchMarkdown(res);
  EXPECT_CONTAINS(md, "## Truth sampled coarsely\n\n- dense paper seed 1: the truth sampled at ");
  EXPECT_EQ(md.find("- plain paper seed 1: the truth"), std::string::npos) << md;
  const nlohmann::json j = nlohmann::json::parse(session::benchJson(res, false));
  EXPECT_DOUBLE_EQ(j["runs"][0]["reconstruction"]["truth_density_lowered_per_m2"].get<double>(),
                   *res.runs[0].truth_density_lowered_per_m2);
  EXPECT_FALSE(j["runs"][1]["reconstruction"].contains("truth_density_lowered_per_m2"));
}
