// The surfmap subcommands: each registers itself on the CLI11 app; no algorithms live in app/.
#pragma once

#include <CLI/CLI.hpp>

namespace surfmap::app {

void addBenchCommand(CLI::App& app);
void addEvaluateCommand(CLI::App& app);
void addMeshCommand(CLI::App& app);
void addReconstructCommand(CLI::App& app);
void addReplayCommand(CLI::App& app);
void addRunCommand(CLI::App& app);

}  // namespace surfmap::app
