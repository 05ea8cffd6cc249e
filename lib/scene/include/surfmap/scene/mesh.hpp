// Triangle meshes: import and export through assimp, and the built-in ground-truth shapes.
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace surfmap::scene {

// An indexed triangle mesh in metres. Faces are counter-clockwise seen from outside, so the
// face normal (v1 - v0) x (v2 - v0) points away from the material.
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> faces;
};

// Loads any mesh format assimp reads (OBJ, STL, PLY, OFF, glTF/GLB, ...), all meshes of the file
// placed by its node transforms (exactly, however small) and merged, triangulated, identical
// vertices joined. Throws std::runtime_error with a message naming the file when it is missing,
// empty, unreadable (an OFF face indexing a vertex it does not have included) or holds no
// triangles.
TriangleMesh loadMesh(const std::string& path);

// Like loadMesh, but a file of points only (a PLY without faces, such as a run's points.ply) is
// read too, as vertices without faces; nothing is joined. Throws std::runtime_error naming the
// file when it is missing, empty or unreadable.
TriangleMesh loadPointsOrMesh(const std::string& path);

// Writes the mesh with assimp; the format follows the extension (.ply, .obj, .stl, .glb, .gltf,
// .off). Written to a temporary name and renamed, so a failure leaves no partial file.
// Throws std::runtime_error on an unknown extension or a write failure.
void saveMesh(const TriangleMesh& mesh, const std::string& path);

// The colour of a value on a blue-green-yellow-red scale: blue at 0 and below, red at `scale`
// and above; grey for NaN. Components 0..255.
Eigen::Vector3i errorColour(double value, double scale);

// A binary PLY with one value per vertex, stored twice: as the vertex colour (errorColour) and as
// the float property `quality`, which MeshLab reads as vertex quality and CloudCompare as a
// scalar field. Written to a temporary name and renamed. Throws std::runtime_error for sizes
// that differ, a face indexing a missing vertex, a non-positive scale or a write failure.
void saveMeshWithVertexValues(const TriangleMesh& mesh, const std::vector<double>& values,
                              double scale, const std::string& path);

// Applies p' = T * (scale * p) to every vertex.
TriangleMesh transformed(const TriangleMesh& mesh, double scale, const Eigen::Isometry3d& T);

// Axis-aligned bounds of the vertices.
Eigen::AlignedBox3d bounds(const TriangleMesh& mesh);

// How many edges two or more faces run along in the same direction and none the other way: faces
// wound against their neighbours (an inconsistently oriented mesh, whose normals point in on some
// faces); a face given twice or three faces on one edge are not counted. Edges are matched by
// their end points' coordinates, so a mesh whose faces do not share vertices (an STL) is checked
// too. 0 for a consistently wound mesh, open or closed.
std::size_t edgesWoundAlike(const TriangleMesh& mesh);

// The mesh's connected parts (faces joined by shared vertices, matched by coordinates), largest
// area first: two objects in one file, or a stray fragment far from the object.
struct MeshPart {
  double area_m2 = 0.0;
  Eigen::AlignedBox3d bounds;
  std::size_t faces = 0;
};
std::vector<MeshPart> meshParts(const TriangleMesh& mesh);

}  // namespace surfmap::scene
