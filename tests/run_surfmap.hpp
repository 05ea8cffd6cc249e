// The surfmap executable run from the source tree, for the command-line tests.
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace surfmap_test {

struct Result {
  int code = 0;
  std::string output;  // stdout and stderr together
};

// Runs in `folder` (default: the source tree, so that relative paths such as meshes/ resolve),
// after the shell commands `before` where given (such as a ulimit).
inline Result runSurfmap(const std::string& args, const std::string& folder = SURFMAP_SOURCE_DIR,
                         const std::string& before = "") {
  const std::string cmd = "cd '" + folder + "' && " + (before.empty() ? "" : before + " && ") +
                          "'" + SURFMAP_EXE + "' " + args + " 2>&1";
  Result r;
  FILE* p = popen(cmd.c_str(), "r");
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), buf.size(), p)) r.output += buf.data();
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

}  // namespace surfmap_test
