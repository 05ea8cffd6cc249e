// `surfmap run`: one surface-following session into a run folder.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <memory>
#include <optional>
#include <stdexcept>

#include "commands.hpp"
#include "surfmap/io/run_folder.hpp"
#include "surfmap/io/scenario.hpp"
#include "surfmap/session/planner.hpp"
#include "surfmap/session/session.hpp"

namespace surfmap::app {
namespace {

namespace fs = std::filesystem;

struct RunOptions {
  std::string scenario;
  std::vector<std::string> set;
  std::string out;
  std::string mesh;
  std::string resume;
  std::optional<std::uint64_t> seed;  // as the scenario's `seed`: any 64-bit value
  bool force = false;
  bool list_keys = false;
};

// The paper's barrel experiment: from the working directory, else from the source tree.
std::string defaultScenario() {
  const fs::path rel = "datasets/scenarios/paper_barrel.yaml";
  if (fs::exists(rel)) return rel.string();
  return (fs::path(SURFMAP_SOURCE_DIR) / rel).string();
}

// A progress bar on stderr, shown only on a terminal and only once a run has taken a second.
class ProgressBar {
 public:
  ProgressBar() : tty_(::isatty(STDERR_FILENO) == 1), start_(std::chrono::steady_clock::now()) {}
  ~ProgressBar() {
    if (shown_) std::fprintf(stderr, "\r%79s\r", "");
  }
  void operator()(double f) {
    if (!tty_) return;
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (elapsed < 1.0) return;
    shown_ = true;
    const int width = 40, filled = static_cast<int>(f * width);
    std::fprintf(stderr, "\r[%.*s%*s] %3.0f%%  %.0f s", filled,
                 "########################################", width - filled, "", 100.0 * f,
                 elapsed);
    std::fflush(stderr);
  }
  // A step after the simulation, whose length is not known: said at once in place of the bar,
  // since the reconstruction alone may take seconds.
  void stage(const std::string& what) {
    if (!tty_) return;
    shown_ = true;
    std::fprintf(stderr, "\r%-79.79s", (what + " ...").c_str());
    std::fflush(stderr);
  }

