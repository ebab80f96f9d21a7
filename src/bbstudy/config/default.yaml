# bbstudy configuration: every physical and numerical parameter, with its unit and
# where its value comes from (paper = the reproduced study; MODEL = the model as this
# project fixes it, docs/model.md, by section; assumed = our choice, with the reason).
# Validated by the schema src/bbstudy/config/schema.yaml (Snakefile and package alike).
# Both ship inside the package: this file is src/bbstudy/config/default.yaml, and
# config.yaml and workflow/schemas/config.schema.yaml are links to the two.
# Override any value on the command line: `bbstudy ... --set ball.mass=0.1`
# or in Snakemake: `--config run=heavy ball='{mass: 0.1}'`.

run: default            # outputs go to results/<run>/
seed: 20240613          # [-] root seed; every stage's seed derives from it (never from time)

gravity: 9.81           # [m/s^2] standard gravity

ball:
  mass: 0.05            # [kg] assumed (MODEL 1); swept in Fig. 5, 7, 8
  radius: 0.02          # [m] the 4 cm virtual ball of the human experiments (paper ref. [8])
  quality_factor: 5.48  # [-] Q = sqrt(k_b m_b)/c_b; assumed (MODEL 1): restitution 0.75 on a rigid floor

racket:
  mass: 1.0             # [kg] paper: "the arm mass is fixed to 1 kg"
  flight: reset         # MODEL 9 item 1, the simplified model's racket in flight: reset (MODEL 5: re-phased
                        # through the racket, the deviation dropped) | persist (e = x_r - x_u carried over)
  flight_stiffness: arm # MODEL 9 item 1, persist's stiffness in flight k_f: arm (the studied k_r all cycle) |
                        # low (K_low in flight, k_r only in contact)

arm:
  stiffness: 25.0       # [N/m] arm stiffness at impact k_r; paper K_low (ref. [9])
  damping: 5.0          # [N s/m] c_r; assumed (MODEL 1): damping ratio 0.5 at K_low
  damping_rule: fixed   # MODEL 9 item 2, the arm of both models: fixed (c_r = damping) |
                        # damping_ratio (c_r = 2 damping_ratio sqrt(k_r m_r)) | proportional (c_r = damping k_r / K_low)
  damping_ratio: 0.5    # [-] zeta of the damping_ratio rule (5 N s/m at K_low)
  law: impedance        # MODEL 9 item 3, the arm of both models in contact: impedance (MODEL 3) |
                        # anchored (spring to the mean position, no feed-forward) | printed (eq. 5's signs as printed)

impact:
  contact_time: 0.025   # [s] T_c; paper: 20-30 ms (ref. [14])
  ball_stiffness_rule: paper   # paper (eq. 3 as printed) | modal (MODEL 2)

control:
  gain: 0.05            # [-] lambda of the amplitude law, eq. (1); assumed, swept
  target_height: 0.5    # [m] h_p, apex height of the ball's centre; assumed, swept

actuator:               # MODEL 9 item 4: a cap on the simplified model's amplitude command (not the Matsuoka loop)
  limit: none           # none | amplitude (A_{k+1} <= max) | velocity (A_{k+1} omega_k <= max)
  max: null             # [m] or [m/s]; or {needed_at_height: h}: what K_low needs at this ball and gain for h_p = h [m]

study:
  stiffness_low: 25.0   # [N/m] K_low, paper Section IV
  stiffness_high: 1025.0  # [N/m] K_high, paper Section IV

restitution:
  coefficient: 0.75     # [-] alpha of the instantaneous-impact baseline (MODEL 6); same ball as Q

simulation:
  contact_end: separation  # continuous simulator: separation (MODEL 4, default) | fixed (after T_c)
  rtol: 1.0e-12         # [-] DOP853 relative tolerance (paper: scipy RK of order 8)
  atol: 1.0e-12         # [-] DOP853 absolute tolerance
  sample_rate: 500.0    # [Hz] dense trajectory sampling for the MCAP logs

fig3:                   # Fig. 3: racket amplitude A_k, continuous (lines) against map (points)
  gains: [0.02, 0.05, 0.1]   # [-] lambda values
  bounces: 40           # [-] bounces per run
  starts:               # end-of-contact starting states: amplitude [m], phase [rad], ball velocity [m/s]
    - {amplitude: 0.03, phase: 0.20, ball_velocity: 2.6}
    - {amplitude: 0.07, phase: 0.40, ball_velocity: 3.4}

