"""Workers of the sensitivity studies (one process or several, on one storage), the trial
budget they share, and the trials as tables.

A run holds ``sensitivity.studies`` independent studies, each under its own name in the
same storage (one journal file, or one database) with its own seeds
(:func:`~bbstudy.studies.sensitivity.space.sampler_seed`). Every worker runs every
study's trials, one study after the other in index order (:func:`run_studies`): the
workers of one run share each study's budget as they share the one study of a run with
``studies: 1``, and a worker on another machine (PostgreSQL) does the same.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import math
import multiprocessing
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import optuna
import pandas as pd
from optuna.trial import TrialState, create_trial

from bbstudy.analysis.symbolic import generate
from bbstudy.io.paths import SYMBOLIC_DIR
from bbstudy.io.provenance import mask_url_password, register_url_secrets
from bbstudy.studies.sensitivity.journal import JournalUse, break_stale_optuna_lock
from bbstudy.studies.sensitivity.objective import FAILURE_ATTR, TrialFailed, evaluate_parameters, make_objective
from bbstudy.studies.sensitivity.space import PARAMETERS, default_values, n_studies, search_space
from bbstudy.studies.sensitivity.storage import (
    StorageSpec,
    fail_running,
    fail_stale,
    open_storage,
    open_study,
    optuna_quiet,
    retried_numbers,
)

#: user attribute of every trial: the index of the worker that ran it
WORKER_ATTR = "worker"
#: ``failure_reason`` of a trial failed from outside its objective (its worker was lost:
#: a missed heartbeat, or :func:`~bbstudy.studies.sensitivity.storage.fail_running`)
#: that is not retried any more
LOST_REASON = "worker_lost: failed while running, without a result (its worker was killed)"

_FINISHED = (TrialState.COMPLETE, TrialState.FAIL, TrialState.PRUNED)
#: rounds of workers in one run: a round after the first runs the retries of trials whose
#: workers (of other processes) were killed while this run's ran
_MAX_ROUNDS = 5


@dataclasses.dataclass(frozen=True)
class Budget:
    """The trials of a study that count towards its budget of ``n``.

    Every trial counts, in any state, except one that was failed because its worker was
    lost and then retried (its retry, a later trial with the same parameters, stands in
    for it). Workers stop once ``n`` trials count; trials that other workers had
    started by then (at most workers - 1) count too, beyond the budget, and the tables
    hold the first ``n`` by trial number (:attr:`first`).
    """

    n: int
    counted: tuple  #: in trial-number order
    retried: int  #: lost trials left out (their retries count instead)

    @property
    def first(self) -> list:
        """The first ``n`` counted trials: those the tables hold."""
        return list(self.counted[: self.n])

    @property
    def done(self) -> int:
        """Finished trials among :attr:`first`."""
        return sum(t.state in _FINISHED for t in self.first)

    @property
    def beyond(self) -> int:
        """Counted trials past the budget (started by other workers before they stopped)."""
        return max(0, len(self.counted) - self.n)

    @property
    def open_work(self) -> bool:
        """A worker has something to do: fewer than ``n`` trials, or a queued retry among them."""
        return len(self.counted) < self.n or any(t.state == TrialState.WAITING for t in self.first)

    @property
    def finished(self) -> bool:
        """All ``n`` trials exist and are finished (the tables can be exported)."""
        return len(self.counted) >= self.n and self.done == self.n


def budget(trials, n_trials: int) -> Budget:
    """The :class:`Budget` of ``n_trials`` in a study's trials (``study.get_trials()``)."""
    lost = retried_numbers(trials)
    counted = tuple(sorted((t for t in trials if t.number not in lost), key=lambda t: t.number))
    return Budget(int(n_trials), counted, len(lost))


@dataclasses.dataclass
class WorkerReport:
    """What one worker did."""

    worker_index: int
    study: int = 0  #: the study it ran trials of
    evaluated: int = 0
    complete: int = 0
    failed: int = 0
    seconds: float = 0.0
    objective_seconds: float = 0.0  #: in the objective's evaluation (fixed point and Jacobian) only


