// The reconstruction runs in a forked child (reconstruction.cpp), which inherits its parent's
// heap. CGAL's advancing front orders some of its candidates by handle address, and the
// addresses the child's allocator hands out depend on what the parent allocated and freed
// before: inside one process (a bench suite) the same points could mesh into a few different
// faces. So the child switches every C++ allocation to a fresh arena, with size classes and LIFO
// free lists: given the same sequence of allocations, the same relative layout, whatever the
// parent's heap holds. (glibc's malloc has no way to start a fresh, private heap; an exec'd
// worker would need its own executable.) Outside the child, the replaced operators are malloc and
// free behind one flag test.
#include "child_heap.hpp"

#include <sys/mman.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <initializer_list>
#include <new>

namespace surfmap::reconstruction::detail {
namespace {

constexpr std::size_t kHeader = 16;                        // the block's size, before its payload
constexpr std::size_t kSmallLimit = std::size_t{1} << 16;  // size classes of 16 bytes up to here
constexpr std::size_t kClasses = kSmallLimit / 16 + 1;

struct FreeBlock {
  FreeBlock* next;
};

struct Arena {
  bool active = false;
  char* base = nullptr;
  char* top = nullptr;
  char* end = nullptr;
  FreeBlock* small[kClasses] = {};
  FreeBlock* large = nullptr;  // freed blocks above kSmallLimit, first fit
};

Arena arena;

std::size_t& sizeOf(void* payload) {
  return *reinterpret_cast<std::size_t*>(static_cast<char*>(payload) - kHeader);
}

// A fresh block from the arena's top, or nullptr when the arena is full.
void* bump(std::size_t bytes, std::size_t align) {
  const auto at = reinterpret_cast<std::uintptr_t>(arena.top) + kHeader;
  const std::uintptr_t payload = (at + align - 1) / align * align;
  if (payload + bytes > reinterpret_cast<std::uintptr_t>(arena.end)) return nullptr;
  arena.top = reinterpret_cast<char*>(payload + bytes);
  void* p = reinterpret_cast<void*>(payload);
  sizeOf(p) = bytes;
  return p;
}

// nullptr when the arena is full: the caller falls back to malloc (release() tells the two apart
// by address), so a long reconstruction is never refused for the arena's sake.
void* arenaAlloc(std::size_t n, std::size_t align) {
  const std::size_t bytes = (n == 0 ? 16 : (n + 15) / 16 * 16);
  if (align > 16) return bump(bytes, align);  // rare; freed, they join the lists by size
  if (bytes <= kSmallLimit) {
    FreeBlock*& list = arena.small[bytes / 16];
    if (list) {
      FreeBlock* b = list;
      list = b->next;
      return b;
    }
    return bump(bytes, 16);
  }
  // Large blocks: the smallest freed one that fits, if it is at most twice the request.
  FreeBlock** best = nullptr;
  for (FreeBlock** link = &arena.large; *link; link = &(*link)->next) {
    const std::size_t size = sizeOf(*link);
    if (size >= bytes && size <= 2 * bytes && (!best || size < sizeOf(*best))) best = link;
  }
  if (best) {
    FreeBlock* b = *best;
    *best = b->next;
    return b;
  }
  return bump(bytes, 16);
}

bool inArena(void* p) {
  return arena.active && static_cast<char*>(p) >= arena.base && static_cast<char*>(p) < arena.end;
}

void arenaFree(void* p) {
  const std::size_t bytes = sizeOf(p);
  auto* b = static_cast<FreeBlock*>(p);
  FreeBlock*& list = bytes <= kSmallLimit ? arena.small[bytes / 16] : arena.large;
  b->next = list;
  list = b;
}

void* allocate(std::size_t n, std::size_t align) {
  if (n > (std::size_t{1} << 60) || align > (std::size_t{1} << 30)) throw std::bad_alloc();
  if (arena.active)
    if (void* p = arenaAlloc(n, align)) return p;
  void* p = align > alignof(std::max_align_t)
                ? std::aligned_alloc(align, (n + align - 1) / align * align)
                : std::malloc(n == 0 ? 1 : n);
  if (!p) throw std::bad_alloc();
  return p;
}

void release(void* p) noexcept {
  if (!p) return;
  if (inArena(p)) {
    arenaFree(p);
    return;
  }
  std::free(p);
}

}  // namespace

bool useFreshHeap() {
  if (arena.active) return true;
  // Address space only: pages are committed as the worker touches them.
  for (std::size_t size : {std::size_t{64} << 30, std::size_t{8} << 30, std::size_t{1} << 30}) {
    void* p = ::mmap(nullptr, size, PROT_READ | PROT_WRITE,
                     MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
    if (p == MAP_FAILED) continue;
    arena.base = arena.top = static_cast<char*>(p);
    arena.end = arena.base + size;
    arena.active = true;
    return true;
  }
  return false;
}

}  // namespace surfmap::reconstruction::detail

// The replaceable global allocation functions ([new.delete]): every form, so that no block is
// allocated by one scheme and freed by the other.
namespace rd = surfmap::reconstruction::detail;

void* operator new(std::size_t n) { return rd::allocate(n, 16); }
void* operator new[](std::size_t n) { return rd::allocate(n, 16); }
void* operator new(std::size_t n, std::align_val_t a) {
  return rd::allocate(n, static_cast<std::size_t>(a));
}
void* operator new[](std::size_t n, std::align_val_t a) {
  return rd::allocate(n, static_cast<std::size_t>(a));
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return rd::allocate(n, 16);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return rd::allocate(n, 16);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  try {
    return rd::allocate(n, static_cast<std::size_t>(a));
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  try {
    return rd::allocate(n, static_cast<std::size_t>(a));
  } catch (...) {
    return nullptr;
  }
}
void operator delete(void* p) noexcept { rd::release(p); }
void operator delete[](void* p) noexcept { rd::release(p); }
void operator delete(void* p, std::size_t) noexcept { rd::release(p); }
void operator delete[](void* p, std::size_t) noexcept { rd::release(p); }
void operator delete(void* p, std::align_val_t) noexcept { rd::release(p); }
void operator delete[](void* p, std::align_val_t) noexcept { rd::release(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { rd::release(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { rd::release(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { rd::release(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { rd::release(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { rd::release(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  rd::release(p);
}
