# The full benchmark suite of `surfmap bench` (the default suite): every committed ground-truth
# mesh planned as `surfmap run --mesh` plans it, and every committed scenario, each under both
# controllers and two seeds, plus the drum band of issue 4 with its targets.
#
# Suite format (paths relative to this file; unknown keys are errors naming the key and file):
#   name: <suite name>              optional; default: the file's stem
#   description: <text>             optional; printed above the table
#   base: <scenario.yaml>           optional; what mesh cases are planned from (default
#                                   datasets/scenarios/paper_barrel.yaml: the paper's robot)
#   cases:                          one or more
#     - name: <unique name>         optional; default: the scenario's or mesh's stem
#       scenario: <scenario.yaml>   exactly one of scenario and mesh
#       mesh: <mesh file>           planned like `surfmap run --mesh` (map mode)
#       base: <scenario.yaml>       optional; overrides the suite's base for this mesh
#       mode: paper | decoupled | map | [paper, map]   optional; default: the scenario's own
#       seeds: N | [N, ...]         optional; default: the scenario's own
#       set: [key=value, ...]       optional; `surfmap run --set` overrides (not mode or seed)
#       targets:                    optional; checked on every run of the case
#         - {metric: <key>, at_least: <v> | at_most: <v>, note: <why>}
#       tolerances:                 optional; this case's runs in a reference (--save-reference)
#         <metric>: {abs: A, rel: R}    |value - reference| <= max(A, R |reference|)
# Metric keys (lengths mm, angles deg; reconstruction in the swept region): standoff_rms_mm,
# orientation_rms_deg, map_normal_rms_deg, world_error_mean_mm, drift_final_mm, map_points,
# accuracy_mm, completeness_mm, chamfer_l1_mm, precision_/recall_/fscore_ 1mm 2mm 5mm,
# vertices, faces.
name: suite
description: >-
  Every ground-truth mesh (planned) and scenario x controller mode x seeds 1 and 2; the drum band
  in map mode with issue 4's targets, with the default noise and with every error source off.
cases:
  # Issue 4, Deliver 8: map controller, stacked passes over the drum band.
  - name: barrel_band
    scenario: ../scenarios/barrel_band.yaml
    mode: map
    seeds: [1, 2]
    targets:
      - {metric: fscore_2mm, at_least: 0.95, note: "issue 4 target, default noise"}
      - {metric: chamfer_l1_mm, at_most: 1.0, note: "issue 4 target, default noise"}
  # The same band with scan-to-map registration (README, "Registration").
  - name: barrel_band_registered
    scenario: ../scenarios/barrel_band.yaml
    mode: map
    seeds: [1, 2]
    set: [map.register=true]
  - name: barrel_band_noiseless
    scenario: ../scenarios/barrel_band.yaml
    mode: map
    seeds: [1]
    set: [noise.sensor=false, noise.slip=false, noise.backlash=false, noise.compliance=false,
          noise.servo=false]
    targets:
      - {metric: fscore_1mm, at_least: 0.99, note: "issue 4 target, every error source off"}
  # The committed scenarios.
  - name: paper_barrel
    scenario: ../scenarios/paper_barrel.yaml
    mode: [paper, decoupled, map]
    seeds: [1, 2]
  - name: concave
    scenario: ../scenarios/concave.yaml
    mode: [paper, decoupled, map]
    seeds: [1, 2]
  - name: box
    scenario: ../scenarios/box.yaml
    mode: [paper, decoupled, map]
    seeds: [1, 2]
  # The committed meshes, each planned like `surfmap run --mesh`.
  - name: mesh_barrel
    mesh: ../../meshes/barrel.ply
    mode: [paper, map]
    seeds: [1, 2]
  - name: mesh_sphere
    mesh: ../../meshes/sphere.ply
    mode: [paper, map]
    seeds: [1, 2]
  - name: mesh_box
    mesh: ../../meshes/box.ply
    mode: [paper, map]
    seeds: [1, 2]
  - name: mesh_bowl
    mesh: ../../meshes/bowl.ply
    mode: [paper, map]
    seeds: [1, 2]
  - name: mesh_concave_wall
    mesh: ../../meshes/concave_wall.ply
    mode: [paper, map]
    seeds: [1, 2]
  - name: mesh_wavy_wall
    mesh: ../../meshes/wavy_wall.ply
    mode: [paper, map]
    seeds: [1, 2]