def run_worker(
    cfg: Mapping,
    spec: StorageSpec,
    n_trials: int,
    *,
    worker_index: int = 0,
    study: int = 0,
    cache_dir=None,
    progress: Callable[[int, int], None] | None = None,
    use: JournalUse | None = None,
) -> WorkerReport:
    """Run trials (``study.optimize``) of study ``study`` until its :class:`Budget` of
    ``n_trials`` is full.

    After each trial the worker counts the study's trials (all workers') and stops once
    ``n_trials`` count and no retry is queued among them, as Optuna's
    ``MaxTrialsCallback`` does; so a worker runs no trial on a full study, and several
    workers together overshoot by at most workers - 1 trials. On an RDB each trial
    sends heartbeats, and fails (and re-queues) the trials of lost workers first.

    Parameters
    ----------
    cfg : mapping
        Resolved config.
    spec : StorageSpec
    n_trials : int
        The study's total trial budget (all workers together).
    worker_index : int
        Seeds the sampler (:func:`sampler_seed`); recorded as the ``worker`` user
        attribute of each trial.
    study : int
        Which of the config's studies (its name and, with ``worker_index``, its
        sampler's seed).
    cache_dir : path-like
        Symbolic Jacobian cache (:func:`bbstudy.analysis.symbolic.generate`).
    progress : callable, optional
        ``progress(done, n_trials)``: the study's finished trials, at the start and after
        each trial.
    use : JournalUse, optional
        On a journal: this process's hold of it (:class:`JournalUse`); by default the
        worker takes its own, so that no other process takes its running trial for one
        of a killed worker.
    """
    sym = generate(cache_dir if cache_dir is not None else SYMBOLIC_DIR)
    report = WorkerReport(worker_index=int(worker_index), study=int(study))
    t0 = time.perf_counter()
    # ERROR: Optuna's two warnings per trial failed by TrialFailed are off too (the reason
    # is the trial's failure_reason, the count is in the report)
    try:
        with contextlib.ExitStack() as held:
            if use is None and spec.kind == "journal":
                use = held.enter_context(JournalUse(spec.location))
            return _run_trials(cfg, spec, n_trials, worker_index, int(study), sym, report, progress)
    finally:
        report.seconds = time.perf_counter() - t0


def _run_trials(cfg, spec, n_trials, worker_index, index, sym, report, progress) -> WorkerReport:
    """The body of :func:`run_worker`."""
    with open_storage(spec) as storage, optuna_quiet(optuna.logging.ERROR):
        study = open_study(cfg, storage, worker_index, index)
        objective = make_objective(cfg, sym)
        with contextlib.suppress(TrialFailed):  # warm-up (imports, caches): not in the timing
            evaluate_parameters(cfg, default_values(cfg), sym)
        state = budget(study.get_trials(deepcopy=False), n_trials)
        if progress is not None:
            progress(state.done, n_trials)
        if not state.open_work:
            return report

        def trial_objective(trial):
            trial.set_user_attr(WORKER_ATTR, int(worker_index))
            try:
                return objective(trial)
            except TrialFailed:  # FAIL with its failure_reason (catch=)
                raise
            except BaseException as exc:  # an interrupt or a bug: Optuna fails the trial and re-raises
                with contextlib.suppress(Exception):
                    trial.set_user_attr(FAILURE_ATTR, f"worker_error: {type(exc).__name__}")
                raise

        def after_trial(study, trial):
            report.evaluated += 1
            report.complete += trial.state == TrialState.COMPLETE
            report.failed += trial.state == TrialState.FAIL
            report.objective_seconds = objective.evaluation_seconds
            now = budget(study.get_trials(deepcopy=False), n_trials)
            if progress is not None:
                progress(now.done, n_trials)
            if not now.open_work:
                study.stop()

        study.optimize(trial_objective, catch=(TrialFailed,), callbacks=[after_trial])
    return report


def _worker_main(cfg, spec, n_trials, worker_index, cache_dir, queue, studies):  # pragma: no cover - in a child
    """A worker process: every study of ``studies`` in turn, one report each."""
    register_url_secrets(spec.location)  # the URL's password is a secret in this process too
    try:
        with contextlib.ExitStack() as held:  # one hold of the journal for all the studies
            use = held.enter_context(JournalUse(spec.location)) if spec.kind == "journal" else None
            for study in studies:
                report = run_worker(
                    cfg, spec, n_trials, worker_index=worker_index, study=study, cache_dir=cache_dir, use=use
                )
                queue.put(dataclasses.asdict(report))
    except Exception as exc:  # noqa: BLE001 - one masked line instead of a traceback that may quote the URL
        raise SystemExit(mask_url_password(f"sensitivity worker {worker_index}: {type(exc).__name__}: {exc}")) from None


