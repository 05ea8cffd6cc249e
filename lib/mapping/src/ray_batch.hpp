// Batched free/occupied updates of an octomap::OcTree: all rays of one cycle in one tree pass.
#pragma once

#include <octomap/OcTree.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace surfmap::mapping {

// octomap::OcTreeNode whose memory comes from a pool: a map of a few million voxels otherwise
// costs a malloc and a free per node, a quarter of a fresh map's integration time and most of its
// teardown. A root is a chunk of its own; every other node lives in its parent's child group, the
// array of eight child pointers together with room for the eight children (ray_batch.cpp), made
// and freed through the five OcTreeBaseImpl members specialised below. Adds no members, so every
// node keeps OcTreeNode's layout and the tree's serialisation is OcTree's, byte for byte.
class PooledOcTreeNode final : public octomap::OcTreeNode {
 public:
  PooledOcTreeNode() = default;
  // OcTreeDataNode's copy would give the copy's children a plain `new[]` array.
  PooledOcTreeNode(const PooledOcTreeNode&) = delete;
  PooledOcTreeNode& operator=(const PooledOcTreeNode&) = delete;
  // The child array, to prefetch it and its children (nullptr for a leaf).
  const octomap::AbstractOcTreeNode* const* childArray() const { return children; }
  static void* operator new(std::size_t size);
  static void operator delete(void* p) noexcept;
};

}  // namespace surfmap::mapping

// OctoMap allocates a node's child array with `new AbstractOcTreeNode*[8]` in allocNodeChildren
// and frees it with `delete[]` in pruneNode and deleteNodeRecurs, and creates and deletes the
// children themselves with `new` and `delete` in createNodeChild, deleteNodeChild, pruneNode and
// deleteNodeRecurs, all five members of the tree template (roots aside); nothing else in OctoMap
// touches the arrays or the children of a tree whose copy is deleted. For PooledOcTree's
// instantiation these are specialised (ray_batch.cpp) to use a pool of child groups: a fresh map
// allocates an array for most nodes it creates, a tenth of its integration time with malloc, and a
// node's children next to its array are a cache miss where scattered ones are up to eight.
// Declared here, before anything can instantiate them.
namespace octomap {
template <>
void OcTreeBaseImpl<surfmap::mapping::PooledOcTreeNode, AbstractOccupancyOcTree>::allocNodeChildren(
    surfmap::mapping::PooledOcTreeNode* node);
template <>
bool OcTreeBaseImpl<surfmap::mapping::PooledOcTreeNode, AbstractOccupancyOcTree>::pruneNode(
    surfmap::mapping::PooledOcTreeNode* node);
template <>
void OcTreeBaseImpl<surfmap::mapping::PooledOcTreeNode, AbstractOccupancyOcTree>::deleteNodeRecurs(
    surfmap::mapping::PooledOcTreeNode* node);
template <>
surfmap::mapping::PooledOcTreeNode*
OcTreeBaseImpl<surfmap::mapping::PooledOcTreeNode, AbstractOccupancyOcTree>::createNodeChild(
    surfmap::mapping::PooledOcTreeNode* node, unsigned int child_idx);
template <>
void OcTreeBaseImpl<surfmap::mapping::PooledOcTreeNode, AbstractOccupancyOcTree>::deleteNodeChild(
    surfmap::mapping::PooledOcTreeNode* node, unsigned int child_idx);
}  // namespace octomap

namespace surfmap::mapping {

// An OcTree of pooled nodes: the same updates, files and queries as octomap::OcTree (its .bt files
// say "OcTree" and load into one). Not copyable: OcTreeDataNode's copy constructor would clone
// children as plain nodes.
class PooledOcTree : public octomap::OccupancyOcTreeBase<PooledOcTreeNode> {
 public:
  explicit PooledOcTree(double resolution_m);
  PooledOcTree(const PooledOcTree&) = delete;
  PooledOcTree& operator=(const PooledOcTree&) = delete;
  ~PooledOcTree() override;
  PooledOcTree* create() const override { return new PooledOcTree(resolution); }
  std::string getTreeType() const override { return "OcTree"; }
};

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
  // Applies and forgets the queued rays. Tree: octomap::OcTree or PooledOcTree.
  template <class Tree>
  void integrate(Tree& tree);

 private:
  template <class Tree>
  bool apply(Tree& tree, typename Tree::NodeType* node, bool just_created, unsigned depth,
             const std::uint64_t* begin, const std::uint64_t* end);
  void updateLeaf(octomap::OcTreeNode* leaf, bool occupied) const;
  template <class Tree>
  bool updateInner(Tree& tree, typename Tree::NodeType* node, float before) const;

  std::vector<std::pair<octomap::point3d, octomap::point3d>> rays_;
  // Scratch kept between cycles so that a cycle does not allocate.
  std::vector<std::uint64_t> codes_;  // one entry per 2x2x2 block, see ray_batch.cpp
  std::vector<std::uint64_t> scratch_;
  unsigned tree_depth_ = 0;
  float hit_ = 0.0f, miss_ = 0.0f, clamp_min_ = 0.0f, clamp_max_ = 0.0f;
};

}  // namespace surfmap::mapping
