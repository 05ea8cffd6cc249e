// `surfmap mesh SHAPE`: writes one of the built-in ground-truth shapes (how meshes/ is made).
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>

#include "commands.hpp"
#include "surfmap/scene/mesh.hpp"
#include "surfmap/scene/shapes.hpp"

namespace surfmap::app {
namespace {

struct MeshOptions {
  std::string shape;
  std::string output;
  std::optional<int> segments;
  std::optional<int> rings;
  bool force = false;
};

std::string describe(const Eigen::Vector3d& v) {
  std::ostringstream s;
  s << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
  return s.str();
}

void runMesh(const MeshOptions& opt) {
  // An option the shape cannot use is refused, not ignored; a count too coarse for a solid is
  // refused with the least that is one, rather than failing on the empty mesh it would give.
  const std::optional<scene::ShapeResolution> least = scene::minimumResolution(opt.shape);
  if (!least && (opt.segments || opt.rings)) {
    const std::string given = opt.segments && opt.rings ? "--segments and --rings do"
                              : opt.segments            ? "--segments does"
                                                        : "--rings does";
    throw std::runtime_error(given + " not apply to the " + opt.shape +
                             ", which has no resolution");
  }
  if (least && opt.segments && *opt.segments < least->segments)
    throw std::runtime_error("--segments " + std::to_string(*opt.segments) + ": the " + opt.shape +
                             " needs at least " + std::to_string(least->segments) + " segments");
  if (least && opt.rings && *opt.rings < least->rings)
    throw std::runtime_error("--rings " + std::to_string(*opt.rings) + ": the " + opt.shape +
                             " needs at least " + std::to_string(least->rings) + " rings");

  // Start from the shape's own resolution so that one flag overrides just its own field.
  scene::ShapeResolution res = scene::defaultResolution(opt.shape);
  if (opt.segments) res.segments = *opt.segments;
  if (opt.rings) res.rings = *opt.rings;
  // Each bound alone allows 2^40 vertices (tens of TB). Measured: 4e6 vertices (a sphere of 2000
  // x 1999, 8e6 triangles) take 1.5 GB and 6.5 s; 2e7 took 7.4 GB and 45 s. 4e6 is far finer than
  // a ground truth needs (the committed ones hold 2e4 at most).
  constexpr double kMaxVertices = 4e6;
  if (static_cast<double>(res.segments) * static_cast<double>(res.rings + 1) > kMaxVertices)
    throw std::runtime_error("--segments " + std::to_string(res.segments) + " x --rings " +
                             std::to_string(res.rings) +
                             " is more than 4 million vertices; choose fewer");
  const std::string out = opt.output.empty() ? "meshes/" + opt.shape + ".ply" : opt.output;
  checkMeshExtension(out);
  checkMeshOutput(out, opt.output.empty() ? "the shape's file" : "-o", {}, opt.force);
  const scene::TriangleMesh mesh = scene::makeShape(opt.shape, res);
  writeMeshOutput(mesh, out);

  const Eigen::AlignedBox3d box = scene::bounds(mesh);
  std::cout << "wrote " << out << ": " << mesh.vertices.size() << " vertices, " << mesh.faces.size()
            << " faces, bounds " << describe(box.min()) << " .. " << describe(box.max()) << "\n";
}

}  // namespace

void addMeshCommand(CLI::App& app) {
  auto opt = std::make_shared<MeshOptions>();
  CLI::App* cmd = app.add_subcommand("mesh", "Write a built-in ground-truth shape as a mesh file");
  cmd->add_option("shape", opt->shape, "Shape to generate")
      ->required()
      ->check(CLI::IsMember(scene::shapeNames()));
  cmd->add_option("-o,--output", opt->output,
                  "Output file; the format follows the extension (default meshes/<shape>.ply)")
      ->check(nonEmpty());
  cmd->add_flag("--force", opt->force, "Replace an existing file (meshes/<shape>.ply included)");
  cmd->add_option("--segments", opt->segments, "Segments around the axis / across the wall")
      ->check(wholeNumber(3, 1 << 20));
  cmd->add_option("--rings", opt->rings, "Rings along z / in latitude")
      ->check(wholeNumber(1, 1 << 20));
  cmd->callback([opt] { runMesh(*opt); });
}

}  // namespace surfmap::app
