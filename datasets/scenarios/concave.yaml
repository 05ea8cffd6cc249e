# A concave surface (the paper used concave and convex ones, sec. 3): HERMIES-III follows the
# inside of a cylinder-arc wall with the range sensor, the platform turning about the wall's axis
# and back. Paths are relative to this file. `surfmap run --list-keys` lists every key.
name: concave
seed: 1
mode: paper
object:
  # Inner (concave) face r 0.6 m about world z, azimuths 180 +- 60 deg, i.e. 120..240 deg;
  # h 0.8 m, 0.02 m thick (meshes/README.md, scene/shapes.hpp makeConcaveWall).
  mesh: ../../meshes/concave_wall.ply
  position_m: [0.0, 0.0, 0.0]
robot:
  urdf: ../robots/hermies3.urdf
  # The beam looks radially outward from inside at azimuth 140 deg, 20 deg in from the wall's
  # end at 120 deg. At home the hand is at platform (1.454, 0.356) with the beam along platform
  # +x, and the surface must be D_g + L = 0.102 + 0.062 = 0.164 m ahead of it, so the hand sits at
  # radius 0.6 - 0.164 = 0.436 m: world (-0.33400, 0.28026). With heading 140 deg:
  #   start = hand - R(140 deg) (1.454, 0.356) = (1.00867, -0.38165).
  # The platform origin is 1.0785 m from the axis, on the wall's open side.
  start: {x_m: 1.00867, y_m: -0.38165, heading_deg: 140.0}
trajectory:
  center_m: [0.0, 0.0]   # the wall's axis, so the beam stays radial and D stays D_g
  # Counter-clockwise from azimuth 140 to 220 deg and back: 20 deg (0.21 m of arc) of wall
  # left beyond each turning point.
  sweep_deg: 80.0
  # Peak speed of the platform origin (radius 1.0785 m, 0.278 rad/s). The outer wheel, at
  # platform (0, -0.38), is 1.2562 m from the axis: 0.3 * 1.2562 / 1.0785 = 0.349 m/s, under the
  # 0.45 m/s limit (the limit allows up to 0.386 m/s here).
  speed_mps: 0.3
  accel_mps2: 0.3        # as paper_barrel
controller:              # the paper's constants, as paper_barrel
  M: 10
  mu: 0.1
  delta_rad: 0.01
  min_spread_m: 0.003
  D_g_m: 0.102