@dataclasses.dataclass
class StudyReport:
    """One study of a run of :func:`run_studies`: this run's work on it and its state
    afterwards.

    ``total``, ``complete``, ``failed`` and ``running`` (running or queued) count the
    first ``n_trials`` trials of the :class:`Budget`; ``beyond`` the trials past it,
    ``retried`` the trials failed because their worker was lost and retried, and
    ``failed_running`` those this run failed (``fail_running``): left ``RUNNING`` by
    killed workers.
    """

    study_name: str
    storage: str  # masked
    n_trials: int
    workers: int
    total: int
    complete: int
    failed: int
    running: int
    evaluated: int
    seconds: float
    objective_seconds: float
    worker_reports: list
    beyond: int = 0
    retried: int = 0
    failed_running: list = dataclasses.field(default_factory=list)
    #: journal: other processes held it at the end, so their running trials are live
    #: (None: not known, or it did not matter)
    shared: bool | None = None
    #: journal: whether its file system has ``flock`` (None: an RDB)
    lock_supported: bool | None = None
    #: which of the config's studies
    study: int = 0

    @property
    def finished(self) -> bool:
        """All ``n_trials`` exist and none is still running."""
        return self.total >= self.n_trials and self.running == 0

    @property
    def trials_per_second(self) -> float:
        return self.evaluated / self.seconds if self.seconds > 0 else float("nan")

    @property
    def objective_ms(self) -> float:
        return 1e3 * self.objective_seconds / self.evaluated if self.evaluated else float("nan")


@dataclasses.dataclass
class StudiesReport:
    """A run of :func:`run_studies`: one :class:`StudyReport` per study (in index order)
    and the run's totals; ``seconds`` is the run's wall time."""

    studies: list
    storage: str  # masked
    n_trials: int  #: per study
    workers: int
    seconds: float
    lock_supported: bool | None = None

    @property
    def finished(self) -> bool:
        """Every study has all its trials and none is still running."""
        return all(r.finished for r in self.studies)

    @property
    def evaluated(self) -> int:
        return sum(r.evaluated for r in self.studies)

    @property
    def running(self) -> int:
        return sum(r.running for r in self.studies)

    @property
    def objective_seconds(self) -> float:
        return sum(r.objective_seconds for r in self.studies)

    @property
    def trials_per_second(self) -> float:
        return self.evaluated / self.seconds if self.seconds > 0 else float("nan")

    @property
    def objective_ms(self) -> float:
        return 1e3 * self.objective_seconds / self.evaluated if self.evaluated else float("nan")


class _Tracker:
    """One ``progress(done, total)`` over the studies of a run: the finished trials of
    all of them, out of ``n_trials`` each (first called with those already done)."""

    def __init__(self, progress, n_trials: int, done: Mapping[int, int]):
        self.progress, self.n_trials, self.done = progress, int(n_trials), dict(done)
        self.total = self.n_trials * len(self.done)
        self.report()

    def report(self) -> None:
        if self.progress is not None:
            self.progress(sum(self.done.values()), self.total)

    def of(self, study: int) -> Callable[[int, int], None]:
        """The callback of one study's worker (:func:`run_worker`)."""

        def update(done: int, _n_trials: int) -> None:
            self.done[study] = int(done)
            self.report()

        return update

    def follow(self, opened: Mapping) -> None:
        """Count every study's finished trials again (while worker processes run)."""
        for index, study in opened.items():
            self.done[index] = budget(study.get_trials(deepcopy=False), self.n_trials).done
        self.report()