eigen_sweep:            # Fig. 5 and the eigenvalue tables: fixed points and Jacobian eigenvalues on a grid
  ball_mass: {start: 0.005, stop: 0.3, num: 60}   # [kg] linear grid; the continuation axis
  gains: [0.02, 0.05, 0.1, 0.2]   # [-] lambda values (the fixed point does not depend on lambda)
  target_heights: [0.5]           # [m] h_p values
  # stiffnesses: study.stiffness_low and study.stiffness_high

phase_plane:            # Fig. 4: map trajectories in (A_k, v_b(k)) converging to the fixed points
  bounces: 40           # [-]
  starts:               # end-of-contact starts: amplitude [m], phase [rad], ball velocity [m/s]
    - {amplitude: 0.04, phase: 0.10, ball_velocity: 2.8}
    - {amplitude: 0.08, phase: 0.30, ball_velocity: 3.3}

sensitivity:            # Optuna study (paper IV.A.2): which parameters move the largest eigenvalue
  trials: 300           # [-] sequential TPE trials of each study
  studies: 5            # [-] independent studies, each with its own derived seeds (C4 is decided over them)
  startup_trials: 30    # [-] random trials before TPE takes over
  direction: minimize   # minimise the spectral radius at the fixed point
  search_space:         # uniform unless log: true; units as in the sections above
    gain: {low: 0.0, high: 0.3}                   # [-] lambda
    arm_stiffness: {low: 25.0, high: 2000.0}      # [N/m] (25 to 2000)
    ball_mass: {low: 0.01, high: 0.2}             # [kg]
    contact_time: {low: 0.02, high: 0.03}         # [s] paper: 20-30 ms
    quality_factor: {low: 2.0, high: 20.0}        # [-]
    target_height: {low: 0.3, high: 1.5}          # [m]
    arm_damping: {low: 1.0, high: 20.0}           # [N s/m]

success:                # MODEL 7: a run succeeds when, after its transient, every apex is near the target
  bounces: 60           # [-] bounces simulated
  judged: 10            # [-] the last bounces judged
  tolerance: 0.02       # [m] paper IV.B (the 2 cm criterion of ref. [3])

starts:                 # random starts of the discretized model (MODEL 7: phi_0 around nominal)
  count: 20             # [-] N starts per (ball mass, stiffness, target height)
  amplitude: 0.06       # [m] nominal A_0 (near the default fixed point, 61.8 mm)
  phase: 0.17           # [rad] nominal phi_0 (near the default fixed point, 0.175 rad)
  phase_spread: 0.3     # [rad] phi_0 uniform in nominal +- spread (clipped to |phi| < pi/2)
  velocity_factor: 1.0  # [-] v_b0 = factor * sqrt(2 g (h_p - r - A_0 sin phi_0)), the speed that reaches h_p

perturbation:           # Fig. 6 (MODEL 7): ball mass times factor from an impact on; k_b and c_b follow
  factor: 1.25          # [-]
  impact: 25            # [-] first perturbed impact
  bounces: 60           # [-]
  gains: [0.05, 0.1, 0.15, 0.2, 0.25]     # [-] limit-case search grid: lambda
  target_heights: [0.3, 0.5, 0.8, 1.2]    # [m] h_p
  ball_mass: {start: 0.01, stop: 0.3, num: 30}   # [kg]

stability_region:       # Fig. 8: highest target height reached by at least one start
  ball_mass: {start: 0.01, stop: 0.3, num: 30}   # [kg] one shard per group of masses
  target_height: {start: 0.1, stop: 3.0, num: 59}  # [m] heights tried
  extension: {ceiling: 1000.0, step: 5.0}  # [m] above the grid top while a region succeeds there: coarse steps, then the grid's spacing; the light balls' limits lie near 400 m
  shards: 4             # [-] Snakemake jobs the masses are split into (results do not depend on it)

uncertainty:            # Monte Carlo replicates of the random starts (regions, limit cases)
  replicates: 5         # [-] independent replicates, each with its own derived seed
  confidence: 0.95      # [-] two-sided level of the Student-t (over replicates) and Wilson intervals

