# bbstudy configuration: every physical and numerical parameter, with its unit and
# where its value comes from (paper = the study in shared/paper.md; MODEL = the model
# contract MODEL.md; assumed = our choice, with the reason).
# Validated by workflow/schemas/config.schema.yaml (Snakefile and package alike).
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

arm:
  stiffness: 25.0       # [N/m] arm stiffness at impact k_r; paper K_low (ref. [9])
  damping: 5.0          # [N s/m] c_r; assumed (MODEL 1): damping ratio 0.5 at K_low

impact:
  contact_time: 0.025   # [s] T_c; paper: 20-30 ms (ref. [14])
  ball_stiffness_rule: paper   # paper (eq. 3 as printed) | modal (MODEL 2)

control:
  gain: 0.05            # [-] lambda of the amplitude law, eq. (1); assumed, swept
  target_height: 0.5    # [m] h_p, apex height of the ball's centre; assumed, swept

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
