// RayBatch: one cycle's rays applied to an OcTree in a single pass over the touched paths.
#include "ray_batch.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstddef>
#include <cstring>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <limits>
#include <memory>
#include <mutex>
#include <new>

namespace surfmap::mapping {
namespace {

// Spreads the 16 bits of v to every third bit.
std::uint64_t spread3(std::uint64_t v) {
  v &= 0xffffu;
  v = (v | v << 16) & 0x0000ff0000ffULL;
  v = (v | v << 8) & 0x00f00f00f00fULL;
  v = (v | v << 4) & 0x0c30c30c30c3ULL;
  v = (v | v << 2) & 0x249249249249ULL;
  return v;
}

// Bits interleaved so that bits 3L..3L+2 are octomap::computeChildIdx(key, L): sorted, the keys
// under any node form one contiguous run, in child order.
std::uint64_t morton(const octomap::OcTreeKey& key) {
  return spread3(key.k[0]) | spread3(key.k[1]) << 1 | spread3(key.k[2]) << 2;
}

// A Morton code's bits of each axis. A step along an axis is the dilated-integer increment or
// decrement of these bits (the other axes' bits forced to 1 so that a carry crosses them, or left 0
// so that a borrow does), then masked: see appendFreeCodes.
constexpr std::uint64_t kAxisMask[3] = {0x249249249249ULL, 0x249249249249ULL << 1,
                                        0x249249249249ULL << 2};

// Entries of the code vector: one 2x2x2 block of finest voxels, i.e. a leaf's parent, as
// (Morton code >> 3) << 16 | occupied mask << 8 | free mask, bit i of a mask for child i. Merging
// the voxels of a block while walking halves what is sorted and lets the tree pass stop one level
// above the leaves.
constexpr unsigned kBlockShift = 16;
std::uint64_t blockEntry(std::uint64_t code, bool occupied) {
  const std::uint64_t bit = std::uint64_t{1} << (code & 7u);
  return (code >> 3) << kBlockShift | (occupied ? bit << 8 : bit);
}
std::uint64_t blockOf(std::uint64_t entry) { return entry >> kBlockShift; }
unsigned occupiedMask(std::uint64_t entry) { return (entry >> 8) & 0xffu; }
unsigned freeMask(std::uint64_t entry) { return entry & 0xffu; }

// LSD radix sort on the block code, one byte a pass, skipping the bytes all codes share: a cycle's
// rays span a few dozen voxels, so only the low three or four bytes of its codes differ. On a
// cycle's ~1000 codes this took ~6 us against ~37 us for std::sort. The masks are not sorted on:
// entries of one block are merged afterwards whatever their order.
void radixSort(std::vector<std::uint64_t>& codes, std::vector<std::uint64_t>& scratch) {
  constexpr int kFirst = kBlockShift / 8, kPasses = 8;  // 45 block code bits above the masks
  const std::size_t n = codes.size(), half = n / 2;
  // Only the bytes in which some code differs from the first are sorted on.
  std::uint64_t differ = 0;
  for (const std::uint64_t c : codes) differ |= c ^ codes.front();
  scratch.resize(n);
  for (int p = kFirst; p < kPasses; ++p) {
    if (((differ >> (8 * p)) & 0xffu) == 0) continue;
    // The codes in two halves, each with its own counts: consecutive codes often share a byte,
    // and one count per byte value would make each increment wait for the one before.
    std::array<std::array<std::uint32_t, 256>, 2> counts{};
    const std::uint64_t* const in = codes.data();
    for (std::size_t i = 0; i < half; ++i) {
      ++counts[0][(in[i] >> (8 * p)) & 0xffu];
      ++counts[1][(in[half + i] >> (8 * p)) & 0xffu];
    }
    if (n % 2 != 0) ++counts[1][(in[n - 1] >> (8 * p)) & 0xffu];
    // Within a byte value, the first half's codes before the second's: the sort stays stable.
    std::uint32_t offset = 0;
    for (unsigned v = 0; v < 256; ++v) {
      const std::uint32_t n0 = counts[0][v], n1 = counts[1][v];
      counts[0][v] = offset;
      counts[1][v] = offset + n0;
      offset += n0 + n1;
    }
    std::uint32_t* const at0 = counts[0].data();
    std::uint32_t* const at1 = counts[1].data();
    std::uint64_t* const out = scratch.data();
    for (std::size_t i = 0; i < half; ++i) {
      const std::uint64_t a = in[i], b = in[half + i];
      out[at0[(a >> (8 * p)) & 0xffu]++] = a;
      out[at1[(b >> (8 * p)) & 0xffu]++] = b;
    }
    if (n % 2 != 0) out[at1[(in[n - 1] >> (8 * p)) & 0xffu]++] = in[n - 1];
    codes.swap(scratch);
  }
}

// octomap's computeRayKeys (OcTreeBaseImpl.hxx: Amanatides & Woo's 3-D DDA) step for step and in
// the same floating-point arithmetic, so that it visits the same voxels, but stepping the current
// voxel's Morton code directly instead of filling a KeyRay whose keys are then each spread into a
// code: that round trip was a fifth of a cycle. Appends the ray's free voxels (all but the end
// voxel) as block entries, consecutive voxels of one block in one entry.
#if !defined(__SSE2__)
std::uint64_t bits(double x) {
  std::uint64_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}
double fromBits(std::uint64_t b) {
  double x;
  std::memcpy(&x, &b, sizeof x);
  return x;
}
#endif

template <class Tree>
void appendFreeCodes(const Tree& tree, const octomap::point3d& origin, const octomap::point3d& end,
                     std::vector<std::uint64_t>& codes) {
  octomap::OcTreeKey key_origin, key_end;
  if (!tree.coordToKeyChecked(origin, key_origin) || !tree.coordToKeyChecked(end, key_end)) return;
  if (key_origin == key_end) return;
  std::uint64_t code = morton(key_origin);
  const std::uint64_t end_code = morton(key_end);

  octomap::point3d direction = end - origin;
  const float length = static_cast<float>(direction.norm());
  direction /= length;
  const double resolution = tree.getResolution();
  double t_max[3], t_delta[3];
  // Per axis, the Morton step of its direction as ((code | set) & keep) + add, masked to the
  // axis's bits: the dilated increment or decrement (kAxisMask) without a branch on the sign.
  std::uint64_t set[3], keep[3], add[3];
  for (int i = 0; i < 3; ++i) {
    const int step = direction(i) > 0.0 ? 1 : direction(i) < 0.0 ? -1 : 0;
    set[i] = step > 0 ? ~kAxisMask[i] : 0;
    keep[i] = step > 0 ? ~std::uint64_t{0} : kAxisMask[i];
    add[i] = step > 0 ? 1 : ~std::uint64_t{0};
    if (step != 0) {
      double voxel_border = tree.keyToCoord(key_origin[i]);
      voxel_border += static_cast<float>(step * resolution * 0.5);
      t_max[i] = (voxel_border - origin(i)) / direction(i);
      t_delta[i] = resolution / std::fabs(direction(i));
    } else {
      t_max[i] = std::numeric_limits<double>::max();
      t_delta[i] = std::numeric_limits<double>::max();
    }
  }
  // The steps are bounded by the voxel borders crossed within the ray's length: about the key
  // distance along each axis; room for that and more, checked as the walk goes.
  int distance = 0;
  for (int i = 0; i < 3; ++i) distance += std::abs(int{key_end[i]} - int{key_origin[i]});
  std::size_t count = codes.size();
  codes.resize(count + static_cast<std::size_t>(distance) + 16);
  std::uint64_t* out = codes.data() + count;  // the current block's entry
  std::uint64_t* limit = codes.data() + codes.size() - 1;
  std::uint64_t block = code >> 3;
  std::uint64_t entry = blockEntry(code, false);
  *out = entry;

  // The voxel joins the current entry, or starts the next one.
  const auto emit = [&] {
    const std::uint64_t next_block = code >> 3;
    const bool fresh = next_block != block;
    out += fresh;
    // Not fresh, the block's bits are already the entry's: the masks are kept or cleared by
    // arithmetic, the compiler's branch for the choice mispredicting half the time.
    entry = (entry & (std::uint64_t{fresh} - 1)) | next_block << kBlockShift |
            std::uint64_t{1} << (code & 7u);
    block = next_block;
    *out = entry;
    if (out == limit) {
      const std::size_t at = static_cast<std::size_t>(out - codes.data());
      codes.resize(codes.size() * 2);
      out = codes.data() + at;
      limit = codes.data() + codes.size() - 1;
    }
  };
  const auto step = [&](int dim) {
    code =
        ((((code | set[dim]) & keep[dim]) + add[dim]) & kAxisMask[dim]) | (code & ~kAxisMask[dim]);
  };
  // octomap's loop, rearranged without changing a value: the axis with the smallest t_max (ties
  // broken as octomap breaks them) is found once per step, and the smallest t_max is also the
  // previous step's dist_from_origin. t_delta is added where stepped, +0.0 elsewhere: x + 0.0 is x
  // for every t (none is NaN). All without branches: the axis is unpredictable.
  const double max_length = length;
#if defined(__SSE2__)
  // In SSE registers, so that the comparisons' masks select the increments directly.
  __m128d t0 = _mm_set_sd(t_max[0]), t1 = _mm_set_sd(t_max[1]), t2 = _mm_set_sd(t_max[2]);
  const __m128d d0 = _mm_set_sd(t_delta[0]), d1 = _mm_set_sd(t_delta[1]),
                d2 = _mm_set_sd(t_delta[2]), stop = _mm_set_sd(max_length),
                ones = _mm_castsi128_pd(_mm_set1_epi32(-1));
  __m128d s0, s1, s2;
  int dim;
  const auto axis = [&] {
    const __m128d c01 = _mm_cmplt_sd(t0, t1), c02 = _mm_cmplt_sd(t0, t2),
                  c12 = _mm_cmplt_sd(t1, t2);
    s0 = _mm_and_pd(c01, c02);     // t0 < t1 and t0 < t2
    s1 = _mm_andnot_pd(c01, c12);  // not t0 < t1, and t1 < t2
    s2 = _mm_andnot_pd(_mm_or_pd(s0, s1), ones);
    dim = (_mm_movemask_pd(s1) & 1) | (_mm_movemask_pd(s2) & 1) << 1;
  };
  axis();
  while (true) {
    step(dim);
    t0 = _mm_add_sd(t0, _mm_and_pd(s0, d0));
    t1 = _mm_add_sd(t1, _mm_and_pd(s1, d1));
    t2 = _mm_add_sd(t2, _mm_and_pd(s2, d2));
    if (code == end_code) break;
    axis();
    // Discretisation errors can step past the end voxel: stop at the ray's length, as octomap does.
    if (_mm_comigt_sd(_mm_min_sd(_mm_min_sd(t0, t1), t2), stop)) break;
    emit();
  }
#else
  double t0 = t_max[0], t1 = t_max[1], t2 = t_max[2];
  const std::uint64_t d0 = bits(t_delta[0]), d1 = bits(t_delta[1]), d2 = bits(t_delta[2]);
  const auto axis = [&] {
    const bool c01 = t0 < t1, c02 = t0 < t2, c12 = t1 < t2;
    return 2 - 2 * static_cast<int>(c01 & c02) - static_cast<int>(!c01 & c12);
  };
  int dim = axis();
  while (true) {
    step(dim);
    t0 += fromBits(d0 & -static_cast<std::uint64_t>(dim == 0));
    t1 += fromBits(d1 & -static_cast<std::uint64_t>(dim == 1));
    t2 += fromBits(d2 & -static_cast<std::uint64_t>(dim == 2));
    if (code == end_code) break;
    dim = axis();
    // Discretisation errors can step past the end voxel: stop at the ray's length, as octomap does.
    const double t01 = t0 < t1 ? t0 : t1;
    if ((t01 < t2 ? t01 : t2) > max_length) break;
    emit();
  }
#endif
  codes.resize(static_cast<std::size_t>(out - codes.data()) + 1);
}

// Fixed-size chunks for the tree's roots and child groups. Our own rather than Boost.Pool, which
// was used before: Boost.Pool writes a free-list link into every chunk of a block as it grows, and
// its purge hands the blocks back, so that each new map faulted in all its pages again. Where a
// page fault costs ~10 us (the 2-core development VM), a fresh 2000-sample map took 25 ms with the
// child arrays in Boost.Pool against 8.4 ms with them in malloc, and 7 ms with this pool. Here a
// block is carved in order as chunks are needed (a fresh tree's nodes lie in the order they were
// made, as they would from a fresh heap), freed chunks are reused last-in first-out, and when no
// pooled tree is left every chunk is free: carving starts again at the first block, whose pages are
// already mapped. Up to kKeptBytes of blocks per pool stay for the next map, as malloc keeps its
// heap; the rest go back. One pool for every tree of the process, behind a mutex,
// so that maps may live in different threads.
template <std::size_t kChunk>
class ChunkPool {
 public:
  static_assert(kChunk >= sizeof(void*) && kChunk % alignof(std::max_align_t) == 0);

