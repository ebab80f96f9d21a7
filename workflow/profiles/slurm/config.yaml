# SLURM: every job is submitted with sbatch (snakemake-executor-plugin-slurm).
#   snakemake --profile workflow/profiles/slurm
# Adjust slurm_partition (and add slurm_account, or keep slurm-no-account) to the
# cluster. Per-rule values: the local measurements (results/<run>/benchmarks/) with
# headroom; runtime in minutes.
# Caches: the Snakefile points every job's NUMBA_CACHE_DIR at one folder,
# $BBSTUDY_CACHE_DIR/numba if that is exported, else results/cache/numba, which the
# first job that runs the compiled kernels fills while the others wait on a file lock
# there (bbstudy.stages.compiled): it must be on a file system the nodes share, with
# working flock (NFS; Lustre mounted with -o flock).
executor: slurm
jobs: 50
max-jobs-per-second: 5
latency-wait: 60
printshellcmds: true
rerun-incomplete: true
keep-going: false
show-failed-logs: true
slurm-no-account: true
default-resources:
  slurm_partition: standard
  runtime: 30  # [min]
  mem_mb: 2000
# measured on run 'default': wall s and max RSS per rule; headroom x3 memory,
# x5 runtime (benchmarks/profile_resources.py --cluster)
set-threads:
  symbolic_jacobian: 1
  boundary_curves: 1
  claims: 1
  claims_what_ifs: 1
  eigen_sweep: 1
  fig3_data: 1
  fig3_figure: 1
  fig4_figure: 1
  fig5_figure: 1
  fig6_figure: 1
  fig7_figure: 1
  fig7_vs_fig8_figure: 1
  fig8_figure: 1
  floquet_figure: 1
  floquet_vs_monte_carlo: 1
  matsuoka_calibration: 1
  matsuoka_calibration_check: 1
  matsuoka_floquet: 1
  matsuoka_stability_merge: 1
  matsuoka_stability_shard: 1
  matsuoka_trajectories: 1
  nearest: 1
  nearest_figure: 1
  nearest_findings: 1
  matsuoka_vs_simplified: 1
  perturbation_study: 1
  phase_plane: 1
  reading_claims: 1
  reading_tables: 1
  readings_matrix: 1
  readings_matrix_figure: 1
  report: 1
  sensitivity_contour_figure: 1
  sensitivity_importances: 1
  sensitivity_importances_figure: 1
  sensitivity_partial_dependence: 1
  sensitivity_partial_dependence_figure: 1
  sensitivity_slices_figure: 1
  sensitivity_study: 1
  stability_boundaries_figure: 1
  stability_region_merge: 1
  stability_region_shard: 1
  theory_vs_simulation: 1
