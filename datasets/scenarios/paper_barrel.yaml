# The seed paper's experiment: HERMIES-III follows a 55-gallon drum with the range sensor while
# the platform drives an arc about it and returns to its start (paper sec. 3, Figs. 3-7).
# Paths are relative to this file. `surfmap run --list-keys` lists every key.
name: paper_barrel
seed: 1
mode: paper
object:
  mesh: ../../meshes/barrel.ply   # radius 0.286 m, height 0.851 m, axis on world z
  position_m: [0.0, 0.0, 0.0]
robot:
  urdf: ../robots/hermies3.urdf
  # The platform faces the drum; at the arm's home pose the beam meets it at D = D_g.
  start: {x_m: -1.904, y_m: -0.356, heading_deg: 0.0}
trajectory:
  center_m: [0.0, 0.0]   # the drum's axis
  sweep_deg: 120.0
  speed_mps: 0.3         # peak speed of the platform origin (outer wheel 0.32 m/s, limit 0.45)
  accel_mps2: 0.3
controller:
  M: 10
  mu: 0.1
  delta_rad: 0.01
  min_spread_m: 0.003
  D_g_m: 0.102