 private:
  bool tty_, shown_ = false;
  std::chrono::steady_clock::time_point start_;
};

// Whether two mesh files are one: the same file, or the same bytes (a copy).
bool sameMesh(const std::string& a, const std::string& b) {
  std::error_code ec;
  if (fs::equivalent(a, b, ec)) return true;
  std::ifstream fa(a, std::ios::binary), fb(b, std::ios::binary);
  if (!fa || !fb) return false;
  return std::equal(std::istreambuf_iterator<char>(fa), std::istreambuf_iterator<char>(),
                    std::istreambuf_iterator<char>(fb), std::istreambuf_iterator<char>());
}

// A map started from must be of this run's object, placed as it is: another object's points would
// be scored against the wrong truth and would steer the map controller. The folder holding the
// map's points tells what they are of: its metrics.json's `object` record (the placed mesh's
// counts, area and bounds) where it has one, which a copy of the mesh, moved or on another
// machine, matches; else the mesh its config.yaml names (its other keys may be another
// version's). Either way the config.yaml's placement keys must be this run's (a turn in place
// keeps the bounds). A folder with neither (a map from elsewhere) is taken as it is.
void checkSameObject(const fs::path& folder, const std::string& where,
                     const io::ScenarioConfig& cfg) {
  const io::ObjectConfig& b = cfg.object;
  const std::string mesh_b = io::resolvePath(cfg, b.mesh);
  const fs::path metrics = folder / "metrics.json";
  bool recorded = false;  // the record was there and agreed
  if (fs::exists(metrics)) {
    std::ifstream in(metrics, std::ios::binary);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::optional<std::string> why;
    try {
      why = session::objectDifference(text, session::truthMesh(cfg));
    } catch (const std::exception& e) {
      throw std::runtime_error(where + e.what());
    }
    if (why && !why->empty())
      throw std::runtime_error(where + "its map is of another object than this run's " + mesh_b +
                               " as placed (" + *why +
                               "); continue a run of the same object, scaled and placed as it was");
    recorded = why.has_value();
  }
  const fs::path previous = folder / "config.yaml";
  if (!fs::exists(previous)) return;
  io::ScenarioConfig before;
  try {
    before = io::loadObjectOnly(previous.string());
  } catch (const std::exception& e) {
    throw std::runtime_error(where + "cannot read its config.yaml: " + e.what());
  }
  const io::ObjectConfig& a = before.object;
  // The placement keys, whatever the record said: an object turned in place keeps its bounds.
  const auto samePlacement = [&] {
    if (a.scale != b.scale || a.position_m != b.position_m || a.rpy_deg != b.rpy_deg)
      throw std::runtime_error(where +
                               "its object was scaled or placed differently (object.scale, "
                               "object.position_m, object.rpy_deg in its config.yaml)");
  };
  // The record told the mesh: a copy anywhere is the same one.
  if (recorded) return samePlacement();
  const std::string mesh_a = io::resolvePath(before, a.mesh);
  if (!fs::exists(mesh_a)) {
    // The folder came from another checkout or machine: its mesh can only be known by name.
    if (fs::path(mesh_a).filename() != fs::path(mesh_b).filename())
      throw std::runtime_error(where + "its map is of " + mesh_a +
                               " (not on this machine), not of this run's object " + mesh_b);
  } else if (!sameMesh(mesh_a, mesh_b)) {
    throw std::runtime_error(where + "its map is of " + mesh_a + ", not of this run's object " +
                             mesh_b + "; continue a run of the same object");
  }
  samePlacement();
}

void runCommand(const RunOptions& o) {
  // Each key with its value in the scenario (the default, or the one given) and --set: what there
  // is to tune, and where it stands.
  // --list-keys shows them as the run would take them: after --mesh's plan, --continue, --set and
  // --seed (not validated: listing the keys is how a bad value is found).
  // The paper's robot and noise come from the scenario (default: paper_barrel); --mesh then plans
  // the path for the mesh, and --set has the last word.
  io::ScenarioConfig cfg = io::loadScenario(o.scenario.empty() ? defaultScenario() : o.scenario);
  std::string plan_notes;  // what --mesh planned, said once the configuration is accepted
  if (!o.mesh.empty()) {
    // The path is planned for the --mesh file: another object.mesh would be simulated instead.
    for (const std::string& a : o.set)
      if (a.substr(0, a.find('=')) == "object.mesh")
        throw std::runtime_error("--mesh and --set '" + a +
                                 "' both name the object: give the mesh once, with --mesh");
    // The plan needs the object as the user places it (--set object.scale=0.001 for a mesh in
    // millimetres, object.position_m for one on a stand); the overrides are applied again below
    // so that a key the user set also wins over what the planner chose. Validated first, so that
    // a bad value is named rather than planned with (object.scale=0 has no triangles).
    io::applyOverrides(cfg, o.set);
    io::validate(cfg);
    cfg = session::planForMesh(o.mesh, cfg, &plan_notes);
  }
  if (!o.resume.empty()) {
    // --continue names the starting map: another map.initial_* would mix two runs' files.
    for (const std::string& a : o.set)
      if (a.rfind("map.initial_", 0) == 0)
        throw std::runtime_error("--continue and --set '" + a +
                                 "' both name the starting map: give it once, with --continue");
    if (!fs::is_directory(o.resume))
      throw std::runtime_error(
          "--continue " + o.resume +
          (fs::exists(o.resume) ? ": not a folder; give the run folder" : ": no such run folder"));
    cfg.map_initial_points = fs::absolute(fs::path(o.resume) / "points.pcd").string();
    cfg.map_initial_octree = fs::absolute(fs::path(o.resume) / "map.bt").string();
    // A folder from before swept.ply was written continues with its map's points as the marks.
    const fs::path swept = fs::path(o.resume) / "swept.ply";
    cfg.map_initial_swept = fs::exists(swept) ? fs::absolute(swept).string() : "";
  }
  io::applyOverrides(cfg, o.set);
  if (o.seed) cfg.seed = *o.seed;
  // The map started from, if any: its points and octree, and the folder of the points (else of
  // the octree), which its seed and its object are read from.
  const std::string points =
      cfg.map_initial_points.empty() ? std::string() : io::resolvePath(cfg, cfg.map_initial_points);
  const std::string octree =
      cfg.map_initial_octree.empty() ? std::string() : io::resolvePath(cfg, cfg.map_initial_octree);
  const fs::path folder = fs::path(points.empty() ? octree : points).parent_path();
  std::string seed_note;
  if (!points.empty() || !octree.empty()) {
    // The same scenario with the same seed repeats the run it continues sample for sample: the
    // map got every point twice, bit for bit (the README's own --continue example). The seed
    // moves on by one unless --seed chose it; the run's config.yaml records the one it used.
    std::optional<std::uint64_t> before;
    try {
      if (fs::exists(folder / "config.yaml"))
        before = io::loadScenario((folder / "config.yaml").string()).seed;
    } catch (const std::exception&) {
    }
    if (before && *before == cfg.seed) {
      if (o.seed) {
        seed_note = "warning: --seed " + std::to_string(cfg.seed) +
                    " is the seed the continued map was made with: where the path is the same, "
                    "its samples repeat point for point\n";
      } else {
        cfg.seed = *before + 1;
        seed_note = "seed " + std::to_string(cfg.seed) + ": the continued map was made with seed " +
                    std::to_string(*before) +
                    ", which would repeat its samples point for point (--seed chooses one)\n";
      }
    }
  }
  if (o.list_keys) {
    std::cout << io::describeKeys(cfg);
    return;
  }
  io::validate(cfg);
  // Whether by --continue, a scenario's or --set's map.initial_points; and the octree's folder
  // too, where it is another (a barrel's map.bt under a sphere's points was taken).
  if (!points.empty() || !octree.empty()) {
    const std::string where = !o.resume.empty() ? "--continue " + o.resume + ": "
                              : !points.empty()
                                  ? "map.initial_points " + cfg.map_initial_points + ": "
                                  : "map.initial_octree " + cfg.map_initial_octree + ": ";
    checkSameObject(folder, where, cfg);
    if (!points.empty() && !octree.empty() && fs::path(octree).parent_path() != folder)
      checkSameObject(fs::path(octree).parent_path(),
                      "map.initial_octree " + cfg.map_initial_octree + ": ", cfg);
  }

  // Said as the simulation starts, flushed: with stdout in a file, the plan shows before a run of
  // minutes, not after it; and a run refused before it starts (a coverage pass out of reach, a
  // starting map that is not one) says so in one line, without a plan it did not carry out.
  const std::string plan = o.mesh.empty() ? std::string() : session::describePlan(cfg) + plan_notes;
  auto plan_said = std::make_shared<bool>(plan.empty());
  const auto sayPlan = [plan, plan_said] {
    if (*plan_said) return;
    *plan_said = true;
    std::cout << plan << std::endl;
  };
  const std::string stem = io::folderName(cfg.name, "run");
  const std::string out =
      o.out.empty() ? io::uniqueFolder("runs/" + stem + "-seed" + std::to_string(cfg.seed)) : o.out;
  auto bar = std::make_shared<ProgressBar>();
  const std::string text = session::run(
      cfg, out, o.force,
      [bar, sayPlan](double f) {
        sayPlan();
        (*bar)(f);
      },
      [bar](const std::string& what) { bar->stage(what); });
  bar.reset();
  sayPlan();
  // After the run, which may still refuse the map's files: a failed one says only why.
  std::cout << seed_note << text;
}

}  // namespace

void addRunCommand(CLI::App& app) {
  auto o = std::make_shared<RunOptions>();
  CLI::App* cmd = app.add_subcommand("run", "Run a surface-following session into a run folder");
  cmd->add_option("scenario", o->scenario,
                  "Scenario YAML (default: datasets/scenarios/paper_barrel.yaml)")
      ->check(nonEmpty());
  cmd->add_option("--set", o->set, "Override a scenario key, e.g. --set controller.mu=0.2")
      ->expected(1)
      ->allow_extra_args(false)  // one value each: a scenario after it is not another --set
      ->take_all();
  CLI::Option* out =
      cmd->add_option("--out", o->out, "Run folder (default: runs/<name>-seed<N>, made unique)")
          ->check(nonEmpty());
  cmd->add_option(
         "--mesh", o->mesh,
         "Map any mesh (OBJ, STL, PLY, OFF, glTF): plans a circle about a closed object or an arc "
         "along an open one's face, mode map")
      ->check(nonEmpty());
  cmd->add_option("--continue", o->resume,
                  "Start from a previous run folder's map (its points.pcd and map.bt)")
      ->check(nonEmpty());
  cmd->add_option("--seed", o->seed, "Random seed (overrides the scenario's)")
      ->check(wholeNumber(0, UINT64_MAX));
  // Without --out the folder is a new one, and there is nothing to replace.
  cmd->add_flag("--force", o->force, "Replace an existing --out folder")->needs(out);
  cmd->add_flag("--list-keys", o->list_keys, "List every scenario key and exit");
  cmd->callback([o] {
    // A mesh named as the scenario would fail as YAML: say what the user meant instead.
    if (hasMeshExtension(o->scenario))
      throw std::runtime_error(
          std::filesystem::exists(o->scenario)
              ? o->scenario + " is a mesh, not a scenario: map it with --mesh " + o->scenario
              : "mesh file '" + o->scenario +
                    "' does not exist (and a mesh is mapped with --mesh, not given as the "
                    "scenario)");
    runCommand(*o);
  });
}

}  // namespace surfmap::app