  // Never destroyed, so that a tree destroyed during static destruction still finds it.
  static ChunkPool& instance() {
    static ChunkPool* const pool = new ChunkPool;
    return *pool;
  }

  void* allocate() {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (free_ != nullptr) {
      void* p = free_;
      free_ = *static_cast<void**>(p);
      return p;
    }
    if (next_ == end_) nextBlock();
    void* p = next_;
    next_ += kChunk;
    return p;
  }

  void deallocate(void* p) noexcept {
    const std::lock_guard<std::mutex> lock(mutex_);
    *static_cast<void**>(p) = free_;
    free_ = p;
  }

  // Only when every chunk is free, i.e. no pooled tree is alive.
  void reset() {
    const std::lock_guard<std::mutex> lock(mutex_);
    free_ = nullptr;
    if (blocks_.size() > kKeptBlocks) blocks_.resize(kKeptBlocks);
    used_ = 0;
    next_ = end_ = nullptr;
  }

 private:
  static constexpr std::size_t kBlockBytes = std::size_t{1} << 20;
  static constexpr std::size_t kKeptBytes = std::size_t{64} << 20;
  static constexpr std::size_t kKeptBlocks = kKeptBytes / kBlockBytes;
  static constexpr std::size_t kChunksPerBlock = kBlockBytes / kChunk;

