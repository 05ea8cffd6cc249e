// RayBatch: one cycle's rays applied to an OcTree in a single pass over the touched paths.
#include "ray_batch.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstddef>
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

// One Morton step along an axis: the dilated-integer increment and decrement (the other axes'
// bits forced to 1 so that a carry crosses them, or left 0 so that a borrow does), then masked.
constexpr std::uint64_t kAxisMask[3] = {0x249249249249ULL, 0x249249249249ULL << 1,
                                        0x249249249249ULL << 2};

std::uint64_t mortonStep(std::uint64_t code, int axis, int step) {
  const std::uint64_t mask = kAxisMask[axis];
  const std::uint64_t along = step > 0 ? ((code | ~mask) + 1) & mask : ((code & mask) - 1) & mask;
  return along | (code & ~mask);
}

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
// cycle's ~1000 codes this takes ~6 us against ~37 us for std::sort. The masks are not sorted on:
// entries of one block are merged afterwards whatever their order.
void radixSort(std::vector<std::uint64_t>& codes, std::vector<std::uint64_t>& scratch) {
  constexpr int kFirst = kBlockShift / 8, kPasses = 8;  // 45 block code bits above the masks
  std::array<std::array<std::uint32_t, 256>, kPasses> counts{};
  for (const std::uint64_t c : codes)
    for (int p = kFirst; p < kPasses; ++p) ++counts[p][(c >> (8 * p)) & 0xffu];
  scratch.resize(codes.size());
  for (int p = kFirst; p < kPasses; ++p) {
    if (counts[p][(codes.front() >> (8 * p)) & 0xffu] == codes.size()) continue;
    std::uint32_t offset = 0;
    for (std::uint32_t& count : counts[p]) {
      const std::uint32_t n = count;
      count = offset;
      offset += n;
    }
    for (const std::uint64_t c : codes) scratch[counts[p][(c >> (8 * p)) & 0xffu]++] = c;
    codes.swap(scratch);
  }
}

// octomap's computeRayKeys (OcTreeBaseImpl.hxx: Amanatides & Woo's 3-D DDA) step for step and in
// the same floating-point arithmetic, so that it visits the same voxels, but stepping the current
// voxel's Morton code directly instead of filling a KeyRay whose keys are then each spread into a
// code: that round trip was a fifth of a cycle. Appends the ray's free voxels (all but the end
// voxel) as block entries, consecutive voxels of one block in one entry.
template <class Tree>
void appendFreeCodes(const Tree& tree, const octomap::point3d& origin, const octomap::point3d& end,
                     std::vector<std::uint64_t>& codes) {
  octomap::OcTreeKey key_origin, key_end;
  if (!tree.coordToKeyChecked(origin, key_origin) || !tree.coordToKeyChecked(end, key_end)) return;
  if (key_origin == key_end) return;
  std::uint64_t code = morton(key_origin);
  const std::uint64_t end_code = morton(key_end);
  std::uint64_t entry = blockEntry(code, false);

  octomap::point3d direction = end - origin;
  const float length = static_cast<float>(direction.norm());
  direction /= length;
  const double resolution = tree.getResolution();
  int step[3];
  double t_max[3], t_delta[3];
  for (int i = 0; i < 3; ++i) {
    step[i] = direction(i) > 0.0 ? 1 : direction(i) < 0.0 ? -1 : 0;
    if (step[i] != 0) {
      double voxel_border = tree.keyToCoord(key_origin[i]);
      voxel_border += static_cast<float>(step[i] * resolution * 0.5);
      t_max[i] = (voxel_border - origin(i)) / direction(i);
      t_delta[i] = resolution / std::fabs(direction(i));
    } else {
      t_max[i] = std::numeric_limits<double>::max();
      t_delta[i] = std::numeric_limits<double>::max();
    }
  }
  while (true) {
    const int dim =
        t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
    code = mortonStep(code, dim, step[dim]);
    t_max[dim] += t_delta[dim];
    // Discretisation errors can step past the end voxel: stop at the ray's length, as octomap does.
    if (code == end_code || std::min(std::min(t_max[0], t_max[1]), t_max[2]) > length) break;
    const std::uint64_t next = blockEntry(code, false);
    if (blockOf(next) == blockOf(entry)) {
      entry |= next;
    } else {
      codes.push_back(entry);
      entry = next;
    }
  }
  codes.push_back(entry);
}