boundaries:             # where the fixed point first loses stability along the gain lambda, by continuation
  gain: {low: 0.001, high: 2.0, scan: 400}   # [-] lambda searched in [low, high]; scan: points of the scans that start a curve and check it is the first loss
  arm_stiffness: {start: 25.0, stop: 2000.0, num: 60}   # [N/m] (k_r, lambda) curve at the configured ball (the sensitivity study's range)
  contact_time: {start: 0.02, stop: 0.03, num: 21}      # [s] (T_c, lambda) curve; paper: 20-30 ms
  quality_factor: {start: 2.0, stop: 20.0, num: 37}     # [-] (Q, lambda) curve; the sensitivity study's range
  check: {distances: [0.001, 0.004]}   # [-] lambda = lambda_c (1 + d): where the map is iterated past the boundary to check its Lyapunov coefficient
  # the (m_b, lambda) curves: eigen_sweep's masses and target heights, at study.stiffness_low and _high

# Matsuoka closed loop (paper Fig. 1, 7; MODEL 8). zeta (the CPG output) and the tonic
# input c are dimensionless; G converts zeta to metres.
matsuoka:
  engine: exact           # the loop's engine in the Monte Carlo stages (Fig. 7, readings, calibration, Floquet):
                          # exact (piecewise-affine propagation, no tolerances; docs: the exact engine) |
                          # fast (the compiled DOP853 at simulation.rtol / atol). Warm-up on the same engine
  cpg:                    # Matsuoka's two neurons with adaptation (MODEL 8)
    tau_ratio: 2.187646591532477  # [-] tau'/tau; calibrated (MODEL 8 prototype 2.5); period/tau re-measured for it
    beta: 2.5             # [-] adaptation strength; MODEL 8
    w: 2.5                # [-] mutual inhibition; MODEL 8 (oscillates for 1 + tau/tau' < w < 1 + beta)
    # period / tau and amplitude / c are measured numerically by bbstudy.matsuoka.cpg_constants
    # (10.03 and 0.501 at 2.5, 2.5, 2.5; MODEL 8), never taken from the closed-form formula.
    initial_states: [0.1, 0.0, 0.0, 0.0]   # [-] u1, u2, v1, v2 at the start of the warm-up; assumed (any asymmetric start)
    warmup: 5.0           # [s] CPG and arm run alone before the ball is released; MODEL 8 prototype
  arm:
    gain: 1.230367854490883  # [m] G, rest position of the arm spring = G zeta; calibrated (prototype 1.0)
    filter_stiffness: 25.0  # [N/m] spring of the reference filter x_u; K_low (paper ref. [9]); damper: arm.damping_rule here
    stiffness_schedule: contact   # contact: k_r during contact, K_low in flight | always: k_r throughout (MODEL 8)
  laws:
    tonic_input: 0.6502986968431468  # [-] c_0, initial tonic input; calibrated (MODEL 8 prototype 0.7)
    gain: 0.2769110631987745  # [1/m] lambda of the amplitude law on c: c_{k+1} = c_k + lambda (h_p - h_a); calibrated (prototype 0.2)
    period_law: fixed     # calibrated (chosen over filtered by the search). fixed: tau stays at the target's cycle period / period_ratio |
                          # filtered: tau <- tau + filter (T_b/period_ratio - tau), relative step limited by rate_limit |
                          # naive: tau = T_b / period_ratio at every apex (MODEL 8: feeds the collapse; for reference)
    period_filter: 0.2770468094453496  # [-] filter weight in [0, 1] of the filtered law; calibrated value, unused with fixed
    period_rate_limit: 0.05  # [-] largest relative change of tau per apex (filtered law); assumed
  coupling:
    gain: 0.0021510830737771773  # [-] visual coupling s_1 = -s_2 = gain * v_b / sqrt(2 g h_p); 0 = off; calibrated (~off)
  start:                  # random starts (MODEL 7: x_b0, v_b0 around nominal), released after the warm-up
    ball_height: 0.5      # [m] nominal x_b0; MODEL 8 prototype
    ball_velocity: 0.0    # [m/s] nominal v_b0; MODEL 8 prototype
    height_spread: 0.1    # [m] x_b0 uniform in nominal +- spread; assumed
    velocity_spread: 0.5  # [m/s] v_b0 uniform in nominal +- spread; assumed
    count: 10             # [-] N starts per (ball mass, stiffness, target height)
  calibration:            # Optuna TPE over the free parameters (bbstudy calibrate; Snakemake rule matsuoka_calibration)
    # How the values above were obtained (this procedure, seed 20240613):
    #  1. a wide search (arm_gain 0.3-3, tonic_input 0.2-1.5, law_gain 0.02-1, period_filter 0-1,
    #     tau_ratio 1.5-4, coupling_gain 0-1, period_law fixed|filtered; 80 trials) found nothing
    #     better than the prototype below (36 of 40 training starts);
    #  2. this focused search (the ranges below, 80 trials) found the values above: success over
    #     the 40 training starts 0.900 -> 0.975, over 40 fresh validation starts 0.800 -> 0.900
    #     (report table results/<run>/matsuoka/calibration_report.parquet).
    # That was with scipy's warm-up and CPG constants in the fast engine. Rerun with both
    # compiled (compiled warm-up, cpg_constants_fast for each trial's tau ratio;
    # the report's tables keep the reference constants) the search returned these values again,
    # to the last digit, with the same success rates.
    # On the exact engine (matsuoka.engine: exact) these values succeed at the same
    # rates (training 0.975, validation 0.900); the search there ends elsewhere, lower (training
    # 0.950, validation 0.825), inside the Wilson intervals of the values in force, so they are
    # kept (bbstudy.studies.calibration.calibration_decision: adopt only what is better beyond
    # chance) and calibrated_for names the exact engine's physics. tests/studies/
    # test_matsuoka_studies.py holds both results. The rebuild checks the
    # values in force (matsuoka/calibration_check). To adopt a result, copy
    # results/<run>/matsuoka/calibrated_values.yaml here (`make calibrate` writes it).
    calibrated_for: a80be164cf16  # fingerprint of the physics the values above were calibrated for
                          # (bbstudy.config.calibration). The rebuild checks them (matsuoka/calibration_check);
                          # a config whose physics differs reruns the search too (rule matsuoka_calibration).
                          # Recomputed when arm.damping_rule and arm.law joined the loop's physics: the
                          # default's (fixed, impedance) gives the same numbers to the bit, the values stand
    per_stiffness: false  # MODEL 9 item 6: false (one calibration, at K_low: section 8) | true (K_high runs on
                          # high_stiffness below, calibrated at K_high by this same search)
    high_stiffness:       # the values the search finds at K_high (calibrate(cfg, level="high"),
                          # as `make calibrate` with per_stiffness: true; sampler seed derived_seed(cfg, ..., "high");
                          # 30 s). Success over the 40 training starts 0.525 -> 0.550, over the 40 validation
                          # starts 0.550 -> 0.550: no value in the ranges below serves h_p = 0.3 or 0.4 m at K_high.
                          # On the exact engine they succeed at the same rates, and the search there
                          # finds others with 0.550 (0.550): not better, kept (calibration_decision)
      calibrated_for: 5493aa24c40a  # the physics and K_high they were calibrated for (calibration_fingerprint(cfg, "high"))
      arm_gain: 0.9499352975710487
      tonic_input: 0.6207700655956018
      law_gain: 0.27000278332231514
      period_filter: 0.19112213355954846
      tau_ratio: 2.6301443998622727
      coupling_gain: 0.00265369890235579
      period_law: fixed
    trials: 80            # [-]
    startup_trials: 15    # [-] random trials before TPE
    target_heights: [0.3, 0.4, 0.5, 0.6, 0.7]   # [m] the default height range the loop must serve
    starts: 8             # [-] random starts per height (seeded by derived_seed(cfg, 'matsuoka_calibration', h_p))
    initial:              # the uncalibrated start and the report's "before": MODEL 8's prototype values
      arm_gain: 1.0
      tonic_input: 0.7
      law_gain: 0.2
      period_filter: 0.2
      tau_ratio: 2.5
      coupling_gain: 0.0
      period_law: fixed
    search_space:         # uniform ranges; units as above
      arm_gain: {low: 0.6, high: 1.6}            # [m] G
      tonic_input: {low: 0.4, high: 1.1}         # [-] c_0
      law_gain: {low: 0.05, high: 0.5}           # [1/m] lambda on c
      period_filter: {low: 0.0, high: 0.3}       # [-]
      tau_ratio: {low: 2.0, high: 3.0}           # [-] tau'/tau (period/tau and amplitude/c are re-measured)
      coupling_gain: {low: 0.0, high: 0.3}       # [-]
      period_law: {choices: [fixed, filtered]}   # the period law itself (naive is known to fail, MODEL 8)
  stability_region:       # Fig. 7: highest target height reached by at least one start
    ball_mass: {start: 0.01, stop: 0.3, num: 30}   # [kg] the grid of Fig. 8 (stability_region), for the comparison
    target_height: {start: 0.1, stop: 3.0, num: 59}  # [m] the heights of Fig. 8
    extension: {ceiling: 6.0, step: 0.5}  # [m] as for Fig. 8; a lower ceiling: a Matsuoka run costs ~100 map runs
    stop_settled: false   # stop a run once its success is certified (bbstudy.analysis.early_stop): the same
                          # verdicts as the full 60 bounces on the whole default grid, but on it no faster
                          # (60.7 s against 62.1 s, benchmarks/early_stop.py); it pays on longer horizons: off
    shards: 2             # [-] Snakemake jobs (results do not depend on it)
  floquet:
    fd_step: 1.0e-5       # [-] relative FD step (scale floor 0.1): noise ~1e-12/1e-6, checked by halving (bbstudy.floquet)
    newton_tol: 1.0e-9    # [-] Newton residual bound on the apex-to-apex map
    warmup_bounces: 60    # [-] bounces before Newton starts (the orbit's basin)
    target_heights: [0.3, 1.0, 1.5, 2.0, 2.5]  # [m] besides control.target_height: where the
                          # multipliers are set against the Monte Carlo region (Fig. 7)

