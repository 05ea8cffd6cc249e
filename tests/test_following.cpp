// End to end: `surfmap run --mesh` on the doubly curved meshes, the map controller against the
// paper's. Each configuration is simulated once per binary (runs are deterministic, seed 1).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "scratch.hpp"
#include "surfmap/geometry/types.hpp"
#include "surfmap/io/scenario.hpp"
#include "surfmap/scene/mesh.hpp"
#include "surfmap/scene/shapes.hpp"
#include "surfmap/session/planner.hpp"
#include "surfmap/session/session.hpp"

using namespace surfmap;

namespace {

const std::vector<std::string> kAllOff = {"noise.sensor=false", "noise.slip=false",
                                          "noise.backlash=false", "noise.compliance=false",
                                          "noise.servo=false"};

// The configuration `surfmap run --mesh meshes/<mesh>.ply [--set ...]` builds (app/cmd_run.cpp):
// the paper's robot and noise, the planned path, then the overrides.
io::ScenarioConfig byMesh(const std::string& mesh, std::vector<std::string> overrides) {
  const std::string src = SURFMAP_SOURCE_DIR;
  io::ScenarioConfig c = io::loadScenario(src + "/datasets/scenarios/paper_barrel.yaml");
  io::applyOverrides(c, overrides);
  c = session::planForMesh(src + "/meshes/" + mesh + ".ply", c);
  io::applyOverrides(c, overrides);
  io::validate(c);
  return c;
}

const session::Metrics& run(const std::string& mesh, bool noise, const std::string& mode,
                            const std::vector<std::string>& extra = {}) {
  static std::map<std::string, session::Metrics> cache;
  std::string key = mesh + (noise ? "+noise" : "-noise") + mode;
  for (const auto& e : extra) key += " " + e;
  auto it = cache.find(key);
  if (it == cache.end()) {
    std::vector<std::string> o = noise ? std::vector<std::string>{} : kAllOff;
    o.insert(o.end(), extra.begin(), extra.end());
    o.push_back("mode=" + mode);
    it = cache.emplace(key, session::simulate(byMesh(mesh, o)).metrics).first;
  }
  return it->second;
}

double returnShare(const session::Metrics& m) {
  return static_cast<double>(m.samples) / static_cast<double>(m.samples + m.dropouts);
}

}  // namespace

TEST(Following, BowlWithNoiseOffIsFollowedByTheMap) {
  const auto& map = run("bowl", false, "map");
  const auto& paper = run("bowl", false, "paper");
  // Measured: map stand-off 0.15 mm RMS, the map driving 1298 of 1315 cycles, no lost return.
  EXPECT_LT(map.standoff_rms_m, 2e-3);
  EXPECT_GE(map.map_cycles_used, 0.8 * map.cycles);
  EXPECT_EQ(map.dropouts, 0);
  // The planned band is the outside just below the rim (the arm cannot reach lower with the beam
  // along the normal), where the surface faces down by 2-9 deg: the paper's level beam still keeps
  // its distance (0.59 mm) but meets the surface off its normal (5.4 vs the map's 2.0 deg RMS).
  EXPECT_LT(map.standoff_rms_m, paper.standoff_rms_m / 2.0);
  EXPECT_LT(map.orientation_rms_deg, paper.orientation_rms_deg / 2.0);
}

TEST(Following, BowlWithDefaultNoiseKeepsItsReturns) {
  const auto& map = run("bowl", true, "map");
  // Measured: stand-off 0.88 mm RMS, the map driving 695 of 1315 cycles (slip drift between the
  // passes makes layers the map declines), 11 of 13144 samples without a return, beam 4.0 deg off.
  EXPECT_LT(map.standoff_rms_m, 3e-3);
  EXPECT_GE(map.map_cycles_used, map.cycles / 3);
  EXPECT_GE(returnShare(map), 0.75);
  EXPECT_LT(map.orientation_rms_deg, 8.0);
}