  void nextBlock() {
    // Not value-initialised: zeroing would touch every page of the block at once.
    if (used_ == blocks_.size()) blocks_.emplace_back(new Chunk[kChunksPerBlock]);
    next_ = reinterpret_cast<std::byte*>(blocks_[used_].get());
    end_ = next_ + kChunksPerBlock * kChunk;
    ++used_;
  }

  // A child group's array on one cache line rather than straddling two.
  static constexpr std::size_t kAlign = kChunk % 64 == 0 ? 64 : alignof(std::max_align_t);
  struct alignas(kAlign) Chunk {
    std::byte bytes[kChunk];
  };
  std::mutex mutex_;
  std::vector<std::unique_ptr<Chunk[]>> blocks_;
  std::size_t used_ = 0;  // blocks carved from, the last of them up to next_
  std::byte* next_ = nullptr;
  std::byte* end_ = nullptr;
  void* free_ = nullptr;  // freed chunks, each holding the next one's address
};

// A node's child array together with room for its eight children, child i in slot i: the
// children of a node lie next to its array (three cache lines in all) rather than wherever the pool
// had a chunk when each was made, so that the look at all eight after an update (updateInner,
// pruning) and the step down to a child do not each miss the cache.
struct ChildGroup {
  octomap::AbstractOcTreeNode* children[8];
  alignas(PooledOcTreeNode) std::byte slots[8][sizeof(PooledOcTreeNode)];
};
static_assert(offsetof(ChildGroup, children) == 0 && sizeof(ChildGroup) == 192);

using NodePool = ChunkPool<sizeof(PooledOcTreeNode)>;  // roots only
using GroupPool = ChunkPool<sizeof(ChildGroup)>;
std::mutex live_trees_mutex;
long live_trees = 0;

octomap::AbstractOcTreeNode** allocChildArray() {
  auto* group = static_cast<ChildGroup*>(GroupPool::instance().allocate());
  std::fill(group->children, group->children + 8, nullptr);
  return group->children;
}

void freeChildArray(octomap::AbstractOcTreeNode** children) {
  if (children != nullptr) GroupPool::instance().deallocate(children);
}

PooledOcTreeNode* createChild(octomap::AbstractOcTreeNode** children, unsigned i) {
  auto* const node = ::new (reinterpret_cast<ChildGroup*>(children)->slots[i]) PooledOcTreeNode();
  children[i] = node;
  return node;
}

void destroyChild(octomap::AbstractOcTreeNode** children, unsigned i) {
  static_cast<PooledOcTreeNode*>(children[i])->~PooledOcTreeNode();
  children[i] = nullptr;
}

// Asks for a pooled node's child group (its array and the first slots) ahead of its use.
void prefetchChildren(const PooledOcTreeNode* node) {
  const void* const children = node->childArray();
#if defined(__GNUC__)
  if (children != nullptr) {
    __builtin_prefetch(children);
    __builtin_prefetch(static_cast<const char*>(children) + 64);
    __builtin_prefetch(static_cast<const char*>(children) + 128);
  }
#else
  (void)children;
#endif
}
void prefetchChildren(const octomap::OcTreeNode*) {}

// nodeHasChildren without looking into the array: a pooled node has an array only while it has
// children (deleteNodeChild below).
bool hasChildren(const PooledOcTree&, const PooledOcTreeNode* node) {
  return node->childArray() != nullptr;
}
bool hasChildren(const octomap::OcTree& tree, const octomap::OcTreeNode* node) {
  return tree.nodeHasChildren(node);
}

}  // namespace

void* PooledOcTreeNode::operator new(std::size_t size) {
  assert(size == sizeof(PooledOcTreeNode));
  (void)size;
  return NodePool::instance().allocate();
}

void PooledOcTreeNode::operator delete(void* p) noexcept {
  if (p != nullptr) NodePool::instance().deallocate(p);
}

}  // namespace surfmap::mapping

