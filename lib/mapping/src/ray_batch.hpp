// Batched free/occupied updates of an octomap::OcTree: all rays of one cycle in one tree pass.
#pragma once

#include <octomap/OcTree.h>

#include <cstdint>
#include <utility>
#include <vector>

namespace surfmap::mapping {

// Equivalent to, per cycle: collect the free keys (computeRayKeys) and end keys (coordToKey) of
// all rays in KeySets, let occupied win over free, updateNode(key, ..., lazy) each unique key,
// then updateInnerOccupancy() - but with the unique keys found by sorting Morton codes instead of
// hashing, and the leaf and inner-node updates done in one top-down pass over the touched paths.
class RayBatch {
 public:
  // Queues a ray whose ends are both inside the tree's extent (checked by the caller).
  void add(const octomap::point3d& origin, const octomap::point3d& end) {
    rays_.emplace_back(origin, end);
  }
  std::size_t size() const { return rays_.size(); }
  bool empty() const { return rays_.empty(); }
  // Applies and forgets the queued rays.
  void integrate(octomap::OcTree& tree);

 private:
  bool apply(octomap::OcTreeNode* node, bool just_created, unsigned depth,
             const std::uint64_t* begin, const std::uint64_t* end);
  void updateLeaf(octomap::OcTreeNode* leaf, bool occupied) const;
  bool updateInner(octomap::OcTreeNode* node, float before) const;

  std::vector<std::pair<octomap::point3d, octomap::point3d>> rays_;
  // Scratch kept between cycles so that a cycle does not allocate.
  std::vector<std::uint64_t> codes_;  // (Morton code << 1) | occupied
  std::vector<std::uint64_t> scratch_;
  octomap::OcTree* tree_ = nullptr;  // during integrate() only
  unsigned tree_depth_ = 0;
  float hit_ = 0.0f, miss_ = 0.0f, clamp_min_ = 0.0f, clamp_max_ = 0.0f;
};

}  // namespace surfmap::mapping
