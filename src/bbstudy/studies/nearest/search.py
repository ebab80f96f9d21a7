"""The Optuna searches of the nearest model: one per target (a cheap claim alone, or
several together), two objectives (the target's margin, maximised; the distance from the
configured model, minimised), on Optuna's journal file, resumable and seeded.

The margins come from the caller (``evaluate(values) -> {claim: margin}``: the claims
layer judges, this one searches). Every trial records every claim's margin, so each
search serves every claim's answer.

Reproducible and resumable: trial ``k`` of a search (``k`` counting the trials of its
budget) samples with a sampler seeded ``derived_seed(cfg, nearest.seed_label, target,
k)``, from the trials before it, so a search resumed after a kill draws the trials an
uninterrupted one draws. A trial left ``RUNNING`` by a killed process is failed once no
other process holds the journal (:class:`bbstudy.studies.sensitivity.JournalUse`), left
out of the budget and drawn again (the same parameters). Trial 0 is the configured
model itself (distance 0).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import math
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import optuna
import pandas as pd
from optuna.distributions import CategoricalDistribution, FloatDistribution
from optuna.exceptions import UpdateFinishedTrialError
from optuna.trial import TrialState

from bbstudy.config import config_hash, derived_seed
from bbstudy.studies.nearest.space import Dimension, dimensions, distance, reference_values
from bbstudy.studies.sensitivity.journal import JournalUse, break_stale_optuna_lock
from bbstudy.studies.sensitivity.storage import StorageSpec, open_storage, optuna_quiet

__all__ = [
    "ALL",
    "FAILURE_ATTR",
    "LOST_ATTR",
    "OBJECTIVE_VERSION",
    "SearchReport",
    "load_trials",
    "make_sampler",
    "margin_attr",
    "run_search",
    "study_name",
    "target_claims",
    "target_name",
    "targets",
    "trials_table",
]

#: the target of all the searched claims together
ALL = "all"
#: bump when the objectives' meaning changes (new study names, old studies untouched)
OBJECTIVE_VERSION = 1
#: the study name's first word (``bbstudy-nearest <run> <target> <hash>``)
STUDY_PREFIX = "bbstudy-nearest"
#: user attribute of a FAIL trial: why
FAILURE_ATTR = "failure_reason"
#: study user attribute: the numbers of the trials failed because their process was killed
LOST_ATTR = "bbstudy_lost"
#: the objectives, as Optuna's metric names
METRIC_NAMES = ("margin", "distance")
#: the config the trials depend on: everything but these (the budget, the run's name,
#: the stages that are not the cheap tables)
_NOT_IN_SLICE = (
    "run",
    "readings",
    "readings_stage",
    "fig3",
    "phase_plane",
    "sensitivity",
    "success",
    "starts",
    "stability_region",
    "uncertainty",
    "matsuoka",
    "simulation",
    "restitution",
)


def margin_attr(claim: str) -> str:
    """The user attribute of a trial holding ``claim``'s margin."""
    return f"margin_{claim}"


def targets(cfg: Mapping) -> tuple[str, ...]:
    """The searches of a config: each of ``nearest.claims`` alone, then all together
    (when there are several)."""
    claims = tuple(cfg["nearest"]["claims"])
    return (*claims, ALL) if len(claims) > 1 else claims


def target_claims(cfg: Mapping, target: str) -> tuple[str, ...]:
    """The claims a target's margin is the worst of (``all``: ``nearest.claims``;
    ``C5+C6``: those two)."""
    return tuple(cfg["nearest"]["claims"]) if target == ALL else tuple(target.split("+"))


def target_name(cfg: Mapping, claims: Sequence[str]) -> str:
    """The target of a set of claims: one claim's id, ``all`` for every searched claim,
    else the ids joined by ``+`` in the order of ``nearest.claims``."""
    order = list(cfg["nearest"]["claims"])
    chosen = [c for c in order if c in set(claims)]
    if set(chosen) == set(order) and len(order) > 1:
        return ALL
    return "+".join(chosen)


def study_slice(cfg: Mapping) -> dict:
    """The config the trials depend on (hashed into the study name): the physics, the
    eigen grid, the boundaries, the claims' thresholds, the root seed and the search's
    settings without its budget (a larger budget extends the same searches)."""
    out = {k: copy.deepcopy(v) for k, v in cfg.items() if k not in _NOT_IN_SLICE}
    out["nearest"] = {k: v for k, v in out["nearest"].items() if k != "trials"}
    out["objective_version"] = OBJECTIVE_VERSION
    return out


def study_name(cfg: Mapping, target: str) -> str:
    """``bbstudy-nearest <run> <target> <16 hex digits of the slice's hash>``."""
    return f"{STUDY_PREFIX} {cfg['run']} {target} {config_hash(study_slice(cfg))[:16]}"