// OcTreeBaseImpl.hxx's three members for the pooled tree: the same code with the pool's arrays.
namespace octomap {
using surfmap::mapping::PooledOcTreeNode;
using PooledTreeBase = OcTreeBaseImpl<PooledOcTreeNode, AbstractOccupancyOcTree>;

template <>
void PooledTreeBase::allocNodeChildren(PooledOcTreeNode* node) {
  node->children = surfmap::mapping::allocChildArray();
}

template <>
PooledOcTreeNode* PooledTreeBase::createNodeChild(PooledOcTreeNode* node, unsigned int child_idx) {
  assert(child_idx < 8);
  if (node->children == nullptr) allocNodeChildren(node);
  assert(node->children[child_idx] == nullptr);
  PooledOcTreeNode* const child = surfmap::mapping::createChild(node->children, child_idx);
  tree_size++;
  size_changed = true;
  return child;
}

// Unlike OctoMap's, frees the array with its last child, so that in a pooled tree a node has
// children exactly when it has an array (hasChildren in ray_batch.cpp); nothing else can tell.
// And the child's own subtree goes first, counted off the size: OctoMap's deletes the child alone,
// so that deleteNode above the finest level leaks the subtree and leaves the size too large.
template <>
void PooledTreeBase::deleteNodeChild(PooledOcTreeNode* node, unsigned int child_idx) {
  assert(child_idx < 8 && node->children != nullptr && node->children[child_idx] != nullptr);
  PooledOcTreeNode* const child = getNodeChild(node, child_idx);
  // The loop's test is read again each time: the array goes with the last grandchild.
  for (unsigned i = 0; child->children != nullptr && i < 8; ++i)
    if (child->children[i] != nullptr) deleteNodeChild(child, i);
  surfmap::mapping::destroyChild(node->children, child_idx);
  tree_size--;
  size_changed = true;
  if (std::all_of(node->children, node->children + 8, [](auto* c) { return c == nullptr; })) {
    surfmap::mapping::freeChildArray(node->children);
    node->children = nullptr;
  }
}

template <>
bool PooledTreeBase::pruneNode(PooledOcTreeNode* node) {
  if (!isNodeCollapsible(node)) return false;
  node->copyData(*getNodeChild(node, 0));
  for (unsigned i = 0; i < 8; ++i) surfmap::mapping::destroyChild(node->children, i);
  tree_size -= 8;
  size_changed = true;
  surfmap::mapping::freeChildArray(node->children);
  node->children = nullptr;
  return true;
}

// Called by OctoMap for the root only (clear()); the root alone is a pooled node of its own.
template <>
void PooledTreeBase::deleteNodeRecurs(PooledOcTreeNode* node) {
  assert(node != nullptr);
  for (unsigned i = 0; node->children != nullptr && i < 8; ++i)
    if (node->children[i] != nullptr) deleteNodeChild(node, i);
  if (node == root) {
    delete node;
  } else {
    node->~PooledOcTreeNode();  // a child's slot; its parent's array forgets it
  }
}

}  // namespace octomap

