$schema: "https://json-schema.org/draft/2020-12/schema"
title: bbstudy configuration
description: >
  Every physical and numerical parameter of the study, SI units. Used by the Snakefile
  (snakemake.utils.validate) and by the package (bbstudy.config). Cross-field rules that
  a schema cannot say (the modal rule's forbidden stiffness window) are checked in
  bbstudy.config.
type: object
additionalProperties: false
required: [run, seed, gravity, ball, racket, arm, impact, control, study, restitution, simulation, fig3, eigen_sweep, phase_plane]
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
    required: [mass]
    properties:
      mass: {$ref: "#/$defs/positive", description: "racket (arm) mass m_r [kg]"}
  arm:
    type: object
    additionalProperties: false
    required: [stiffness, damping]
    properties:
      stiffness: {$ref: "#/$defs/positive", description: "arm stiffness at impact k_r [N/m]"}
      damping: {$ref: "#/$defs/nonnegative", description: "arm damping c_r [N s/m]"}
  impact:
    type: object
    additionalProperties: false
    required: [contact_time, ball_stiffness_rule]
    properties:
      contact_time: {$ref: "#/$defs/positive", description: "contact time T_c [s]"}
      ball_stiffness_rule: {enum: [paper, modal], description: "rule for k_b (MODEL 2)"}
  control:
    type: object
    additionalProperties: false
    required: [gain, target_height]
    properties:
      gain: {$ref: "#/$defs/nonnegative", description: "amplitude-control gain lambda [-]"}
      target_height: {$ref: "#/$defs/positive", description: "target apex height h_p [m]"}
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
  phase_plane:
    type: object
    additionalProperties: false
    required: [bounces, starts]
    properties:
      bounces: {type: integer, minimum: 1, maximum: 100000, description: "bounces per run [-]"}
      starts: {type: array, minItems: 1, items: {$ref: "#/$defs/start"}}
