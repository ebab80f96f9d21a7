# Workflow profile of a local run (`make paper`, the tests):
#   snakemake --workflow-profile workflow/profiles/default
# (The Snakefile sits at the repository root, so Snakemake does not pick this folder up
# by itself: name it.) Per-rule values were measured on the default config
# (results/<run>/benchmarks/*.tsv: max_rss [MB], s); the limits leave headroom.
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
set-threads:
  fig3_data: 1  # one DOP853 integration after the other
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
    mem_mb: 1000  # measured 240 MB, 7 s on the default config
    runtime: 20
  fig3_figure:
    mem_mb: 1000  # measured 190 MB, 3 s
    runtime: 5
  symbolic_jacobian:
    mem_mb: 1000
    runtime: 10
  eigen_sweep:
    mem_mb: 2000
    runtime: 30
  phase_plane:
    mem_mb: 1000
    runtime: 10
  fig4_figure:
    mem_mb: 1000
    runtime: 5
  fig5_figure:
    mem_mb: 1000
    runtime: 5
  perturbation_study:
    mem_mb: 1000  # measured 175 MB, 3.5 s
    runtime: 20
  fig6_figure:
    mem_mb: 1000
    runtime: 5
  stability_region_shard:  # one job (one core) per shard of ball masses
    mem_mb: 1000  # measured 185 MB, 6.5 s per shard of 4
    runtime: 30
  stability_region_merge:
    mem_mb: 1000
    runtime: 5
  theory_vs_simulation:
    mem_mb: 1000  # measured 225 MB, 6 s
    runtime: 20
  fig8_figure:
    mem_mb: 1000
    runtime: 5
  # Future stages: uncomment and adjust when their rules exist.
  # sensitivity:
  #   mem_mb: 2000
  #   runtime: 60
  # claims:
  #   mem_mb: 1000
  #   runtime: 10