TEST(Following, SphereWithNoiseOffIsFollowedByTheMapAndNotByThePaper) {
  const auto& map = run("sphere", false, "map");
  const auto& paper = run("sphere", false, "paper");
  // Measured: map 0.49 mm RMS, beam 3.8 deg off the normal; paper 5.47 mm and 21.3 deg.
  EXPECT_LT(map.standoff_rms_m, 2e-3);
  EXPECT_GT(paper.standoff_rms_m, 4e-3);
  EXPECT_GE(paper.orientation_rms_deg, 15.0);
  EXPECT_LE(map.orientation_rms_deg, 6.0);
  EXPECT_GE(map.map_cycles_used, map.cycles / 2);  // 1039 of 1316
}

TEST(Following, SphereWithDefaultNoiseIsFollowedByTheMapAndNotByThePaper) {
  const auto& map = run("sphere", true, "map");
  const auto& paper = run("sphere", true, "paper");
  // Measured: map 0.56 mm RMS, paper 5.86 mm; beam 3.8 vs 21.5 deg off the normal.
  EXPECT_LT(map.standoff_rms_m, 2e-3);
  EXPECT_GT(paper.standoff_rms_m, 4e-3);
  EXPECT_LT(map.orientation_rms_deg, paper.orientation_rms_deg / 3.0);
  EXPECT_EQ(map.dropouts, 0);
}

// The map mode's stand-off trim (map.range_gain): on the sphere the goal's geometry alone leaves
// the hand a steady third of a millimetre too far (the aim slides along the tangent plane towards
// the raster's height, off the curved surface); the range sensor sees it and the trim takes it out.
TEST(Following, TheStandoffTrimTakesOutTheSpheresSteadyError) {
  const auto& trimmed = run("sphere", true, "map");
  const auto& untrimmed = run("sphere", true, "map", {"map.range_gain=0"});
  // Measured: mean D - D_g +0.002 mm with the trim, +0.34 mm without; RMS 0.56 and 0.88 mm.
  EXPECT_LT(std::abs(trimmed.standoff_mean_m), 1e-4);
  EXPECT_GT(untrimmed.standoff_mean_m, 2e-4);
  EXPECT_LT(trimmed.standoff_rms_m, 0.8 * untrimmed.standoff_rms_m);
}

TEST(Following, PlannerKeepsTheBowlsRasterBelowTheRim) {
  const auto c = byMesh("bowl", {});
  const double first = c.robot.arm_base_height_m + c.robot.home_z_m;
  const double top =
      first + (c.coverage.passes - 1) * c.coverage.z_step_m + c.coverage.raster_amplitude_m;
  // The rim is at z = 0.3 m; the highest raster crest stays at least 1 cm below it, and the
  // lowest trough above the arm's lowest reach along the normal (measured 0.245 m).
  EXPECT_LE(top, 0.29 + 1e-9);
  EXPECT_GT(first - c.coverage.raster_amplitude_m, 0.2);
  EXPECT_GT(c.coverage.raster_amplitude_m, 0.0);
}

// The same bowl in millimetres, scaled back by object.scale, plans the same passes. The band is
// searched in 5 mm steps from mid-height (0.2 m) and its last step lands on the rim (0.3 m): the
// scaled rim came a rounding below that step, the metre one a rounding above, and the millimetre
// plan was a step shorter (passes 8 mm apart and a raster of +-7.5 mm, against 9 and 8.75 mm).
TEST(Planner, AMeshInMillimetresPlansAsInMetres) {
  scene::TriangleMesh mm = scene::loadMesh(SURFMAP_SOURCE_DIR "/meshes/bowl.ply");
  for (auto& v : mm.vertices) v = (v.cast<float>() * 1000.0f).cast<double>();
  const std::string path = (surfmap_test::scratchRoot() / "bowl_mm.ply").string();
  scene::saveMesh(mm, path);
  const auto metres = byMesh("bowl", {});
  io::ScenarioConfig base =
      io::loadScenario(SURFMAP_SOURCE_DIR "/datasets/scenarios/paper_barrel.yaml");
  io::applyOverrides(base, {"object.scale=0.001"});
  const auto millimetres = session::planForMesh(path, base);
  EXPECT_EQ(millimetres.coverage.passes, metres.coverage.passes);
  EXPECT_NEAR(millimetres.coverage.z_step_m, metres.coverage.z_step_m, 1e-6);
  EXPECT_NEAR(millimetres.coverage.raster_amplitude_m, metres.coverage.raster_amplitude_m, 1e-6);
  EXPECT_NEAR(millimetres.robot.home_z_m, metres.robot.home_z_m, 1e-6);
  EXPECT_NEAR(millimetres.robot.start_world.x, metres.robot.start_world.x, 1e-6);
  EXPECT_NEAR(millimetres.robot.start_world.y, metres.robot.start_world.y, 1e-6);
  EXPECT_DOUBLE_EQ(millimetres.trajectory.sweep_deg, metres.trajectory.sweep_deg);
  // Read as metres, it is refused with the fix.
  try {
    session::planForMesh(
        path, io::loadScenario(SURFMAP_SOURCE_DIR "/datasets/scenarios/paper_barrel.yaml"));
    ADD_FAILURE() << "planned a mesh in millimetres as metres";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("a mesh in millimetres? --set object.scale=0.001"),
              std::string::npos)
        << e.what();
  }
}

