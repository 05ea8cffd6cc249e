# The short benchmark suite, for CI: a few sessions of 8 to 32 simulated seconds, a few seconds
# wall each (about 4 s for the whole suite on two cores). tests/test_bench.cpp runs it and holds
# every metric to short_reference.json within the tolerances stated there; refresh it with
#   surfmap bench datasets/bench/short.yaml --save-reference datasets/bench/short_reference.json
# Paths are relative to this file. The format is described in suite.yaml.
name: short
description: >-
  Short CI suite: the paper's drum scan line, a short drum band in map mode with the default
  noise and with every error source off (issue 4's targets), the sphere planned from its mesh,
  the box's edge.
cases:
  - name: barrel_paper
    scenario: ../scenarios/paper_barrel.yaml
    mode: paper
    seeds: [1]
    set: [duration_s=10]
  # Issue 4's targets on a shortened band: 3 stacked passes of a 30 deg arc (out and back).
  - name: barrel_band_short
    scenario: ../scenarios/barrel_band.yaml
    mode: map
    seeds: [1]
    set: [trajectory.sweep_deg=30, coverage.passes=3]
    targets:
      - {metric: fscore_2mm, at_least: 0.95, note: "issue 4 target, default noise"}
      - {metric: chamfer_l1_mm, at_most: 1.0, note: "issue 4 target, default noise"}
  - name: barrel_band_short_noiseless
    scenario: ../scenarios/barrel_band.yaml
    mode: map
    seeds: [1]
    set: [trajectory.sweep_deg=30, coverage.passes=3, noise.sensor=false, noise.slip=false,
          noise.backlash=false, noise.compliance=false, noise.servo=false]
    tolerances:   # noiseless, the shares at 1 mm are steady (1.000): held to 0.01, not 0.03
      precision_1mm: {abs: 0.01}
      recall_1mm: {abs: 0.01}
      fscore_1mm: {abs: 0.01}
    targets:
      - {metric: fscore_1mm, at_least: 0.99, note: "issue 4 target, every error source off"}
  - name: sphere_map
    mesh: ../../meshes/sphere.ply
    mode: map
    seeds: [1]
    set: [duration_s=15]
  - name: box_paper
    scenario: ../scenarios/box.yaml
    mode: paper
    seeds: [1]
    set: [duration_s=8]
