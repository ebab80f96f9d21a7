#!/usr/bin/env bash
# Cancel jobs started by submit.sh: terminate each job's whole session.
set -uo pipefail

dir="${BBSTUDY_JOBS_DIR:-.snakemake/local-jobs}"
for id in "$@"; do
    pid=$(cat "$dir/$id/pid" 2>/dev/null) || continue
    kill -TERM -- "-$pid" 2>/dev/null || true
done
