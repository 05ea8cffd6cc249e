// Temporary names for files written through a rename: beside their target, and short enough.
#pragma once

#include <unistd.h>

#include <algorithm>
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
  std::size_t room = 255 - std::min<std::size_t>(255, prefix.size() + suffix.size());
  if (name.size() > room) {
    // Not inside a UTF-8 character: back to the start of the one the cut would split.
    while (room > 0 && (static_cast<unsigned char>(name[room]) & 0xC0) == 0x80) --room;
    name.resize(room);
  }
  return (p.parent_path() / (prefix + name + suffix)).string();
}

}  // namespace surfmap