def _run_processes(cfg, spec, n_trials, workers, worker_index, cache_dir, studies, follow) -> list:
    """``workers`` worker processes (``spawn``; the storage URL goes to each through a
    pipe, never on a command line), each running the trials of every study of ``studies``
    in turn; this process follows the studies (``follow()``) for the progress."""
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    procs = [
        ctx.Process(
            target=_worker_main,
            name=f"bbstudy-sensitivity-worker-{worker_index + i}",
            args=(dict(cfg), spec, n_trials, worker_index + i, str(cache_dir), queue, list(studies)),
        )
        for i in range(workers)
    ]
    reports = []
    expected = workers * len(studies)

    follow()
    try:
        for proc in procs:
            proc.start()
        while any(proc.is_alive() for proc in procs):
            while not queue.empty():
                reports.append(WorkerReport(**queue.get()))
            follow()
            time.sleep(0.5)
        for proc in procs:
            proc.join()
    except BaseException:
        for proc in procs:
            if proc.is_alive():
                proc.terminate()
        raise
    while len(reports) < expected:
        try:
            reports.append(WorkerReport(**queue.get(timeout=1.0)))
        except Exception:  # noqa: BLE001 - a worker that died reports nothing
            break
    follow()
    bad = [p.exitcode for p in procs if p.exitcode != 0]
    if bad:
        raise RuntimeError(f"{len(bad)} of {workers} sensitivity worker processes failed (exit codes {bad})")
    return reports


def run_study(
    cfg: Mapping,
    spec: StorageSpec,
    n_trials: int,
    *,
    study: int = 0,
    workers: int = 1,
    worker_index: int = 0,
    cache_dir=None,
    progress: Callable[[int, int], None] | None = None,
    fail_running_trials: bool = False,
    sole_process: bool = False,
) -> StudyReport:
    """One study of the config (``study``, default 0) by :func:`run_studies`; its
    report, with the run's wall time as ``seconds``."""
    run = run_studies(
        cfg,
        spec,
        n_trials,
        studies=[study],
        workers=workers,
        worker_index=worker_index,
        cache_dir=cache_dir,
        progress=progress,
        fail_running_trials=fail_running_trials,
        sole_process=sole_process,
    )
    return dataclasses.replace(run.studies[0], seconds=run.seconds)


def run_studies(
    cfg: Mapping,
    spec: StorageSpec,
    n_trials: int,
    *,
    studies=None,
    workers: int = 1,
    worker_index: int = 0,
    cache_dir=None,
    progress: Callable[[int, int], None] | None = None,
    fail_running_trials: bool = False,
    sole_process: bool = False,
) -> StudiesReport:
    """Run the config's studies (``studies``: their indices, by default all
    ``sensitivity.studies`` of them), ``n_trials`` each, with ``workers`` local processes
    (1: in this process).

    The studies are created first, in index order, then every worker runs them one
    after the other: all of study 0's trials, then study 1's, and so on (a worker stops a
    study once its :class:`Budget` is full, so workers that share a storage share every
    study's budget). With several workers each is a separate process seeded by its index
    ``worker_index + i`` and the study (:func:`~bbstudy.studies.sensitivity.space.
    sampler_seed`); this process follows the studies for the ``progress(done, total)``,
    summed over them (``total`` = ``n_trials`` times the studies).

    Trials whose worker was killed: on an RDB, those whose heartbeat stopped are failed
    and queued again (by every worker). On the journal file, which has no heartbeat,
    every process running trials holds the file (:class:`JournalUse`): when this one
    holds it alone, before its workers start and again after they are done, every trial
    still ``RUNNING`` in any study is a killed worker's and is failed and queued again
    (:func:`~bbstudy.studies.sensitivity.storage.fail_running`), and their retries run.
    A killed writer's append lock is broken then too, instead of after Optuna's 30 s.

    ``fail_running_trials``: fail every ``RUNNING`` trial first, whoever holds the
    journal (``--fail-running``: workers that do not hold it, as on a file system without
    ``flock``). ``sole_process``: the caller is the journal's only process (the
    Snakemake stage), so without ``flock`` the running trials are failed too.
    """
    indices = list(range(n_studies(cfg))) if studies is None else [int(s) for s in studies]
    cache_dir = Path(cache_dir) if cache_dir is not None else SYMBOLIC_DIR
    generate(cache_dir)  # once here; the workers load the verified artifact
    t0 = time.perf_counter()
    reports: list[WorkerReport] = []
    lost: dict[int, list[int]] = {s: [] for s in indices}
    shared: dict[int, bool | None] = dict.fromkeys(indices)
    with contextlib.ExitStack() as held:
        use, opened = _open_studies(held, cfg, spec, worker_index, indices)
        tracker = _Tracker(progress, n_trials, {s: b.done for s, b in _budgets(opened, n_trials).items()})
        for s in indices:
            lost[s] += _recover_running(opened[s], spec, use, fail_running_trials, sole_process)
        run = functools.partial(
            run_worker, cfg, spec, n_trials, worker_index=worker_index, cache_dir=cache_dir, use=use
        )
        for _round in range(_MAX_ROUNDS):
            if workers == 1:
                reports += [run(study=s, progress=tracker.of(s)) for s in indices]
            else:
                reports += _run_processes(
                    cfg, spec, n_trials, workers, worker_index, cache_dir, indices, lambda: tracker.follow(opened)
                )
            if not _requeue_killed(opened, spec, use, n_trials, lost, shared):
                break
        final = _budgets(opened, n_trials)
        names = {s: opened[s].study_name for s in indices}
    lock_supported = None if use is None else use.supported
    common = {"spec": spec, "n_trials": n_trials, "workers": workers, "lock_supported": lock_supported}
    per_study = [
        _study_report(s, names[s], final[s], [r for r in reports if r.study == s], lost[s], shared[s], **common)
        for s in indices
    ]
    return StudiesReport(
        studies=per_study,
        storage=spec.describe(),
        n_trials=n_trials,
        workers=workers,
        seconds=time.perf_counter() - t0,
        lock_supported=lock_supported,
    )


