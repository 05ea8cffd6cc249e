#include "surfmap/io/run_folder.hpp"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <stdexcept>
#include <system_error>

#include "surfmap/geometry/temp_names.hpp"
#include "surfmap/io/interrupt.hpp"

namespace surfmap::io {
namespace fs = std::filesystem;

namespace {

// The folder as an absolute path without a trailing separator, so that `runs/x/`, `.` and `..`
// name the folder itself and never a file inside it.
fs::path normalised(const std::string& p) {
  fs::path n = fs::weakly_canonical(fs::absolute(p));
  if (!n.has_filename()) n = n.parent_path();
  return n;
}

// What a run, a replay or a bench writes in its folder (session::run, session::replay,
// session::writeBench; the mesh in any reconstruction format with the .mtl or .bin beside it),
// and what `surfmap reconstruct` writes beside a run's points by default (points_mesh.*).
bool writtenBySurfmap(const std::string& name) {
  static const std::regex names(
      R"((config\.yaml|log\.csv|metrics\.json|points\.(ply|pcd)|swept\.ply|map\.bt|section\.csv)"
      R"(|(points_)?mesh\.(ply|obj|mtl|stl|off|gltf|glb|bin)|mesh_error\.ply)"
      R"(|fig[0-9]+_[a-z_]+\.(png|svg))"
      R"(|bench\.(md|csv|json)))");
  return std::regex_match(name, names);
}

// --force replaces only what surfmap wrote: an empty folder, or a run, replay or bench folder
// that holds nothing but the files those write (and the figures' gnuplot scripts in plots/). Two
// marker files alone are not enough: a project folder with a config.yaml and a metrics.json of
// its own would go with everything else in it. Returns why `p` is not one ("" when it is).
std::string notARunFolder(const fs::path& p) {
  if (!fs::is_directory(p)) return "it is not a folder";
  const auto foreign = [](const std::string& name) {
    return "it holds '" + name + "', which surfmap does not write";
  };
  for (const fs::directory_entry& e : fs::directory_iterator(p)) {
    const std::string name = e.path().filename().string();
    if (e.is_symlink() || !(e.is_regular_file() || e.is_directory())) return foreign(name);
    if (e.is_regular_file() && !writtenBySurfmap(name)) return foreign(name);
    if (e.is_directory() && name == "plots") {
      for (const fs::directory_entry& f : fs::directory_iterator(e.path()))
        if (f.is_symlink() || !f.is_regular_file() ||
            !(f.path().extension() == ".gp" || f.path().extension() == ".csv"))
          return foreign("plots/" + f.path().filename().string());
    } else if (e.is_directory()) {
      // A replay's default folder is replay (replay-2, ...) inside the run it replays; a hidden
      // .replay*.tmp-PID is one a killed replay left (a signal it could catch removes it).
      static const std::regex replay(R"(replay(-[0-9]+)?)"),
          left(R"(\.replay(-[0-9]+)?\.tmp-[0-9]+)");
      if (std::regex_match(name, left)) continue;
      if (!std::regex_match(name, replay)) return foreign(name + "/");
      const std::string inner = notARunFolder(e.path());
      if (!inner.empty()) return name + "/: " + inner;
    }
  }
  const bool marked = (fs::exists(p / "config.yaml") && fs::exists(p / "metrics.json")) ||
                      (fs::exists(p / "bench.json") && fs::exists(p / "bench.md"));
  return marked ? "" : "it has neither config.yaml and metrics.json nor bench.json and bench.md";
}

// Whether `inside` is `folder` or lies under it (both absolute and normalised).
bool within(const fs::path& inside, const fs::path& folder) {
  return std::mismatch(folder.begin(), folder.end(), inside.begin(), inside.end()).first ==
         folder.end();
}

// Writes `contents` to `file`, the flush at close included (where a full disk shows); on a failure
// throws "cannot write 'named': <reason>". The stream keeps no reason: the failed call's errno is
// the best there is (ENOSPC, ENOENT).
void writeOrThrow(const fs::path& file, const std::string& contents, const std::string& named) {
  errno = 0;
  std::ofstream f(file, std::ios::binary);
  f << contents;
  f.close();
  if (f) return;
  const int why = errno;
  throw std::runtime_error("cannot write '" + named + "'" +
                           (why != 0 ? std::string(": ") + std::strerror(why) : std::string()));
}

}  // namespace

bool RunFolder::holds(const std::string& path) const {
  return !path.empty() && within(normalised(path), fs::path(final_));
}

RunFolder::RunFolder(const std::string& final_path, bool overwrite,
                     const std::vector<std::string>& inputs)
    : final_(normalised(final_path).string()), shown_(final_path), overwrite_(overwrite) {
  // "runs/x/" is shown as "runs/x"; nothing else is changed ("a/../r" after a link "a" is not
  // "r").
  while (shown_.size() > 1 && shown_.back() == '/') shown_.pop_back();
  const fs::path cwd = fs::current_path();
  const fs::path target(final_);
  // The working folder, one above it, or the root is never a run folder to write or replace.
  if (target == target.root_path() || within(cwd, target))
    throw std::runtime_error("output folder '" + final_path +
                             "' is the working folder or above it; choose a new folder for --out");
  // Replaced at the end, the folder would take the command's own inputs with it.
  for (const std::string& input : inputs)
    if (!input.empty() && within(normalised(input), target))
      throw std::runtime_error("output folder '" + shown_ + "' holds this command's input '" +
                               input + "'; choose another --out");
  if (const std::string link = danglingLinkAbove(final_); !link.empty())
    throw std::runtime_error("cannot create the run folder '" + final_path + "': " + link);
  if (fs::exists(target) && !(fs::is_directory(target) && fs::is_empty(target))) {
    // --force is offered only where it would replace the folder: a file, or a folder of other
    // files, it never replaces, and "pass --force" sent the user to a second refusal.
    if (!fs::is_directory(target))
      throw std::runtime_error("output folder '" + shown_ +
                               "' is a file, not a folder; choose another --out");
    const std::string why = notARunFolder(target);
    if (!why.empty())
      throw std::runtime_error("output folder '" + shown_ + "' exists and is not a surfmap run " +
                               "folder (" + why + "); choose another --out" +
                               (overwrite ? " (--force replaces only run folders)" : ""));
    if (!overwrite)
      throw std::runtime_error("output folder '" + shown_ +
                               "' already exists; choose another --out or pass --force");
  }
  const fs::path parent = fs::absolute(final_).parent_path();
  // The folders above it that are not there yet are made here, and go again unless committed.
  for (const fs::path& p : missingFolders(final_)) created_.push_back(p.string());
  // ".<name>.tmp-<pid>", hidden beside it.
  temp_ = tempBeside((parent / fs::path(final_).filename()).string(), ".");
  // Registered before anything is made, so that a signal from here on finds all of it (the
  // handler passes over what is not there yet).
  interrupt_slots_.push_back(removeOnInterrupt(temp_));
  for (const std::string& p : created_) interrupt_slots_.push_back(removeOnInterrupt(p, false));
  // Errors name the folder the user asked for, not the temporary one beside it.
  const auto cannot = [&](const std::error_code& e) {
    removeCreatedParents();
    forgetOnInterrupt();
    return std::runtime_error("cannot create the run folder '" + final_path + "': " + e.message());
  };
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw cannot(ec);
  fs::remove_all(temp_, ec);
  if (!fs::create_directory(temp_, ec))
    throw cannot(ec ? ec : std::make_error_code(std::errc::file_exists));
}

void RunFolder::forgetOnInterrupt() noexcept {
  for (const int slot : interrupt_slots_) io::forgetOnInterrupt(slot);
  interrupt_slots_.clear();
}

RunFolder::~RunFolder() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(temp_, ec);
    removeCreatedParents();
  }
  forgetOnInterrupt();
}