// The bowl on a 0.35 m stand: the arm now serves its lower outside, which faces down by up to
// ~45 deg (an overhang). The paper's level beam meets it far off its normal and loses the
// distance; the map's 3-D normal keeps both. Measured: noise off, stand-off RMS 0.46 vs 5.29 mm
// and beam 5.6 vs 21.0 deg off the normal; default noise 0.71 vs 5.43 mm, 6.1 vs 22.0 deg.
TEST(Following, BowlOnAStandIsFollowedByTheMapAndNotByThePaper) {
  const std::vector<std::string> stand = {"object.position_m=[0, 0, 0.35]"};
  for (bool noise : {false, true}) {
    SCOPED_TRACE(noise ? "default noise" : "noise off");
    const auto& map = run("bowl", noise, "map", stand);
    const auto& paper = run("bowl", noise, "paper", stand);
    EXPECT_LT(map.standoff_rms_m, noise ? 2e-3 : 1e-3);
    EXPECT_GT(paper.standoff_rms_m, 4e-3);
    EXPECT_LT(map.orientation_rms_deg, 8.0);
    EXPECT_GT(paper.orientation_rms_deg, 15.0);
    EXPECT_EQ(map.dropouts, 0);
  }
}

// The walls are open: no circle about them keeps the beam on a face, so the planner drives an arc
// along the face the sensor sees, out and back, centred where a circle fitted to that face puts
// it. Closed objects (the drum, the sphere, the bowl, the box) still get a full circle.
TEST(Planner, OpenWallsGetAnArcAlongTheirFaceAndClosedObjectsAFullCircle) {
  const auto concave = byMesh("concave_wall", {});
  // The wall is an arc of 120 deg about the z axis (inner r 0.6, outer 0.62): the path turns about
  // that axis (measured within 1e-6 m) and sweeps the wall less 3 cm at each end (113.7 deg).
  EXPECT_LT(concave.trajectory.center_m.norm(), 1e-3);
  EXPECT_GT(concave.trajectory.sweep_deg, 105.0);
  EXPECT_LT(concave.trajectory.sweep_deg, 120.0);
  EXPECT_TRUE(concave.trajectory.return_to_start);

  const auto wavy = byMesh("wavy_wall", {});
  // A face 1.2 m wide, facing -x, waving +-3 cm: straighter than any circle through it fits, so
  // the arc is 10 m in radius, centred behind the wall, and covers at least 1 m of the face.
  const Eigen::Vector2d centre = wavy.trajectory.center_m;
  EXPECT_GT(centre.x(), 5.0);
  EXPECT_LT(std::abs(centre.y()), 0.05);
  EXPECT_TRUE(wavy.trajectory.return_to_start);
  EXPECT_GE(wavy.trajectory.sweep_deg * kPi / 180.0 * centre.x(), 1.0);
  EXPECT_LE(wavy.trajectory.sweep_deg * kPi / 180.0 * centre.x(), 1.2);
  // Its normal turns up to 7.4 rad per metre, faster than the beam may turn (map.delta_rad a
  // cycle) at the default speed: the planner slows the platform (measured 0.040 m/s).
  EXPECT_LT(wavy.trajectory.speed_mps, 0.1);

  // A 300 degree C, 0.8 m in radius (a thick slab, closed): the beam passes through its opening,
  // so no circle about it; its outer face is followed round almost all of its 300 degrees.
  const std::string dir = surfmap_test::scratchRoot().string();
  scene::saveMesh(scene::makeConcaveWall(0.8, 300.0, 0.8, 0.02), dir + "/c300.ply");
  const auto c300 = session::planForMesh(dir + "/c300.ply", byMesh("barrel", {}));
  EXPECT_TRUE(c300.trajectory.return_to_start);
  EXPECT_GT(c300.trajectory.sweep_deg, 280.0);  // measured 295.4
  EXPECT_LT(c300.trajectory.sweep_deg, 300.0);
  EXPECT_LT(c300.trajectory.center_m.norm(), 1e-3);
  // A box 1.8 x 1.2 m: closed, but 0.48 m nearer its axis on its faces than at its corners, more
  // than the arm absorbs round a circle: one face instead, on a 10 m arc along it (1.73 m).
  scene::saveMesh(scene::makeBox(1.8, 1.2, 2.4), dir + "/big_box.ply");
  const auto big = session::planForMesh(dir + "/big_box.ply", byMesh("barrel", {}));
  const std::string said = session::describePlan(big);
  EXPECT_TRUE(big.trajectory.return_to_start);
  EXPECT_NEAR(big.trajectory.sweep_deg * kPi / 180.0 * 10.0, 1.74, 0.06) << said;
  // Its mid-height (1.2 m) is above what the arm reaches comfortably, so the passes start at the
  // top of the band and climb down.
  EXPECT_LT(big.coverage.z_step_m, 0.0) << said;
  EXPECT_NE(said.find("apart"), std::string::npos);

  // A wall 1.2 x 0.3 m with a block 0.4 m square standing 0.9 m in front of it: seen from the
  // block's side the two fronts, parallel and 0.75 m apart in depth, were one run of hits, bent by
  // the circle fit into a face "under 11 cm wide" (refused). Split where the depth jumps, the
  // wall's 1.2 m back is followed.
  {
    scene::TriangleMesh pair = scene::makeBox(1.2, 0.3, 0.6);
    scene::TriangleMesh block = scene::makeBox(0.4, 0.4, 0.6);
    const int base = static_cast<int>(pair.vertices.size());
    for (Eigen::Vector3d v : block.vertices)
      pair.vertices.push_back(v + Eigen::Vector3d(0, -1.2, 0));
    for (const Eigen::Vector3i& f : block.faces)
      pair.faces.push_back(f + Eigen::Vector3i::Constant(base));
    scene::saveMesh(pair, dir + "/wall_and_block.ply");
    const auto behind = session::planForMesh(dir + "/wall_and_block.ply", byMesh("barrel", {}));
    const double r = (behind.trajectory.center_m - Eigen::Vector2d(0.0, 0.15)).norm();  // its back
    EXPECT_NEAR(behind.trajectory.sweep_deg * kPi / 180.0 * r, 1.2 - 0.06, 0.06)
        << session::describePlan(behind);
  }

  // A wall 5 m long: a 10 m arc would leave it 6 cm at 1.1 m either side of its middle and end
  // there (the beam's tolerance); the arc is flattened to 62.5 m so that it runs to 3 cm inside
  // each end.
  scene::saveMesh(scene::makeBox(0.1, 5.0, 2.0), dir + "/long_wall.ply");
  const auto wall = session::planForMesh(dir + "/long_wall.ply", byMesh("barrel", {}));
  const double radius = wall.trajectory.center_m.norm();
  EXPECT_NEAR(radius, 62.5, 0.5) << session::describePlan(wall);  // measured 62.33
  EXPECT_NEAR(wall.trajectory.sweep_deg * kPi / 180.0 * radius, 5.0 - 0.06, 0.02)
      << session::describePlan(wall);
  // The raster's lines cross the face half a period (0.3 s) apart at the hit's speed, and more
  // than 3 cm apart (1.5 normal radii) the map has only lines: the hit is kept to 10 cm/s. The
  // wall's hit moves at the platform's speed (0.3 m/s before); a drum 5 m in radius circled 1.6 m
  // out, at 5 / 6.6 of it.
  EXPECT_NEAR(wall.trajectory.speed_mps, 0.10, 0.005) << session::describePlan(wall);
  scene::saveMesh(scene::makeBarrel(5.0, 1.0), dir + "/tank.ply");
  const auto tank = session::planForMesh(dir + "/tank.ply", byMesh("barrel", {}));
  EXPECT_DOUBLE_EQ(tank.trajectory.sweep_deg, 360.0);
  EXPECT_NEAR(tank.trajectory.speed_mps, 0.132, 0.005) << session::describePlan(tank);

  // An object no taller than one raster gets one pass, not three at one height: a 1 cm cube at
  // the sensor's height (three passes 0 mm apart before).
  scene::saveMesh(scene::makeBox(0.01, 0.01, 0.01), dir + "/cube.ply");
  io::ScenarioConfig at_home = byMesh("barrel", {});
  at_home.object.position_m.z() = at_home.robot.arm_base_height_m + at_home.robot.home_z_m - 0.005;
  const auto cube = session::planForMesh(dir + "/cube.ply", at_home);
  EXPECT_EQ(cube.coverage.passes, 1) << session::describePlan(cube);
  EXPECT_EQ(cube.coverage.z_step_m, 0.0);
  EXPECT_NE(session::describePlan(cube).find("1 pass at z"), std::string::npos);
  EXPECT_EQ(tank.coverage.passes, 3);  // a tall one keeps three
  // Nor a raster wider than the object: a plate 3 mm thick got +-5 mm and three passes 0 mm
  // apart, and lost 93 % of its samples.
  scene::saveMesh(scene::makeBox(0.6, 0.4, 0.003), dir + "/plate.ply");
  const auto plate = session::planForMesh(dir + "/plate.ply", at_home);
  EXPECT_EQ(plate.coverage.passes, 1) << session::describePlan(plate);
  EXPECT_LE(plate.coverage.raster_amplitude_m, 0.0015) << session::describePlan(plate);
  // A mesh whose middle is below the arm's heights and whose top reaches 5 mm into them is refused
  // as that: the level beam there meets only its rim (said "no side faces the sensor" before).
  scene::saveMesh(scene::makeBox(0.6, 0.4, 0.205), dir + "/low.ply");
  try {
    session::planForMesh(
        dir + "/low.ply",
        io::loadScenario(SURFMAP_SOURCE_DIR "/datasets/scenarios/paper_barrel.yaml"));
    ADD_FAILURE() << "planned a box reaching 5 mm into the arm's heights";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("less than 1 cm into the heights the arm reaches"),
              std::string::npos)
        << e.what();
  }
  // Under 4 cm tall, no raster at all: a 25 mm plate's +-5 mm (three passes) lost 87 %.
  scene::saveMesh(scene::makeBox(0.6, 0.4, 0.025), dir + "/plate25.ply");
  const auto plate25 = session::planForMesh(dir + "/plate25.ply", at_home);
  EXPECT_EQ(plate25.coverage.raster_amplitude_m, 0.0) << session::describePlan(plate25);
  EXPECT_EQ(cube.coverage.raster_amplitude_m, 0.0);
  EXPECT_GT(tank.coverage.raster_amplitude_m, 0.0);

  // A box with one triangle wound against its neighbours is planned (where its faces face out)
  // and said to be wound so: it was followed on part of one face without a word.
  {
    scene::TriangleMesh mixed = scene::makeBox(0.6, 0.4, 0.8);
    std::swap(mixed.faces[3][1], mixed.faces[3][2]);
    scene::saveMesh(mixed, dir + "/mixed.ply");
    std::string notes;
    session::planForMesh(dir + "/mixed.ply", byMesh("barrel", {}), &notes);
    EXPECT_NE(notes.find("3 edges of the mesh have two faces wound the same way"),
              std::string::npos)
        << notes;
    session::planForMesh(dir + "/big_box.ply", byMesh("barrel", {}), &notes);
    EXPECT_EQ(notes.find("wound"), std::string::npos) << notes;
    EXPECT_EQ(notes.find("separate parts"), std::string::npos) << notes;
    // A second box 4 m away: the plan is for both, and says so.
    scene::TriangleMesh two = scene::makeBox(0.6, 0.4, 0.8);
    const int base = static_cast<int>(two.vertices.size());
    for (const Eigen::Vector3d& v : scene::makeBox(0.6, 0.4, 0.8).vertices)
      two.vertices.push_back(v + Eigen::Vector3d(4.0, 0.0, 0.0));
    for (const Eigen::Vector3i& f : scene::makeBox(0.6, 0.4, 0.8).faces)
      two.faces.push_back(f + Eigen::Vector3i::Constant(base));
    scene::saveMesh(two, dir + "/two.ply");
    session::planForMesh(dir + "/two.ply", byMesh("barrel", {}), &notes);
    EXPECT_NE(notes.find("the mesh is 2 separate parts spread over 4.69 m, the largest 50 %"),
              std::string::npos)
        << notes;
  }

  // A mesh scaled to millimetres, to nothing or a thousandfold is named with its scale and what to
  // do: it was "flat and level" (stand it up), a degenerate mesh without a file, or "in
  // millimetres?" for a scale of 1000.
  for (const auto& [scale, why] : std::vector<std::pair<std::string, std::string>>{
           {"0.001", "at object.scale = 0.001 is 1.04 mm across: too small to follow"},
           {"1e-300", "at object.scale = 1e-300: the mesh has no triangle of non-zero area"},
           {"1000", "at object.scale = 1000 reaches 600 m from the world origin"},
           // 18 m across: its sides at the arm's heights face down too steeply.
           {"30",
            "at object.scale = 30 faces the sensor at z 0.700 m (the level beam meets none "
            "within 60 deg"}}) {
    io::ScenarioConfig scaled =
        io::loadScenario(SURFMAP_SOURCE_DIR "/datasets/scenarios/paper_barrel.yaml");
    io::applyOverrides(scaled, {"object.scale=" + scale});
    try {
      session::planForMesh(SURFMAP_SOURCE_DIR "/meshes/sphere.ply", scaled);
      ADD_FAILURE() << "planned the sphere at scale " << scale;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
      if (scale == "1000") {
        EXPECT_NE(std::string(e.what()).find("lower object.scale"), std::string::npos) << e.what();
      }
    }
  }

  // A level square (a floor tile, raised or not) has no side for the level beam: said so.
  for (const double z : {0.0, 0.3}) {
    const std::string tile = dir + "/tile.obj";
    std::ofstream(tile) << "v -0.5 -0.5 " << z << "\nv 0.5 -0.5 " << z << "\nv 0.5 0.5 " << z
                        << "\nv -0.5 0.5 " << z << "\nf 1 2 3 4\n";
    try {
      session::planForMesh(tile, byMesh("barrel", {}));
      ADD_FAILURE() << "planned a level tile at z " << z;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("is flat and level"), std::string::npos) << e.what();
    }
  }

  // The box turned 45 degrees too: its level rays meet faces on their triangles' shared edges.
  for (const auto& [closed, set] : std::vector<std::pair<std::string, std::vector<std::string>>>{
           {"barrel", {}},
           {"box", {}},
           {"box", {"object.rpy_deg=[0, 0, 45]"}},
           {"sphere", {}},
           {"bowl", {}}}) {
    SCOPED_TRACE(closed + (set.empty() ? "" : " " + set[0]));
    const auto c = byMesh(closed, set);
    EXPECT_DOUBLE_EQ(c.trajectory.sweep_deg, 360.0);
    EXPECT_FALSE(c.trajectory.return_to_start);
    EXPECT_DOUBLE_EQ(c.trajectory.speed_mps, 0.3);  // the scenario's: no normal turns too fast
  }
  // Turned about z, the box keeps its band: the circle starts where a face meets the beam, not on
  // an edge (at 45 deg the band came out 12 cm higher, 7.5 cm a pass instead of 8).
  const auto straight = byMesh("box", {});
  for (const char* yaw : {"30", "45", "60"}) {
    const auto turned = byMesh("box", {std::string("object.rpy_deg=[0, 0, ") + yaw + "]"});
    EXPECT_DOUBLE_EQ(turned.robot.home_z_m, straight.robot.home_z_m) << yaw;
    EXPECT_DOUBLE_EQ(turned.coverage.z_step_m, straight.coverage.z_step_m) << yaw;
  }
}