def _open_studies(held: contextlib.ExitStack, cfg: Mapping, spec: StorageSpec, worker_index: int, indices):
    """The journal's :class:`JournalUse` (None on an RDB; a killed writer's append lock
    broken if this process holds it alone) and the studies ``indices``, created once, in
    index order, before any worker; both held open by ``held``."""
    use = held.enter_context(JournalUse(spec.location)) if spec.kind == "journal" else None
    if use is not None:
        use.when_alone(lambda: break_stale_optuna_lock(spec.location))
    storage = held.enter_context(open_storage(spec))
    return use, {s: open_study(cfg, storage, worker_index, s) for s in indices}


def _budgets(opened: Mapping[int, optuna.Study], n_trials: int) -> dict[int, Budget]:
    """The :class:`Budget` of each opened study, as its storage holds it now."""
    return {s: budget(study.get_trials(deepcopy=False), n_trials) for s, study in opened.items()}


def _recover_running(study, spec: StorageSpec, use, fail_running_trials: bool, sole_process: bool) -> list[int]:
    """The running trials of killed workers, failed and queued again (:func:`run_studies`):
    on an RDB by heartbeat, on the journal when this process holds it alone (or always,
    ``fail_running_trials``, or as its sole process without ``flock``)."""
    failed = fail_running(study, spec.max_retry) if fail_running_trials else []
    if use is None:  # an RDB: by heartbeat
        fail_stale(study)
    elif not failed and sole_process and not use.supported:
        failed = fail_running(study, spec.max_retry)
    elif not failed:
        failed = use.when_alone(lambda: fail_running(study, spec.max_retry)) or []
    return failed


def _requeue_killed(opened, spec: StorageSpec, use, n_trials: int, lost, shared) -> bool:
    """After a round of workers on the journal: fail and queue again the trials still
    running in an unfinished study when this process holds the journal alone (their
    workers were killed meanwhile; the numbers go to ``lost``), and say whether another
    round should run them. Where other processes hold the journal, their running trials
    are live: ``shared`` records it and no round follows."""
    now = _budgets(opened, n_trials)
    stuck = [s for s in opened if not now[s].finished and any(t.state == TrialState.RUNNING for t in now[s].first)]
    if not stuck or use is None:
        return False
    more = use.when_alone(lambda: {s: fail_running(opened[s], spec.max_retry) for s in stuck})
    if more is None:
        for s in stuck:
            shared[s] = True if use.supported else None
        return False
    if not any(more.values()):  # they finished meanwhile
        return False
    for s, numbers in more.items():
        lost[s] += numbers
    return True


