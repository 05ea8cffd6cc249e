// A session for any mesh: the platform's path planned from the mesh's bounds and the arm's reach.
#pragma once

#include <string>

#include "surfmap/io/scenario.hpp"

namespace surfmap::session {

// Returns `base` with the object set to the mesh and the robot placed to map it: the beam at the
// mesh's mid-height, the platform facing the mesh's vertical axis with the sensor at D_g from the
// first surface it meets, a full circle about that axis at a speed every wheel can drive, three
// passes climbing the mesh with a z raster, and the `map` controller.
// Throws std::runtime_error when the mesh does not load or no side of it can be reached.
io::ScenarioConfig planForMesh(const std::string& mesh_path, const io::ScenarioConfig& base);

}  // namespace surfmap::session
