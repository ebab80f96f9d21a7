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
    UsageError,
    add_cache_option,
    add_config_options,
    integer,
    resolve_config,
    schema_maximum,
    writable_out_dir,
)
from bbstudy.io.paths import output
from bbstudy.io.provenance import mask_url_password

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


_RESUME_HINT = (
    "rerun with --resume to keep its intact lines (the rest is moved beside it, to journal.log.damaged-<n>), "
    "or remove it to start the study afresh"
)


def _check_journal(path: Path, resume: bool) -> None:
    """A damaged journal: an error (the file untouched), or with ``resume`` its damaged
    tail moved aside (one line on stderr)."""
    from bbstudy.studies.sensitivity import journal

    try:
        if not resume:
            damage = journal.check_journal(path)
            if damage is not None:
                raise UsageError("journal", str(path), f"{damage.what()}; {_RESUME_HINT}")
            return
        moved = journal.move_damaged_tail(path)
    except journal.JournalInUse:
        raise UsageError(
            "--resume", str(path), "the journal is held by other running processes; stop them first"
        ) from None
    if moved is not None:
        print(f"bbstudy: {moved.describe()}", file=sys.stderr)


def _from_the_database(exc: BaseException) -> bool:
    """An error of SQLAlchemy or the PostgreSQL driver (whose text may name the server)."""
    module = type(exc).__module__ or ""
    return module.split(".")[0] in ("sqlalchemy", "psycopg2")


def _run_sensitivity(args: argparse.Namespace) -> int:
    # slow imports (optuna, pandas: ~0.7 s), which --help and a usage error of another command do not need
    from bbstudy.io.tables import read_table
    from bbstudy.studies import sensitivity as sens

    # Every input is checked here, before anything is computed or written.
    cfg = resolve_config(args)
    sens.search_space(cfg)  # ConfigError for a range the schema cannot reject
    n_trials = int(cfg["sensitivity"]["trials"]) if args.trials is None else args.trials
    out_dir = writable_out_dir(args.out_dir or output("sensitivity_trials", cfg["run"]).parent)
    try:
        spec = sens.parse_storage(args.storage, out_dir)
        if spec.kind == "rdb" and args.resume:
            raise UsageError("--resume", True, "applies to the journal file only (without --storage)")
        if spec.kind == "rdb":  # connect (and create Optuna's tables) before computing anything
            with sens.open_storage(spec):
                pass
    except sens.StorageError as exc:
        raise UsageError("--storage", mask_url_password(str(args.storage)), str(exc)) from None
    if spec.kind == "journal":
        _check_journal(Path(spec.location), args.resume)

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
    except sens.JournalDamaged as exc:  # damaged while the study ran (by another process)
        raise UsageError("journal", str(exc.path), f"{exc.what()}; {_RESUME_HINT}") from None
    except Exception as exc:
        if spec.kind == "rdb" and _from_the_database(exc):  # a connection lost under way: a fault, not a bug
            print(mask_url_password(f"bbstudy: error: --storage: {sens.storage.one_line(exc)}"), file=sys.stderr)
            return 1
        raise
    print(f"storage: {report.storage}, {len(report.studies)} studies")
    for one in report.studies:
        print(f"study {one.study}: {one.study_name}")
        print(
            f"  trials: {one.total} of {n_trials} ({one.complete} complete, {one.failed} failed, {one.running} running)"
        )
        if one.failed_running:
            print(f"  failed and queued again (left running by a killed worker): trials {one.failed_running}")
        if one.retried or one.beyond:
            print(
                f"  not in the tables: {one.retried} trial(s) failed because their worker was lost (each run "
                f"again), {one.beyond} started past the budget by parallel workers"
            )
    print(
        f"this run: {report.evaluated} trials in {report.seconds:.2f} s = {report.trials_per_second:.1f} trials/s "
        f"with {args.workers} worker(s); objective {report.objective_ms:.2f} ms/trial (fixed point + Jacobian)"
    )
    if paths is None:
        if spec.kind == "rdb":
            lost = (
                f"on PostgreSQL they are failed and run again once they miss their heartbeat for {spec.grace_period} s"
            )
        elif report.lock_supported:
            lost = (
                "on the journal file they are failed and run again by the first run that finds no other process on it"
            )
        else:
            lost = "this file system has no flock: rerun with --fail-running when no other worker is running"
        print(
            f"not exported: {report.running} trial(s) still running in other workers; rerun this command when they "
            f"are done (it runs no new trial) to export the tables. Trials of a killed worker: {lost}"
        )
        return 0
    trials = read_table(paths["trials"])[0]
    done = trials[trials.state == "COMPLETE"]
    if len(done):
        best = done.loc[done.spectral_radius.idxmin()]
        values = ", ".join(f"{p}={best[p]:.4g}" for p in sens.PARAMETERS)
        print(
            f"best: spectral radius {best.spectral_radius:.4f} (study {int(best.study)}, trial "
            f"{int(best.number)}) at {values}"
        )
    importances = read_table(paths["importances"])[0]
    n_studies = importances.study.nunique()
    for name in sens.EVALUATORS:
        sub = importances[importances.evaluator == name].groupby("parameter", sort=False).importance.mean()
        if len(sub):
            print(
                f"importance {name} (mean over {n_studies} studies): "
                + ", ".join(f"{p} {v:.3f}" for p, v in sub.sort_values(ascending=False).items())
            )
    ratio = read_table(paths["ratio"])[0]
    if len(ratio):
        print(
            "importance(gain) / importance(arm_stiffness) per study: "
            + "; ".join(
                f"{name} " + ", ".join(f"{r:.3g}" for r in ratio[ratio.evaluator == name].ratio)
                for name in sens.EVALUATORS
                if (ratio.evaluator == name).any()
            )
        )
    ranges = sens.dependence_ranges(read_table(paths["partial_dependence"])[0])
    for method in ("uniform_average", "sweep_at_defaults", "trial_bins"):
        sub = ranges[ranges.method == method]
        if len(sub):
            print(
                f"spectral radius range along each parameter ({method}): "
                + ", ".join(f"{r.parameter} {r.range:.4f}" for r in sub.itertuples())
            )
    print("tables: " + ", ".join(str(p) for p in paths.values()))
    return 0


COMMANDS: tuple[Command, ...] = (
    Command(
        "sensitivity",
        "Optuna study: which parameters move the largest eigenvalue (paper IV.A.2)",
        _add_sensitivity,
        _run_sensitivity,
    ),
)
