// The checks shared by the subcommands' options (commands.hpp).
#include <stdlib.h>  // mkdtemp (POSIX)
#include <unistd.h>  // access

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <system_error>

#include "commands.hpp"
#include "surfmap/geometry/temp_names.hpp"
#include "surfmap/geometry/text_formats.hpp"
#include "surfmap/io/interrupt.hpp"
#include "surfmap/io/run_folder.hpp"

namespace surfmap::app {
namespace {

std::string shortest(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace

CLI::Validator wholeNumber(std::uint64_t min, std::uint64_t max) {
  // A bound in the millions reads as a range; one near the integer's limit is no rule to a user.
  const bool bounded = max < (std::uint64_t{1} << 53);
  const std::string rule = bounded ? "from " + std::to_string(min) + " to " + std::to_string(max)
                                   : ">= " + std::to_string(min);
  return CLI::Validator(
      [=](std::string& s) -> std::string {
        double ignored = 0.0;
        if (!parseDecimal(s, ignored)) return "'" + s + "' is not a number";
        const std::string want = "must be a whole number " + rule + ", got " + s;
        const std::string given = s;
        // "+3" is 3, as a scenario's `seed: +3` reads (YAML's integers take the sign).
        if (s.size() > 1 && s[0] == '+' &&
            s.find_first_not_of("0123456789", 1) == std::string::npos)
          s.erase(0, 1);
        if (s.find_first_not_of("0123456789") != std::string::npos) return want;
        // CLI11 converts "010" as octal (seed 8), as YAML does in a scenario or a bench suite.
        if (s.size() > 1 && s[0] == '0')
          return "write it without a leading 0 (it would read as octal), got " + given;
        errno = 0;
        const unsigned long long v = std::strtoull(s.c_str(), nullptr, 10);
        if (errno == ERANGE || v > max)
          return "must be a whole number from " + std::to_string(min) + " to " +
                 std::to_string(max) + ", got " + given;
        if (v < min) return want;
        return {};
      },
      bounded ? "IN [" + std::to_string(min) + ", " + std::to_string(max) + "]"
              : (min == 0 ? std::string("NONNEGATIVE") : ">= " + std::to_string(min)));
}

CLI::Validator positiveNumber(double max) {
  return CLI::Validator(
      [=](std::string& s) -> std::string {
        double v = 0.0;
        if (!parseDecimal(s, v)) return "'" + s + "' is not a number";
        if (!(v > 0.0)) return "must be a number > 0, got " + s;  // nan too
        if (v > max) return "must be at most " + shortest(max) + ", got " + s;
        if (!std::isfinite(v)) return "must be a finite number > 0, got " + s;
        return {};
      },
      std::isfinite(max) ? "IN (0, " + shortest(max) + "]" : "POSITIVE");
}

namespace {

// The comma-separated items of a list (or one per line), blanks around each removed, empty ones
// kept.
std::vector<std::string> listItems(const std::string& text) {
  std::vector<std::string> items;
  std::size_t from = 0;
  while (true) {
    // A newline is where CLI11 joined the option given twice (--thresholds 1 --thresholds 2).
    const std::size_t comma = text.find_first_of(",\n", from);
    std::string item =
        text.substr(from, comma == std::string::npos ? std::string::npos : comma - from);
    const std::size_t first = item.find_first_not_of(" \t");
    item = first == std::string::npos
               ? std::string()
               : item.substr(first, item.find_last_not_of(" \t") - first + 1);
    items.push_back(item);
    if (comma == std::string::npos) return items;
    from = comma + 1;
  }
}

}  // namespace

std::vector<double> splitPositiveList(const std::string& text) {
  std::vector<double> out;
  for (const std::string& item : listItems(text)) {
    double v = 0.0;
    parseDecimal(item, v);
    out.push_back(v);
  }
  return out;
}

CLI::Validator positiveList(double max) {
  const CLI::Validator each = positiveNumber(max);
  return CLI::Validator(
      [=](std::string& s) -> std::string {
        if (s.find_first_not_of(" \t") == std::string::npos) return "give at least one number";
        for (std::string item : listItems(s)) {
          if (item.empty())
            return "'" + s + "' has an empty item: give numbers separated by single commas";
          const std::string why = each(item);
          if (!why.empty()) return why;
        }
        return {};
      },
      each.get_description());
}

CLI::Validator finiteNumber(double max) {
  return CLI::Validator(
      [=](std::string& s) -> std::string {
        double v = 0.0;
        if (!parseDecimal(s, v)) return "'" + s + "' is not a number";
        if (v > max) return "must be at most " + shortest(max) + ", got " + s;
        if (!std::isfinite(v)) return "must be a finite number, got " + s;
        return {};
      },
      std::isfinite(max) ? "AT MOST " + shortest(max) : "FINITE");
}

CLI::Validator nonEmpty() {
  return CLI::Validator(
      [](std::string& s) -> std::string { return s.empty() ? "must not be empty" : ""; }, "");
}

bool hasMeshExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const char* mesh : {".ply", ".obj", ".stl", ".off", ".glb", ".gltf"})
    if (ext == mesh) return true;
  return false;
}

void checkMeshExtension(const std::string& path) {
  if (hasMeshExtension(path)) return;
  throw std::runtime_error("cannot write mesh '" + path +
                           "': use a .ply, .obj, .stl, .glb, .gltf or .off name");
}

void checkOutputFile(const std::string& path, const std::string& what,
                     const std::vector<std::string>& inputs, bool force) {
  namespace fs = std::filesystem;
  const std::string named = what + " '" + path + "'";
  const fs::path file = fs::absolute(path);
  std::error_code ec;
  if (fs::is_directory(file, ec))
    throw std::runtime_error(named + " is a folder; give a file name");
  for (const std::string& input : inputs)
    if (!input.empty() && fs::equivalent(file, input, ec))
      throw std::runtime_error(named + " is this command's input '" + input +
                               "': writing it would replace it; give another file name");
  if (const std::string link = io::danglingLinkAbove(file.string()); !link.empty())
    throw std::runtime_error(named + ": " + link);
  const fs::path folder = file.parent_path();
  fs::path existing = folder;
  while (!fs::exists(existing, ec) && existing != existing.root_path())
    existing = existing.parent_path();
  if (!fs::is_directory(existing, ec))
    throw std::runtime_error(named + ": '" + existing.string() + "' is not a folder");
  // Only an attempt tells: permissions, a read-only mount or a file system such as /proc.
  std::string probe = (existing / ".surfmap-write-test-XXXXXX").string();
  if (mkdtemp(probe.data()) == nullptr) {
    const std::string why = std::strerror(errno);
    throw std::runtime_error(
        named + ": cannot " +
        (existing == folder ? "write in the folder '" : "create the folder '") + folder.string() +
        "': " + why);
  }
  fs::remove(probe, ec);
  if (fs::exists(file, ec) && !force)
    throw std::runtime_error(named + " already exists; pass --force to replace it");
  if (fs::exists(file, ec) && ::access(file.c_str(), W_OK) != 0)
    throw std::runtime_error(named + " cannot be replaced: " + std::strerror(errno));
}

void checkMeshOutput(const std::string& path, const std::string& what,
                     const std::vector<std::string>& inputs, bool force) {
  checkOutputFile(path, what, inputs, force);
  // assimp writes an OBJ's materials and a glTF's buffers beside it, under the same stem.
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  const char* companion = ext == ".obj" ? ".mtl" : ext == ".gltf" ? ".bin" : nullptr;
  if (companion)
    checkOutputFile(std::filesystem::path(path).replace_extension(companion).string(),
                    what + "'s " + (ext == ".obj" ? "material file" : "buffer file"), inputs,
                    force);
}

void writeMeshOutput(const scene::TriangleMesh& mesh, const std::string& path) {
  namespace fs = std::filesystem;
  const std::vector<fs::path> made = io::missingFolders(path);
  // The scratch folder first: slots are few (8), and it is what must not be left. Then the
  // folders made for it, deepest first, which an interrupt removes where still empty.
  std::vector<int> slots = {io::removeOnInterrupt(tempBeside(path))};
  for (const fs::path& f : made) slots.push_back(io::removeOnInterrupt(f.string(), false));
  const auto forget = [&] {
    for (const int slot : slots) io::forgetOnInterrupt(slot);
  };
  std::error_code ec;
  try {
    if (!made.empty() && !fs::create_directories(made.front(), ec) && ec)
      throw std::runtime_error("cannot create folder '" + made.front().string() +
                               "': " + ec.message());
    scene::saveMesh(mesh, path);
  } catch (...) {
    forget();
    io::removeMadeFolders(made);  // nothing is left of a mesh not written
    throw;
  }
  forget();
}

}  // namespace surfmap::app
