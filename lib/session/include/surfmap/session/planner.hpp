// A session for any mesh: the platform's path planned from the mesh's bounds and the arm's reach.
#pragma once

#include <string>

#include "surfmap/io/scenario.hpp"

namespace surfmap::session {

// Returns `base` with the object set to the mesh and the robot placed to map it: the beam at the
// mesh's mid-height, and the `map` controller. An object whose surface faces away from its
// vertical axis all round (a drum, a sphere, a box) is circled once about that axis; an open one
// (a wall, a shell) is followed along the face a level view sees most of, on an arc about the
// centre of a circle fitted to that face (10 m when the face is straighter), out and back. The
// platform starts with the sensor at D_g from the surface, at a speed every wheel can drive and
// slow enough for the beam to turn with the surface's normal; three passes climb the height band
// where the arm can hold the sensor along the normal, with a z raster.
// With `notes`, what the user should know of the plan beyond describePlan's line, each starting
// "; " (empty when nothing): the arm can hold the sensor along the normal at no height in view
// (the passes then stay at one height), the mesh is so large its units may be millimetres.
// Throws std::runtime_error when the mesh does not load or no side of it can be followed.
io::ScenarioConfig planForMesh(const std::string& mesh_path, const io::ScenarioConfig& base,
                               std::string* notes = nullptr);

// One line saying what a configuration's path and passes are ("planned: a full circle about
// ..."), for a plan after the user's overrides have had their say.
std::string describePlan(const io::ScenarioConfig& config);

}  // namespace surfmap::session
