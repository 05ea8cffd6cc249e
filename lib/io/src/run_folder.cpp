#include "surfmap/io/run_folder.hpp"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>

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

// --force replaces only what surfmap wrote: an empty folder, a previous run folder or a previous
// `surfmap bench` folder.
bool isRunFolder(const fs::path& p) {
  return fs::is_directory(p) &&
         (fs::is_empty(p) || (fs::exists(p / "config.yaml") && fs::exists(p / "metrics.json")) ||
          (fs::exists(p / "bench.json") && fs::exists(p / "bench.md")));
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

RunFolder::RunFolder(const std::string& final_path, bool overwrite)
    : final_(normalised(final_path).string()), shown_(final_path), overwrite_(overwrite) {
  // "runs/x/" is shown as "runs/x"; nothing else is changed ("a/../r" after a link "a" is not
  // "r").
  while (shown_.size() > 1 && shown_.back() == '/') shown_.pop_back();
  const fs::path cwd = fs::current_path();
  const fs::path target(final_);
  // The working folder, one above it, or the root is never a run folder to write or replace.
  if (target == target.root_path() || cwd == target ||
      std::mismatch(target.begin(), target.end(), cwd.begin(), cwd.end()).first == target.end())
    throw std::runtime_error("output folder '" + final_path +
                             "' is the working folder or above it; choose a new folder for --out");
  if (fs::exists(target) && !(fs::is_directory(target) && fs::is_empty(target))) {
    if (!overwrite)
      throw std::runtime_error("output folder '" + shown_ +
                               "' already exists; choose another --out or pass --force");
    if (!isRunFolder(target))
      throw std::runtime_error("output folder '" + shown_ +
                               "' is not a surfmap run folder; --force replaces only those");
  }
  const fs::path parent = fs::absolute(final_).parent_path();
  // The folders above it that are not there yet are made here, and go again unless committed.
  for (fs::path p = parent; !p.empty() && !fs::exists(p) && p != p.root_path(); p = p.parent_path())
    created_.push_back(p.string());
  temp_ =
      (parent / ("." + fs::path(final_).filename().string() + ".tmp-" + std::to_string(::getpid())))
          .string();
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
  // Deepest first, and only while empty: something another process put there stays.
  std::error_code ec;
  for (const std::string& p : created_)
    if (!fs::remove(p, ec)) break;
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
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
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
