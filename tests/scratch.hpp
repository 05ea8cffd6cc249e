// Scratch folders for the tests. Each test process gets a root of its own, made with mkdtemp in
// the system's temporary folder (TMPDIR, else /tmp), so that two runs of the suite at once (two
// checkouts, or `ctest -j`, which runs every test in a process of its own) never write into each
// other's files; the root goes, with everything in it, when the process exits normally.
#pragma once

#include <stdlib.h>  // mkdtemp (POSIX)

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <system_error>

namespace surfmap_test {

class ScratchRoot {
 public:
  ScratchRoot() {
    std::string pattern = (std::filesystem::temp_directory_path() / "surfmap_test_XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr)
      throw std::runtime_error("cannot make a scratch folder " + pattern + ": " +
                               std::strerror(errno));
    path_ = pattern;
  }
  ~ScratchRoot() {
    std::error_code ignored;  // a test may have left a file read-only; nothing to do about it now
    std::filesystem::remove_all(path_, ignored);
  }
  ScratchRoot(const ScratchRoot&) = delete;
  ScratchRoot& operator=(const ScratchRoot&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// This process's scratch root, made on first use.
inline const std::filesystem::path& scratchRoot() {
  static const ScratchRoot root;
  return root.path();
}

// The folder `name` in the scratch root, made empty.
inline std::filesystem::path scratchDir(const std::string& name) {
  const std::filesystem::path p = scratchRoot() / name;
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

}  // namespace surfmap_test
