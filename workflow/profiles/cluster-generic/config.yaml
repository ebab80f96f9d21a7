# Cluster-generic executor with a local "cluster" (submit.sh runs each job in the
# background on this machine), to test cluster-style execution without a cluster:
#   snakemake --profile workflow/profiles/cluster-generic
# For a real scheduler, replace the three commands (e.g. sbatch --parsable / sacct).
executor: cluster-generic
cluster-generic-submit-cmd: submit.sh  # relative to this folder (Snakemake resolves it)
cluster-generic-status-cmd: status.sh
cluster-generic-cancel-cmd: cancel.sh
jobs: 2
local-cores: 1
max-status-checks-per-second: 5
seconds-between-status-checks: 1  # a local "cluster": checking is cheap
printshellcmds: true
rerun-incomplete: true
keep-going: false
latency-wait: 10
show-failed-logs: true
default-resources:
  mem_mb: 1000
  runtime: 10  # [min]