// `surfmap run --mesh meshes/wavy_wall.ply`: the waves turn the normal by +-25 deg every 0.2 m.
// The paper's filter (delta 0.01 rad a cycle) cannot turn the beam that fast and meets the face
// 15 deg off its normal; the map's normal keeps it within about 5. Measured, default noise: map
// stand-off 1.00 mm RMS, beam 5.6 deg off the normal, the map driving 1979 of 2045 cycles; paper
// 1.78 mm, 15.5 deg. Noise off: map 0.49 mm, 3.9 deg; paper 0.68 mm, 14.7 deg.
TEST(Following, WavyWallIsFollowedAlongItsFaceWithTheBeamOnTheNormal) {
  for (bool noise : {false, true}) {
    SCOPED_TRACE(noise ? "default noise" : "noise off");
    const auto& map = run("wavy_wall", noise, "map");
    const auto& paper = run("wavy_wall", noise, "paper");
    EXPECT_LT(map.standoff_rms_m, noise ? 3e-3 : 1.5e-3);
    EXPECT_LT(map.orientation_rms_deg, 8.0);
    EXPECT_LT(map.orientation_rms_deg, paper.orientation_rms_deg / 2.0);
    EXPECT_GE(map.map_cycles_used, 0.9 * map.cycles);
    EXPECT_GE(returnShare(map), noise ? 0.99 : 1.0);  // measured: 57 of 20441 lost with noise
  }
}

