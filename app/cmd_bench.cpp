// `surfmap bench [SUITE.yaml]`: every case of a benchmark suite into one table (bench.md, .csv,
// .json), with its targets, totals and, optionally, a check against a reference result.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>

#include "commands.hpp"
#include "surfmap/io/run_folder.hpp"
#include "surfmap/io/scenario.hpp"
#include "surfmap/session/bench.hpp"

namespace surfmap::app {
namespace {

namespace fs = std::filesystem;

struct BenchOptions {
  std::string suite;
  std::string out;
  bool force = false;
  std::string reference;
  std::string save_reference;
};

// The full suite: from the working directory, else from the source tree.
std::string defaultSuite() {
  const fs::path rel = "datasets/bench/suite.yaml";
  if (fs::exists(rel)) return rel.string();
  return (fs::path(SURFMAP_SOURCE_DIR) / rel).string();
}

std::string readFile(const std::string& path, const std::string& what) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(what + " '" + path + "' cannot be read");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void benchCommand(const BenchOptions& o) {
  if (hasMeshExtension(o.suite))
    throw std::runtime_error(
        std::filesystem::exists(o.suite)
            ? o.suite + " is a mesh, not a suite: name it in a suite's case (mesh: " + o.suite +
                  "), or map it with surfmap run --mesh " + o.suite
            : "mesh file '" + o.suite +
                  "' does not exist (and a mesh is named in a suite's case, not given as the "
                  "suite)");
  const session::BenchSuite suite = session::loadSuite(o.suite.empty() ? defaultSuite() : o.suite);
  // Everything that can be refused is refused before the first simulation.
  if (!o.reference.empty() && std::filesystem::is_directory(o.reference))
    throw std::runtime_error("--reference '" + o.reference + "' is a folder; give its .json file");
  const std::string reference =
      o.reference.empty() ? std::string() : readFile(o.reference, "reference");
  // An empty file is no reference: skipped, it would let a CI gate pass with nothing compared.
  if (!o.reference.empty() && reference.empty())
    throw std::runtime_error("--reference '" + o.reference +
                             "' is empty: save one with --save-reference");
  // A reference that is not one (bad JSON, no runs or tolerances), or is another suite's, is
  // refused here, not after the runs.
  if (!reference.empty()) {
    const std::string of = session::referenceSuite(reference);
    if (!of.empty() && of != suite.name)
      throw std::runtime_error(
          "--reference '" + o.reference + "' is a reference of the suite '" + of + "', not of '" +
          suite.name + "': run that suite, or save one for this suite with --save-reference");
  }
  // The suite, its reference and its cases' files must outlive a --force onto their folder, and
  // a --save-reference naming one of them.
  std::vector<std::string> inputs = {suite.path, o.reference};
  for (const session::BenchCase& c : suite.cases) {
    const std::vector<std::string> read = session::caseInputs(c);
    inputs.insert(inputs.end(), read.begin(), read.end());
  }
  io::RunFolder folder(
      o.out.empty() ? io::uniqueFolder("runs/bench-" + io::folderName(suite.name, "suite")) : o.out,
      o.force, inputs);
  // Inside the folder, the reference would go with it at the next --force (it is no file bench
  // writes there, so that --force would refuse the folder instead), and a --reference to it
  // would make the folder this command's input.
  if (folder.holds(o.save_reference))
    throw std::runtime_error("--save-reference '" + o.save_reference + "' lies inside the output " +
                             "folder '" + folder.shownPath() +
                             "', which bench replaces whole: write the reference elsewhere");
  if (!o.save_reference.empty() && fs::is_directory(o.save_reference))
    throw std::runtime_error("--save-reference '" + o.save_reference + "' is a folder");
  // Refreshing a reference in place is what the option is for: an existing one is replaced. Its
  // folder is made if it is not there, as every other output's is.
  // Any other input of the suite is refused (a scenario or a mesh a case reads).
  if (!o.save_reference.empty()) {
    std::vector<std::string> others;
    std::error_code ec;
    for (const std::string& input : inputs)
      if (o.reference.empty() || !fs::equivalent(input, o.reference, ec)) others.push_back(input);
    checkOutputFile(o.save_reference, "--save-reference", others, true);
  }
  const session::BenchResult result =
      session::runSuite(suite, [](int i, int total, const std::string& label) {
        std::cerr << "[" << i + 1 << "/" << total << "] " << label << "\n";
      });
  session::writeBench(result, folder);
  folder.commit();
  std::cout << session::benchMarkdown(result) << "\nwrote " << folder.shownPath()
            << "/: bench.md bench.csv bench.json\n";
  // The runs that went are written, and compared with the reference; a reference is not saved,
  // as it would hold no values for the failed ones. A failed run is an error: exit 1, not 3.
  if (result.runs_failed == 0 && !o.save_reference.empty()) {
    const fs::path parent = fs::absolute(o.save_reference).parent_path();
    const std::vector<fs::path> made = io::missingFolders(o.save_reference);
    std::error_code ec;
    try {
      fs::create_directories(parent, ec);
      if (ec)
        throw std::runtime_error("--save-reference '" + o.save_reference +
                                 "': cannot create the folder '" + parent.string() +
                                 "': " + ec.message());
      io::writeFileAtomic(o.save_reference, session::referenceJson(result));
    } catch (const std::exception&) {
      io::removeMadeFolders(made);  // nothing is left of a reference not written
      throw;
    }
    std::cout << "wrote the reference " << o.save_reference << "\n";
  }
  std::string compared;
  if (!reference.empty()) {
    const session::ReferenceComparison cmp = session::compareWithReference(result, reference);
    for (const std::string& line : cmp.lines) std::cerr << "reference: " << line << "\n";
    if (result.runs_failed > 0) {
      compared = "; against the reference " + o.reference + ": " +
                 (cmp.lines.empty() ? std::string("within the tolerances") : cmp.summary());
    } else if (!cmp.lines.empty()) {
      throw CommandFailure(kExitDiffers,
                           "against the reference " + o.reference + ": " + cmp.summary());
    } else {
      std::cout << "within the tolerances of the reference " << o.reference << "\n";
    }
  }
  if (result.runs_failed > 0) {
    const session::BenchRun* first = nullptr;
    for (const session::BenchRun& r : result.runs)
      if (!r.error.empty() && first == nullptr) first = &r;
    const bool all = result.runs_failed == static_cast<int>(result.runs.size());
    throw std::runtime_error(
        std::to_string(result.runs_failed) + " of " + std::to_string(result.runs.size()) +
        " runs failed (the first, " + first->case_name + " " + first->mode + " seed " +
        std::to_string(first->seed) + ": " + first->error + "); " +
        (all ? "the table is in " : "the others are in ") + folder.shownPath() + "/" + compared +
        (o.save_reference.empty() ? "" : "; no reference written"));
  }
}

}  // namespace

void addBenchCommand(CLI::App& app) {
  auto o = std::make_shared<BenchOptions>();
  CLI::App* cmd = app.add_subcommand(
      "bench", "Run a benchmark suite (scenarios/meshes x modes x seeds) into one table");
  cmd->add_option("suite", o->suite, "Suite YAML (default: datasets/bench/suite.yaml)")
      ->check(nonEmpty());
  CLI::Option* out =
      cmd->add_option("--out", o->out, "Output folder (default: runs/bench-<suite>, made unique)")
          ->check(nonEmpty());
  // Without --out the folder is a new one, and there is nothing to replace.
  cmd->add_flag("--force", o->force, "Replace an existing --out folder")->needs(out);
  cmd->add_option("--reference", o->reference,
                  "Compare with a reference result (e.g. datasets/bench/short_reference.json); "
                  "exit 3 when a value is outside its tolerance")
      ->check(nonEmpty());
  cmd->add_option("--save-reference", o->save_reference,
                  "Write this result as a reference (metrics and tolerances) to the file")
      ->check(nonEmpty());
  cmd->callback([o] { benchCommand(*o); });
}

}  // namespace surfmap::app
