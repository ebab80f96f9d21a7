# Smoke run: a small config layered on config.yaml (later files override; mappings merge
# key by key, lists replace), so the whole DAG runs in under a minute on 2 cores:
#   snakemake --configfile config.yaml tests/smoke.yaml --workflow-profile workflow/profiles/default
# Used by tests/test_workflow.py; every other value is the default run's.
run: smoke

fig3:
  gains: [0.02, 0.1]
  bounces: 8
  starts:
    - {amplitude: 0.03, phase: 0.20, ball_velocity: 2.6}

eigen_sweep:
  ball_mass: {start: 0.01, stop: 0.1, num: 5}  # start within nearest's range of it
  gains: [0.05, 0.1]
  target_heights: [0.5]

phase_plane:
  bounces: 8
  starts:
    - {amplitude: 0.04, phase: 0.10, ball_velocity: 2.8}

starts:
  count: 4

perturbation:
  gains: [0.05, 0.2]
  target_heights: [0.5, 1.2]
  ball_mass: {start: 0.02, stop: 0.2, num: 4}

stability_region:
  ball_mass: {start: 0.02, stop: 0.2, num: 4}
  target_height: {start: 0.2, stop: 2.0, num: 7}
  shards: 2

uncertainty:
  replicates: 2

sensitivity:
  trials: 20
  startup_trials: 8
  studies: 5  # claims.c4_min_studies: fewer studies leave C4 not testable

claims:
  what_if: false  # the what-if checks rerun stages in-process (8 s); the verdicts stay

matsuoka:
  start:
    count: 3
  calibration:
    trials: 3
    startup_trials: 2
    target_heights: [0.5]
    starts: 3
  stability_region:
    ball_mass: {start: 0.02, stop: 0.2, num: 4}
    target_height: {start: 0.2, stop: 2.0, num: 7}
    extension: {ceiling: 3.0, step: 0.5}
    shards: 2
  floquet:
    target_heights: [1.7]

boundaries:
  gain: {low: 0.001, high: 2.0, scan: 100}
  arm_stiffness: {start: 25.0, stop: 2000.0, num: 4}
  contact_time: {start: 0.02, stop: 0.03, num: 3}
  quality_factor: {start: 2.0, stop: 20.0, num: 3}
  check: {distances: [0.002, 0.008]}  # farther past the boundary than the default: the orbit settles sooner

nearest:
  # one claim (one search, no all-together), a short search: C7's boundary band, whose
  # nearest set the readings stage then judges by its Monte Carlo limit cases
  trials: 16
  startup_trials: 8
  claims: [C7]

readings_stage:
  # 4 readings, a small matrix: none reruns the Matsuoka loop (the tests run the smoke DAG often;
  # the damping rules and arm laws reach it, MODEL 9 items 2 and 3)
  include: [default, persist_low, perturb_down, cap_velocity_2m]