claims:                 # thresholds that turn each claim's metric into a verdict (the rules
                        # are declared in bbstudy.claims.specs); fixed before the numbers were computed,
                        # never tuned to make a claim pass
  min_grid_points: 4                  # [count] fewest grid points (or ball masses) a grid metric may decide on
  min_converged_share: 0.9            # [-] a grid metric decides only where this share of the declared eigen grid converged
  region_definition: paper            # highest height of a region: paper (one start succeeds) or robust (contiguous band)
  c1_fixed_tolerance: 1.0e-7          # [m] map vs fixed-contact simulator, amplitude (claim C1's check)
  c1_separation_apex_tolerance: 0.02  # [m] "minor differences": within the study's own 2 cm success band
  c2_min_amplitude_drop: 0.0          # [m] A*(K_low) - A*(K_high) at the default point: "smaller" is > 0
  c2_min_share: 0.9                   # [-] share of grid points with A(K_high) < A(K_low)
  c2_partial_share: 0.5               # [-] partly: a majority of the grid points
  c3_zero_tolerance: 1.0e-12          # [-] |zero eigenvalue| (claim C3's check; the paper prints 1e-15)
  c3_min_complex_share: 1.0           # [-] share of fixed points with a complex-conjugate pair: the paper says always
  c3_partial_complex_share: 0.5       # [-] partly: the pair at most points
  c4_evaluator: fanova                # Optuna's default importance evaluator (the paper names none); PED-ANOVA is the robustness check
  c4_min_ratio: 10.0                  # [-] "far more": importance(lambda) / importance(stiffness)
  c4_partial_ratio: 2.0               # [-] partly reproduced above this ratio
  c4_min_studies: 5                   # [count] fewest independent sensitivity studies (sensitivity.studies) C4 may decide on
  c5_band: [-0.15, -0.05]             # [-] (rho_high - rho_low) / rho_low, the paper's 5-15 % smaller
  c5_min_share: 0.5                   # [-] share of grid points inside the band
  c5_partial_median: 0.0              # [-] partly: median below this (high stiffness helps, less than the paper says)
  c6_mass_limit: 0.02                 # [kg] "ball masses below about 20 g"
  c6_min_share: 0.5                   # [-] share of light-ball points where rho_high > rho_low
  c6_max_heavy_share: 0.5             # [-] the same share for heavier balls must stay below this ("below 20 g" only)
  c7_majority_share: 0.5              # [-] "limit cases exist": one grid point shows a strict case in a majority of replicates
  c7_partial_share: 0.0               # [-] partly: one shows it in some replicate
  c7_min_band: 0.0                    # [-] lambda_c(K_high) - lambda_c(K_low) must be positive at some mass for a limit case to exist at all (logic, not a tuned value)
  c8_simplified_gain: 0.30            # [m] "more than 30 cm" (simplified model)
  c8_matsuoka_gain: 0.05              # [m] "about 10 cm" (Matsuoka), at least half of it
  c8_partial_gain: 0.0                # [m] partly: high stiffness reaches higher at all (gain above this)
  c9_min_difference: 0.0              # [m] simplified minus Matsuoka mean highest height, per stiffness: "lower" is > 0
  what_if: true                       # run the what-if checks of the disagreeing claims

