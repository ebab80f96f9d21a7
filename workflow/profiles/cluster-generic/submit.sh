#!/usr/bin/env bash
# A "cluster" that is this machine, for testing the cluster-generic executor:
# run the job script Snakemake passes as the last argument in the background, in a
# session of its own, and print a job id. status.sh reads the job's marker files,
# cancel.sh kills its session.
#
# Markers, per job, in $BBSTUDY_JOBS_DIR (default .snakemake/local-jobs, relative to
# the working directory Snakemake runs in):
#   <id>/pid       process (and session) id of the running job
#   <id>/log       stdout and stderr of the job script
#   <id>/exitcode  written (atomically) when the job script ends
set -euo pipefail

jobscript="${!#}"
dir="${BBSTUDY_JOBS_DIR:-.snakemake/local-jobs}"
mkdir -p "$dir"
job=$(mktemp -d "$dir/job.XXXXXXXX")

# setsid: the job survives this script and can be cancelled as a process group.
# Nothing may keep Snakemake's pipe on our stdout open, hence the redirections.
setsid bash -c 'bash "$1" >"$2/log" 2>&1; echo $? >"$2/exitcode.tmp"; mv "$2/exitcode.tmp" "$2/exitcode"' \
    job "$jobscript" "$job" </dev/null >/dev/null 2>&1 &
echo $! >"$job/pid"
basename "$job"