// The box by --mesh: a full circle past four vertical edges on each of three passes. Where the beam
// runs off an edge the map mode turns it about the edge at once (MapController::edgeTurn); where
// nothing returns for map.search_after_s it searches (the hand rides with the platform, the beam
// aims behind the last hit). The turn takes most edges, so the search is left with few; without
// both the beam is lost. Measured, seeds 1-6, the share of samples valid: the default 0.93-0.96
// (searching 0-14 cycles a run), the search alone (map.edge_turn_rad=0) 0.91-0.92 (43-54 cycles),
// the turn alone (map.search_after_s=1000) 0.39-0.96 (nothing restarts a turn that found no
// edge), neither 0.11-0.22, the paper mode 0.99. Stand-off RMS 9.7-13.9 mm (seeds 1-24: mean 12.0
// mm, the search alone 12.2), the paper's 4.8-5.2 mm; the beam 21-25 deg off the normal (the
// search alone 23-26, the paper 30-32; seed 1 24.7 against the search alone's 23.4). The runs are
// chaotic at the edges (one rounding moved seed 1's RMS by 30 %): hence margins.
TEST(Following, BoxEdgesAreTurnedAboutOrFoundAgainByTheSearch) {
  const auto& map = run("box", true, "map");
  const auto& paper = run("box", true, "paper");
  const auto& search_only = run("box", true, "map", {"map.edge_turn_rad=0"});
  const auto& neither = run("box", true, "map", {"map.search_after_s=1000", "map.edge_turn_rad=0"});
  EXPECT_GE(returnShare(map), 0.92);
  EXPECT_GE(returnShare(search_only), 0.85);
  EXPECT_LT(returnShare(neither), 0.4);
  EXPECT_GE(returnShare(paper), 0.98);
  EXPECT_GT(map.map_edge_turn_cycles, 0);
  EXPECT_EQ(search_only.map_edge_turn_cycles, 0);
  EXPECT_LT(map.map_search_cycles, search_only.map_search_cycles / 2);  // seed 1: 10 against 52
  EXPECT_EQ(neither.map_search_cycles + neither.map_edge_turn_cycles, 0);
  EXPECT_LT(map.orientation_rms_deg, paper.orientation_rms_deg);  // seed 1: 24.7 / 29.8
  EXPECT_LT(map.standoff_rms_m, 0.015);
}

