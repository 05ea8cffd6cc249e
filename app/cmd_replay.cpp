// `surfmap replay LOG.csv`: the map, the reconstruction and the metrics of a logged session,
// rebuilt from its measured columns.
#include <algorithm>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>

#include "commands.hpp"
#include "surfmap/io/csv.hpp"
#include "surfmap/io/run_folder.hpp"
#include "surfmap/io/scenario.hpp"
#include "surfmap/scene/mesh.hpp"
#include "surfmap/session/replay.hpp"
#include "surfmap/session/session.hpp"

namespace surfmap::app {
namespace {

namespace fs = std::filesystem;

struct ReplayOptions {
  std::string log;
  std::string config;
  std::string truth;
  bool no_truth = false;
  std::vector<std::string> set;
  std::string out;
  bool force = false;
};

void runReplay(const ReplayOptions& o) {
  if (!fs::is_regular_file(o.log))
    throw std::runtime_error("log '" + o.log + "' does not exist or is not a file");
  // Another kind of file given as the log, or as the config, is named as such, not as a
  // "column" that is not a number.
  const std::string ext = fs::path(o.log).extension().string();
  if (hasMeshExtension(o.log))
    throw std::runtime_error(o.log +
                             " is a mesh, not a log: replay reads a run's log.csv (map the mesh "
                             "with surfmap run --mesh " +
                             o.log + ", or score against it with --truth " + o.log + ")");
  if (ext == ".yaml" || ext == ".yml")
    throw std::runtime_error(o.log +
                             " is a scenario, not a log: replay reads a run's log.csv (give it "
                             "with --config " +
                             o.log + ", or run it with surfmap run " + o.log + ")");
  // An empty file is readCsv's to name ("is empty").
  if (const std::vector<std::string> header = io::readCsvHeader(o.log);
      !header.empty() && std::find(header.begin(), header.end(), "t_s") == header.end())
    throw std::runtime_error(
        "'" + o.log + "' is not a surfmap log: its first line has no t_s column" +
        (header.size() == 1 && header[0].find_first_of(";\t") != std::string::npos
             ? " (its fields are not separated by commas)"
             : "") +
        "; replay reads a run's log.csv, whose header names t_s, D_m, sensor_x_m ...");
  if (!o.config.empty() && hasMeshExtension(o.config))
    throw std::runtime_error("--config " + o.config +
                             " is a mesh, not a scenario: give it as --truth " + o.config +
                             ", and the run's config.yaml as --config");
  if (!o.truth.empty() && o.no_truth)
    throw std::runtime_error("--truth and --no-truth exclude each other");
  // The settings: --config, else the run's config.yaml beside the log, else the defaults.
  std::string config_path = o.config;
  const fs::path beside = fs::path(o.log).parent_path() / "config.yaml";
  if (config_path.empty() && fs::is_regular_file(beside)) config_path = beside.string();
  io::ScenarioConfig cfg =
      config_path.empty() ? io::ScenarioConfig{} : io::loadScenario(config_path);
  // The log holds what the controller did, so a key that would have changed it changes nothing
  // here; taken and written into the replay's config.yaml, it would say it had.
  for (const std::string& a : o.set) {
    if (a.find('=') == std::string::npos || a.find('=') == 0)
      throw std::runtime_error("--set '" + a + "': expected key=value");
    const std::string key = a.substr(0, a.find('='));
    // The map controller's keys (its smoothing, height moves, search, trim and horizon) changed
    // what the log holds, not how its map is built.
    static const std::set<std::string> controller_keys = {"map.mu",
                                                          "map.delta_rad",
                                                          "map.max_z_shift_m",
                                                          "map.search_after_s",
                                                          "map.search_depth_m",
                                                          "map.search_sweep_m",
                                                          "map.edge_turn_rad",
                                                          "map.max_age_s",
                                                          "map.range_gain"};
    const bool used = (key.rfind("map.", 0) == 0 && key.rfind("map.initial_", 0) != 0 &&
                       key.rfind("map.register", 0) != 0 && controller_keys.count(key) == 0) ||
                      key.rfind("reconstruction.", 0) == 0 || key.rfind("evaluation.", 0) == 0 ||
                      key.rfind("object.", 0) == 0 || key == "controller.D_g_m" ||
                      key == "controller.rate_hz" || key == "seed";
    if (!used)
      throw std::runtime_error(
          "--set " + key +
          ": a replay rebuilds the map and its products from the log, and "
          "uses only the map's own map.* keys (not map.register*, map.initial_* or the map "
          "controller's), reconstruction.*, "
          "evaluation.*, object.*, controller.D_g_m, controller.rate_hz and "
          "seed");
  }
  io::applyOverrides(cfg, o.set);
  io::validate(cfg, io::Use::Replay);
  // The truth: --truth (world frame, as is), else the config's object as placed; without a
  // config there is no truth to assume.
  std::optional<scene::TriangleMesh> truth;
  if (!o.truth.empty())
    truth = scene::loadMesh(o.truth);
  else if (!o.no_truth && !config_path.empty())
    truth = session::truthMesh(cfg);
  const std::string out =
      o.out.empty() ? io::uniqueFolder((fs::path(o.log).parent_path() / "replay").string()) : o.out;
  // Scored against another file (--truth) or nothing (--no-truth), the folder still records the
  // config's object its map is of, where that loads, so that `run --continue` of it can tell
  // whether the file still holds it. One that does not load records nothing: the folder is then
  // checked by the object's name alone, as one from another machine.
  std::optional<scene::TriangleMesh> own;
  if ((!o.truth.empty() || o.no_truth) && !config_path.empty() && !cfg.object.mesh.empty()) {
    try {
      own = session::truthMesh(cfg);
    } catch (const std::exception&) {
    }
  }
  std::cout << session::replay(o.log, cfg, truth, out, o.force, o.truth, own ? &*own : nullptr);
  if (!truth) std::cout << "note: no truth mesh (give --truth or --config): nothing was scored\n";
}

}  // namespace

void addReplayCommand(CLI::App& app) {
  auto o = std::make_shared<ReplayOptions>();
  CLI::App* cmd = app.add_subcommand(
      "replay", "Rebuild the map, the reconstruction and the metrics from a session's log.csv");
  cmd->add_option("log", o->log, "log.csv of a run (or a real robot's log in its columns)")
      ->required()
      ->check(nonEmpty());
  cmd->add_option("--config", o->config,
                  "Scenario with the map, reconstruction and D_g settings (default: config.yaml "
                  "beside the log, else the built-in defaults)")
      ->check(nonEmpty());
  cmd->add_option("--truth", o->truth,
                  "Ground-truth mesh in the log's world frame (default: the config's object)")
      ->check(nonEmpty());
  cmd->add_flag("--no-truth", o->no_truth, "Do not score against the config's object");
  cmd->add_option("--set", o->set,
                  "Override a config key, e.g. --set reconstruction.method=poisson")
      ->expected(1)
      ->allow_extra_args(false)  // one value each: a scenario after it is not another --set
      ->take_all();
  CLI::Option* out = cmd->add_option("--out", o->out,
                                     "Output folder (default: replay/ beside the log, made unique)")
                         ->check(nonEmpty());
  // Without --out the folder is a new one, and there is nothing to replace.
  cmd->add_flag("--force", o->force, "Replace an existing --out folder")->needs(out);
  cmd->callback([o] { runReplay(*o); });
}

}  // namespace surfmap::app
