# SLURM: every job is submitted with sbatch (snakemake-executor-plugin-slurm).
#   snakemake --profile workflow/profiles/slurm
# Adjust slurm_partition (and add slurm_account, or keep slurm-no-account) to the
# cluster. Per-rule values: the local measurements (results/<run>/benchmarks/) with
# headroom; runtime in minutes.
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
set-threads:
  fig3_data: 1
  fig3_figure: 1
  symbolic_jacobian: 1
  eigen_sweep: 1
  phase_plane: 1
  fig4_figure: 1
  fig5_figure: 1
  perturbation_study: 1
  fig6_figure: 1
  stability_region_shard: 1
  stability_region_merge: 1
  theory_vs_simulation: 1
  fig8_figure: 1
set-resources:
  fig3_data:
    mem_mb: 2000
    runtime: 30
  fig3_figure:
    mem_mb: 2000
    runtime: 10
  symbolic_jacobian:
    mem_mb: 2000
    runtime: 15
  eigen_sweep:
    mem_mb: 4000
    runtime: 60
  phase_plane:
    mem_mb: 2000
    runtime: 15
  fig4_figure:
    mem_mb: 2000
    runtime: 10
  fig5_figure:
    mem_mb: 2000
    runtime: 10
  perturbation_study:
    mem_mb: 2000
    runtime: 30
  fig6_figure:
    mem_mb: 2000
    runtime: 10
  stability_region_shard:  # one job per shard of ball masses
    mem_mb: 2000
    runtime: 60
  stability_region_merge:
    mem_mb: 2000
    runtime: 10
  theory_vs_simulation:
    mem_mb: 2000
    runtime: 30
  fig8_figure:
    mem_mb: 2000
    runtime: 10
  # Future stages: uncomment and adjust when their rules exist.
  # sensitivity:
  #   mem_mb: 4000
  #   runtime: 120
  # claims:
  #   mem_mb: 2000
  #   runtime: 15
