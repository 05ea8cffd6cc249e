// Sanity checks of a triangle mesh as a solid: the properties the ground-truth shapes promise.
#pragma once

#include "surfmap/scene/mesh.hpp"

namespace surfmap::scene {

struct MeshReport {
  bool manifold = false;           // every face fits a halfedge structure (edge-manifold, wound)
  bool closed = false;             // manifold and without border edges
  bool outward = false;            // closed and wound so that face normals point out
  bool self_intersecting = false;  // faces cross away from shared vertices/edges (if manifold)
  double volume_m3 = 0.0;          // enclosed volume when closed, else 0
};

// Uses exact predicates, so coplanar neighbours (extruded walls) are not reported as crossing.
MeshReport inspectMesh(const TriangleMesh& mesh);

}  // namespace surfmap::scene