// Fixed-size chunks for the tree's nodes and child arrays. Our own rather than Boost.Pool, which
// was used before: Boost.Pool writes a free-list link into every chunk of a block as it grows, and
// its purge hands the blocks back, so that each new map faulted in all its pages again. Where a
// page fault costs ~10 us (the 2-core development VM), a fresh 2000-sample map took 25 ms with the
// child arrays in Boost.Pool against 8.4 ms with them in malloc, and 7 ms with this pool. Here a
// block is carved in order as chunks are needed (a fresh tree's nodes lie in the order they were
// made, as they would from a fresh heap), freed chunks are reused last-in first-out, and when no
// pooled tree is left every chunk is free: carving starts again at the first block, whose pages are
// already mapped. Up to kKeptBytes of blocks (each pool: 128 MiB in all) stay for the next map, as
// malloc keeps its heap; the rest go back. One pool for every tree of the process, behind a mutex,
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

  struct alignas(std::max_align_t) Chunk {
    std::byte bytes[kChunk];
  };
  std::mutex mutex_;
  std::vector<std::unique_ptr<Chunk[]>> blocks_;
  std::size_t used_ = 0;  // blocks carved from, the last of them up to next_
  std::byte* next_ = nullptr;
  std::byte* end_ = nullptr;
  void* free_ = nullptr;  // freed chunks, each holding the next one's address
};

using NodePool = ChunkPool<sizeof(PooledOcTreeNode)>;
using ChildArray = octomap::AbstractOcTreeNode* [8];
using ChildArrayPool = ChunkPool<sizeof(ChildArray)>;
std::mutex live_trees_mutex;
long live_trees = 0;

octomap::AbstractOcTreeNode** allocChildArray() {
  auto** children =
      static_cast<octomap::AbstractOcTreeNode**>(ChildArrayPool::instance().allocate());
  std::fill(children, children + 8, nullptr);
  return children;
}

void freeChildArray(octomap::AbstractOcTreeNode** children) {
  if (children != nullptr) ChildArrayPool::instance().deallocate(children);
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
bool PooledTreeBase::pruneNode(PooledOcTreeNode* node) {
  if (!isNodeCollapsible(node)) return false;
  node->copyData(*getNodeChild(node, 0));
  for (unsigned i = 0; i < 8; ++i) deleteNodeChild(node, i);
  surfmap::mapping::freeChildArray(node->children);
  node->children = nullptr;
  return true;
}

template <>
void PooledTreeBase::deleteNodeRecurs(PooledOcTreeNode* node) {
  assert(node != nullptr);
  if (node->children != nullptr) {
    for (unsigned i = 0; i < 8; ++i)
      if (node->children[i] != nullptr)
        deleteNodeRecurs(static_cast<PooledOcTreeNode*>(node->children[i]));
    surfmap::mapping::freeChildArray(node->children);
    node->children = nullptr;
  }
  delete node;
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
    ChildArrayPool::instance().reset();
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
  std::size_t kept = 0;
  for (std::size_t i = 0; i < codes_.size();) {
    std::uint64_t merged = codes_[i];
    for (++i; i < codes_.size() && blockOf(codes_[i]) == blockOf(merged); ++i) merged |= codes_[i];
    const unsigned occupied = occupiedMask(merged);
    codes_[kept++] =
        blockOf(merged) << kBlockShift | occupied << 8 | (freeMask(merged) & ~occupied);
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
  if (!just_created && !tree.nodeHasChildren(node)) {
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
    for (const std::uint64_t* run = begin; run != end;) {
      const unsigned child = static_cast<unsigned>((*run >> shift) & 7u);
      // The run is sorted and shares every bit above this level: its codes for this child end at
      // the first code above `run`'s prefix + child + all ones below.
      const std::uint64_t* stop =
          ((*(end - 1) >> shift) & 7u) == child ? end : std::upper_bound(run, end, *run | below);
      bool created = false;
      if (!tree.nodeChildExists(node, child)) {
        tree.createNodeChild(node, child);
        created = true;
      }
      changed |= apply(tree, tree.getNodeChild(node, child), created, depth + 1, run, stop);
      run = stop;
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
    collapsible = collapsible && !tree.nodeHasChildren(child) && value == first;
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