nearest:                # the nearest model that reproduces each cheap claim (bbstudy nearest; docs/design.md,
                        # bbstudy.studies.nearest): an Optuna search of the claims' margins against the distance
                        # from this config, per claim and for all together. The ranges are what a reader could
                        # defend for a human arm and a ball, not what the paper states
  trials: 300           # [-] trials of each search (the configured model is trial 0)
  startup_trials: 40    # [-] random trials before TPE takes over
  seed_label: nearest   # trial k of the search for target T samples with derived_seed(cfg, seed_label, T, k):
                        # a resumed search draws the trials an uninterrupted one draws
  journal: journal.log  # Optuna's journal file of the searches, in results/<run>/nearest/
  keep_margin: 0.02     # [-] the margin a polished answer keeps (or its search's, if smaller): an answer on the
                        # threshold itself would turn on the last digit of a recomputed table
  claims: [C2, C3, C5, C6, C7]   # the cheap claims searched, each alone and all together (C7: its boundary
                        # band, a necessary condition for its Monte Carlo limit cases)
  weights: {stated: 4.0, assumed: 1.0, reading: 1.0}   # [-] cost of a full range's change (or of a changed
                        # option) by status: a value the paper states costs four times an assumed one
  dimensions:           # key: dotted config key; status: stated (paper) | assumed (MODEL) | reading (an option);
                        # low/high on scale log (positive physical values) or linear; or values (an option's);
                        # grid: the eigen grid's axis that follows the key (scaled by value / configured value)
    - key: racket.mass
      status: stated
      low: 0.3
      high: 3.0
      scale: log
      source: "[kg] paper II.B: fixed to 1 kg 'for simplicity's sake'; the forearm, hand and racket as a mass at the hand lie within about 0.3-3 kg"
    - key: impact.contact_time
      status: stated
      low: 0.01
      high: 0.05
      scale: log
      source: "[s] paper II.B: 20-30 ms from human experiments (ref. [14]); searched from half the shortest to 5/3 of the longest"
    - key: study.stiffness_low
      status: stated
      low: 10.0
      high: 200.0
      scale: log
      source: "[N/m] paper IV.A.1: K_low = 25 N/m from ref. [9]; a relaxed arm's endpoint stiffness, tens to a few hundred N/m"
    - key: study.stiffness_high
      status: stated
      low: 300.0
      high: 2000.0
      scale: log
      source: "[N/m] paper IV.A.1: K_high = 1025 N/m; 'the human arm endpoint stiffness on one axis can go up to 2000 N/m' (ref. [5])"
    - key: arm.damping
      status: assumed
      low: 1.0
      high: 20.0
      scale: log
      source: "[N s/m] MODEL 1: 5 N s/m assumed (damping ratio 0.5 at K_low); 1-20 N s/m, ratio 0.1-2 at K_low, the sensitivity study's range"
    - key: ball.quality_factor
      status: assumed
      low: 2.0
      high: 20.0
      scale: log
      source: "[-] MODEL 1: Q = 5.48 assumed (restitution 0.75, a tennis ball); 2-20, restitution about 0.45-0.92, the sensitivity study's range"
    - key: eigen_sweep.ball_mass.start
      status: assumed
      low: 0.002
      high: 0.015
      scale: log
      source: "[kg] MODEL 1: the ball masses of Fig. 5 are assumed (5-300 g); the lightest kept below C6's 20 g"
    - key: eigen_sweep.ball_mass.stop
      status: assumed
      low: 0.1
      high: 0.6
      scale: log
      source: "[kg] MODEL 1: the heaviest ball of Fig. 5 is assumed (300 g); up to 600 g, heavier than a handball"
    - key: control.gain
      status: assumed
      low: 0.0125
      high: 0.2
      scale: log
      grid: eigen_sweep.gains
      source: "[-] MODEL 1: lambda = 0.05 assumed, swept in Fig. 5 with unprinted values; the grid's gains follow it (0.005-0.8 at the ends)"
    - key: control.target_height
      status: assumed
      low: 0.3
      high: 1.5
      scale: log
      grid: eigen_sweep.target_heights
      source: "[m] MODEL 1: h_p = 0.5 m assumed; 0.3-1.5 m, the sensitivity study's range; the grid's heights follow it"
    - key: arm.damping_rule
      status: reading
      values: [fixed, damping_ratio, proportional]
      source: "MODEL 9 item 2: the arm damping from the stiffness it acts with"
    - key: arm.law
      status: reading
      values: [impedance, anchored, printed]
      source: "MODEL 9 item 3: the arm's law in contact"
    - key: impact.ball_stiffness_rule
      status: reading
      values: [paper, modal]
      source: "MODEL 2: the ball stiffness, eq. (3) as printed or the contact's half period"
    - key: racket.flight
      status: reading
      values: [reset, persist]
      source: "MODEL 9 item 1: the simplified model's racket in flight"
    - key: perturbation.factor
      status: reading
      values: [1.25, 0.75]
      source: "MODEL 9 item 5: Fig. 6's mass perturbation, up or down (the paper gives no sign); moves C7's Monte Carlo cases, no cheap margin"