def make_sampler(cfg: Mapping, target: str, k: int):
    """The TPE sampler of trial ``k`` of a target's search (seeded by the trial's place)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.samplers.TPESampler(
            seed=derived_seed(cfg, cfg["nearest"]["seed_label"], target, int(k)),
            n_startup_trials=int(cfg["nearest"]["startup_trials"]),
            multivariate=True,
        )


def distributions(dims: Sequence[Dimension]) -> dict:
    """Optuna's distribution of every dimension, in order."""
    return {
        d.key: CategoricalDistribution(d.options) if d.categorical else FloatDistribution(*d.ends, log=d.scale == "log")
        for d in dims
    }


@dataclasses.dataclass
class SearchReport:
    """What one run of :func:`run_search` did."""

    target: str
    study_name: str
    n_trials: int
    total: int  #: trials of the budget now
    complete: int
    failed: int
    evaluated: int  #: by this run
    lost: list  #: trials this run failed: left running by a killed process
    seconds: float
    evaluation_seconds: float  #: in ``evaluate`` only

    @property
    def finished(self) -> bool:
        return self.total >= self.n_trials

    @property
    def evaluation_ms(self) -> float:
        return 1e3 * self.evaluation_seconds / self.evaluated if self.evaluated else math.nan


def _open_study(cfg: Mapping, storage, target: str):
    name = study_name(cfg, target)
    with optuna_quiet():
        study = optuna.create_study(
            study_name=name, storage=storage, directions=["maximize", "minimize"], load_if_exists=True
        )
    if study.user_attrs.get("bbstudy_target") is None:
        study.set_user_attr("bbstudy_target", target)
        study.set_user_attr("bbstudy_claims", list(target_claims(cfg, target)))
        study.set_user_attr(
            "bbstudy_objectives",
            "margin: the worst margin of the target's claims (bbstudy.claims.margins), maximised; distance: the "
            "weighted L1 distance from the configured model (bbstudy.studies.nearest.space), minimised",
        )
        study.set_user_attr("bbstudy_run", str(cfg["run"]))
        study.set_user_attr(LOST_ATTR, [])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        if study.metric_names is None:
            study.set_metric_names(list(METRIC_NAMES))
    return study


def _counted(study) -> list:
    """The trials of the budget, in number order: all but the lost ones and the queued."""
    lost = set(study.user_attrs.get(LOST_ATTR, []))
    trials = study.get_trials(deepcopy=False)
    return [t for t in trials if t.number not in lost and t.state != TrialState.WAITING]


def _fail_running(study) -> list[int]:
    """Fail every RUNNING trial (their process was killed: called only while this
    process holds the journal alone) and record them as lost."""
    failed = []
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        with contextlib.suppress(UpdateFinishedTrialError, ValueError):
            study.tell(t.number, state=TrialState.FAIL)
            failed.append(t.number)
    if failed:
        study.set_user_attr(LOST_ATTR, sorted({*study.user_attrs.get(LOST_ATTR, []), *failed}))
    return failed


