// A run's output folder, built under a temporary name and renamed only when complete, so a
// failed or interrupted run leaves nothing half-written (interrupted by a signal: see
// interrupt.hpp).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace surfmap::io {

class RunFolder {
 public:
  // Refuses (std::runtime_error) a final path that exists and is not an empty folder, unless
  // overwrite is set and it holds only what a surfmap run, replay or bench writes; refuses one
  // that holds any of `inputs` (the command's input files, which the replacement would delete).
  // Creates the temporary folder beside it (and the folders above it). A folder that cannot be
  // made is an error naming final_path.
  RunFolder(const std::string& final_path, bool overwrite,
            const std::vector<std::string>& inputs = {});
  // Removes the temporary folder, and the folders above it that the constructor made, unless
  // commit() succeeded.
  ~RunFolder();
  RunFolder(const RunFolder&) = delete;
  RunFolder& operator=(const RunFolder&) = delete;

  // Writes a file inside the folder (name relative to it).
  void write(const std::string& name, const std::string& contents) const;
  // Path of a file inside the temporary folder, for writers that take a path.
  std::string path(const std::string& name) const;
  // Renames the temporary folder to the final path.
  void commit();
  const std::string& finalPath() const { return final_; }
  // Whether `path` is the final folder or lies inside it.
  bool holds(const std::string& path) const;
  // The final path as the user gave it (relative stays relative), for messages.
  const std::string& shownPath() const { return shown_; }

 private:
  void removeCreatedParents() noexcept;

  std::string final_, shown_, temp_;
  std::vector<std::string> created_;  // folders above final_ made by the constructor, deepest first
  bool overwrite_ = false, committed_ = false;
  // removeOnInterrupt's slots while the temporary folder exists: it, then the folders created.
  std::vector<int> interrupt_slots_;
  void forgetOnInterrupt() noexcept;  // the slots above
};

// The first of base, base-2, base-3, ... that does not exist yet.
std::string uniqueFolder(const std::string& base);

// A scenario's or suite's name as one folder name: letters, digits and - _ . kept, everything
// else (a '/' above all) '_', and never starting with . - or _ (a hidden folder, an option, or
// what "../../etc" leaves): "etc". `fallback` when nothing is left.
std::string folderName(const std::string& name, const std::string& fallback);

// Writes a file through a temporary name and a rename.
void writeFileAtomic(const std::string& path, const std::string& contents);

// The folders above the file or folder `path` that are not there, deepest first: what writing it
// makes, and what a failed write removes again (removeMadeFolders). A link is there, dangling or
// not (a dangling one was taken for a folder not there, and deleted after a failed write).
std::vector<std::filesystem::path> missingFolders(const std::string& path);
// Removes the folders of missingFolders that are still empty, deepest first, stopping at one that
// is not (something another process put there stays) or cannot be removed.
void removeMadeFolders(const std::vector<std::filesystem::path>& made) noexcept;
// Where one of the folders above `path` is a link to nothing, the sentence that says so ("'x' is
// a link to 'y', which does not exist"); empty otherwise. Writing through it would fail with the
// system's "File exists".
std::string danglingLinkAbove(const std::string& path);

}  // namespace surfmap::io