// A small object: the sphere scaled to 1.5 cm radius on a stand. Circling it turns the platform's
// frame rigidly about it, so a beam the odometry's drift has moved off it stays off while the
// search aims at the same point; the search's sweep crosses it. Measured, seeds 1-6: 56 % of the
// samples valid with the sweep (42-62 % a seed), 37 % without (23-50 %); searching 2288 cycles
// against 3716. One seed may show less (seed 2: 60 against 50 %): the sum does.
TEST(Following, ASmallObjectLostIsFoundAgainByTheSweep) {
  long swept_valid = 0, held_valid = 0, swept_search = 0, held_search = 0;
  for (int seed = 1; seed <= 6; ++seed) {
    const std::vector<std::string> small = {"object.scale=0.05", "object.position_m=[0, 0, 0.35]",
                                            "seed=" + std::to_string(seed)};
    std::vector<std::string> still = small;
    still.push_back("map.search_sweep_m=0");
    const auto& swept = run("sphere", true, "map", small);
    const auto& held = run("sphere", true, "map", still);
    swept_valid += swept.samples;
    held_valid += held.samples;
    swept_search += swept.map_search_cycles;
    held_search += held.map_search_cycles;
  }
  EXPECT_GT(static_cast<double>(swept_valid), 1.2 * static_cast<double>(held_valid));
  EXPECT_LT(static_cast<double>(swept_search), 0.8 * static_cast<double>(held_search));
}

