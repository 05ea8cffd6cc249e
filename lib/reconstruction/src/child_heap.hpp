// A deterministic heap for the forked reconstruction worker (see child_heap.cpp).
#pragma once

namespace surfmap::reconstruction::detail {

// From this call on, every C++ allocation of this process comes from a fresh arena whose layout
// depends only on the sequence of allocations made after it. Call once, in the forked child
// only: its memory is never returned. Returns false (and changes nothing) when the arena cannot
// be reserved.
bool useFreshHeap();

}  // namespace surfmap::reconstruction::detail
