"""The Optuna sensitivity studies (paper IV.A.2): which parameters move the largest eigenvalue."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from bbstudy.config import derived_seed
from bbstudy.config.errors import ConfigError
from bbstudy.io.progress import note, progress
from bbstudy.io.provenance import mask_url_password
from bbstudy.io.tables import read_table, write_table
from bbstudy.report.summaries import sensitivity_summary_lines, sensitivity_unexported_lines
from bbstudy.stages.common import PathLike, resolved
from bbstudy.stages.symbolic import symbolic_cache_dir, symbolic_map
from bbstudy.studies import sensitivity as sens

__all__ = [
    "RESUME_HINT",
    "database_fault",
    "database_hint",
    "sensitivity",
    "sensitivity_importances",
    "sensitivity_partial_dependence",
    "sensitivity_storage",
    "sensitivity_study",
    "sensitivity_summary",
]

#: what to do with a damaged journal, said with its damage
RESUME_HINT = (
    "rerun with --resume to keep its intact lines (the rest is moved beside it, to journal.log.damaged-<n>), "
    "or remove it to start the study afresh"
)

_log = logging.getLogger("bbstudy.studies.sensitivity")


def sensitivity_study(stage: Mapping, config: Mapping, pointer: PathLike, journal: PathLike, trials: PathLike) -> None:
    """The ``sensitivity.studies`` Optuna studies (one worker, seeded TPE: reproducible),
    their journal (one file, a study per name) and trials (column ``study``).

    ``trials`` holds the values, the same bytes on every rerun; the start and end time
    of each trial, which no rerun reproduces, stay in the journal only (the CLI also
    exports them, to ``trials_timing.parquet``). The same code as ``bbstudy
    sensitivity``: a trial an earlier, killed run left ``RUNNING`` is failed and its
    parameters run again once no other process holds the journal (it is the journal's
    only process, so also where the file system has no ``flock``), and a damaged journal
    raises :class:`~bbstudy.studies.sensitivity.JournalDamaged` (one line, naming the
    file and the damage) before anything is read or written, the file left as it is
    (Snakemake removes a job's outputs before it runs it again).
    """
    cfg = resolved(config, stage)
    n_trials = int(cfg["sensitivity"]["trials"])
    spec = sens.StorageSpec("journal", str(journal))
    with progress("sensitivity", "trial") as update:
        run = sens.run_studies(
            cfg, spec, n_trials, cache_dir=symbolic_cache_dir(pointer), progress=update, sole_process=True
        )
    for report in run.studies:
        if report.failed_running:
            _log.info(
                "study %d: trials %s were left running by a killed run: failed, and queued again",
                report.study,
                report.failed_running,
            )
        if not report.finished:
            raise RuntimeError(
                f"sensitivity study {report.study_name}: {report.total} of {n_trials} trials, {report.running} running"
            )
    _log.info(
        "%d studies, %d trials in %.2f s = %.1f trials/s; objective %.2f ms/trial; %d complete, %d failed",
        len(run.studies),
        run.evaluated,
        run.seconds,
        run.trials_per_second,
        run.objective_ms,
        sum(r.complete for r in run.studies),
        sum(r.failed for r in run.studies),
    )
    table, _ = sens.trials_tables(sens.load_studies(cfg, spec, n_trials))
    extra = sens.provenance_extra(cfg, "sensitivity_study", spec, n_trials=n_trials, workers=1)
    write_table(table, trials, cfg, seed=sens.sampler_seed(cfg), extra=extra)


def sensitivity_importances(
    stage: Mapping, config: Mapping, trials: PathLike, importances: PathLike, ratio: PathLike
) -> None:
    """fANOVA and PED-ANOVA importances from the cached trials, and the lambda/stiffness
    ratio, per study (each study's fANOVA its own seed)."""
    cfg = resolved(config, stage)
    imp = sens.importance_table(read_table(trials)[0], cfg)
    extra = sens.provenance_extra(cfg, "sensitivity_importances", evaluators=sens.evaluator_settings(cfg))
    write_table(imp, importances, cfg, seed=sens.fanova_seed(cfg), extra=extra)
    write_table(sens.importance_ratio_table(imp), ratio, cfg, seed=sens.fanova_seed(cfg), extra=extra)


def sensitivity_partial_dependence(
    stage: Mapping, config: Mapping, pointer: PathLike, trials: PathLike, dependence: PathLike, grid: PathLike
) -> None:
    """Spectral radius along lambda and along the stiffness, and on a lambda x stiffness grid."""
    cfg = resolved(config, stage)
    sym = symbolic_map(pointer)
    table = sens.partial_dependence_table(cfg, sym, read_table(trials)[0])
    extra = sens.provenance_extra(
        cfg,
        "sensitivity_partial_dependence",
        points=sens.PD_POINTS,
        samples=sens.PD_SAMPLES,
        bins=sens.PD_BINS,
        symbolic_structure_hash=sym.structure_hash,
    )
    write_table(table, dependence, cfg, seed=derived_seed(cfg, "sensitivity", "partial_dependence"), extra=extra)
    write_table(sens.grid_table(cfg, sym), grid, cfg, extra={**extra, "points": sens.GRID_POINTS})


def sensitivity(
    config: Mapping,
    out_dir: PathLike,
    *,
    storage: sens.StorageSpec,
    trials: int,
    cache: PathLike,
    workers: int = 1,
    worker_index: int = 0,
    fail_running: bool = False,
    command: str | None = None,
) -> tuple[Any, dict[str, Path] | None]:
    """The config's ``sensitivity.studies`` studies of ``trials`` trials each on
    ``storage`` by ``workers`` processes (each runs every study's trials, one study after
    the other), and, once they have them all, every table of
    :data:`bbstudy.studies.sensitivity.TABLE_FILES` in ``out_dir`` (``bbstudy
    sensitivity``; the storage is checked and connected by then).

    ``fail_running``: first fail (and queue again) every trial left ``RUNNING``, whoever
    holds the journal; without it, only the trials of killed workers
    (:func:`bbstudy.studies.sensitivity.run_studies`). The tables hold the first
    ``trials`` trials of each study by number (:class:`bbstudy.studies.sensitivity.Budget`).

    Returns
    -------
    report : StudiesReport
        Of :func:`bbstudy.studies.sensitivity.run_studies`.
    paths : dict or None
        Table name to path; None while trials (of other workers, or of lost ones) are
        still running in any study.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        with progress("sensitivity", "trial") as update:
            report = sens.run_studies(
                config,
                storage,
                trials,
                workers=workers,
                worker_index=worker_index,
                cache_dir=cache,
                progress=update,
                fail_running_trials=fail_running,
            )
    except sens.JournalDamaged as exc:  # damaged while the study ran (by another process)
        raise ConfigError("journal", str(exc.path), f"{exc.what()}; {RESUME_HINT}") from None
    if not report.finished:
        return report, None
    note("sensitivity: exporting the tables (importances, partial dependence)")
    extra = {**({} if command is None else {"command": command}), "n_trials": trials, "workers": workers}
    paths = sens.export_tables(
        config,
        sens.load_studies(config, storage, trials),
        out_dir,
        symbolic_map(cache=cache),
        spec=storage,
        extra=extra,
    )
    return report, paths


def sensitivity_storage(
    config: Mapping, storage: str | None, out_dir: PathLike, *, resume: bool = False
) -> tuple[sens.StorageSpec, str | None]:
    """The storage of :func:`sensitivity`, checked before anything is computed: the
    search space (a range the schema cannot reject), the URL (``storage``; None: the
    journal file in ``out_dir``) parsed and, for PostgreSQL, connected (Optuna's tables
    created); a journal file checked, or with ``resume`` its damaged tail moved aside.

    Returns the storage and, when a damaged tail was moved, the line that says so.

    Raises
    ------
    ConfigError
        Named ``--storage`` (a bad URL, an unreachable server; the password masked),
        ``--resume`` (with PostgreSQL, or a journal other processes hold) or ``journal``
        (a damaged journal without ``resume``).
    """
    sens.search_space(config)
    try:
        spec = sens.parse_storage(storage, out_dir)
        if spec.kind == "rdb" and resume:
            raise ConfigError("--resume", True, "applies to the journal file only (without --storage)")
        if spec.kind == "rdb":
            with sens.open_storage(spec):
                pass
    except sens.StorageError as exc:
        raise ConfigError("--storage", mask_url_password(str(storage)), str(exc)) from None
    if spec.kind != "journal":
        return spec, None
    path = Path(spec.location)
    try:
        if not resume:
            damage = sens.check_journal(path)
            if damage is not None:
                raise ConfigError("journal", str(path), f"{damage.what()}; {RESUME_HINT}")
            return spec, None
        moved = sens.move_damaged_tail(path)
    except sens.JournalInUse:
        raise ConfigError(
            "--resume", str(path), "the journal is held by other running processes; stop them first"
        ) from None
    return spec, None if moved is None else moved.describe()


def database_fault(spec: sens.StorageSpec, exc: BaseException) -> str | None:
    """The one line for an error of the database while the study ran (a connection lost
    under way: a fault of the environment, not a bug), or None for any other error.

    The database's error may be the cause or the context of the one raised: Optuna's
    trial loop, asking the lost database for the trial it failed to update, raises an
    ``UnboundLocalError`` of its own from the ``finally`` that follows."""
    if spec.kind != "rdb":
        return None
    seen: set[int] = set()
    error: BaseException | None = exc
    while error is not None and id(error) not in seen:
        seen.add(id(error))
        if (type(error).__module__ or "").split(".")[0] in ("sqlalchemy", "psycopg2"):
            from bbstudy.studies.sensitivity.storage import one_line

            return mask_url_password(f"--storage: the database was lost ({one_line(error)}); {database_hint(spec)}")
        error = error.__cause__ or error.__context__
    return None


def database_hint(spec: sens.StorageSpec) -> str:
    """What to do after the database was lost mid-study."""
    return (
        "rerun the same command once it is back: the study goes on from its completed trials, and the trials "
        f"cut off run again when their heartbeat is {spec.grace_period} s old, or at once with --fail-running "
        "if no other worker runs"
    )


def sensitivity_summary(
    report: Any, paths: Mapping[str, Path] | None, *, spec: sens.StorageSpec, trials: int, workers: int
) -> list[str]:
    """What ``bbstudy sensitivity`` says when done (:mod:`bbstudy.report.summaries`):
    from the run's report and, once exported, its tables (``paths`` of :func:`sensitivity`)."""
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
        return sensitivity_unexported_lines(report, trials, workers, lost)
    return sensitivity_summary_lines(
        report,
        trials,
        workers,
        trials=read_table(paths["trials"])[0],
        importances=read_table(paths["importances"])[0],
        ratio=read_table(paths["ratio"])[0],
        ranges=sens.dependence_ranges(read_table(paths["partial_dependence"])[0]),
        parameters=sens.PARAMETERS,
        evaluators=sens.EVALUATORS,
        paths=[str(p) for p in paths.values()],
    )
