// RayBatch: one cycle's rays applied to an OcTree in a single pass over the touched paths.
#include "ray_batch.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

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

// octomap's computeRayKeys (OcTreeBaseImpl.hxx: Amanatides & Woo's 3-D DDA) step for step and in
// the same floating-point arithmetic, so that it visits the same voxels, but stepping the current
// voxel's Morton code directly instead of filling a KeyRay whose keys are then each spread into a
// code: that round trip was a fifth of a cycle. Appends (code << 1) of the ray's free voxels,
// i.e. all but the end voxel.
void appendFreeCodes(const octomap::OcTree& tree, const octomap::point3d& origin,
                     const octomap::point3d& end, std::vector<std::uint64_t>& codes) {
  octomap::OcTreeKey key_origin, key_end;
  if (!tree.coordToKeyChecked(origin, key_origin) || !tree.coordToKeyChecked(end, key_end)) return;
  if (key_origin == key_end) return;
  std::uint64_t code = morton(key_origin);
  const std::uint64_t end_code = morton(key_end);
  codes.push_back(code << 1);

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
    if (code == end_code) return;
    // Discretisation errors can step past the end voxel: stop at the ray's length, as octomap does.
    if (std::min(std::min(t_max[0], t_max[1]), t_max[2]) > length) return;
    codes.push_back(code << 1);
  }
}

}  // namespace

void RayBatch::integrate(octomap::OcTree& tree) {
  if (rays_.empty()) return;
  codes_.clear();
  for (const auto& [origin, end] : rays_) {
    appendFreeCodes(tree, origin, end, codes_);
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
  tree_depth_ = tree.getTreeDepth();
  hit_ = tree.getProbHitLog();
  miss_ = tree.getProbMissLog();
  clamp_min_ = tree.getClampingThresMinLog();
  clamp_max_ = tree.getClampingThresMaxLog();
  apply(tree.getRoot(), false, 0, codes_.data(), codes_.data() + codes_.size());
  tree_ = nullptr;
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
bool RayBatch::apply(octomap::OcTreeNode* node, bool just_created, unsigned depth,
                     const std::uint64_t* begin, const std::uint64_t* end) {
  octomap::OcTree& tree = *tree_;
  const float before = node->getLogOdds();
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
  const unsigned shift = 1 + 3 * (tree_depth_ - 1 - depth);
  if (depth + 1 == tree_depth_) {
    // The children are voxels of the finest level, one unique code each: updated here rather
    // than one call each.
    for (const std::uint64_t* c = begin; c != end; ++c) {
      const unsigned child = static_cast<unsigned>((*c >> shift) & 7u);
      octomap::OcTreeNode* leaf;
      if (tree.nodeChildExists(node, child)) {
        leaf = tree.getNodeChild(node, child);
      } else {
        leaf = tree.createNodeChild(node, child);
        changed = true;
      }
      const float leaf_before = leaf->getLogOdds();
      updateLeaf(leaf, (*c & 1u) != 0);
      changed |= leaf->getLogOdds() != leaf_before;
    }
  } else {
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
  }
  if (!changed) return false;
  return updateInner(node, before);
}

// pruneNode, else updateOccupancyChildren, in one look at the children instead of up to three
// (isNodeCollapsible, pruneNode's own check, getMaxChildLogOdds out of line in liboctomap).
// Returns whether the node's value or shape changed.
bool RayBatch::updateInner(octomap::OcTreeNode* node, float before) const {
  octomap::OcTree& tree = *tree_;
  float max = -std::numeric_limits<float>::max();
  bool collapsible = true;
  float first = 0.0f;
  for (unsigned i = 0; i < 8; ++i) {
    if (!tree.nodeChildExists(node, i)) {
      collapsible = false;
      continue;
    }
    const octomap::OcTreeNode* child = tree.getNodeChild(node, i);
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

}  // namespace surfmap::mapping
