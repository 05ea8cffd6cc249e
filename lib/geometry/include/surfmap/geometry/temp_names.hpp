// Temporary names for files written through a rename: beside their target, and short enough.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

namespace surfmap {

// A temporary name in `path`'s folder: prefix + its file name + ".tmp-<pid>", the file name cut
// so that the whole stays within the 255 bytes a file name may have (a legal 250-character
// target failed with "File name too long" for its temporary name alone).
inline std::string tempBeside(const std::string& path, const std::string& prefix = "") {
  const std::filesystem::path p(path);
  const std::string suffix = ".tmp-" + std::to_string(::getpid());
  std::string name = p.filename().string();
  const std::size_t room = 255 - prefix.size() - suffix.size();
  if (name.size() > room) name.resize(room);
  return (p.parent_path() / (prefix + name + suffix)).string();
}

}  // namespace surfmap
