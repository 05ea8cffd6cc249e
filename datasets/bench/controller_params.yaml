# The paper's proposed "systematic experiments for the optimum values" of its smoothing
# parameters (sec. 3: M points per line fit, mu the running average, delta the rate bound), under
# the paper's controller with the default noise: each parameter varied alone about the paper's
# M = 10, mu = 0.1, delta = 0.01 rad, on the drum (paper_barrel: the normal turns with the
# platform) and on the box's edge (box: the normal jumps by 90 degrees), two seeds each, no
# reconstruction. README, "Tuning the controller".
#   surfmap bench datasets/bench/controller_params.yaml
name: controller_params
description: >-
  The paper's M, mu and delta, each varied alone about M = 10, mu = 0.1, delta = 0.01 rad, on
  the drum and on the box's edge with the default noise (paper mode, seeds 1 and 2).
cases:
  - name: paper_barrel_paper
    scenario: ../scenarios/paper_barrel.yaml
    mode: paper
    seeds: [1, 2]
    set: [reconstruction.enabled=false]
  - name: paper_barrel_M_3
    scenario: ../scenarios/paper_barrel.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.M=3, reconstruction.enabled=false]
  - name: paper_barrel_M_5
    scenario: ../scenarios/paper_barrel.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.M=5, reconstruction.enabled=false]
  - name: paper_barrel_M_20
    scenario: ../scenarios/paper_barrel.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.M=20, reconstruction.enabled=false]
  - name: paper_barrel_M_40
    scenario: ../scenarios/paper_barrel.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.M=40, reconstruction.enabled=false]
  - name: paper_barrel_mu_0.02
    scenario: ../scenarios/paper_barrel.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.mu=0.02, reconstruction.enabled=false]
  - name: paper_barrel_mu_0.05
    scenario: ../scenarios/paper_barrel.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.mu=0.05, reconstruction.enabled=false]
  - name: paper_barrel_mu_0.2
    scenario: ../scenarios/paper_barrel.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.mu=0.2, reconstruction.enabled=false]
  - name: paper_barrel_mu_0.5
    scenario: ../scenarios/paper_barrel.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.mu=0.5, reconstruction.enabled=false]
  - name: paper_barrel_mu_1.0
    scenario: ../scenarios/paper_barrel.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.mu=1.0, reconstruction.enabled=false]
  - name: paper_barrel_delta_0.002
    scenario: ../scenarios/paper_barrel.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.delta_rad=0.002, reconstruction.enabled=false]
  - name: paper_barrel_delta_0.005
    scenario: ../scenarios/paper_barrel.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.delta_rad=0.005, reconstruction.enabled=false]
  - name: paper_barrel_delta_0.02
    scenario: ../scenarios/paper_barrel.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.delta_rad=0.02, reconstruction.enabled=false]
  - name: paper_barrel_delta_0.05
    scenario: ../scenarios/paper_barrel.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.delta_rad=0.05, reconstruction.enabled=false]
  - name: paper_barrel_delta_0.1
    scenario: ../scenarios/paper_barrel.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.delta_rad=0.1, reconstruction.enabled=false]
  - name: box_paper
    scenario: ../scenarios/box.yaml
    mode: paper
    seeds: [1, 2]
    set: [reconstruction.enabled=false]
  - name: box_M_3
    scenario: ../scenarios/box.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.M=3, reconstruction.enabled=false]
  - name: box_M_5
    scenario: ../scenarios/box.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.M=5, reconstruction.enabled=false]
  - name: box_M_20
    scenario: ../scenarios/box.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.M=20, reconstruction.enabled=false]
  - name: box_M_40
    scenario: ../scenarios/box.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.M=40, reconstruction.enabled=false]
  - name: box_mu_0.02
    scenario: ../scenarios/box.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.mu=0.02, reconstruction.enabled=false]
  - name: box_mu_0.05
    scenario: ../scenarios/box.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.mu=0.05, reconstruction.enabled=false]
  - name: box_mu_0.2
    scenario: ../scenarios/box.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.mu=0.2, reconstruction.enabled=false]
  - name: box_mu_0.5
    scenario: ../scenarios/box.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.mu=0.5, reconstruction.enabled=false]
  - name: box_mu_1.0
    scenario: ../scenarios/box.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.mu=1.0, reconstruction.enabled=false]
  - name: box_delta_0.002
    scenario: ../scenarios/box.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.delta_rad=0.002, reconstruction.enabled=false]
  - name: box_delta_0.005
    scenario: ../scenarios/box.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.delta_rad=0.005, reconstruction.enabled=false]
  - name: box_delta_0.02
    scenario: ../scenarios/box.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.delta_rad=0.02, reconstruction.enabled=false]
  - name: box_delta_0.05
    scenario: ../scenarios/box.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.delta_rad=0.05, reconstruction.enabled=false]
  - name: box_delta_0.1
    scenario: ../scenarios/box.yaml
    mode: paper
    seeds: [1, 2]
    set: [controller.delta_rad=0.1, reconstruction.enabled=false]
