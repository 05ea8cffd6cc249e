// Generators for the committed ground-truth meshes (meshes/): closed, outward-facing solids and
// open walls, all with their base on z = 0 and centred on the z axis unless stated.
#pragma once

#include <string>
#include <vector>

#include "surfmap/scene/mesh.hpp"

namespace surfmap::scene {

struct ShapeResolution {
  int segments = 256;  // around the axis (cylinders, spheres, arcs)
  int rings = 64;      // along the axis / in latitude
};

// Closed cylinder with caps: the paper's 55-gallon drum is radius 0.286 m, height 0.851 m.
TriangleMesh makeBarrel(double radius_m, double height_m, const ShapeResolution& res = {});
// Closed axis-aligned box centred on the z axis, base on z = 0 (sharp edges).
TriangleMesh makeBox(double size_x_m, double size_y_m, double size_z_m);
// The inside of a cylinder arc (concave towards the axis): a thin wall of the given radius and
// angular sweep, centred on the -x direction as seen from the axis; normals face the axis.
TriangleMesh makeConcaveWall(double radius_m, double sweep_deg, double height_m,
                             double thickness_m, const ShapeResolution& res = {});
// A wall in the plane x = 0, facing -x, whose surface is x = amplitude * sin(2 pi y / wavelength).
TriangleMesh makeWavyWall(double width_m, double height_m, double amplitude_m, double wavelength_m,
                          double thickness_m, const ShapeResolution& res = {});
// Sphere of the given radius, resting on z = 0.
TriangleMesh makeSphere(double radius_m, const ShapeResolution& res = {});
// A hemispherical bowl (open on top, inner surface facing up/inward) with a wall thickness.
TriangleMesh makeBowl(double radius_m, double thickness_m, const ShapeResolution& res = {});

// Names accepted by makeShape and `surfmap mesh`.
std::vector<std::string> shapeNames();
// The named shape with its default (paper) dimensions; throws std::invalid_argument naming the
// valid shapes when the name is unknown.
TriangleMesh makeShape(const std::string& name, const ShapeResolution& res = {});

}  // namespace surfmap::scene
