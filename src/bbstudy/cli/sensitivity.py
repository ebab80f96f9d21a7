"""The ``sensitivity`` command: the Optuna studies (paper IV.A.2; ``sensitivity.studies``
of them) on a journal file or a PostgreSQL storage shared by workers on several machines,
and their tables."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bbstudy import stages
from bbstudy.cli.options import (
    Command,
    add_cache_option,
    add_config_options,
    integer,
    resolve_config,
    schema_maximum,
    writable_out_dir,
)
from bbstudy.io.paths import output

__all__ = ["COMMANDS"]


def _add_sensitivity(p: argparse.ArgumentParser) -> None:
    add_config_options(p)
    add_cache_option(p)
    p.add_argument(
        "--trials",
        metavar="N",
        default=None,
        type=integer(1, schema_maximum("sensitivity", "trials")),
        help="each study's total number of trials (default sensitivity.trials; the number of studies is "
        "sensitivity.studies); each worker stops a study once it has N and goes on to the next (K workers "
        "may start up to K - 1 more, which the tables leave out: they hold the first N of each), so "
        "rerunning finished studies runs none and only exports",
    )
    p.add_argument(
        "--storage",
        metavar="URL",
        default=None,
        help="RDB storage postgresql://user:password@host[:port]/database shared by workers on several "
        "machines (default: Optuna's journal file DIR/journal.log); the password is masked wherever "
        "the URL is printed or recorded. Running trials send heartbeats: one without a heartbeat for "
        "120 s (its worker was killed) is failed and its parameters run again",  # storage.GRACE_PERIOD
    )
    p.add_argument(
        "--workers",
        metavar="K",
        default=1,
        type=integer(1, 256),
        help="worker processes on this machine, all on the same storage, each running every study's "
        "trials in turn (default 1: sequential, reproducible; K > 1 is not bitwise reproducible)",
    )
    p.add_argument(
        "--worker-index",
        metavar="I",
        default=0,
        type=integer(0, 2**31 - 1),
        help="index of this machine's first worker, which seeds its sampler in every study (default 0; on "
        "several machines give each its own range, e.g. 0 and 2 with --workers 2)",
    )
    p.add_argument(
        "--fail-running",
        action="store_true",
        help="first fail every trial left RUNNING and queue its parameters again, whoever runs it. "
        "Not needed on the journal file: every process running trials holds it open (flock), and a "
        "trial left RUNNING once no other process holds it (its worker was killed) is failed and run "
        "again anyway; only for workers that cannot be seen so (a file system without flock)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="resume from a damaged journal file (cut mid-line by a crash or a full disk, or with "
        "foreign bytes): keep its intact lines, move the damaged rest beside it to "
        "journal.log.damaged-<n> (said on stderr) and continue the study to --trials. Without it a "
        "damaged journal is an error and is left as it is. Journal file only",
    )
    p.add_argument(
        "--out-dir",
        metavar="DIR",
        default=None,
        type=Path,
        help="the tables, and the default journal, go here (default results/<run>/sensitivity)",
    )


def _run_sensitivity(args: argparse.Namespace) -> int:
    # slow imports (optuna, pandas: ~0.7 s), which --help and a usage error of another command do not need
    from bbstudy.stages import optuna_study

    # Every input is checked here, before anything is computed or written.
    cfg = resolve_config(args)
    n_trials = int(cfg["sensitivity"]["trials"]) if args.trials is None else args.trials
    out_dir = writable_out_dir(args.out_dir or output("sensitivity_trials", cfg["run"]).parent)
    spec, moved = optuna_study.sensitivity_storage(cfg, args.storage, out_dir, resume=args.resume)
    if moved is not None:
        print(f"bbstudy: {moved}", file=sys.stderr)
    try:
        report, paths = stages.sensitivity(
            cfg,
            out_dir,
            storage=spec,
            trials=n_trials,
            workers=args.workers,
            worker_index=args.worker_index,
            cache=args.cache,
            fail_running=args.fail_running,
            command="sensitivity",
        )
    except Exception as exc:
        line = optuna_study.database_fault(spec, exc)
        if line is None:
            raise
        print(f"bbstudy: error: {line}", file=sys.stderr)
        return 2
    for line in optuna_study.sensitivity_summary(report, paths, spec=spec, trials=n_trials, workers=args.workers):
        print(line)
    return 0


COMMANDS: tuple[Command, ...] = (
    Command(
        "sensitivity",
        "Optuna study: which parameters move the largest eigenvalue (paper IV.A.2)",
        _add_sensitivity,
        _run_sensitivity,
    ),
)
