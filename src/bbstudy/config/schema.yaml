$schema: "https://json-schema.org/draft/2020-12/schema"
title: bbstudy configuration
description: >
  Every physical and numerical parameter of the study, SI units. Read by the package
  (bbstudy.config), for the CLI and the Snakefile alike. The model options' values
  (racket.flight, arm.law, ...) are not listed here: bbstudy.config fills each one's enum
  from the one registry of them (bbstudy.model.readings.OPTION_VALUES). Cross-field rules
  that a schema cannot say (the modal rule's forbidden stiffness window) are checked in
  bbstudy.config.
type: object
additionalProperties: false
required: [run, seed, gravity, ball, racket, arm, impact, control, actuator, study, restitution, simulation, fig3, eigen_sweep, phase_plane, sensitivity, success, starts, perturbation, stability_region, uncertainty, boundaries, matsuoka, claims, nearest, readings, readings_stage]
$defs:
  positive: {type: number, exclusiveMinimum: 0}
  nonnegative: {type: number, minimum: 0}
  start:
    type: object
    additionalProperties: false
    required: [amplitude, phase, ball_velocity]
    properties:
      amplitude: {type: number, exclusiveMinimum: 0, description: "A_0 [m]"}
      phase: {type: number, minimum: -1.5707963267948966, maximum: 1.5707963267948966, description: "phi_0 [rad]"}
      ball_velocity: {type: number, exclusiveMinimum: 0, description: "v_b0 [m/s]"}
  interval:
    type: object
    additionalProperties: false
    required: [low, high]
    properties:
      low: {type: number, minimum: 0}
      high: {type: number, exclusiveMinimum: 0}
      log: {type: boolean}
  extension:
    type: object
    additionalProperties: false
    required: [ceiling, step]
    description: heights above the grid top while a region still succeeds there
    properties:
      ceiling: {type: number, exclusiveMinimum: 0, maximum: 10000, description: "highest height ever tried [m]; at or below the grid top: no extension"}
      step: {type: number, exclusiveMinimum: 0, description: "spacing of the coarse scan above the grid top [m]"}
  linear_grid:
    type: object
    additionalProperties: false
    required: [start, stop, num]
    properties:
      start: {type: number, exclusiveMinimum: 0}
      stop: {type: number, exclusiveMinimum: 0}
      num: {type: integer, minimum: 1, maximum: 100000}
properties:
  run:
    type: string
    pattern: "^[A-Za-z0-9][A-Za-z0-9_.-]*$"
    maxLength: 64
    description: run name; outputs go to results/<run>/
  seed: {type: integer, minimum: 0, maximum: 4294967295, description: "root seed [-]"}
  gravity: {$ref: "#/$defs/positive", description: "gravity g [m/s^2]"}
  ball:
    type: object
    additionalProperties: false
    required: [mass, radius, quality_factor]
    properties:
      mass: {$ref: "#/$defs/positive", description: "ball mass m_b [kg]"}
      radius: {$ref: "#/$defs/positive", description: "ball radius r [m]"}
      quality_factor: {$ref: "#/$defs/positive", description: "Q = sqrt(k_b m_b)/c_b [-]"}
  racket:
    type: object
    additionalProperties: false
    required: [mass, flight, flight_stiffness]
    properties:
      mass: {$ref: "#/$defs/positive", description: "racket (arm) mass m_r [kg]"}
      flight: {description: "the simplified model's racket in flight (MODEL 9 item 1)"}
      flight_stiffness: {description: "persist's arm stiffness in flight k_f (MODEL 9 item 1)"}
  arm:
    type: object
    additionalProperties: false
    required: [stiffness, damping, damping_rule, damping_ratio, law]
    properties:
      stiffness: {$ref: "#/$defs/positive", description: "arm stiffness at impact k_r [N/m]"}
      damping: {$ref: "#/$defs/nonnegative", description: "arm damping c_r [N s/m]"}
      damping_rule: {description: "the arm damping from its stiffness (MODEL 9 item 2; the Matsuoka loop's at k_r in contact, at its filter's and flight's stiffness elsewhere)"}
      damping_ratio: {$ref: "#/$defs/nonnegative", description: "zeta of the damping_ratio rule [-]"}
      law: {description: "the arm's law in contact (MODEL 9 item 3), in both models"}
  impact:
    type: object
    additionalProperties: false
    required: [contact_time, ball_stiffness_rule]
    properties:
      contact_time: {$ref: "#/$defs/positive", description: "contact time T_c [s]"}
      ball_stiffness_rule: {description: "rule for k_b (MODEL 2)"}
  control:
    type: object
    additionalProperties: false
    required: [gain, target_height]
    properties:
      gain: {$ref: "#/$defs/nonnegative", description: "amplitude-control gain lambda [-]"}
      target_height: {$ref: "#/$defs/positive", description: "target apex height h_p [m]"}
  actuator:
    type: object
    additionalProperties: false
    required: [limit, max]
    description: "a cap on the simplified model's amplitude command (MODEL 9 item 4)"
    properties:
      limit: {description: "the actuator limit (MODEL 9 item 4)"}
      max:
        description: "the cap [m or m/s], or {needed_at_height: h}: the amplitude (or peak racket velocity) K_low needs at this ball for h_p = h [m]; null with limit none"
        oneOf:
          - {type: "null"}
          - {type: number, exclusiveMinimum: 0}
          - type: object
            additionalProperties: false
            required: [needed_at_height]
            properties:
              needed_at_height: {type: number, exclusiveMinimum: 0, description: "h_p [m] at which K_low's fixed point sets the cap"}
  study:
    type: object
    additionalProperties: false
    required: [stiffness_low, stiffness_high]
    properties:
      stiffness_low: {$ref: "#/$defs/positive", description: "K_low [N/m]"}
      stiffness_high: {$ref: "#/$defs/positive", description: "K_high [N/m]"}
  restitution:
    type: object
    additionalProperties: false
    required: [coefficient]
    properties:
      coefficient: {type: number, minimum: 0, exclusiveMaximum: 1, description: "restitution alpha [-]"}
  simulation:
    type: object
    additionalProperties: false
    required: [contact_end, rtol, atol, sample_rate]
    properties:
      contact_end: {enum: [separation, fixed], description: "end of contact in the continuous simulator"}
      rtol: {type: number, exclusiveMinimum: 0, maximum: 0.001, description: "DOP853 rtol [-]"}
      atol: {type: number, exclusiveMinimum: 0, maximum: 0.001, description: "DOP853 atol [-]"}
      sample_rate: {type: number, exclusiveMinimum: 0, maximum: 100000, description: "MCAP sampling [Hz]"}
  fig3:
    type: object
    additionalProperties: false
    required: [gains, bounces, starts]
    properties:
      gains:
        type: array
        minItems: 1
        items: {$ref: "#/$defs/nonnegative"}
        description: "lambda values [-]"
      bounces: {type: integer, minimum: 1, maximum: 100000, description: "bounces per run [-]"}
      starts:
        type: array
        minItems: 1
        items: {$ref: "#/$defs/start"}
  eigen_sweep:
    type: object
    additionalProperties: false
    required: [ball_mass, gains, target_heights]
    properties:
      ball_mass: {$ref: "#/$defs/linear_grid", description: "ball masses [kg] (continuation axis)"}
      gains: {type: array, minItems: 1, items: {$ref: "#/$defs/nonnegative"}, description: "lambda values [-]"}
      target_heights: {type: array, minItems: 1, items: {$ref: "#/$defs/positive"}, description: "h_p values [m]"}
  boundaries:
    type: object
    additionalProperties: false
    required: [gain, arm_stiffness, contact_time, quality_factor, check]
    description: the first loss of stability along the gain by continuation
    properties:
      gain:
        type: object
        additionalProperties: false
        required: [low, high, scan]
        description: "lambda range searched [-]"
        properties:
          low: {type: number, exclusiveMinimum: 0, description: "lowest lambda [-] (at 0 the amplitude is neutral: an eigenvalue 1)"}
          high: {type: number, exclusiveMinimum: 0, maximum: 100, description: "highest lambda [-]"}
          scan: {type: integer, minimum: 3, maximum: 100000, description: "points of the scans that start a curve and check it is the first loss [-]"}
      arm_stiffness: {$ref: "#/$defs/linear_grid", description: "k_r values [N/m] of the (k_r, lambda) curve"}
      contact_time: {$ref: "#/$defs/linear_grid", description: "T_c values [s] of the (T_c, lambda) curve"}
      quality_factor: {$ref: "#/$defs/linear_grid", description: "Q values [-] of the (Q, lambda) curve"}
      check:
        type: object
        additionalProperties: false
        required: [distances]
        properties:
          distances: {type: array, minItems: 2, maxItems: 8, items: {type: number, exclusiveMinimum: 0, maximum: 0.5}, description: "relative distances past lambda_c [-] where the map is iterated to check the Lyapunov coefficient"}
  phase_plane:
    type: object
    additionalProperties: false
    required: [bounces, starts]
    properties:
      bounces: {type: integer, minimum: 1, maximum: 100000, description: "bounces per run [-]"}
      starts: {type: array, minItems: 1, items: {$ref: "#/$defs/start"}}
  sensitivity:
    type: object
    additionalProperties: false
    required: [trials, studies, startup_trials, direction, search_space]
    properties:
      trials: {type: integer, minimum: 1, maximum: 1000000, description: "Optuna trials of each study [-]"}
      studies: {type: integer, minimum: 1, maximum: 1000, description: "independent Optuna studies, each with its own derived sampler and fANOVA seeds; claim C4 is decided over them [-]"}
      startup_trials: {type: integer, minimum: 0, maximum: 1000000, description: "random trials before TPE [-]"}
      direction: {enum: [minimize], description: "optimisation direction of the spectral radius"}
      search_space:
        type: object
        additionalProperties: false
        required: [gain, arm_stiffness, ball_mass, contact_time, quality_factor, target_height, arm_damping]
        properties:
          gain: {$ref: "#/$defs/interval", description: "lambda range [-]"}
          arm_stiffness: {$ref: "#/$defs/interval", description: "k_r range [N/m]"}
          ball_mass: {$ref: "#/$defs/interval", description: "m_b range [kg]"}
          contact_time: {$ref: "#/$defs/interval", description: "T_c range [s]"}
          quality_factor: {$ref: "#/$defs/interval", description: "Q range [-]"}
          target_height: {$ref: "#/$defs/interval", description: "h_p range [m]"}
          arm_damping: {$ref: "#/$defs/interval", description: "c_r range [N s/m]"}
  success:
    type: object
    additionalProperties: false
    required: [bounces, judged, tolerance]
    properties:
      bounces: {type: integer, minimum: 1, maximum: 100000, description: "bounces simulated [-]"}
      judged: {type: integer, minimum: 1, maximum: 100000, description: "last bounces judged [-]"}
      tolerance: {$ref: "#/$defs/positive", description: "apex tolerance [m]"}
  starts:
    type: object
    additionalProperties: false
    required: [count, amplitude, phase, phase_spread, velocity_factor]
    properties:
      count: {type: integer, minimum: 1, maximum: 100000, description: "random starts N [-]"}
      amplitude: {$ref: "#/$defs/positive", description: "nominal A_0 [m]"}
      phase: {type: number, minimum: -1.5707963267948966, maximum: 1.5707963267948966, description: "nominal phi_0 [rad]"}
      phase_spread: {$ref: "#/$defs/nonnegative", description: "half-width of the phi_0 draw [rad]"}
      velocity_factor: {$ref: "#/$defs/positive", description: "v_b0 over the speed that reaches h_p [-]"}
  perturbation:
    type: object
    additionalProperties: false
    required: [factor, impact, bounces, gains, target_heights, ball_mass]
    properties:
      factor: {$ref: "#/$defs/positive", description: "ball mass factor [-]"}
      impact: {type: integer, minimum: 1, maximum: 100000, description: "first perturbed impact [-]"}
      bounces: {type: integer, minimum: 1, maximum: 100000, description: "bounces simulated [-]"}
      gains: {type: array, minItems: 1, items: {$ref: "#/$defs/nonnegative"}, description: "lambda values [-]"}
      target_heights: {type: array, minItems: 1, items: {$ref: "#/$defs/positive"}, description: "h_p values [m]"}
      ball_mass: {$ref: "#/$defs/linear_grid", description: "ball masses [kg]"}
  stability_region:
    type: object
    additionalProperties: false
    required: [ball_mass, target_height, extension, shards]
    properties:
      ball_mass: {$ref: "#/$defs/linear_grid", description: "ball masses [kg]"}
      target_height: {$ref: "#/$defs/linear_grid", description: "target heights tried [m]"}
      extension: {$ref: "#/$defs/extension"}
      shards: {type: integer, minimum: 1, maximum: 10000, description: "Snakemake shards by ball mass [-]"}
  uncertainty:
    type: object
    additionalProperties: false
    description: Monte Carlo replicates of the random starts and the level of their intervals
    required: [replicates, confidence]
    properties:
      replicates: {type: integer, minimum: 1, maximum: 1000, description: "independent replicates of the random starts [-]"}
      confidence: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, description: "two-sided confidence level of the intervals [-]"}
  matsuoka:
    type: object
    additionalProperties: false
    description: Matsuoka closed loop (paper Fig. 1, 7; MODEL 8)
    required: [engine, cpg, arm, laws, coupling, start, calibration, stability_region, floquet]
    properties:
      engine: {enum: [exact, fast], description: "engine of the loop's Monte Carlo stages: exact or the compiled DOP853"}
      cpg:
        type: object
        additionalProperties: false
        required: [tau_ratio, beta, w, initial_states, warmup]
        properties:
          tau_ratio: {$ref: "#/$defs/positive", description: "tau'/tau of the Matsuoka neurons [-]"}
          beta: {$ref: "#/$defs/positive", description: "adaptation strength beta [-]"}
          w: {$ref: "#/$defs/positive", description: "mutual inhibition w [-]; oscillation needs 1 + tau/tau' < w < 1 + beta"}
          initial_states: {type: array, minItems: 4, maxItems: 4, items: {type: number}, description: "u1, u2, v1, v2 at the warm-up start, in units of c_0 [-]"}
          warmup: {$ref: "#/$defs/nonnegative", description: "CPG and arm alone before the release [s]"}
      arm:
        type: object
        additionalProperties: false
        required: [gain, filter_stiffness, stiffness_schedule]
        properties:
          gain: {$ref: "#/$defs/positive", description: "G: arm rest position = G zeta [m]"}
          filter_stiffness: {$ref: "#/$defs/positive", description: "spring of the reference filter (K_low) [N/m]; its damper is arm.damping_rule at this stiffness"}
          stiffness_schedule: {description: "k_r during contact only, or throughout"}
      laws:
        type: object
        additionalProperties: false
        required: [tonic_input, gain, period_law, period_filter, period_rate_limit]
        properties:
          tonic_input: {$ref: "#/$defs/positive", description: "c_0, initial tonic input [-]"}
          gain: {$ref: "#/$defs/nonnegative", description: "lambda of the amplitude law on c [1/m]"}
          period_law: {enum: [fixed, filtered, naive], description: "period law on tau"}
          period_filter: {type: number, minimum: 0, maximum: 1, description: "filter weight of the filtered period law [-]"}
          period_rate_limit: {$ref: "#/$defs/nonnegative", description: "largest relative change of tau per apex [-]"}
      coupling:
        type: object
        additionalProperties: false
        required: [gain]
        properties:
          gain: {type: number, description: "visual coupling gain kappa, s_1 = -s_2 = kappa v_b / sqrt(2 g h_p) [-]; 0 = off"}
      start:
        type: object
        additionalProperties: false
        required: [ball_height, ball_velocity, height_spread, velocity_spread, count]
        properties:
          ball_height: {$ref: "#/$defs/positive", description: "nominal release height x_b0 [m]"}
          ball_velocity: {type: number, description: "nominal release velocity v_b0 [m/s]"}
          height_spread: {$ref: "#/$defs/nonnegative", description: "x_b0 uniform in nominal +- spread [m]"}
          velocity_spread: {$ref: "#/$defs/nonnegative", description: "v_b0 uniform in nominal +- spread [m/s]"}
          count: {type: integer, minimum: 1, maximum: 100000, description: "random starts per grid point [-]"}
      calibration:
        type: object
        additionalProperties: false
        required: [trials, startup_trials, target_heights, starts, search_space, per_stiffness]
        properties:
          trials: {type: integer, minimum: 1, maximum: 100000, description: "Optuna trials [-]"}
          startup_trials: {type: integer, minimum: 0, maximum: 100000, description: "random trials before TPE [-]"}
          target_heights: {type: array, minItems: 1, items: {$ref: "#/$defs/positive"}, description: "heights the loop must serve [m]"}
          starts: {type: integer, minimum: 1, maximum: 100000, description: "random starts per height [-]"}
          calibrated_for: {type: string, pattern: "^[0-9a-f]{12}$", description: "fingerprint of the physics the configured values were calibrated for (bbstudy.config.calibration); absent: never calibrated"}
          per_stiffness: {description: "K_high runs on its own calibrated values, high_stiffness (MODEL 9 item 6)"}
          high_stiffness:
            type: object
            additionalProperties: false
            required: [arm_gain, tonic_input, law_gain, period_filter, tau_ratio, coupling_gain, period_law]
            description: the values calibrated at K_high (per_stiffness)
            properties:
              calibrated_for: {type: string, pattern: "^[0-9a-f]{12}$", description: "fingerprint of the physics and K_high these values were calibrated for"}
              arm_gain: {$ref: "#/$defs/positive"}
              tonic_input: {$ref: "#/$defs/positive"}
              law_gain: {$ref: "#/$defs/nonnegative"}
              period_filter: {type: number, minimum: 0, maximum: 1}
              tau_ratio: {$ref: "#/$defs/positive"}
              coupling_gain: {type: number}
              period_law: {enum: [fixed, filtered, naive]}
          initial:
            type: object
            additionalProperties: false
            description: uncalibrated starting values (the report's before)
            properties:
              arm_gain: {$ref: "#/$defs/positive"}
              tonic_input: {$ref: "#/$defs/positive"}
              law_gain: {$ref: "#/$defs/nonnegative"}
              period_filter: {type: number, minimum: 0, maximum: 1}
              tau_ratio: {$ref: "#/$defs/positive"}
              coupling_gain: {type: number}
              period_law: {enum: [fixed, filtered, naive]}
          search_space:
            type: object
            additionalProperties: false
            properties:
              arm_gain: {$ref: "#/$defs/interval", description: "G [m]"}
              tonic_input: {$ref: "#/$defs/interval", description: "c_0 [-]"}
              law_gain: {$ref: "#/$defs/interval", description: "lambda on c [1/m]"}
              period_filter: {$ref: "#/$defs/interval", description: "period filter [-]"}
              tau_ratio: {$ref: "#/$defs/interval", description: "tau'/tau [-]"}
              coupling_gain: {$ref: "#/$defs/interval", description: "visual coupling gain [-]"}
              period_law:
                type: object
                additionalProperties: false
                required: [choices]
                properties:
                  choices: {type: array, minItems: 1, items: {enum: [fixed, filtered, naive]}}
      stability_region:
        type: object
        additionalProperties: false
        required: [ball_mass, target_height, extension, stop_settled, shards]
        properties:
          ball_mass: {$ref: "#/$defs/linear_grid", description: "ball masses [kg]"}
          target_height: {$ref: "#/$defs/linear_grid", description: "target heights tried [m]"}
          extension: {$ref: "#/$defs/extension"}
          stop_settled: {type: boolean, description: "stop a run once its success is certified (bbstudy.analysis.early_stop; the same verdicts)"}
          shards: {type: integer, minimum: 1, maximum: 10000, description: "Snakemake shards by ball mass [-]"}
      floquet:
        type: object
        additionalProperties: false
        required: [fd_step, newton_tol, warmup_bounces, target_heights]
        properties:
          fd_step: {$ref: "#/$defs/positive", description: "relative finite-difference step [-]"}
          newton_tol: {$ref: "#/$defs/positive", description: "Newton residual bound [-]"}
          warmup_bounces: {type: integer, minimum: 1, maximum: 100000, description: "bounces before Newton [-]"}
          target_heights: {type: array, items: {$ref: "#/$defs/positive"}, description: "target heights of the Floquet analysis besides control.target_height [m]"}
  claims:
    type: object
    additionalProperties: false
    required: [min_grid_points, min_converged_share, region_definition, c1_fixed_tolerance, c1_separation_apex_tolerance,
               c2_min_amplitude_drop, c2_min_share, c2_partial_share, c3_zero_tolerance, c3_min_complex_share,
               c3_partial_complex_share, c4_evaluator, c4_min_ratio, c4_partial_ratio, c4_min_studies, c5_band,
               c5_min_share, c5_partial_median, c6_mass_limit, c6_min_share, c6_max_heavy_share, c7_majority_share,
               c7_partial_share, c7_min_band, c8_simplified_gain, c8_matsuoka_gain, c8_partial_gain, c9_min_difference,
               what_if]
    properties:
      min_grid_points: {type: integer, minimum: 1, maximum: 1000000, description: "fewest grid points or ball masses a grid metric decides on [count]"}
      min_converged_share: {type: number, minimum: 0, maximum: 1, description: "smallest share of the declared eigen grid whose fixed points converged for a grid metric to decide [1]"}
      region_definition: {enum: [paper, robust], description: "highest height of a stability region: paper (one start succeeds) or robust (contiguous band from the lowest height)"}
      c1_fixed_tolerance: {$ref: "#/$defs/positive", description: "map vs fixed-contact simulator, max amplitude difference [m]"}
      c1_separation_apex_tolerance: {$ref: "#/$defs/positive", description: "map vs separation simulator, max apex difference [m]"}
      c2_min_amplitude_drop: {type: number, description: "A*(K_low) - A*(K_high) at the default point must exceed this [m]"}
      c2_min_share: {type: number, minimum: 0, maximum: 1, description: "share of grid points with A*(K_high) < A*(K_low), reproduced [1]"}
      c2_partial_share: {type: number, minimum: 0, maximum: 1, description: "the same share, partly [1]"}
      c3_zero_tolerance: {$ref: "#/$defs/positive", description: "largest zero-eigenvalue modulus [1]"}
      c3_min_complex_share: {type: number, minimum: 0, maximum: 1, description: "share of fixed points with a complex pair, reproduced [1]"}
      c3_partial_complex_share: {type: number, minimum: 0, maximum: 1, description: "the same share, partly [1]"}
      c4_evaluator: {enum: [fanova, ped_anova], description: "importance evaluator that decides C4 (Optuna's default: fanova)"}
      c4_min_ratio: {$ref: "#/$defs/positive", description: "importance(lambda) / importance(arm stiffness), reproduced [1]"}
      c4_partial_ratio: {$ref: "#/$defs/positive", description: "the same ratio, partly [1]"}
      c4_min_studies: {type: integer, minimum: 1, maximum: 1000, description: "fewest independent sensitivity studies C4 decides on [count]"}
      c5_band: {type: array, minItems: 2, maxItems: 2, items: {type: number}, description: "band of (rho_high - rho_low)/rho_low [1]"}
      c5_min_share: {type: number, minimum: 0, maximum: 1, description: "share of grid points inside c5_band [1]"}
      c5_partial_median: {type: number, description: "partly: median of (rho_high - rho_low)/rho_low below this [1]"}
      c6_mass_limit: {$ref: "#/$defs/positive", description: "light ball limit [kg]"}
      c6_min_share: {type: number, minimum: 0, maximum: 1, description: "share of light-ball points with rho_high > rho_low [1]"}
      c6_max_heavy_share: {type: number, minimum: 0, maximum: 1, description: "that share for heavier balls stays below this [1]"}
      c7_majority_share: {type: number, minimum: 0, maximum: 1, description: "a grid point shows strict limit cases in more than this share of the replicates: reproduced (a majority: 0.5) [1]"}
      c7_partial_share: {type: number, minimum: 0, maximum: 1, description: "partly: in more than this share (some replicate: 0) [1]"}
      c7_min_band: {type: number, description: "lambda_c(K_high) - lambda_c(K_low) at some mass must exceed this [-]"}
      c8_simplified_gain: {type: number, description: "highest height gain of K_high, simplified model [m]"}
      c8_matsuoka_gain: {type: number, description: "highest height gain of K_high, Matsuoka loop [m]"}
      c8_partial_gain: {type: number, description: "partly: a gain above this [m]"}
      c9_min_difference: {$ref: "#/$defs/nonnegative", description: "simplified minus Matsuoka mean highest height must exceed this [m]"}
      what_if: {type: boolean, description: "run the what-if checks"}
  nearest:
    type: object
    additionalProperties: false
    required: [trials, startup_trials, seed_label, journal, keep_margin, claims, weights, dimensions]
    description: "the nearest model that reproduces each cheap claim: an Optuna search of the claims' margins against the distance from this config (bbstudy nearest)"
    properties:
      trials: {type: integer, minimum: 1, maximum: 1000000, description: "Optuna trials of each search, the configured model first [-]"}
      startup_trials: {type: integer, minimum: 0, maximum: 1000000, description: "random trials before TPE [-]"}
      seed_label: {type: string, pattern: "^[a-z][a-z0-9_]*$", maxLength: 64, description: "label after the root seed of every trial's sampler seed, derived_seed(cfg, seed_label, target, trial) [-]"}
      journal: {type: string, pattern: "^[A-Za-z0-9][A-Za-z0-9_.-]*[.]log$", maxLength: 128, description: "file name of the searches' Optuna journal in results/<run>/nearest/ [-]"}
      keep_margin: {type: number, minimum: 0, maximum: 1, description: "the margin a polished answer keeps, or its search's if smaller (normalised, bbstudy.claims.margins) [-]"}
      claims:
        type: array
        minItems: 1
        uniqueItems: true
        items: {enum: [C2, C3, C5, C6, C7]}
        description: "the cheap claims searched, each alone and all together [-]"
      weights:
        type: object
        additionalProperties: false
        required: [stated, assumed, reading]
        description: "cost of a dimension's change over its whole range (a changed option: 1) by its status [-]"
        properties:
          stated: {$ref: "#/$defs/nonnegative", description: "a value the paper states [-]"}
          assumed: {$ref: "#/$defs/nonnegative", description: "a value the model contract assumes [-]"}
          reading: {$ref: "#/$defs/nonnegative", description: "a reading's option (MODEL 9) [-]"}
      dimensions:
        type: array
        minItems: 1
        description: "the searched config keys: a plausible range on a scale, or a categorical option's values"
        items:
          type: object
          additionalProperties: false
          required: [key, status, source]
          properties:
            key: {type: string, pattern: "^[a-z_][a-z0-9_]*([.][a-z_][a-z0-9_]*)+$", maxLength: 200, description: "dotted config key [-]"}
            status: {enum: [stated, assumed, reading], description: "stated by the paper, assumed by the model contract, or a reading's option"}
            low: {type: number, description: "lowest plausible value [the key's unit]"}
            high: {type: number, description: "highest plausible value [the key's unit]"}
            scale: {enum: [log, linear], description: "the scale the distance and the sampler use (log: positive physical values)"}
            values:
              type: array
              minItems: 2
              items: {type: [string, number, boolean]}
              description: "a categorical option's values (of the options registry, bbstudy.model.readings) [the key's unit]"
            grid: {type: string, pattern: "^[a-z_][a-z0-9_]*([.][a-z_][a-z0-9_]*)+$", maxLength: 200, description: "the eigen grid's axis (a list) scaled by value / configured value [-]"}
            source: {type: string, minLength: 1, maxLength: 400, description: "where the value and the range come from, its unit first"}
  readings:
    type: object
    description: "named readings of the paper (MODEL 9): each a mapping of dotted config keys to values, applied like --set; at most 100, as each reruns the claims' tables (minutes) and the DAG plans every one"
    maxProperties: 100
    propertyNames: {pattern: "^[a-z][a-z0-9_]*$", maxLength: 64}
    additionalProperties:
      type: object
      propertyNames: {pattern: "^[a-z_][a-z0-9_.]*$", maxLength: 200}
  readings_stage:
    type: object
    additionalProperties: false
    required: [include, nearest]
    description: "the readings stage: every reading's claims, the matrix of verdicts"
    properties:
      include:
        description: "the readings it runs: all (every configured reading, in config order) or a list of their names"
        oneOf:
          - {const: all}
          - {type: array, minItems: 1, uniqueItems: true, items: {type: string, pattern: "^[a-z][a-z0-9_]*$", maxLength: 64}}
      nearest: {type: boolean, description: "the nearest model's reproducing sets join the matrix as generated readings nearest_<target>"}