namespace surfmap::mapping {

PooledOcTree::PooledOcTree(double resolution_m)
    : octomap::OccupancyOcTreeBase<PooledOcTreeNode>(resolution_m) {
  const std::lock_guard<std::mutex> lock(live_trees_mutex);
  ++live_trees;
}

PooledOcTree::~PooledOcTree() {
  clear();  // now, while the pool is certainly alive; the base destructor finds the tree empty
  const std::lock_guard<std::mutex> lock(live_trees_mutex);
  if (--live_trees == 0) {
    NodePool::instance().reset();
    GroupPool::instance().reset();
  }
}

template <class Tree>
void RayBatch::integrate(Tree& tree) {
  if (rays_.empty()) return;
  codes_.clear();
  for (const auto& [origin, end] : rays_) {
    appendFreeCodes(tree, origin, end, codes_);
    codes_.push_back(blockEntry(morton(tree.coordToKey(end)), true));
  }
  // One entry per block. A voxel that holds an endpoint of this cycle is occupied even if another
  // ray of the cycle passes through it (the hit is evidence of surface, the pass a nearby grazing
  // ray).
  radixSort(codes_, scratch_);
  // Entries of one block merged in place (without a branch on where a block ends), then the
  // occupied voxels taken out of the free masks.
  std::uint64_t* const codes = codes_.data();
  std::uint64_t merged = codes[0];
  std::size_t last = 0;
  for (std::size_t i = 1; i < codes_.size(); ++i) {
    const std::uint64_t c = codes[i];
    const bool fresh = blockOf(c) != blockOf(merged);
    last += fresh;
    merged = (fresh ? 0 : merged) | c;
    codes[last] = merged;
  }
  const std::size_t kept = last + 1;
  for (std::size_t i = 0; i < kept; ++i) {
    const std::uint64_t c = codes[i];
    codes[i] = c & ~((c >> 8) & 0xffu);
  }
  codes_.resize(kept);

  if (tree.getRoot() == nullptr) {
    // OcTree creates its root only inside its own updates: a zero update makes it (and one path)
    // without changing any value.
    tree.updateNode(tree.coordToKey(rays_.front().second), 0.0f, true);
  }
  tree_depth_ = tree.getTreeDepth();
  hit_ = tree.getProbHitLog();
  miss_ = tree.getProbMissLog();
  clamp_min_ = tree.getClampingThresMinLog();
  clamp_max_ = tree.getClampingThresMaxLog();
  apply(tree, tree.getRoot(), false, 0, codes_.data(), codes_.data() + codes_.size());
  rays_.clear();
}

// OccupancyOcTreeBase::updateNodeLogOdds, with OcTreeNode::addValue (out of line in liboctomap)
// written out.
void RayBatch::updateLeaf(octomap::OcTreeNode* leaf, bool occupied) const {
  float value = leaf->getLogOdds();
  value += occupied ? hit_ : miss_;
  leaf->setLogOdds(value < clamp_min_ ? clamp_min_ : value > clamp_max_ ? clamp_max_ : value);
}

// OccupancyOcTreeBase::updateNodeRecurs for a whole sorted run of keys at once: each node on the
// touched paths is visited once, and pruned on the way up as a non-lazy updateNode would. Returns
// whether the node's value or shape changed, so that unchanged parents (all leaves below already
// clamped) skip their recomputation.
template <class Tree>
bool RayBatch::apply(Tree& tree, typename Tree::NodeType* node, bool just_created, unsigned depth,
                     const std::uint64_t* begin, const std::uint64_t* end) {
  const float before = node->getLogOdds();
  bool changed = just_created;
  if (!just_created && !hasChildren(tree, node)) {
    // A pruned block. Like updateNode's early abort: leave it when every update would only push
    // it further into its clamp (most free space, passed again and again), else expand it.
    const bool all_hits =
        std::none_of(begin, end, [](std::uint64_t c) { return freeMask(c) != 0; });
    const bool all_misses =
        std::none_of(begin, end, [](std::uint64_t c) { return occupiedMask(c) != 0; });
    if ((all_misses && before <= clamp_min_) || (all_hits && before >= clamp_max_)) return false;
    tree.expandNode(node);
    changed = true;
  }
  if (depth + 1 == tree_depth_) {
    // The children are voxels of the finest level, all in the one entry of this block: updated
    // here rather than one call each.
    const unsigned occupied = occupiedMask(*begin);
    for (unsigned mask = occupied | freeMask(*begin); mask != 0; mask &= mask - 1) {
      const unsigned child = static_cast<unsigned>(__builtin_ctz(mask));
      typename Tree::NodeType* leaf;
      if (tree.nodeChildExists(node, child)) {
        leaf = tree.getNodeChild(node, child);
      } else {
        leaf = tree.createNodeChild(node, child);
        changed = true;
      }
      const float leaf_before = leaf->getLogOdds();
      updateLeaf(leaf, (occupied >> child & 1u) != 0);
      changed |= leaf->getLogOdds() != leaf_before;
    }
  } else {
    // Bits of the entries' block codes below this level's child index.
    const unsigned shift = kBlockShift + 3 * (tree_depth_ - 2 - depth);
    const std::uint64_t below = (std::uint64_t{1} << shift) - 1;
    // The touched children's runs, found first so that the child arrays of all of them can be
    // fetched at once: each level down is otherwise one cache miss after another.
    const std::uint64_t* runs[9];
    unsigned children[8], n_runs = 0;
    for (const std::uint64_t* run = begin; run != end; ++n_runs) {
      const unsigned child = static_cast<unsigned>((*run >> shift) & 7u);
      // The run is sorted and shares every bit above this level: its codes for this child end at
      // the first code above `run`'s prefix + child + all ones below.
      const std::uint64_t* stop;
      if (((*(end - 1) >> shift) & 7u) == child) {
        stop = end;
      } else if (end - run <= 16) {
        // Short near the blocks: a scan ends with one mispredicted branch, a search with several.
        stop = run + 1;
        while (((*stop >> shift) & 7u) == child) ++stop;  // the last code's child differs
      } else {
        stop = std::upper_bound(run, end, *run | below);
      }
      runs[n_runs] = run;
      children[n_runs] = child;
      if (tree.nodeChildExists(node, child)) prefetchChildren(tree.getNodeChild(node, child));
      run = stop;
    }
    runs[n_runs] = end;
    for (unsigned r = 0; r < n_runs; ++r) {
      const unsigned child = children[r];
      bool created = false;
      if (!tree.nodeChildExists(node, child)) {
        tree.createNodeChild(node, child);
        created = true;
      }
      changed |=
          apply(tree, tree.getNodeChild(node, child), created, depth + 1, runs[r], runs[r + 1]);
    }
  }
  if (!changed) return false;
  return updateInner(tree, node, before);
}

// pruneNode, else updateOccupancyChildren, in one look at the children instead of up to three
// (isNodeCollapsible, pruneNode's own check, getMaxChildLogOdds out of line in liboctomap).
// Returns whether the node's value or shape changed.
template <class Tree>
bool RayBatch::updateInner(Tree& tree, typename Tree::NodeType* node, float before) const {
  float max = -std::numeric_limits<float>::max();
  bool collapsible = true;
  float first = 0.0f;
  for (unsigned i = 0; i < 8; ++i) {
    if (!tree.nodeChildExists(node, i)) {
      collapsible = false;
      continue;
    }
    const typename Tree::NodeType* child = tree.getNodeChild(node, i);
    const float value = child->getLogOdds();
    if (value > max) max = value;
    if (i == 0) first = value;
    collapsible = collapsible && value == first && !hasChildren(tree, child);
  }
  if (collapsible) {
    tree.pruneNode(node);
    return true;
  }
  node->setLogOdds(max);
  return max != before;
}

template void RayBatch::integrate(octomap::OcTree&);
template void RayBatch::integrate(PooledOcTree&);

}  // namespace surfmap::mapping