void RunFolder::removeCreatedParents() noexcept {
  removeMadeFolders({created_.begin(), created_.end()});
}

std::vector<fs::path> missingFolders(const std::string& path) {
  std::vector<fs::path> made;
  std::error_code ec;
  for (fs::path f = fs::absolute(path).parent_path();
       !f.empty() && !fs::exists(fs::symlink_status(f, ec)) && f != f.root_path();
       f = f.parent_path())
    made.push_back(f);
  return made;
}

std::string danglingLinkAbove(const std::string& path) {
  std::error_code ec;
  for (fs::path f = fs::absolute(path).parent_path(); !f.empty() && f != f.root_path();
       f = f.parent_path())
    if (fs::is_symlink(fs::symlink_status(f, ec)) && !fs::exists(f, ec))
      return "'" + f.string() + "' is a link to '" + fs::read_symlink(f, ec).string() +
             "', which does not exist";
  return {};
}

void removeMadeFolders(const std::vector<fs::path>& made) noexcept {
  std::error_code ec;
  for (const fs::path& f : made)
    if (!fs::remove(f, ec)) break;
}

std::string RunFolder::path(const std::string& name) const {
  return (fs::path(temp_) / name).string();
}

void RunFolder::write(const std::string& name, const std::string& contents) const {
  const fs::path p = fs::path(temp_) / name;
  fs::create_directories(p.parent_path());
  // Named where the user will look for it, not by the hidden folder it is written in first.
  writeOrThrow(p, contents, (fs::path(shown_) / name).string());
}

void RunFolder::commit() {
  std::error_code ec;
  if (fs::exists(final_)) {
    if (!overwrite_ && !fs::is_empty(final_))
      throw std::runtime_error("output folder '" + shown_ + "' appeared during the run");
    // From here a signal must not take the new run as well as the old one: it stays, hidden.
    forgetOnInterrupt();
    fs::remove_all(final_, ec);
  }
  fs::rename(temp_, final_, ec);
  if (ec) throw std::runtime_error("cannot move the run to '" + shown_ + "': " + ec.message());
  committed_ = true;
  forgetOnInterrupt();
}

std::string folderName(const std::string& name, const std::string& fallback) {
  std::string stem = name;
  for (char& ch : stem)
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '-' && ch != '_' && ch != '.')
      ch = '_';
  stem.erase(0, stem.find_first_not_of("._-"));
  // A folder name, not a file's worth of text: a 10,000-character scenario name made the run
  // folder's name longer than a file system takes.
  constexpr std::size_t kLongest = 100;
  if (stem.size() > kLongest) stem.resize(kLongest);
  return stem.empty() ? fallback : stem;
}

std::string uniqueFolder(const std::string& base) {
  if (!fs::exists(base)) return base;
  for (int i = 2;; ++i) {
    const std::string candidate = base + "-" + std::to_string(i);
    if (!fs::exists(candidate)) return candidate;
  }
}

void writeFileAtomic(const std::string& path, const std::string& contents) {
  const std::string tmp = tempBeside(path);
  std::error_code ec;
  try {
    writeOrThrow(tmp, contents, path);
  } catch (const std::runtime_error&) {
    fs::remove(tmp, ec);
    throw;
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw std::runtime_error("cannot write '" + path + "': " + ec.message());
  }
}

}  // namespace surfmap::io