readings:               # MODEL 9: named readings of the paper, each a mapping of dotted config
                        # keys to values over this config (like --set; not run, seed or readings).
                        # `bbstudy readings --list`; `--reading NAME` on the commands
  default: {}
  damping_ratio: {arm.damping_rule: damping_ratio}          # c_r = 2 zeta sqrt(k_r m_r), zeta 0.5
  damping_proportional: {arm.damping_rule: proportional}    # c_r = c_r0 k_r / K_low
  # the deviation carried, k_f = k_r; the Matsuoka loop's counterpart: k_r in flight too
  persist_arm: {racket.flight: persist, racket.flight_stiffness: arm, matsuoka.arm.stiffness_schedule: always}
  # the deviation carried, k_f = K_low: what the Matsuoka loop does already (its table the main run's)
  persist_low: {racket.flight: persist, racket.flight_stiffness: low}
  anchored: {arm.law: anchored}                             # the arm's spring to its mean position, no feed-forward
  printed: {arm.law: printed}                               # eq. (5)'s signs as printed
  modal: {impact.ball_stiffness_rule: modal}                # k_b from the contact's half period (MODEL 2)
  q_low: {ball.quality_factor: 2.0}                         # [-] a softer, lossier ball
  q_high: {ball.quality_factor: 10.0}                       # [-] a livelier ball
  perturb_down: {perturbation.factor: 0.75}                 # Fig. 6's mass perturbation downwards
  matsuoka_per_stiffness: {matsuoka.calibration.per_stiffness: true}   # K_high on its own calibration
  # the actuator caps K_low needs at this ball and gain for h_p = 2 m (computed: MODEL 9 item 4)
  cap_amplitude_2m: {actuator.limit: amplitude, actuator.max: {needed_at_height: 2.0}}
  cap_velocity_2m: {actuator.limit: velocity, actuator.max: {needed_at_height: 2.0}}
  # combinations: the damping rules with the perturbation downwards (Fig. 6's limit cases
  # need K_high stable and K_low not, which the damping rule moves), and with a velocity cap
  damping_ratio_perturb_down: {arm.damping_rule: damping_ratio, perturbation.factor: 0.75}
  damping_proportional_perturb_down: {arm.damping_rule: proportional, perturbation.factor: 0.75}
  damping_proportional_cap_velocity_2m: {arm.damping_rule: proportional, actuator.limit: velocity, actuator.max: {needed_at_height: 2.0}}

readings_stage:         # the readings stage: each reading's claims, their matrix and findings
  include: all          # all (the configured readings, in order) or a list of reading names
  nearest: true         # the nearest model's sets join the matrix as generated readings nearest_<target>
                        # (its every claim judged, the Monte Carlo ones included)
