# A surface with discontinuous normals: HERMIES-III follows a sharp-edged box with the range
# sensor while the platform turns about the box's axis past one vertical edge and back. The paper
# notes a line fit is poor where the normal jumps; the delta bound on theta_c (0.01 rad per
# 10 Hz cycle, 5.7 deg/s) then makes the beam's orientation lag the 90 deg turn at the corner.
# Paths are relative to this file. `surfmap run --list-keys` lists every key.
name: box
seed: 1
mode: paper
object:
  # Axis-aligned box 0.6 x 0.4 x 0.8 m (x, y, z), centred on world z, base on z = 0: faces at
  # x = +-0.3 and y = +-0.2, vertical edges at (+-0.3, +-0.2) (meshes/README.md, shapes.hpp).
  mesh: ../../meshes/box.ply
  position_m: [0.0, 0.0, 0.0]
robot:
  urdf: ../robots/hermies3.urdf
  # The platform faces the middle of the -x face (0.4 m wide). At home the hand is at platform
  # (1.454, 0.356) with the beam along platform +x, and the face must be D_g + L = 0.102 + 0.062
  # = 0.164 m ahead of it: hand at world (-0.3 - 0.164, 0) = (-0.464, 0), so with heading 0
  #   start = (-0.464 - 1.454, 0 - 0.356) = (-1.918, -0.356).
  start: {x_m: -1.918, y_m: -0.356, heading_deg: 0.0}
trajectory:
  center_m: [0.0, 0.0]   # the box's axis; the beam's home line stays through it
  # Counter-clockwise the hand moves towards -y. The beam's home line meets the edge at
  # (-0.3, -0.2) after atan(0.2 / 0.3) = 33.7 deg and, at 60 deg, the y = -0.2 face at
  # x = -0.2 / tan(60 deg) = -0.115 m, 0.185 m past the edge (the lagging beam gets to
  # x = -0.07); then back over the edge to the start.
  sweep_deg: 60.0
  # Peak speed of the platform origin (radius 1.9508 m, 0.154 rad/s = 8.8 deg/s). The outer
  # wheel, at platform (0, -0.38), is 2.0544 m from the axis: 0.3 * 2.0544 / 1.9508 = 0.316 m/s,
  # under the 0.45 m/s limit. Why 0.3: on a flat face the normal turns in the platform frame at
  # the platform's rate, faster than delta allows (5.7 deg/s), so the beam lags 17 deg by the
  # edge; that lag tilts it towards the next face, which it then meets at 72 deg incidence,
  # inside the sensor's 75 deg. Slower (0.2) it meets the next face beyond 75 deg and loses the
  # surface for seconds; slower still (0.15) the 10 points spread less than min_spread_m, and
  # no normal is fitted over most of the first face.
  speed_mps: 0.3
  accel_mps2: 0.3        # as paper_barrel
  # theta_c still lags 17 deg when the platform stops; delta turns it back in 3 s, so 4 s.
  end_dwell_s: 4.0
controller:              # the paper's constants, as paper_barrel
  M: 10
  mu: 0.1
  delta_rad: 0.01
  min_spread_m: 0.003
  D_g_m: 0.102
