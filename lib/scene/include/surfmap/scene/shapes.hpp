// Generators for the committed ground-truth meshes (meshes/): closed, outward-facing solids (the
// walls are thin closed slabs), all with their base on z = 0 and centred on the z axis unless
// stated. Vertices lie exactly on the analytic surfaces; the chordal error is between them.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "surfmap/scene/mesh.hpp"

namespace surfmap::scene {

// Tessellation override. Passing the default-constructed struct (exactly {256, 64}) selects the
// shape's own resolution, see defaultResolution(); any other value is used as given.
// Both 0 (the default) stand for the shape's own resolution (defaultResolution); any other pair is
// taken as given, so that every resolution a user may ask for is one.
struct ShapeResolution {
  int segments = 0;  // around the axis (cylinders, spheres), across an arc or a wavy wall
  int rings = 0;     // along z (barrel side, walls) / in latitude (sphere pole to pole, bowl
                     // bottom to rim)
};

// Closed cylinder with caps: the paper's 55-gallon drum is radius 0.286 m, height 0.851 m.
// Default 720 segments, 8 rings: sagitta r (1 - cos(pi / 720)) = 0.0027 mm.
TriangleMesh makeBarrel(double radius_m, double height_m, const ShapeResolution& res = {});
// Closed axis-aligned box centred on the z axis, base on z = 0 (sharp edges).
TriangleMesh makeBox(double size_x_m, double size_y_m, double size_z_m);
// The inside of a cylinder arc (concave towards the axis): a thin wall of the given radius and
// angular sweep, centred on the -x direction as seen from the axis; normals face the axis.
// The axis is the z axis: the concave face is the cylinder of radius radius_m for azimuths
// 180 +- sweep/2 degrees (its middle at (-radius, 0)), the back face is at radius + thickness.
// Default 360 segments across the sweep, 8 rings (sagitta 0.0025 mm for 0.6 m, 120 deg).
TriangleMesh makeConcaveWall(double radius_m, double sweep_deg, double height_m, double thickness_m,
                             const ShapeResolution& res = {});
// A wall in the plane x = 0, facing -x, whose surface is x = amplitude * sin(2 pi y / wavelength)
// for |y| <= width / 2, 0 <= z <= height; its back face is the same curve shifted by thickness
// along +x. Default 600 segments across the width, 8 rings (sagitta 0.004 mm at the defaults).
TriangleMesh makeWavyWall(double width_m, double height_m, double amplitude_m, double wavelength_m,
                          double thickness_m, const ShapeResolution& res = {});
// Sphere of the given radius, resting on z = 0 (centre at z = radius). Default 192 segments,
// 96 rings (chordal error 0.08 mm for r = 0.3 m); at least 2 rings.
TriangleMesh makeSphere(double radius_m, const ShapeResolution& res = {});
// A hemispherical bowl (open on top, inner surface facing up/inward) with a wall thickness: the
// lower half of a spherical shell centred at z = radius, outer radius radius_m (touching z = 0),
// inner radius radius - thickness, flat rim ring at z = radius. Default 192 segments, 48 rings.
TriangleMesh makeBowl(double radius_m, double thickness_m, const ShapeResolution& res = {});

// Names accepted by makeShape and `surfmap mesh`.
std::vector<std::string> shapeNames();
// The resolution a shape uses when given the default-constructed ShapeResolution (the box has
// none and returns ShapeResolution{}); throws std::invalid_argument for an unknown name.
ShapeResolution defaultResolution(const std::string& name);
// The coarsest resolution at which the shape is still a closed solid: 3 segments and 1 ring, but 2
// rings for the sphere (with 1 it is only its two poles); std::nullopt for the box, which has no
// resolution. Throws std::invalid_argument for an unknown name.
std::optional<ShapeResolution> minimumResolution(const std::string& name);
// The named shape with its default (paper) dimensions; throws std::invalid_argument naming the
// valid shapes when the name is unknown. Defaults: barrel r 0.286 h 0.851; box 0.6 x 0.4 x 0.8;
// concave_wall r 0.6, 120 deg, h 0.8, t 0.02; wavy_wall w 1.2, h 0.8, amplitude 0.03,
// wavelength 0.4, t 0.02; sphere r 0.3; bowl r 0.3, t 0.01 (metres).
TriangleMesh makeShape(const std::string& name, const ShapeResolution& res = {});

}  // namespace surfmap::scene
