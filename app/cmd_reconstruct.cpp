// `surfmap reconstruct POINTS`: a mesh from a run's points and normals, saved by extension.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>

#include "commands.hpp"
#include "surfmap/mapping/surface_map.hpp"
#include "surfmap/reconstruction/reconstruction.hpp"
#include "surfmap/scene/mesh.hpp"
#include "surfmap/session/products.hpp"

namespace surfmap::app {
namespace {

namespace fs = std::filesystem;

struct ReconstructOptions {
  std::string points;
  std::string method = "afsr";
  std::string output;
  reconstruction::ReconstructionConfig config;
  bool trim_given = false, max_edge_given = false;
  bool force = false;
};

void runReconstruct(const ReconstructOptions& opt) {
  const reconstruction::Method method = reconstruction::parseMethod(opt.method);
  // An option the method does not read is a mistake, not something to ignore.
  const bool poisson = method == reconstruction::Method::Poisson;
  if (opt.trim_given && !poisson)
    throw std::runtime_error("--trim-distance applies to --method poisson only");
  if (opt.max_edge_given && poisson)
    throw std::runtime_error("--max-edge-factor applies to --method afsr and scale-space only");
  const fs::path in(opt.points);
  const std::string out = opt.output.empty()
                              ? (in.parent_path() / (in.stem().string() + "_mesh.ply")).string()
                              : opt.output;
  checkMeshExtension(out);

  // A cloud from elsewhere may come without ray origins: its normals are what a mesh needs.
  mapping::SurfaceMap::LoadOptions from_elsewhere;
  from_elsewhere.origins_optional = true;
  mapping::SurfaceMap map = mapping::SurfaceMap::load(opt.points, "", {}, from_elsewhere);
  const long not_finite = map.stats().refused_nonfinite;
  // A run's cloud without normals (its origins kept): they are estimated as a run estimates them,
  // from the neighbours within map.normal_radius_m, each turned towards its ray's origin.
  const std::vector<Eigen::Vector3d> given = map.normals();
  const bool estimated =
      map.size() > 0 && std::none_of(given.begin(), given.end(), [](const Eigen::Vector3d& n) {
        return n.allFinite() && n.norm() > 0.0;
      });
  if (estimated) map.estimateNormals();
  if (map.size() == 0 && not_finite > 0)
    throw std::runtime_error("'" + opt.points + "' holds no finite point (" +
                             std::to_string(not_finite) + " placeholders, not a number)");
  std::size_t dropped = 0;
  if (const auto why = session::cannotReconstruct(map, method))
    throw std::runtime_error("'" + opt.points + "': " + *why + "; --method afsr meshes its ribbon");
  const reconstruction::OrientedPoints oriented = session::orientedPoints(map, dropped);
  if (oriented.points.empty() && dropped > 0)
    throw std::runtime_error(
        "'" + opt.points + "' has no point with a normal" +
        (estimated ? std::string(" (none in the file, and none could be estimated: too few "
                                 "neighbours within 2 cm of every point)")
                   : std::string()));
  // The input first (a missing one is the problem), then the output, before the long part.
  checkMeshOutput(out, opt.output.empty() ? "the mesh beside the points" : "-o", {opt.points},
                  opt.force);

  const reconstruction::ReconstructionResult r =
      reconstruction::reconstruct(oriented, method, opt.config);
  if (!r.ok) throw std::runtime_error(r.message);
  writeMeshOutput(r.mesh, out);

  std::cout << "reconstructed " << oriented.points.size() << " points with "
            << reconstruction::methodName(method);
  if (dropped > 0) std::cout << " (" << dropped << " without a normal left out)";
  if (not_finite > 0) std::cout << " (" << not_finite << " not finite, placeholders, left out)";
  if (estimated) std::cout << " (normals estimated: the file has none)";
  std::cout << ": " << r.mesh.vertices.size() << " vertices, " << r.mesh.faces.size() << " faces, "
            << r.removed_degenerate_faces << " degenerate faces removed, "
            << std::round(r.seconds * 1000.0) / 1000.0 << " s\n";
  if (!r.message.empty()) std::cout << "note: " << r.message << "\n";
  std::cout << "wrote " << out << "\n";
}

}  // namespace

void addReconstructCommand(CLI::App& app) {
  auto opt = std::make_shared<ReconstructOptions>();
  CLI::App* cmd = app.add_subcommand(
      "reconstruct", "Reconstruct a mesh from a run's points.ply/.pcd (points with normals)");
  cmd->add_option("points", opt->points, "Points with normals, as `surfmap run` writes them")
      ->required()
      ->check(nonEmpty());
  cmd->add_option("--method", opt->method, "afsr (open surfaces), poisson (trimmed) or scale-space")
      ->capture_default_str()
      ->check(CLI::Validator(
          [](std::string& m) -> std::string {
            try {
              reconstruction::parseMethod(m);
            } catch (const std::invalid_argument& e) {
              return e.what();
            }
            return {};
          },
          "METHOD"));
  cmd->add_option("-o,--output", opt->output,
                  "Mesh file; the format follows the extension: .ply .obj .stl .glb .gltf .off "
                  "(default <points stem>_mesh.ply beside the input)")
      ->check(nonEmpty());
  cmd->add_flag("--force", opt->force, "Replace an existing mesh file");
  cmd->add_option("--time-limit", opt->config.time_limit_s,
                  "Seconds after which the method is stopped and reported")
      ->capture_default_str()
      ->check(positiveNumber(1e6));
  CLI::Option* max_edge =
      cmd->add_option("--max-edge-factor", opt->config.afsr_max_edge_factor,
                      "afsr and scale-space: longest facet edge, x the average point spacing "
                      "(<= 0: no bound)")
          ->capture_default_str()
          ->check(finiteNumber(1000.0));
  CLI::Option* trim = cmd->add_option("--trim-distance", opt->config.trim_distance_m,
                                      "Poisson: remove faces farther than this from every point, "
                                      "metres, > 0 (default 2 x the average spacing)")
                          ->check(positiveNumber(10.0));
  cmd->callback([opt, max_edge, trim] {
    opt->max_edge_given = max_edge->count() > 0;
    opt->trim_given = trim->count() > 0;
    runReconstruct(*opt);
  });
}

}  // namespace surfmap::app
