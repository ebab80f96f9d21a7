# Workflow profile of a local run (`make paper`, the tests):
#   snakemake --workflow-profile workflow/profiles/default
# (The Snakefile sits at the repository root, so Snakemake does not pick this folder up
# by itself: name it.) Per-rule values were measured on the default config
# (results/<run>/benchmarks/*.tsv: max_rss [MB], s); the limits leave headroom.
# numba's cache of every job: $BBSTUDY_CACHE_DIR/numba or results/cache/numba (set by
# the Snakefile, filled by the first job that runs the compiled kernels, under a lock).
cores: 2
printshellcmds: true
rerun-incomplete: true
keep-going: false
latency-wait: 10
show-failed-logs: true
# Snakemake's own progress ("3 of 9 steps (33%) done") and each job's reason stay on:
# nothing is silenced here.
default-resources:
  mem_mb: 1000
  runtime: 10  # [min]
# measured on run 'default': wall s and max RSS per rule; headroom x2 memory,
# x3 runtime (benchmarks/profile_resources.py)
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
    mem_mb: 1000
    runtime: 10
  boundary_curves:  # 16 s (default config, 1 thread), 215 MB
    mem_mb: 600
    runtime: 5
  stability_boundaries_figure:  # 3 s, 220 MB
    mem_mb: 700
    runtime: 5
  claims:  # 2 s, 209 MB
    mem_mb: 500
    runtime: 5
  claims_what_ifs:  # 15 s, 269 MB
    mem_mb: 600
    runtime: 5
  eigen_sweep:  # 3 s, 215 MB
    mem_mb: 500
    runtime: 5
  fig3_data:  # 9 s, 281 MB
    mem_mb: 600
    runtime: 5
  fig3_figure:  # 4 s, 337 MB
    mem_mb: 700
    runtime: 5
  fig4_figure:  # 4 s, 330 MB
    mem_mb: 700
    runtime: 5
  fig5_figure:  # 3 s, 334 MB
    mem_mb: 700
    runtime: 5
  fig6_figure:  # 6 s, 330 MB
    mem_mb: 700
    runtime: 5
  fig7_figure:  # 5 s, 347 MB
    mem_mb: 700
    runtime: 5
  fig7_vs_fig8_figure:  # 4 s, 328 MB
    mem_mb: 700
    runtime: 5
  fig8_figure:  # 4 s, 356 MB
    mem_mb: 800
    runtime: 5
  floquet_figure:  # 3 s, 333 MB
    mem_mb: 700
    runtime: 5
  floquet_vs_monte_carlo:  # 3 s, 303 MB
    mem_mb: 700
    runtime: 5
  matsuoka_calibration:  # 254 s, 343 MB
    mem_mb: 700
    runtime: 13
  matsuoka_calibration_check:  # ~2 s (2 x 2 x 40 runs; not yet measured by profile_resources)
    mem_mb: 700
    runtime: 5
  matsuoka_floquet:  # 11 s, 335 MB
    mem_mb: 700
    runtime: 5
  matsuoka_stability_merge:  # 3 s, 301 MB
    mem_mb: 700
    runtime: 5
  matsuoka_stability_shard:  # 369 s, 357 MB
    mem_mb: 800
    runtime: 19
  matsuoka_trajectories:  # 12 s, 371 MB
    mem_mb: 800
    runtime: 5
  matsuoka_vs_simplified:  # 3 s, 297 MB
    mem_mb: 600
    runtime: 5
  perturbation_study:  # 5 s, 301 MB
    mem_mb: 700
    runtime: 5
  phase_plane:  # 3 s, 202 MB
    mem_mb: 500
    runtime: 5
  reading_claims:  # 3 s, 166 MB
    mem_mb: 500
    runtime: 5
  reading_tables:  # 743 s, 497 MB (modal: every claim table, a whole Fig. 7 region among them)
    mem_mb: 1000
    runtime: 40
  readings_matrix:  # 1 s
    mem_mb: 500
    runtime: 5
  readings_matrix_figure:  # 3 s, 203 MB
    mem_mb: 500
    runtime: 5
  nearest:  # the nearest-model search (not measured by profile_resources yet; the CLI's took 51 s)
    mem_mb: 1000
    runtime: 10
  nearest_findings:  # reads two tables and the readings matrix
    mem_mb: 500
    runtime: 5
  nearest_figure:  # not measured yet, as the other figures
    mem_mb: 700
    runtime: 5
  report:  # 2 s, 245 MB
    mem_mb: 500
    runtime: 5
  sensitivity_contour_figure:  # 3 s, 339 MB
    mem_mb: 700
    runtime: 5
  sensitivity_importances:  # 5 s, 266 MB
    mem_mb: 600
    runtime: 5
  sensitivity_importances_figure:  # 3 s, 331 MB
    mem_mb: 700
    runtime: 5
  sensitivity_partial_dependence:  # 3 s, 227 MB
    mem_mb: 500
    runtime: 5
  sensitivity_partial_dependence_figure:  # 3 s, 333 MB
    mem_mb: 700
    runtime: 5
  sensitivity_slices_figure:  # 4 s, 347 MB
    mem_mb: 700
    runtime: 5
  sensitivity_study:  # 7 s, 201 MB
    mem_mb: 500
    runtime: 5
  stability_region_merge:  # 3 s, 328 MB
    mem_mb: 700
    runtime: 5
  stability_region_shard:  # 25 s, 318 MB
    mem_mb: 700
    runtime: 5
  theory_vs_simulation:  # 3 s, 326 MB
    mem_mb: 700
    runtime: 5