def _study_report(s, name, final: Budget, mine, failed_running, shared, **fields) -> StudyReport:
    """One study's :class:`StudyReport` from its final budget, its workers' reports
    ``mine``, the trials of killed workers it queued again and whether other processes
    shared its journal; ``fields`` the run's ``spec``, ``n_trials``, ``workers`` and
    ``lock_supported``."""
    spec, workers = fields.pop("spec"), fields["workers"]
    states = [t.state for t in final.first]
    return StudyReport(
        study_name=name,
        storage=spec.describe(),
        total=len(states),
        complete=states.count(TrialState.COMPLETE),
        failed=states.count(TrialState.FAIL),
        running=states.count(TrialState.RUNNING) + states.count(TrialState.WAITING),
        evaluated=sum(r.evaluated for r in mine),
        # one worker: its time on the study; several: the slowest one's
        seconds=sum(r.seconds for r in mine) if workers == 1 else max((r.seconds for r in mine), default=0.0),
        objective_seconds=sum(r.objective_seconds for r in mine),
        worker_reports=mine,
        beyond=final.beyond,
        retried=final.retried,
        study=s,
        failed_running=failed_running,
        shared=shared,
        **fields,
    )


def load_trials(cfg: Mapping, spec: StorageSpec, n_trials: int | None = None, study: int = 0) -> list:
    """The trials of the config's study ``study`` that the tables hold: the first
    ``n_trials`` of its :class:`Budget` (all counted trials when None), in number order."""
    return load_studies(cfg, spec, n_trials, [study])[int(study)]


def load_studies(cfg: Mapping, spec: StorageSpec, n_trials: int | None = None, studies=None) -> dict[int, list]:
    """:func:`load_trials` of every study of ``studies`` (by default all
    ``sensitivity.studies``): study index -> its trials, for :func:`trials_tables`."""
    indices = list(range(n_studies(cfg))) if studies is None else [int(s) for s in studies]
    out = {}
    with open_storage(spec) as storage:
        for s in indices:
            trials = open_study(cfg, storage, study=s).get_trials(deepcopy=True)
            counted = budget(trials, len(trials))
            out[s] = counted.first if n_trials is None else list(counted.counted[: int(n_trials)])
    return out


# --------------------------------------------------------------------------- tables


def trials_tables(trials, study: int = 0) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The trials as two tables: deterministic values, and the timing.

    Parameters
    ----------
    trials : optuna.Study, list of FrozenTrial, or mapping of int to list of FrozenTrial
        A study: all its trials (:func:`load_trials` gives those of its budget); a list:
        the trials of study ``study``; a mapping (:func:`load_studies`): the trials of
        each study, the tables one after the other in study order.
    study : int
        The ``study`` column of a study's or a list's trials.

    Returns
    -------
    trials : DataFrame
        ``study``, ``number``, ``state``, ``spectral_radius`` (NaN for a FAIL trial), one column
        per parameter, ``stable`` (radius < 1), ``failure_reason`` (None when
        complete; :data:`LOST_REASON` for a trial failed from outside its objective),
        ``worker``; sorted by study and number. Same trials, same bytes.
    timing : DataFrame
        ``study``, ``number``, ``worker``, ``datetime_start``, ``datetime_complete`` (ISO 8601
        strings), ``duration_seconds``: not reproducible, kept apart.
    """
    if isinstance(trials, Mapping):
        parts = [trials_tables(trials[s], s) for s in sorted(trials)] or [trials_tables([])]
        return tuple(pd.concat(tables, ignore_index=True) for tables in zip(*parts, strict=True))
    if isinstance(trials, optuna.Study):
        trials = trials.get_trials(deepcopy=False)
    df = _trials_frame(trials)
    return _values_table(df, study), _timing_table(df, study)


def _trials_frame(trials) -> pd.DataFrame:
    """Study.trials_dataframe's columns, from a study without metric names (which would
    rename "value" after them); add_trials numbers the trials afresh, so the numbers are
    the trials' own (a lost trial left out leaves a gap)."""
    with optuna_quiet():
        holder = optuna.create_study(storage=optuna.storages.InMemoryStorage())
        holder.add_trials(trials)
    df = holder.trials_dataframe(
        attrs=("number", "value", "datetime_start", "datetime_complete", "duration", "params", "user_attrs", "state"),
        multi_index=False,
    )
    if len(df):
        df["number"] = [t.number for t in trials]
    return df