// A surface 2 km out: the run says that the map's 32-bit points there are 0.12 mm apart.
TEST(Following, AFarSurfaceIsSaidToCarryTheMapsRounding) {
  const std::vector<std::string> far = {"object.position_m=[2000, 0, 0]", "map.resolution_m=0.1",
                                        "duration_s=5"};
  const session::Metrics& m = run("barrel", true, "map", far);
  EXPECT_GT(m.farthest_hit_m, 1999.7);
  EXPECT_LT(m.farthest_hit_m, 2000.3);
  EXPECT_NE(session::summary(byMesh("barrel", far), m).find("0.12 mm apart"), std::string::npos);
  EXPECT_LT(run("barrel", true, "map", {"duration_s=5"}).farthest_hit_m, 1.0);
}

// The concave wall by --mesh: its outer (convex) face, followed about its axis. Its ends lie at
// the arc's ends, where the platform slows and turns back: the beam is not turned about them
// (that needs the platform driving on), and the search holds it on the end for the way back.
// Measured, seeds 1-6: 0.41-0.54 mm RMS, 97-99 % of the samples valid (those lost near the ends,
// where the slip drift eats into the 3 cm the plan keeps clear), no edge turn. Turned about the
// ends (before the plan was consulted): seed 1 0.88 mm, the beam meeting the end faces.
TEST(Following, ConcaveWallByMeshKeepsItsDistance) {
  const auto& map = run("concave_wall", true, "map");
  EXPECT_LT(map.standoff_rms_m, 0.7e-3);
  EXPECT_GE(returnShare(map), 0.95);
  EXPECT_EQ(map.map_edge_turn_cycles, 0);
}

// map.search_after_s may be tiny: with the 1e-9 tolerance, 1e-9 s made the cycle of a return
// "lost" too, and the sphere was searched for in all 401 cycles (the arm never driven by the map,
// the stand-off 71 mm RMS). A search needs a cycle without a return.
TEST(Following, ATinySearchDelaySearchesOnlyWithoutReturns) {
  const session::Metrics& m =
      run("sphere", true, "map", {"map.search_after_s=1e-9", "duration_s=20"});
  EXPECT_LT(m.map_search_cycles, 20);
  EXPECT_LT(m.standoff_rms_m, 2e-3);
}

// The stand-off trim's gain is per 0.1 s: taken per cycle of a 300 Hz controller, it wound up to
// -14 mm and froze there (14 mm RMS on the sphere, 0.5 at 10 Hz).
TEST(Following, TheTrimKeepsItsPaceAtAFasterController) {
  const session::Metrics& m =
      run("sphere", true, "map", {"sensor.rate_hz=300", "controller.rate_hz=300", "duration_s=40"});
  EXPECT_LT(m.standoff_rms_m, 2e-3);
  EXPECT_LT(std::abs(m.standoff_mean_m), 1e-3);
}
