// RayBatch: one cycle's rays applied to an OcTree in a single pass over the touched paths.
#include "ray_batch.hpp"

#include <algorithm>
#include <array>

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

// LSD radix sort, one byte a pass, skipping the bytes all codes share: a cycle's rays span a few
// dozen voxels, so only the low three or four bytes of its codes differ. On a cycle's ~1000 codes
// this takes ~6 us against ~37 us for std::sort.
void radixSort(std::vector<std::uint64_t>& codes, std::vector<std::uint64_t>& scratch) {
  constexpr int kPasses = 7;  // 49 bits used: 3 x 16 key bits and the occupied flag
  std::array<std::array<std::uint32_t, 256>, kPasses> counts{};
  for (const std::uint64_t c : codes)
    for (int p = 0; p < kPasses; ++p) ++counts[p][(c >> (8 * p)) & 0xffu];
  scratch.resize(codes.size());
  for (int p = 0; p < kPasses; ++p) {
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

}  // namespace

void RayBatch::integrate(octomap::OcTree& tree) {
  if (rays_.empty()) return;
  codes_.clear();
  for (const auto& [origin, end] : rays_) {
    if (tree.computeRayKeys(origin, end, key_ray_))
      for (const octomap::OcTreeKey& key : key_ray_) codes_.push_back(morton(key) << 1);
    codes_.push_back(morton(tree.coordToKey(end)) << 1 | 1u);
  }
  // Unique voxels; sorting puts a voxel's occupied code after its free ones, and keeping the last
  // of each run makes a voxel that holds an endpoint of this cycle occupied even if another ray of
  // the cycle passes through it (the hit is evidence of surface, the pass a nearby grazing ray).
  radixSort(codes_, scratch_);
  std::size_t kept = 0;
  for (std::size_t i = 0; i < codes_.size(); ++i)
    if (i + 1 == codes_.size() || (codes_[i] >> 1) != (codes_[i + 1] >> 1))
      codes_[kept++] = codes_[i];
  codes_.resize(kept);

  if (tree.getRoot() == nullptr) {
    // OcTree creates its root only inside its own updates: a zero update makes it (and one path)
    // without changing any value.
    tree.updateNode(tree.coordToKey(rays_.front().second), 0.0f, true);
  }
  tree_ = &tree;
  hit_ = tree.getProbHitLog();
  miss_ = tree.getProbMissLog();
  clamp_min_ = tree.getClampingThresMinLog();
  clamp_max_ = tree.getClampingThresMaxLog();
  apply(tree.getRoot(), false, 0, codes_.data(), codes_.data() + codes_.size());
  tree_ = nullptr;
  rays_.clear();
}

// OccupancyOcTreeBase::updateNodeRecurs for a whole sorted run of keys at once: each node on the
// touched paths is visited once, and pruned on the way up as a non-lazy updateNode would. Returns
// whether the node's value or shape changed, so that unchanged parents (all leaves below already
// clamped) skip their recomputation.
bool RayBatch::apply(octomap::OcTreeNode* node, bool just_created, unsigned depth,
                     const std::uint64_t* begin, const std::uint64_t* end) {
  octomap::OcTree& tree = *tree_;
  const unsigned tree_depth = tree.getTreeDepth();
  const float before = node->getLogOdds();
  if (depth == tree_depth) {  // a voxel of the finest level; its run holds exactly one code
    tree.updateNodeLogOdds(node, (*begin & 1u) ? hit_ : miss_);
    return just_created || node->getLogOdds() != before;
  }
  bool changed = just_created;
  if (!just_created && !tree.nodeHasChildren(node)) {
    // A pruned block. Like updateNode's early abort: leave it when every update would only push
    // it further into its clamp (most free space, passed again and again), else expand it.
    const bool all_hits = std::all_of(begin, end, [](std::uint64_t c) { return (c & 1u) != 0; });
    const bool all_misses = std::none_of(begin, end, [](std::uint64_t c) { return (c & 1u) != 0; });
    if ((all_misses && before <= clamp_min_) || (all_hits && before >= clamp_max_)) return false;
    tree.expandNode(node);
    changed = true;
  }
  const unsigned shift = 1 + 3 * (tree_depth - 1 - depth);
  const std::uint64_t below = (std::uint64_t{1} << shift) - 1;  // bits of deeper levels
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
    changed |= apply(tree.getNodeChild(node, child), created, depth + 1, run, stop);
    run = stop;
  }
  if (!changed) return false;
  if (tree.pruneNode(node)) return true;
  node->updateOccupancyChildren();
  return node->getLogOdds() != before;
}

}  // namespace surfmap::mapping
