"""Workers of the sensitivity study (one process or several, on one storage), and the
trials as tables.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import multiprocessing
import time
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
import optuna
import pandas as pd
from optuna.trial import TrialState, create_trial

from bbstudy.analysis.symbolic import generate
from bbstudy.io.paths import SYMBOLIC_DIR
from bbstudy.studies.sensitivity.objective import FAILURE_ATTR, TrialFailed, evaluate_parameters, make_objective
from bbstudy.studies.sensitivity.space import PARAMETERS, default_values, search_space, study_name
from bbstudy.studies.sensitivity.storage import StorageSpec, open_backend, open_study, optuna_quiet

#: user attribute of every trial: the index of the worker that ran it
WORKER_ATTR = "worker"


@dataclasses.dataclass
class WorkerReport:
    """What one worker did."""

    worker_index: int
    evaluated: int = 0
    complete: int = 0
    failed: int = 0
    seconds: float = 0.0
    objective_seconds: float = 0.0  #: in the objective's evaluation (fixed point and Jacobian) only


class _Progress:
    """A line per 10 % of the trial budget (each threshold once per process)."""

    def __init__(self, n_trials: int, emit: Callable[[str], None] | None):
        self.n = n_trials
        self.emit = emit
        self.thresholds = sorted({max(1, math.ceil(n_trials * k / 10)) for k in range(1, 11)})
        self.t0 = time.perf_counter()
        self.start_done: int | None = None

    def update(self, done: int, extra: str = ""):
        if self.emit is None:
            return
        if self.start_done is None:
            self.start_done = done - 1 if done > 0 else 0
        crossed = [t for t in self.thresholds if t <= done]
        if not crossed:
            return
        self.thresholds = [t for t in self.thresholds if t > done]
        el = time.perf_counter() - self.t0
        rate = (done - self.start_done) / el if el > 0 else float("nan")
        self.emit(f"sensitivity: {done}/{self.n} trials ({100 * done // self.n}%), {rate:.1f} trials/s{extra}")


def run_worker(
    cfg: Mapping,
    spec: StorageSpec,
    n_trials: int,
    *,
    worker_index: int = 0,
    cache_dir=None,
    progress: Callable[[str], None] | None = None,
) -> WorkerReport:
    """Run trials until the study has ``n_trials`` (claimed under the storage's lock).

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
    cache_dir : path-like
        Symbolic Jacobian cache (:func:`bbstudy.analysis.symbolic.generate`).
    progress : callable, optional
        Receives a progress line at every 10 % of the budget (by trial number).
    """
    sym = generate(cache_dir if cache_dir is not None else SYMBOLIC_DIR)
    name = study_name(cfg)
    report = WorkerReport(worker_index=int(worker_index))
    reporter = _Progress(n_trials, progress)
    backend = open_backend(spec, name)
    t0 = time.perf_counter()
    try:
        with optuna_quiet():
            study = open_study(cfg, backend, worker_index)
            sid = backend.study_id()
            objective = make_objective(cfg, sym)
            with contextlib.suppress(TrialFailed):  # warm-up (imports, caches): not in the timing
                evaluate_parameters(cfg, default_values(cfg), sym)
            while True:
                with backend.claim():
                    if backend.n_trials(sid) >= n_trials:
                        break
                    trial = study.ask()
                try:
                    trial.set_user_attr(WORKER_ATTR, int(worker_index))
                    try:
                        value = objective(trial)
                    except TrialFailed:
                        value = None
                except BaseException as exc:  # an interrupt or a bug: the trial must not stay RUNNING
                    with contextlib.suppress(Exception):
                        trial.set_user_attr(FAILURE_ATTR, f"worker_error: {type(exc).__name__}")
                        study.tell(trial, state=TrialState.FAIL)
                    raise
                report.objective_seconds = objective.evaluation_seconds
                if value is None:
                    study.tell(trial, state=TrialState.FAIL)
                    report.failed += 1
                else:
                    study.tell(trial, value)
                    report.complete += 1
                report.evaluated += 1
                reporter.update(trial.number + 1, f" (this worker: {report.complete} complete, {report.failed} failed)")
    finally:
        report.seconds = time.perf_counter() - t0
        backend.close()
    return report


def _worker_main(cfg, spec, n_trials, worker_index, cache_dir, queue):  # pragma: no cover - in a child
    report = run_worker(cfg, spec, n_trials, worker_index=worker_index, cache_dir=cache_dir)
    queue.put(dataclasses.asdict(report))


@dataclasses.dataclass
class StudyReport:
    """A run of :func:`run_study`: this run's work and the study's state afterwards."""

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


def run_study(
    cfg: Mapping,
    spec: StorageSpec,
    n_trials: int,
    *,
    workers: int = 1,
    worker_index: int = 0,
    cache_dir=None,
    progress: Callable[[str], None] | None = None,
) -> StudyReport:
    """Run the study with ``workers`` local processes (1: in this process).

    With several workers each is a separate process (``spawn``; the storage URL goes to
    it through a pipe, never on a command line) seeded by its index ``worker_index + i``;
    this process prints the progress from the storage.
    """
    cache_dir = Path(cache_dir) if cache_dir is not None else SYMBOLIC_DIR
    generate(cache_dir)  # once here; the workers load the verified artifact
    name = study_name(cfg)
    backend = open_backend(spec, name)
    t0 = time.perf_counter()
    reports = []
    try:
        open_study(cfg, backend, worker_index)  # created once, before any worker
        sid = backend.study_id()
        if workers == 1:
            reports.append(
                run_worker(cfg, spec, n_trials, worker_index=worker_index, cache_dir=cache_dir, progress=progress)
            )
        else:
            ctx = multiprocessing.get_context("spawn")
            queue = ctx.Queue()
            procs = [
                ctx.Process(
                    target=_worker_main,
                    name=f"bbstudy-sensitivity-worker-{worker_index + i}",
                    args=(dict(cfg), spec, n_trials, worker_index + i, str(cache_dir), queue),
                )
                for i in range(workers)
            ]
            reporter = _Progress(n_trials, progress)
            try:
                for proc in procs:
                    proc.start()
                while any(proc.is_alive() for proc in procs):
                    while not queue.empty():
                        reports.append(WorkerReport(**queue.get()))
                    reporter.update(backend.n_trials(sid, finished_only=True), f" ({workers} workers)")
                    time.sleep(0.2)
                for proc in procs:
                    proc.join()
            except BaseException:
                for proc in procs:
                    if proc.is_alive():
                        proc.terminate()
                raise
            while len(reports) < workers:
                try:
                    reports.append(WorkerReport(**queue.get(timeout=1.0)))
                except Exception:  # noqa: BLE001 - a worker that died reports nothing
                    break
            reporter.update(backend.n_trials(sid, finished_only=True), f" ({workers} workers)")
            bad = [p.exitcode for p in procs if p.exitcode != 0]
            if bad:
                raise RuntimeError(f"{len(bad)} of {workers} sensitivity worker processes failed (exit codes {bad})")
        trials = backend.storage.get_all_trials(sid, deepcopy=False)
    finally:
        backend.close()
    states = [t.state for t in trials]
    return StudyReport(
        study_name=name,
        storage=spec.describe(),
        n_trials=n_trials,
        workers=workers,
        total=len(trials),
        complete=states.count(TrialState.COMPLETE),
        failed=states.count(TrialState.FAIL),
        running=states.count(TrialState.RUNNING),
        evaluated=sum(r.evaluated for r in reports),
        seconds=time.perf_counter() - t0,
        objective_seconds=sum(r.objective_seconds for r in reports),
        worker_reports=reports,
    )


def load_trials(cfg: Mapping, spec: StorageSpec) -> list:
    """The trials of the config's study in a storage (to export them); the backend is closed after."""
    backend = open_backend(spec, study_name(cfg))
    try:
        study = open_study(cfg, backend)
        trials = study.get_trials(deepcopy=True)
    finally:
        backend.close()
    return trials


# --------------------------------------------------------------------------- tables


def trials_tables(trials) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The trials as two tables: deterministic values, and the timing.

    Parameters
    ----------
    trials : optuna.Study or list of FrozenTrial

    Returns
    -------
    trials : DataFrame
        ``number``, ``state``, ``spectral_radius`` (NaN for a FAIL trial), one column
        per parameter, ``stable`` (radius < 1), ``failure_reason`` (None when
        complete), ``worker``; sorted by number. Same trials, same bytes.
    timing : DataFrame
        ``number``, ``worker``, ``datetime_start``, ``datetime_complete`` (ISO 8601
        strings), ``duration_seconds``: not reproducible, kept apart.
    """
    if isinstance(trials, optuna.Study):
        df = trials.trials_dataframe(
            attrs=(
                "number",
                "value",
                "datetime_start",
                "datetime_complete",
                "duration",
                "params",
                "user_attrs",
                "state",
            ),
            multi_index=False,
        )
    else:  # the same columns as Study.trials_dataframe, from a list
        with optuna_quiet():
            study = optuna.create_study(storage=optuna.storages.InMemoryStorage())
            study.add_trials(trials)
        return trials_tables(study)
    n = len(df)

    def col(name, default=None):
        return df[name] if name in df.columns else pd.Series([default] * n, index=df.index, dtype=object)

    out = pd.DataFrame({"number": col("number").astype("int64"), "state": col("state").astype(str)})
    out["spectral_radius"] = pd.to_numeric(col("value", np.nan), errors="coerce").astype("float64")
    for name in PARAMETERS:
        out[name] = pd.to_numeric(col(f"params_{name}", np.nan), errors="coerce").astype("float64")
    out["stable"] = (out["state"] == "COMPLETE") & (out["spectral_radius"] < 1.0)
    reasons = col(f"user_attrs_{FAILURE_ATTR}")
    out["failure_reason"] = [
        None if (r is None or (isinstance(r, float) and math.isnan(r))) else str(r) for r in reasons
    ]
    workers = pd.to_numeric(col(f"user_attrs_{WORKER_ATTR}", np.nan), errors="coerce")
    out["worker"] = workers.astype("Int64")
    out = out.sort_values("number", kind="stable").reset_index(drop=True)

    def iso(series):
        return [None if pd.isna(v) else pd.Timestamp(v).isoformat() for v in series]

    timing = (
        pd.DataFrame(
            {
                "number": col("number").astype("int64"),
                "worker": workers.astype("Int64"),
                "datetime_start": iso(col("datetime_start")),
                "datetime_complete": iso(col("datetime_complete")),
                "duration_seconds": [None if pd.isna(v) else pd.Timedelta(v).total_seconds() for v in col("duration")],
            }
        )
        .sort_values("number", kind="stable")
        .reset_index(drop=True)
    )
    timing["duration_seconds"] = timing["duration_seconds"].astype("float64")
    return out, timing


def study_from_trials(trials: pd.DataFrame, cfg: Mapping):
    """An in-memory study holding the trials of a :func:`trials_tables` table.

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