# The first job on an empty numba cache that runs the compiled kernels (a numba shard,
# the calibration, its check, the Floquet stage, a reading's tables) compiles them
# first: 30-50 s and about 410 MB at the peak (2026-12-25); the others wait for it, then
# load them in 0.3 s. The limits of those rules leave room for it.
set-resources:
  symbolic_jacobian:  # 1-2 s, sympy (results/symbolic/symbolic_jacobian.tsv)
    mem_mb: 2000
    runtime: 15
  boundary_curves:  # 16 s (default config, 1 thread), 215 MB
    mem_mb: 600
    runtime: 5
  stability_boundaries_figure:  # 3 s, 220 MB
    mem_mb: 700
    runtime: 5
  claims:  # 2 s, 209 MB
    mem_mb: 1000
    runtime: 10
  claims_what_ifs:  # 15 s, 269 MB
    mem_mb: 1000
    runtime: 10
  eigen_sweep:  # 3 s, 215 MB
    mem_mb: 1000
    runtime: 10
  fig3_data:  # 9 s, 281 MB
    mem_mb: 1000
    runtime: 10
  fig3_figure:  # 4 s, 337 MB
    mem_mb: 1100
    runtime: 10
  fig4_figure:  # 4 s, 330 MB
    mem_mb: 1000
    runtime: 10
  fig5_figure:  # 3 s, 334 MB
    mem_mb: 1100
    runtime: 10
  fig6_figure:  # 6 s, 330 MB
    mem_mb: 1000
    runtime: 10
  fig7_figure:  # 5 s, 347 MB
    mem_mb: 1100
    runtime: 10
  fig7_vs_fig8_figure:  # 4 s, 328 MB
    mem_mb: 1000
    runtime: 10
  fig8_figure:  # 4 s, 356 MB
    mem_mb: 1100
    runtime: 10
  floquet_figure:  # 3 s, 333 MB
    mem_mb: 1000
    runtime: 10
  floquet_vs_monte_carlo:  # 3 s, 303 MB
    mem_mb: 1000
    runtime: 10
  matsuoka_calibration:  # 254 s, 343 MB
    mem_mb: 1100
    runtime: 22
  matsuoka_calibration_check:  # ~2 s (2 x 2 x 40 runs; not yet measured by profile_resources)
    mem_mb: 1000
    runtime: 5
  matsuoka_floquet:  # 11 s, 335 MB
    mem_mb: 1100
    runtime: 10
  matsuoka_stability_merge:  # 3 s, 301 MB
    mem_mb: 1000
    runtime: 10
  matsuoka_stability_shard:  # 369 s, 357 MB
    mem_mb: 1100
    runtime: 31
  matsuoka_trajectories:  # 12 s, 371 MB
    mem_mb: 1200
    runtime: 10
  matsuoka_vs_simplified:  # 3 s, 297 MB
    mem_mb: 1000
    runtime: 10
  perturbation_study:  # 5 s, 301 MB
    mem_mb: 1000
    runtime: 10
  phase_plane:  # 3 s, 202 MB
    mem_mb: 1000
    runtime: 10
  reading_claims:  # 3 s, 166 MB
    mem_mb: 700
    runtime: 5
  reading_tables:  # 743 s, 497 MB (modal: every claim table, a whole Fig. 7 region among them)
    mem_mb: 1400
    runtime: 60
  readings_matrix:  # 1 s
    mem_mb: 700
    runtime: 5
  readings_matrix_figure:  # 3 s, 203 MB
    mem_mb: 700
    runtime: 5
  nearest:  # the nearest-model search (not measured by profile_resources yet; the CLI's took 51 s)
    mem_mb: 1500
    runtime: 15
  nearest_findings:  # reads two tables and the readings matrix
    mem_mb: 700
    runtime: 5
  nearest_figure:  # not measured yet, as the other figures
    mem_mb: 1000
    runtime: 10
  report:  # 2 s, 245 MB
    mem_mb: 1000
    runtime: 10
  sensitivity_contour_figure:  # 3 s, 339 MB
    mem_mb: 1100
    runtime: 10
  sensitivity_importances:  # 5 s, 266 MB
    mem_mb: 1000
    runtime: 10
  sensitivity_importances_figure:  # 3 s, 331 MB
    mem_mb: 1000
    runtime: 10
  sensitivity_partial_dependence:  # 3 s, 227 MB
    mem_mb: 1000
    runtime: 10
  sensitivity_partial_dependence_figure:  # 3 s, 333 MB
    mem_mb: 1000
    runtime: 10
  sensitivity_slices_figure:  # 4 s, 347 MB
    mem_mb: 1100
    runtime: 10
  sensitivity_study:  # 7 s, 201 MB
    mem_mb: 1000
    runtime: 10
  stability_region_merge:  # 3 s, 328 MB
    mem_mb: 1000
    runtime: 10
  stability_region_shard:  # 25 s, 318 MB
    mem_mb: 1000
    runtime: 10
  theory_vs_simulation:  # 3 s, 326 MB
    mem_mb: 1000
    runtime: 10
