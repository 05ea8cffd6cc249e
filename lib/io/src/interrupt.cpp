#include "surfmap/io/interrupt.hpp"

#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <initializer_list>

namespace surfmap::io {
namespace {

constexpr int kSlots = 8;
constexpr std::size_t kPathMax = 4096;

// Written by the registering thread, read by the handler: `armed` is set only once `path` is
// complete, and cleared before the slot is reused.
struct Slot {
  std::atomic<bool> used{false};
  std::atomic<bool> armed{false};
  bool whole_tree = true;
  char path[kPathMax];
};
Slot slots[kSlots];

#if defined(__linux__)
// The record getdents64 fills (linux/dirent.h, not in glibc's headers).
struct Dirent64 {
  std::uint64_t ino;
  std::int64_t off;
  unsigned short reclen;
  unsigned char type;
  char name[1];
};

// Removes the folder `name` (relative to the open folder `parent`, or absolute) with everything
// in it, by openat, getdents64, unlinkat and close alone: async-signal-safe system calls, where
// std::filesystem allocates and the interrupted thread may hold the heap's lock. Returns whether
// the folder is gone.
bool removeTree(int parent, const char* name, int depth) {
  const int fd = ::openat(parent, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  if (fd >= 0) {
    alignas(8) char buf[4096];
    // Removing entries while listing them may make the listing skip some: list again until a
    // pass removes nothing.
    for (bool removed = true; removed;) {
      removed = false;
      ::lseek(fd, 0, SEEK_SET);
      for (long n; (n = ::syscall(SYS_getdents64, fd, buf, sizeof buf)) > 0;) {
        for (long at = 0; at < n;) {
          const auto* d = reinterpret_cast<const Dirent64*>(buf + at);
          at += d->reclen;
          if (std::strcmp(d->name, ".") == 0 || std::strcmp(d->name, "..") == 0) continue;
          if (::unlinkat(fd, d->name, 0) == 0 ||
              (errno == EISDIR && depth < 8 && removeTree(fd, d->name, depth + 1)))
            removed = true;
        }
      }
    }
    ::close(fd);
  }
  return ::unlinkat(parent, name, AT_REMOVEDIR) == 0;
}

void onSignal(int sig) {
  const int saved = errno;
  for (Slot& s : slots)
    if (s.armed.load() && s.whole_tree) removeTree(AT_FDCWD, s.path, 0);
  for (Slot& s : slots)
    if (s.armed.load() && !s.whole_tree) ::rmdir(s.path);
  errno = saved;
  // End by the same signal: blocked while this handler runs, it is delivered as it returns (a
  // fault's instruction, run again, raises it anew under the default action).
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

// A forked child (the reconstruction's, a popen's shell) is not the process that made the
// folders: one that crashes, or is signalled, must not remove its parent's work under it.
void disarmInChild() {
  for (Slot& s : slots) s.armed.store(false);
}
#endif

}  // namespace

void installInterruptCleanup() {
#if defined(__linux__)
  ::pthread_atfork(nullptr, nullptr, disarmInChild);
  // The interrupts, and the crashes (an assertion's abort, a fault): a process that ends by any
  // of them leaves nothing half-written either.
  for (const int sig : {SIGINT, SIGTERM, SIGHUP, SIGABRT, SIGSEGV, SIGBUS, SIGFPE}) {
    struct sigaction old {};
    // A signal ignored when surfmap started (a job started with nohup) stays ignored.
    if (::sigaction(sig, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
    struct sigaction sa {};
    sa.sa_handler = onSignal;
    // Every signal waits while the handler runs: one arriving on top of another would otherwise
    // end the process by its default action halfway through the cleaning up.
    sigfillset(&sa.sa_mask);
    ::sigaction(sig, &sa, nullptr);
  }
#endif
}

int removeOnInterrupt(const std::string& folder, bool whole_tree) {
  if (folder.size() + 1 > kPathMax) return -1;
  for (int i = 0; i < kSlots; ++i) {
    bool expected = false;
    if (slots[i].used.compare_exchange_strong(expected, true)) {
      std::memcpy(slots[i].path, folder.c_str(), folder.size() + 1);
      slots[i].whole_tree = whole_tree;
      slots[i].armed.store(true);
      return i;
    }
  }
  return -1;
}

void forgetOnInterrupt(int slot) {
  if (slot < 0 || slot >= kSlots) return;
  slots[slot].armed.store(false);
  slots[slot].used.store(false);
}

}  // namespace surfmap::io
