#!/usr/bin/env bash
# Status of a job started by submit.sh: prints one of running, success, failed.
set -uo pipefail

job="${BBSTUDY_JOBS_DIR:-.snakemake/local-jobs}/$1"

exit_status() {
    if [ "$(cat "$job/exitcode")" = 0 ]; then echo success; else echo failed; fi
}

if [ -f "$job/exitcode" ]; then
    exit_status
elif [ -f "$job/pid" ] && kill -0 "$(cat "$job/pid")" 2>/dev/null; then
    echo running
elif [ -f "$job/exitcode" ]; then
    exit_status # it ended between the two checks above
else
    echo failed # killed before it could write its exit code, or no such job
fi
