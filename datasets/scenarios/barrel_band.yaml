# A band of the paper's drum mapped for reconstruction: the paper's barrel and robot, the 3-D
# `map` controller, and 8 stacked passes of the paper's 120 deg arc (out and back), each 3 mm
# above the last: a band 21 mm high and 0.6 m long. 8 x 31 s = 248 s simulated (~0.4 s wall).
# `surfmap reconstruct` and `surfmap evaluate --swept points.ply` score the band against the
# truth (README). Paths are relative to this file. `surfmap run --list-keys` lists every key.
name: barrel_band
seed: 1
mode: map
object:
  mesh: ../../meshes/barrel.ply   # radius 0.286 m, height 0.851 m, axis on world z
  position_m: [0.0, 0.0, 0.0]
robot:
  urdf: ../robots/hermies3.urdf
  start: {x_m: -1.904, y_m: -0.356, heading_deg: 0.0}   # as paper_barrel
trajectory:
  center_m: [0.0, 0.0]
  sweep_deg: 120.0
  speed_mps: 0.3
  accel_mps2: 0.3
controller:
  M: 10
  mu: 0.1
  delta_rad: 0.01
  min_spread_m: 0.003
  D_g_m: 0.102
coverage:
  # The pass step sets the widest gap the mesh spans: 3 mm, under afsr_max_edge_factor x the
  # spacing (~8 mm) and the evaluation's 5 mm swept radius.
  passes: 8
  z_step_m: 0.003