def run_search(
    cfg: Mapping,
    journal: str | Path,
    target: str,
    evaluate: Callable[[Mapping[str, Any]], Mapping[str, float]],
    n_trials: int | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> SearchReport:
    """Run ``target``'s search on ``journal`` until it holds ``n_trials`` trials
    (default ``nearest.trials``).

    ``evaluate(values)`` takes the dimensions' values (dotted key -> value) and returns
    every claim's margin (``{claim: margin}``), or raises :class:`ValueError` for a
    parameter set without one (its message is the trial's ``failure_reason``; the trial
    fails). The target's margin is the worst of its claims' (:func:`target_claims`).
    """
    dims = dimensions(cfg)
    n_trials = int(cfg["nearest"]["trials"] if n_trials is None else n_trials)
    reference = reference_values(cfg, dims)
    weights = cfg["nearest"]["weights"]
    space = distributions(dims)
    claims = target_claims(cfg, target)
    path = Path(journal)
    t0 = time.perf_counter()
    evaluated, spent = 0, 0.0
    with JournalUse(path) as use:
        use.when_alone(lambda: break_stale_optuna_lock(path))
        with open_storage(StorageSpec("journal", str(path))) as storage, optuna_quiet(optuna.logging.ERROR):
            study = _open_study(cfg, storage, target)
            lost = use.when_alone(lambda: _fail_running(study)) or []
            while True:
                counted = _counted(study)
                if progress is not None:
                    progress(min(len(counted), n_trials), n_trials)
                if len(counted) >= n_trials:
                    break
                k = len(counted)
                waiting = study.get_trials(deepcopy=False, states=(TrialState.WAITING,))
                if k == 0 and not waiting:
                    study.enqueue_trial(dict(reference))
                study.sampler = make_sampler(cfg, target, k)
                trial = study.ask(space)
                values = {d.key: trial.params[d.key] for d in dims}
                d = distance(values, reference, dims, weights)
                t1 = time.perf_counter()
                try:
                    margins = evaluate(values)
                except ValueError as why:
                    spent += time.perf_counter() - t1
                    trial.set_user_attr(FAILURE_ATTR, str(why))
                    trial.set_user_attr("distance", d)
                    study.tell(trial, state=TrialState.FAIL)
                    evaluated += 1
                    continue
                except BaseException:
                    with contextlib.suppress(Exception):
                        trial.set_user_attr(FAILURE_ATTR, "worker_error")
                        study.tell(trial, state=TrialState.FAIL)
                    raise
                spent += time.perf_counter() - t1
                for claim, m in margins.items():
                    trial.set_user_attr(margin_attr(claim), float(m))
                trial.set_user_attr("distance", d)
                study.tell(trial, values=[float(min(margins[c] for c in claims)), d])
                evaluated += 1
            final = _counted(study)[:n_trials]
            name = study.study_name
    return SearchReport(
        target=target,
        study_name=name,
        n_trials=n_trials,
        total=len(final),
        complete=sum(t.state == TrialState.COMPLETE for t in final),
        failed=sum(t.state == TrialState.FAIL for t in final),
        evaluated=evaluated,
        lost=lost,
        seconds=time.perf_counter() - t0,
        evaluation_seconds=spent,
    )


def load_trials(cfg: Mapping, journal: str | Path, target: str, n_trials: int | None = None) -> list:
    """The first ``n_trials`` trials of ``target``'s search (all when None), by number;
    ``[]`` when the journal holds no such search."""
    path = Path(journal)
    if not path.exists():
        return []
    with open_storage(StorageSpec("journal", str(path))) as storage, optuna_quiet(optuna.logging.ERROR):
        names = {s.study_name for s in optuna.get_all_study_summaries(storage, include_best_trial=False)}
        if study_name(cfg, target) not in names:
            return []
        study = optuna.load_study(study_name=study_name(cfg, target), storage=storage)
        lost = set(study.user_attrs.get(LOST_ATTR, []))
        trials = [t for t in study.get_trials(deepcopy=True) if t.number not in lost and t.state != TrialState.WAITING]
    return trials if n_trials is None else trials[: int(n_trials)]


def trials_table(cfg: Mapping, trials: Mapping[str, Sequence]) -> pd.DataFrame:
    """Every trial of every target's search (``{target: trials}``) as one table:
    ``target``, ``number``, ``state``, ``model_distance`` (the distance), ``margin`` (the target's), a
    ``margin_<claim>`` per searched claim, one column per dimension (its dotted key),
    ``failure_reason``; by target, then number."""
    dims = dimensions(cfg)
    claims = cfg["nearest"]["claims"]
    rows = []
    for target, ts in trials.items():
        for t in ts:
            row = {
                "target": target,
                "number": int(t.number),
                "state": t.state.name,
                "model_distance": float(t.user_attrs.get("distance", math.nan)),
                "margin": float(t.values[0]) if t.state == TrialState.COMPLETE else math.nan,  # noqa: PD011
                **{margin_attr(c): float(t.user_attrs.get(margin_attr(c), math.nan)) for c in claims},
                **{d.key: t.params.get(d.key) for d in dims},
                "failure_reason": t.user_attrs.get(FAILURE_ATTR),
            }
            rows.append(row)
    columns = ["target", "number", "state", "model_distance", "margin", *(margin_attr(c) for c in claims)]
    columns += [d.key for d in dims] + ["failure_reason"]
    table = pd.DataFrame(rows, columns=columns)
    for d in dims:
        if not d.categorical or all(isinstance(v, float) for v in d.options):
            table[d.key] = table[d.key].astype(float)
        else:
            table[d.key] = table[d.key].astype(object)
    table["number"] = table["number"].astype("int64")
    for c in ("model_distance", "margin", *(margin_attr(c) for c in claims)):
        table[c] = table[c].astype("float64")
    return table.reset_index(drop=True)


def pareto_mask(margin, dist) -> np.ndarray:
    """The points no other point beats in both margin (higher) and distance (lower)."""
    m, d = np.asarray(margin, float), np.asarray(dist, float)
    ok = np.isfinite(m) & np.isfinite(d)
    out = np.zeros(len(m), bool)
    for i in np.flatnonzero(ok):
        better = ok & (m >= m[i]) & (d <= d[i]) & ((m > m[i]) | (d < d[i]))
        out[i] = not better.any()
    return out
