// The surfmap subcommands: each registers itself on the CLI11 app; no algorithms live in app/.
#pragma once

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "surfmap/scene/mesh.hpp"

namespace surfmap::app {

// The exit statuses, as diff and grep use them: 0 done; 1 an error in the input or the work (one
// line naming it); 2 a command line surfmap cannot parse (an unknown command or option, a bad
// option value); 3 `bench --reference`: the results differ from the reference.
enum ExitStatus : int { kExitOk = 0, kExitError = 1, kExitUsage = 2, kExitDiffers = 3 };

// A one-line error whose exit status is not kExitError.
class CommandFailure : public std::runtime_error {
 public:
  CommandFailure(ExitStatus status, const std::string& what)
      : std::runtime_error(what), status_(status) {}
  ExitStatus status() const { return status_; }

 private:
  ExitStatus status_;
};

void addBenchCommand(CLI::App& app);
void addEvaluateCommand(CLI::App& app);
void addMeshCommand(CLI::App& app);
void addReconstructCommand(CLI::App& app);
void addReplayCommand(CLI::App& app);
void addRunCommand(CLI::App& app);

// Checks for numeric options, shared by every subcommand (options.cpp). Their messages name the
// rule and the value ("--seed: must be a whole number >= 0, got -3", "--density: 'abc' is not a
// number"; CLI11 puts the option first); CLI11's own PositiveNumber and Range print the range of
// a double (a 309-digit maximum) and call a word "not in range".
//
// A whole number in [min, max], written in digits.
CLI::Validator wholeNumber(std::uint64_t min,
                           std::uint64_t max = std::numeric_limits<std::int64_t>::max());
// A finite number > 0, at most max.
CLI::Validator positiveNumber(double max = HUGE_VAL);
// A finite number, at most max.
CLI::Validator finiteNumber(double max = HUGE_VAL);
// Comma-separated finite numbers > 0, each at most max, none empty. An option of a vector with
// CLI11's delimiter drops an empty item ("1,,2" read as 1,2, "1," as 1): this one is given the
// whole text and splitPositiveList() makes the numbers.
CLI::Validator positiveList(double max = HUGE_VAL);
std::vector<double> splitPositiveList(const std::string& text);

// A path given as '' (which would silently mean the option's default): refused.
CLI::Validator nonEmpty();

// Whether the file name ends in one of the mesh extensions surfmap reads and writes (.ply .obj
// .stl .off .glb .gltf, any case).
bool hasMeshExtension(const std::string& path);

// Refuses a mesh file name surfmap cannot write (checked before the work, so that a typo does not
// cost its run time).
void checkMeshExtension(const std::string& path);

// Refuses (std::runtime_error, one line starting with `what` and the path) an output file that
// could not be written once the work is done: a folder, or one whose folder does not exist and
// cannot be made, or takes no new file. Leaves nothing behind: the test makes and removes a
// temporary folder in the nearest folder that exists. Refuses too a file that is one of `inputs`
// (the same file by any name), which the output would replace, and, unless `force`, a file that
// exists: as `run`, `bench` and `replay` refuse an existing --out folder, no command replaces a
// file the user did not ask to replace.
void checkOutputFile(const std::string& path, const std::string& what,
                     const std::vector<std::string>& inputs, bool force);
// The same for a mesh file and what its writer puts beside it (an OBJ's .mtl, a glTF's .bin).
void checkMeshOutput(const std::string& path, const std::string& what,
                     const std::vector<std::string>& inputs, bool force);

// Writes a mesh file (scene::saveMesh, which stages it in a scratch folder beside `path`), its
// folder made if need be: a signal that ends the process meanwhile removes the scratch folder and
// the folders made for it, as an interrupted run's (a mesh of millions of triangles is written
// for seconds, and SIGTERM left an empty scratch folder beside it).
void writeMeshOutput(const scene::TriangleMesh& mesh, const std::string& path);

}  // namespace surfmap::app