def _column(df: pd.DataFrame, name: str, default=None) -> pd.Series:
    """A column of the trials' frame, or ``default`` throughout (no trial set it)."""
    return df[name] if name in df.columns else pd.Series([default] * len(df), index=df.index, dtype=object)


def _values_table(df: pd.DataFrame, study: int) -> pd.DataFrame:
    """The deterministic table of :func:`trials_tables`."""
    n = len(df)
    out = pd.DataFrame(
        {
            "study": pd.Series([int(study)] * n, index=df.index, dtype="int64"),
            "number": _column(df, "number").astype("int64"),
            "state": _column(df, "state").astype(str),
        }
    )
    out["spectral_radius"] = pd.to_numeric(_column(df, "value", np.nan), errors="coerce").astype("float64")
    for name in PARAMETERS:
        out[name] = pd.to_numeric(_column(df, f"params_{name}", np.nan), errors="coerce").astype("float64")
    out["stable"] = (out["state"] == "COMPLETE") & (out["spectral_radius"] < 1.0)
    reasons = _column(df, f"user_attrs_{FAILURE_ATTR}")
    out["failure_reason"] = [
        (LOST_REASON if state == "FAIL" else None)
        if (r is None or (isinstance(r, float) and math.isnan(r)))
        else str(r)
        for state, r in zip(out["state"], reasons, strict=True)
    ]
    out["worker"] = pd.to_numeric(_column(df, f"user_attrs_{WORKER_ATTR}", np.nan), errors="coerce").astype("Int64")
    return out.sort_values("number", kind="stable").reset_index(drop=True)


def _timing_table(df: pd.DataFrame, study: int) -> pd.DataFrame:
    """The timing table of :func:`trials_tables` (not reproducible, kept apart)."""

    def iso(series):
        return [None if pd.isna(v) else pd.Timestamp(v).isoformat() for v in series]

    n = len(df)
    workers = pd.to_numeric(_column(df, f"user_attrs_{WORKER_ATTR}", np.nan), errors="coerce")
    timing = (
        pd.DataFrame(
            {
                "study": pd.Series([int(study)] * n, index=df.index, dtype="int64"),
                "number": _column(df, "number").astype("int64"),
                "worker": workers.astype("Int64"),
                "datetime_start": iso(_column(df, "datetime_start")),
                "datetime_complete": iso(_column(df, "datetime_complete")),
                "duration_seconds": [
                    None if pd.isna(v) else pd.Timedelta(v).total_seconds() for v in _column(df, "duration")
                ],
            }
        )
        .sort_values("number", kind="stable")
        .reset_index(drop=True)
    )
    timing["duration_seconds"] = timing["duration_seconds"].astype("float64")
    return timing


def study_from_trials(trials: pd.DataFrame, cfg: Mapping):
    """An in-memory study holding the trials of a :func:`trials_tables` table (of one
    study: select its rows by the ``study`` column first).

    So that the importances are computed from the cached table alone, exactly as from
    the original study (same parameters, values and states).
    """
    dists = search_space(cfg)
    with optuna_quiet():
        study = optuna.create_study(
            storage=optuna.storages.InMemoryStorage(),
            direction=cfg["sensitivity"]["direction"],
            sampler=optuna.samplers.RandomSampler(seed=0),
        )
        frozen = []
        row: Any  # a named tuple of the table's columns
        for row in trials.sort_values("number").itertuples(index=False):
            params = {name: float(getattr(row, name)) for name in PARAMETERS}
            if row.state == "COMPLETE":
                frozen.append(create_trial(params=params, distributions=dists, value=float(row.spectral_radius)))
            elif row.state == "FAIL":
                frozen.append(
                    create_trial(
                        params=params,
                        distributions=dists,
                        state=TrialState.FAIL,
                        user_attrs={FAILURE_ATTR: row.failure_reason},
                    )
                )
            else:
                raise ValueError(f"trial {row.number} is {row.state}: export only a finished study")
        study.add_trials(frozen)
    return study
