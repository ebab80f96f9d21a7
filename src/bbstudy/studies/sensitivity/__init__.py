"""Optuna sensitivity study (paper IV.A.2): which parameters move the largest eigenvalue.

The paper states that the amplitude-control gain ``lambda`` matters "far more" for the
stability of the simplified model than the arm stiffness at impact, and that this was
checked with Optuna. This module makes that check explicit and repeatable.

Objective
    The spectral radius (largest eigenvalue modulus) of the reduced map's Jacobian,
    eq. (13), at its fixed point, eq. (14) corrected (MODEL.md 5): one fixed point (a
    Newton iteration on ``(phi, V)`` with the exact symbolic Jacobian, certified by
    :func:`bbstudy.analysis.fixed_point.solve_fixed_points`, the batched solver the rest of the
    project uses, with its residual tolerance) and one symbolic Jacobian
    (:mod:`bbstudy.analysis.symbolic`) per trial, a few milliseconds. The search space is
    ``sensitivity.search_space``: ``gain`` (lambda), ``arm_stiffness``, ``ball_mass``,
    ``contact_time``, ``quality_factor``, ``target_height``, ``arm_damping``; every other
    parameter comes from the config. A trial whose parameters are invalid (the ``modal``
    ball-stiffness rule's forbidden window, a non-positive ball stiffness) or whose fixed
    point is not found is recorded in state ``FAIL`` with the reason in the user
    attribute ``failure_reason`` (``invalid_parameters: ...``, ``no_fixed_point: ...``,
    ``jacobian_failed``); it never gets a made-up value.

Storage and workers
    By default the study lives in Optuna's journal file storage
    (``optuna.storages.JournalStorage`` with ``optuna.storages.journal.JournalFileBackend``)
    at ``results/<run>/sensitivity/journal.log``; ``--storage postgresql://...`` puts it in
    an RDB (``optuna.storages.RDBStorage``) so that workers on several machines share it.
    The study name is ``bbstudy-sensitivity-<hash>``, the hash of the config slice the
    trials depend on (:func:`study_slice`), so runs with another config never mix. The
    trial budget ``N`` is the study's total: a worker creates a trial only while holding
    a claim lock (an ``flock`` on the journal file, a PostgreSQL advisory lock) and only
    if the study has fewer than ``N`` trials, so however many workers run, every trial is
    recorded once and the study ends with exactly ``N``. A rerun against a complete
    study runs no trial and only exports. A trial interrupted by an exception (Ctrl-C,
    a bug) is told ``FAIL`` (``worker_error: ...``) before the worker stops; one whose
    worker was killed outright stays ``RUNNING``, counts towards ``N`` and holds the
    export back until it is told ``FAIL`` by hand
    (``optuna.load_study(...).tell(number, state=TrialState.FAIL)``). URL passwords are masked
    (:func:`bbstudy.io.provenance.mask_url_password`) wherever a storage is printed or
    recorded.

Reproducibility
    A sequential run (one worker) is reproducible: the TPE sampler is seeded with
    ``derived_seed(cfg, "sensitivity")``, the objective is deterministic, and the trial
    table (without its timing columns, which live in ``trials_timing.parquet``) is the
    same byte for byte. Parallel runs (``--workers K`` or several machines) are not
    bitwise reproducible, and cannot be: which worker creates which trial, and which
    finished (or running, "constant liar") trials each sampler sees when it samples,
    depend on the operating system's scheduling and the storage's latency, so trial ``k``
    has other parameters from one run to the next. Each worker's sampler is seeded from
    the config and its worker index (no clock), every trial's value is still the
    deterministic function of its parameters, and the study still has exactly ``N``
    trials; only the sequence differs, and with it the importances, within their
    sampling noise. A study that is interrupted and resumed differs from an
    uninterrupted one for the same reason (the resumed sampler starts its random stream
    afresh).

Importances and the paper's question
    :func:`importance_table` computes the importances with two explicitly chosen
    evaluators, ``optuna.importance.FanovaImportanceEvaluator`` (seeded from
    ``derived_seed(cfg, "sensitivity", "fanova")``) and
    ``optuna.importance.PedAnovaImportanceEvaluator``, never the library default.
    :func:`importance_ratio_table` gives importance(lambda) / importance(stiffness) per
    evaluator; :func:`partial_dependence_table` the dependence of the spectral radius on
    lambda and on the stiffness three ways (binned means over the completed trials, a
    1-D sweep at the config defaults, and the average over uniform samples of the other
    parameters), and :func:`grid_table` a lambda x stiffness grid at the defaults.
    Fitted importances describe the trials the sampler drew, which TPE concentrates where
    the spectral radius is small; the uniform average does not have that bias.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import hashlib
import logging
import math
import time
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from bbstudy.config import ConfigError, config_hash, derived_seed
from bbstudy.io.provenance import mask_url_password

__all__ = [
    "PARAMETERS",
    "CONFIG_KEYS",
    "LABELS",
    "OBJECTIVE_VERSION",
    "FAILURE_ATTR",
    "WORKER_ATTR",
    "EVALUATORS",
    "JOURNAL_FILE",
    "TABLE_FILES",
    "TrialFailed",
    "StorageError",
    "StorageSpec",
    "search_space",
    "study_slice",
    "study_name",
    "sampler_seed",
    "make_sampler",
    "default_values",
    "physical_parameters",
    "evaluate_parameters",
    "evaluate_batch",
    "make_objective",
    "parse_storage",
    "open_backend",
    "open_study",
    "run_worker",
    "run_study",
    "load_trials",
    "trials_tables",
    "study_from_trials",
    "importance_table",
    "importance_ratio_table",
    "partial_dependence_table",
    "dependence_ranges",
    "grid_table",
    "export_tables",
]

log = logging.getLogger(__name__)

#: the searched parameters, in the order they are suggested (the order is part of the
#: sampler's random stream: do not reorder)
PARAMETERS = ("gain", "arm_stiffness", "ball_mass", "contact_time", "quality_factor", "target_height", "arm_damping")

#: where each searched parameter's default lives in the config
CONFIG_KEYS = {
    "gain": ("control", "gain"),
    "arm_stiffness": ("arm", "stiffness"),
    "ball_mass": ("ball", "mass"),
    "contact_time": ("impact", "contact_time"),
    "quality_factor": ("ball", "quality_factor"),
    "target_height": ("control", "target_height"),
    "arm_damping": ("arm", "damping"),
}

#: parameters that must be > 0 (the others, gain and arm damping, may be 0)
_POSITIVE = ("arm_stiffness", "ball_mass", "contact_time", "quality_factor", "target_height")

#: axis labels with units
LABELS = {
    "gain": r"$\lambda$ [-]",
    "arm_stiffness": r"arm stiffness $k_r$ [N/m]",
    "ball_mass": r"ball mass $m_b$ [kg]",
    "contact_time": r"contact time $T_c$ [s]",
    "quality_factor": r"quality factor $Q$ [-]",
    "target_height": r"target height $h_p$ [m]",
    "arm_damping": r"arm damping $c_r$ [N s/m]",
}

#: bump when the objective's meaning changes (a new study name, old studies untouched)
OBJECTIVE_VERSION = 1

STUDY_PREFIX = "bbstudy-sensitivity-"
#: user attribute of a FAIL trial: why (``category: detail``)
FAILURE_ATTR = "failure_reason"
#: user attribute of every trial: the index of the worker that ran it
WORKER_ATTR = "worker"
#: the two importance evaluators, in table order
EVALUATORS = ("fanova", "ped_anova")
FANOVA_SETTINGS = {"n_trees": 64, "max_depth": 64}
PED_ANOVA_SETTINGS = {"target_quantile": 0.1, "region_quantile": 1.0, "evaluate_on_local": True}

#: parameters of the partial-dependence table and of the grid (the paper's question)
PD_PARAMETERS = ("gain", "arm_stiffness")
PD_POINTS = 41  #: grid points of the 1-D sweeps
PD_SAMPLES = 200  #: uniform samples of the other parameters per grid point
PD_BINS = 10  #: bins of the trial means
GRID_POINTS = 41  #: lambda x stiffness grid, per axis

JOURNAL_FILE = "journal.log"
#: the files an export writes into the output directory
TABLE_FILES = {
    "trials": "trials.parquet",
    "timing": "trials_timing.parquet",
    "importances": "importances.parquet",
    "ratio": "importance_ratio.parquet",
    "partial_dependence": "partial_dependence.parquet",
    "grid": "grid.parquet",
}

_RDB_SCHEMES = ("postgresql", "postgresql+psycopg2")
#: PostgreSQL advisory-lock key under which workers open (and set up) a storage
_INIT_LOCK_KEY = int.from_bytes(hashlib.sha256(b"bbstudy-optuna-storage-init").digest()[:8], "big", signed=True)


class TrialFailed(Exception):
    """A trial without a value: invalid parameters or no fixed point (``reason``)."""

    def __init__(self, reason: str):
        self.reason = str(reason)
        super().__init__(self.reason)


class StorageError(ValueError):
    """A storage URL that cannot be used; the message never holds the password."""


# ------------------------------------------------------------------ config slices


def search_space(cfg: Mapping) -> dict:
    """The Optuna distributions of ``sensitivity.search_space``.

    Returns
    -------
    dict of str to optuna.distributions.FloatDistribution
        In :data:`PARAMETERS` order.

    Raises
    ------
    ConfigError
        ``low >= high``, a non-positive ``low`` for a positive parameter, or
        ``log: true`` with ``low <= 0`` (the schema cannot say these).
    """
    from optuna.distributions import FloatDistribution

    space = cfg["sensitivity"]["search_space"]
    out = {}
    for name in PARAMETERS:
        spec = space[name]
        key = f"sensitivity.search_space.{name}"
        low, high, log_scale = float(spec["low"]), float(spec["high"]), bool(spec.get("log", False))
        if not low < high:
            raise ConfigError(key, dict(spec), "must have low < high (a range to search)")
        if name in _POSITIVE and low <= 0:
            raise ConfigError(f"{key}.low", spec["low"], f"must be > 0 ({name} is a positive quantity)")
        if log_scale and low <= 0:
            raise ConfigError(f"{key}.low", spec["low"], "must be > 0 with log: true")
        out[name] = FloatDistribution(low, high, log=log_scale)
    return out


def study_slice(cfg: Mapping) -> dict:
    """The config values the trials depend on (hashed into the study name).

    The physics sections without the searched parameters (their values come from the
    sampler), the root seed, and the sensitivity settings without ``trials`` (the
    budget does not change trial ``k``; a larger budget extends the same study).
    """
    out: dict[str, Any] = {"objective_version": OBJECTIVE_VERSION, "seed": cfg["seed"], "gravity": cfg["gravity"]}
    for section in ("ball", "racket", "arm", "impact", "control"):
        out[section] = copy.deepcopy(dict(cfg[section]))
    for section, key in CONFIG_KEYS.values():
        out[section].pop(key, None)
    out["sensitivity"] = {k: copy.deepcopy(v) for k, v in cfg["sensitivity"].items() if k != "trials"}
    return out


def study_name(cfg: Mapping) -> str:
    """``bbstudy-sensitivity-<first 16 hex digits of the hash of study_slice(cfg)>``."""
    return STUDY_PREFIX + config_hash(study_slice(cfg))[:16]


def sampler_seed(cfg: Mapping, worker_index: int = 0) -> int:
    """Seed of a worker's TPE sampler: ``derived_seed(cfg, "sensitivity")`` for worker 0.

    Worker ``i > 0`` gets ``derived_seed(cfg, "sensitivity", "worker", i)``, so parallel
    workers do not draw the same random start-up trials.
    """
    if worker_index == 0:
        return derived_seed(cfg, "sensitivity")
    return derived_seed(cfg, "sensitivity", "worker", int(worker_index))


def sampler_settings(cfg: Mapping, worker_index: int = 0) -> dict:
    """The TPE sampler's settings, all explicit (recorded in the provenance)."""
    return {
        "name": "TPESampler",
        "seed": sampler_seed(cfg, worker_index),
        "n_startup_trials": int(cfg["sensitivity"]["startup_trials"]),
        "multivariate": True,
        "constant_liar": True,
    }


def make_sampler(cfg: Mapping, worker_index: int = 0):
    """The seeded TPE sampler of a worker (:func:`sampler_settings`)."""
    import optuna

    s = sampler_settings(cfg, worker_index)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.samplers.TPESampler(seed=s["seed"], n_startup_trials=s["n_startup_trials"],
                                          multivariate=s["multivariate"], constant_liar=s["constant_liar"])


# ------------------------------------------------------------------ the objective


def default_values(cfg: Mapping) -> dict[str, float]:
    """The config's value of every searched parameter."""
    return {name: float(cfg[section][key]) for name, (section, key) in CONFIG_KEYS.items()}


def physical_parameters(cfg: Mapping, values: Mapping[str, Any]):
    """``(ImpactParameters, ControlParameters)`` for searched values (defaults elsewhere).

    Parameters
    ----------
    values : mapping
        Some or all of :data:`PARAMETERS`; scalars, or arrays of one shape ``(N,)``
        (every field is then broadcast to ``(N,)``, which the batched solver needs).
    """
    from bbstudy.model.parameters import ControlParameters, ImpactParameters

    v = {**default_values(cfg), **{k: values[k] for k in values}}
    unknown = set(v) - set(PARAMETERS)
    if unknown:
        raise KeyError(f"not searched parameters: {sorted(unknown)}")
    arrays = [np.asarray(v[name], dtype=float) for name in PARAMETERS]
    if any(a.ndim for a in arrays):
        arrays = [np.ascontiguousarray(a) for a in np.broadcast_arrays(*arrays)]
        v = dict(zip(PARAMETERS, arrays))
    else:
        v = {name: float(a) for name, a in zip(PARAMETERS, arrays)}
    with np.errstate(invalid="ignore", divide="ignore"):  # invalid sets are reported by _parameter_problems
        p = ImpactParameters.from_physical(
            ball_mass=v["ball_mass"], ball_radius=cfg["ball"]["radius"], quality_factor=v["quality_factor"],
            racket_mass=cfg["racket"]["mass"], arm_stiffness=v["arm_stiffness"], arm_damping=v["arm_damping"],
            contact_time=v["contact_time"], gravity=cfg["gravity"], rule=cfg["impact"]["ball_stiffness_rule"],
        )
    return p, ControlParameters(gain=v["gain"], target_height=v["target_height"])


def _parameter_problems(cfg: Mapping, p) -> np.ndarray:
    """Why each parameter set is invalid (``""`` when it is valid), shape ``(N,)``."""
    from bbstudy.model.ball import modal_forbidden_window

    k_r = np.atleast_1d(np.asarray(p.arm_stiffness, float))
    n = k_r.shape[0]
    m_b = np.broadcast_to(np.asarray(p.ball_mass, float), (n,))
    T_c = np.broadcast_to(np.asarray(p.contact_time, float), (n,))
    m_r = np.broadcast_to(np.asarray(p.racket_mass, float), (n,))
    k_b = np.broadcast_to(np.asarray(p.ball_stiffness, float), (n,))
    c_b = np.broadcast_to(np.asarray(p.ball_damping, float), (n,))
    out = np.full(n, "", dtype=object)
    modal = cfg["impact"]["ball_stiffness_rule"] == "modal"
    for i in range(n):
        if modal:
            low, high = modal_forbidden_window(float(m_b[i]), float(m_r[i]), float(T_c[i]))
            if low <= k_r[i] <= high:
                out[i] = (f"invalid_parameters: arm_stiffness = {k_r[i]:.6g} N/m lies in the modal rule's "
                          f"forbidden window [{low:.6g}, {high:.6g}] N/m (MODEL 2)")
                continue
        with np.errstate(invalid="ignore"):
            if not (np.isfinite(k_b[i]) and k_b[i] > 0):
                out[i] = f"invalid_parameters: ball stiffness k_b = {k_b[i]:.6g} N/m is not positive"
            elif not np.isfinite(c_b[i]):
                out[i] = f"invalid_parameters: ball damping c_b = {c_b[i]:.6g} N s/m is not finite"
    return out


def _newton_unknowns(sym, p, c, modes, max_iter=30):
    """``(phi, V)`` of the fixed point by Newton with the exact symbolic Jacobian, or None.

    ``state = (A, phi, dt, V)(phi, V)`` by eq. (14); ``A sin(phi) = h_p - r - V^2/(2g)``
    does not depend on ``phi`` and ``V^2 + 2 g A sin(phi) = 2 g (h_p - r)`` is constant,
    so ``dA/dphi = -A cot(phi)``, ``dA/dV = -V / (g sin(phi))``, ``d dt/dphi = 0`` and
    ``d dt/dV = 1/g``. The result is only a starting point: the batched solver certifies
    it (or finds the fixed point itself).
    """
    from bbstudy.analysis.fixed_point import RESIDUAL_TOLERANCE, initial_guess, state_from_unknowns

    g = float(p.gravity)
    x = np.asarray(initial_guess(p, c, (1,))[0], dtype=float)

    def evaluate(x):
        state = state_from_unknowns(x[0], x[1], p, c)
        with np.errstate(all="ignore"):
            nxt, J, code = sym.map_and_jacobian(state, p, c, modes=modes)
            if int(code) != 0 or not (np.isfinite(nxt).all() and np.isfinite(J).all()):
                return math.inf, None, None
            G = np.array([nxt[1] - x[0], nxt[3] - x[1]])
            A = state[0]
            dS = np.array([[-A / math.tan(x[0]), -x[1] / (g * math.sin(x[0]))], [1.0, 0.0], [0.0, 1.0 / g], [0.0, 1.0]])
            DG = J[[1, 3], :] @ dS - np.eye(2)
        r = float(np.abs(G).max())
        return (r, G, DG) if math.isfinite(r) and np.isfinite(DG).all() else (math.inf, None, None)

    r, G, DG = evaluate(x)
    for _ in range(max_iter):
        if r <= 0.1 * RESIDUAL_TOLERANCE:
            return x
        if G is None:
            return None
        try:
            step = np.linalg.solve(DG, -G)
        except np.linalg.LinAlgError:
            return None
        t = 1.0
        for _ in range(8):
            xn = x + t * step
            rn, Gn, DGn = evaluate(xn)
            if rn < r:
                break
            t /= 2
        else:  # no decrease: at the round-off floor, or stuck
            return x if r <= RESIDUAL_TOLERANCE else None
        x, r, G, DG = xn, rn, Gn, DGn
    return x if r <= RESIDUAL_TOLERANCE else None


def evaluate_parameters(cfg: Mapping, values: Mapping[str, float], sym) -> dict:
    """Spectral radius at the fixed point for one parameter set (the objective).

    Parameters
    ----------
    cfg : mapping
        Resolved config (the values not in ``values``).
    values : mapping of str to float
        Searched parameters (:data:`PARAMETERS`), scalars.
    sym : bbstudy.analysis.symbolic.SymbolicMap

    Returns
    -------
    dict
        ``spectral_radius``, ``state`` (``A, phi, dt, V``), ``eigenvalues`` (by
        decreasing modulus), ``residual``.

    Raises
    ------
    TrialFailed
        ``invalid_parameters: ...``, ``no_fixed_point: <solver reason> ...`` or
        ``jacobian_failed``.
    """
    from bbstudy.model.contact import contact_modes
    from bbstudy.analysis.eigen import analyse
    from bbstudy.analysis.fixed_point import solve_fixed_points

    p, c = physical_parameters(cfg, values)
    problem = _parameter_problems(cfg, p)[0]
    if problem:
        raise TrialFailed(problem)
    modes = contact_modes(p)
    with np.errstate(all="ignore"):
        x = _newton_unknowns(sym, p, c, modes)
        fp = solve_fixed_points(p, c, guess=x[None], modes=modes) if x is not None else None
        if fp is None or not fp.converged[0]:  # the project's solver from its own guess
            fp = solve_fixed_points(p, c, modes=modes)
    if not fp.converged[0]:
        res = fp.residual[0]
        detail = f" (residual {res:.3g})" if np.isfinite(res) else ""
        raise TrialFailed(f"no_fixed_point: {fp.reason[0]}{detail}")
    a = analyse(sym.jacobian(fp.state, p, c, modes=modes))
    radius = float(a["spectral_radius"][0])
    if not math.isfinite(radius):
        raise TrialFailed("jacobian_failed: the Jacobian at the fixed point is not finite")
    return {"spectral_radius": radius, "state": fp.state[0].copy(), "eigenvalues": a["eigenvalues"][0].copy(),
            "residual": float(fp.residual[0])}


def evaluate_batch(cfg: Mapping, values: Mapping[str, Any], sym) -> pd.DataFrame:
    """The objective for many parameter sets at once (batched solver), for sweeps.

    Parameters
    ----------
    values : mapping
        Arrays of one shape ``(N,)`` (or scalars) for some of :data:`PARAMETERS`.

    Returns
    -------
    DataFrame
        One row per set: every parameter, ``spectral_radius`` (NaN where it failed),
        ``reason`` (``ok`` or as :class:`TrialFailed`).
    """
    from bbstudy.analysis.eigen import analyse
    from bbstudy.analysis.fixed_point import solve_fixed_points

    shape = np.broadcast(*[np.asarray(v) for v in values.values()]).shape if values else ()
    n = int(np.prod(shape)) if shape else 1
    merged = {**default_values(cfg), **{k: np.broadcast_to(np.asarray(v, float), shape).reshape(n) for k, v in values.items()}}
    table = pd.DataFrame({name: np.broadcast_to(np.asarray(merged[name], float), (n,)).copy() for name in PARAMETERS})
    p, c = physical_parameters(cfg, {name: table[name].to_numpy() for name in PARAMETERS})
    problems = _parameter_problems(cfg, p)
    radius = np.full(n, np.nan)
    reason = np.where(problems != "", problems, "ok").astype(object)
    ok = problems == ""
    if ok.any():
        sub = {name: table[name].to_numpy()[ok] for name in PARAMETERS}
        ps, cs = physical_parameters(cfg, sub)
        with np.errstate(all="ignore"):
            fp = _solve_batch(ps, cs)
            a = analyse(sym.jacobian(fp.state, ps, cs))
        r = np.where(fp.converged, a["spectral_radius"], np.nan)
        why = np.where(fp.converged, np.where(np.isfinite(r), "ok", "jacobian_failed"),
                       np.char.add("no_fixed_point: ", fp.reason.astype(str))).astype(object)
        radius[ok] = np.where(np.isfinite(r), r, np.nan)
        reason[ok] = why
    table["spectral_radius"] = radius
    table["reason"] = reason.astype(str)
    return table


def _subset(params, mask):
    """The rows ``mask`` of a batch of ImpactParameters / ControlParameters."""
    return dataclasses.replace(params, **{f.name: (np.asarray(getattr(params, f.name))[mask]
                                                   if np.ndim(getattr(params, f.name)) == 1 else getattr(params, f.name))
                                          for f in dataclasses.fields(params)})


def _solve_batch(p, c, first_pass: int = 10):
    """:func:`bbstudy.analysis.fixed_point.solve_fixed_points` in two passes, same result.

    The batched Newton iterates every row until the slowest converges, and its rows are
    independent (each row's iterates depend on that row only), so ``first_pass``
    iterations for all rows and then the full solve, from the default guess again, for
    the few rows not converged yet give exactly the rows of one full solve, several times
    faster on large batches.
    """
    from bbstudy.analysis.fixed_point import FixedPoints, solve_fixed_points

    fp = solve_fixed_points(p, c, max_iter=first_pass)
    bad = ~fp.converged
    if not bad.any():
        return fp
    again = solve_fixed_points(_subset(p, bad), _subset(c, bad))
    fields = {}
    for f in dataclasses.fields(FixedPoints):
        a = np.array(getattr(fp, f.name), copy=True)
        a[bad] = getattr(again, f.name)
        fields[f.name] = a
    return FixedPoints(**fields)


def make_objective(cfg: Mapping, sym) -> Callable:
    """An Optuna objective: suggests :data:`PARAMETERS` and returns the spectral radius.

    A failed evaluation sets the trial's ``failure_reason`` user attribute and raises
    :class:`TrialFailed`: with ``study.optimize(objective, catch=(TrialFailed,))`` the
    trial is recorded as ``FAIL``; :func:`run_worker` tells ``FAIL`` itself.
    """
    space = search_space(cfg)

    def objective(trial):
        values = {name: trial.suggest_float(name, d.low, d.high, log=d.log) for name, d in space.items()}
        t0 = time.perf_counter()
        try:
            return evaluate_parameters(cfg, values, sym)["spectral_radius"]
        except TrialFailed as exc:
            trial.set_user_attr(FAILURE_ATTR, exc.reason)
            raise
        finally:
            objective.evaluation_seconds += time.perf_counter() - t0

    objective.evaluation_seconds = 0.0  # time in evaluate_parameters only (not the sampler, not the storage)
    return objective


# ------------------------------------------------------------------------- storage


@dataclasses.dataclass(frozen=True)
class StorageSpec:
    """Where a study lives: ``kind`` ``journal`` (a file path) or ``rdb`` (a URL).

    ``str()`` and ``repr()`` mask the URL's password.
    """

    kind: str
    location: str

    def describe(self) -> str:
        """The location with any URL password masked."""
        return mask_url_password(self.location)

    def __str__(self) -> str:
        return self.describe()

    def __repr__(self) -> str:
        return f"StorageSpec(kind={self.kind!r}, location={self.describe()!r})"


def parse_storage(url: str | None, out_dir) -> StorageSpec:
    """The storage of a run: the journal file in ``out_dir`` or the RDB at ``url``.

    Raises
    ------
    StorageError
        A URL that is not ``postgresql://[user[:password]@]host[:port]/database``
        (the message never contains the password).
    """
    if url is None:
        return StorageSpec("journal", str(Path(out_dir) / JOURNAL_FILE))
    from sqlalchemy.engine import make_url

    try:
        parsed = make_url(url)
    except Exception:  # noqa: BLE001 - any parse failure is the same bad input
        raise StorageError("is not a database URL; expected postgresql://user:password@host[:port]/database") from None
    if parsed.drivername not in _RDB_SCHEMES:
        raise StorageError(f"unsupported scheme {parsed.drivername!r}; expected postgresql://user:password@host[:port]/"
                           "database (without --storage, the journal file in --out-dir)")
    if not parsed.database:
        raise StorageError("names no database; expected postgresql://user:password@host[:port]/database")
    return StorageSpec("rdb", url)


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return mask_url_password(f"{type(exc).__name__}: {text[0] if text else ''}".strip())


class _Backend:
    """An opened storage with its claim lock and a fresh trial count."""

    def __init__(self, spec: StorageSpec, name: str):
        import optuna

        self.spec = spec
        self.name = name
        if spec.kind == "journal":
            from optuna.storages.journal import JournalFileBackend

            path = Path(spec.location)
            path.parent.mkdir(parents=True, exist_ok=True)
            self.path = path
            self.storage = optuna.storages.JournalStorage(JournalFileBackend(str(path)))
            self._lock_file = None
        elif spec.kind == "rdb":
            try:
                self.storage = self._open_rdb(spec.location)
            except Exception as exc:  # noqa: BLE001 - connection, authentication, permissions
                raise StorageError(f"cannot open the storage ({_one_line(exc)})") from None
            self._lock_key = int.from_bytes(hashlib.sha256(f"bbstudy-claim:{name}".encode()).digest()[:8],
                                            "big", signed=True)
            self._conn = None
        else:
            raise ValueError(f"storage kind {spec.kind!r}")

    @staticmethod
    def _open_rdb(url):
        """``RDBStorage(url)`` under a database-wide advisory lock.

        Opening an RDBStorage creates Optuna's tables and its version row when they are
        missing; two workers doing that at once on a fresh database collide
        (``duplicate key value violates unique constraint``), so they take turns.
        """
        import optuna
        from sqlalchemy import create_engine, text
        from sqlalchemy.pool import NullPool

        engine = create_engine(url, poolclass=NullPool)
        try:
            with engine.connect() as conn:
                conn.execute(text("SELECT pg_advisory_lock(:k)"), {"k": _INIT_LOCK_KEY})
                conn.commit()
                try:
                    return optuna.storages.RDBStorage(url)
                finally:
                    conn.execute(text("SELECT pg_advisory_unlock(:k)"), {"k": _INIT_LOCK_KEY})
                    conn.commit()
        finally:
            engine.dispose()

    @contextlib.contextmanager
    def claim(self):
        """Exclusive, across processes and machines, for counting and creating a trial."""
        if self.spec.kind == "journal":
            import fcntl

            with open(self.path, "ab") as fh:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
                try:
                    yield
                finally:
                    fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
        else:
            from sqlalchemy import text

            if self._conn is None:
                self._conn = self.storage.engine.connect()
            self._conn.execute(text("SELECT pg_advisory_lock(:k)"), {"k": self._lock_key})
            self._conn.commit()
            try:
                yield
            finally:
                self._conn.execute(text("SELECT pg_advisory_unlock(:k)"), {"k": self._lock_key})
                self._conn.commit()

    def study_id(self) -> int:
        return self.storage.get_study_id_from_name(self.name)

    def n_trials(self, study_id: int, finished_only: bool = False) -> int:
        """Trials of the study in the storage now (all states, or finished only)."""
        from optuna.trial import TrialState

        if self.spec.kind == "rdb":
            from optuna.storages._rdb import models
            from sqlalchemy import func, select

            T = models.TrialModel
            q = select(func.count(T.trial_id)).where(T.study_id == study_id)
            if finished_only:
                q = q.where(T.state.in_([TrialState.COMPLETE, TrialState.FAIL, TrialState.PRUNED]))
            conn = self._conn if self._conn is not None else None
            if conn is None:
                with self.storage.engine.connect() as c:
                    return int(c.execute(q).scalar())
            n = int(conn.execute(q).scalar())
            conn.commit()
            return n
        states = (TrialState.COMPLETE, TrialState.FAIL, TrialState.PRUNED) if finished_only else None
        return len(self.storage.get_all_trials(study_id, deepcopy=False, states=states))

    def close(self):
        if self.spec.kind == "rdb":
            if self._conn is not None:
                self._conn.close()
                self._conn = None
            with contextlib.suppress(Exception):
                self.storage.remove_session()
            with contextlib.suppress(Exception):
                self.storage.engine.dispose()


def open_backend(spec: StorageSpec, name: str) -> _Backend:
    """Open (and for an RDB, connect to and set up) a storage; :class:`StorageError` if not."""
    return _Backend(spec, name)


@contextlib.contextmanager
def optuna_quiet():
    """Optuna's per-trial INFO lines off (our own progress replaces them)."""
    import optuna

    before = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        yield
    finally:
        optuna.logging.set_verbosity(before)


def open_study(cfg: Mapping, backend: _Backend, worker_index: int = 0):
    """Create or load the config's study in a storage, with a worker's sampler."""
    import optuna

    name = study_name(cfg)
    with optuna_quiet():
        study = optuna.create_study(study_name=name, storage=backend.storage,
                                    sampler=make_sampler(cfg, worker_index),
                                    direction=cfg["sensitivity"]["direction"], load_if_exists=True)
    recorded = study.user_attrs.get("bbstudy_study_slice")
    current = study_slice(cfg)
    if recorded is None:
        study.set_user_attr("bbstudy_study_slice", current)
        study.set_user_attr("bbstudy_objective", "spectral radius of the reduced map's symbolic Jacobian at its "
                                                 "fixed point (paper eqs. 13-14, MODEL.md 5)")
    elif recorded != current:
        raise RuntimeError(f"study {name} in {backend.spec} was created for another config slice")
    return study


# -------------------------------------------------------------------------- workers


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


def run_worker(cfg: Mapping, spec: StorageSpec, n_trials: int, *, worker_index: int = 0,
               cache_dir=None, progress: Callable[[str], None] | None = None) -> WorkerReport:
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
    from optuna.trial import TrialState

    from bbstudy.analysis.symbolic import generate

    sym = generate(cache_dir if cache_dir is not None else Path("results") / "symbolic")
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


def run_study(cfg: Mapping, spec: StorageSpec, n_trials: int, *, workers: int = 1, worker_index: int = 0,
              cache_dir=None, progress: Callable[[str], None] | None = None) -> StudyReport:
    """Run the study with ``workers`` local processes (1: in this process).

    With several workers each is a separate process (``spawn``; the storage URL goes to
    it through a pipe, never on a command line) seeded by its index ``worker_index + i``;
    this process prints the progress from the storage.
    """
    import multiprocessing

    from optuna.trial import TrialState

    from bbstudy.analysis.symbolic import generate

    cache_dir = Path(cache_dir) if cache_dir is not None else Path("results") / "symbolic"
    generate(cache_dir)  # once here; the workers load the verified artifact
    name = study_name(cfg)
    backend = open_backend(spec, name)
    t0 = time.perf_counter()
    reports = []
    try:
        open_study(cfg, backend, worker_index)  # created once, before any worker
        sid = backend.study_id()
        if workers == 1:
            reports.append(run_worker(cfg, spec, n_trials, worker_index=worker_index, cache_dir=cache_dir,
                                      progress=progress))
        else:
            ctx = multiprocessing.get_context("spawn")
            queue = ctx.Queue()
            procs = [ctx.Process(target=_worker_main, name=f"bbstudy-sensitivity-worker-{worker_index + i}",
                                 args=(dict(cfg), spec, n_trials, worker_index + i, str(cache_dir), queue))
                     for i in range(workers)]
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
        study_name=name, storage=spec.describe(), n_trials=n_trials, workers=workers, total=len(trials),
        complete=states.count(TrialState.COMPLETE), failed=states.count(TrialState.FAIL),
        running=states.count(TrialState.RUNNING), evaluated=sum(r.evaluated for r in reports),
        seconds=time.perf_counter() - t0, objective_seconds=sum(r.objective_seconds for r in reports),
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
    import optuna

    if isinstance(trials, optuna.Study):
        df = trials.trials_dataframe(attrs=("number", "value", "datetime_start", "datetime_complete", "duration",
                                            "params", "user_attrs", "state"), multi_index=False)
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
    out["failure_reason"] = [None if (r is None or (isinstance(r, float) and math.isnan(r))) else str(r) for r in reasons]
    workers = pd.to_numeric(col(f"user_attrs_{WORKER_ATTR}", np.nan), errors="coerce")
    out["worker"] = workers.astype("Int64")
    out = out.sort_values("number", kind="stable").reset_index(drop=True)

    def iso(series):
        return [None if pd.isna(v) else pd.Timestamp(v).isoformat() for v in series]

    timing = pd.DataFrame({
        "number": col("number").astype("int64"),
        "worker": workers.astype("Int64"),
        "datetime_start": iso(col("datetime_start")),
        "datetime_complete": iso(col("datetime_complete")),
        "duration_seconds": [None if pd.isna(v) else pd.Timedelta(v).total_seconds() for v in col("duration")],
    }).sort_values("number", kind="stable").reset_index(drop=True)
    timing["duration_seconds"] = timing["duration_seconds"].astype("float64")
    return out, timing


def study_from_trials(trials: pd.DataFrame, cfg: Mapping):
    """An in-memory study holding the trials of a :func:`trials_tables` table.

    So that the importances are computed from the cached table alone, exactly as from
    the original study (same parameters, values and states).
    """
    import optuna
    from optuna.trial import TrialState, create_trial

    dists = search_space(cfg)
    with optuna_quiet():
        study = optuna.create_study(storage=optuna.storages.InMemoryStorage(), direction=cfg["sensitivity"]["direction"],
                                    sampler=optuna.samplers.RandomSampler(seed=0))
        frozen = []
        for row in trials.sort_values("number").itertuples(index=False):
            params = {name: float(getattr(row, name)) for name in PARAMETERS}
            if row.state == "COMPLETE":
                frozen.append(create_trial(params=params, distributions=dists, value=float(row.spectral_radius)))
            elif row.state == "FAIL":
                frozen.append(create_trial(params=params, distributions=dists, state=TrialState.FAIL,
                                           user_attrs={FAILURE_ATTR: row.failure_reason}))
            else:
                raise ValueError(f"trial {row.number} is {row.state}: export only a finished study")
        study.add_trials(frozen)
    return study


def evaluators(cfg: Mapping) -> dict:
    """The two importance evaluators, with every setting explicit."""
    import optuna

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return {
            "fanova": optuna.importance.FanovaImportanceEvaluator(seed=fanova_seed(cfg), **FANOVA_SETTINGS),
            "ped_anova": optuna.importance.PedAnovaImportanceEvaluator(**PED_ANOVA_SETTINGS),
        }


def fanova_seed(cfg: Mapping) -> int:
    """``derived_seed(cfg, "sensitivity", "fanova")``: the random forest's seed."""
    return derived_seed(cfg, "sensitivity", "fanova")


def evaluator_settings(cfg: Mapping) -> dict:
    """What :func:`evaluators` uses (recorded in the provenance)."""
    return {"fanova": {"class": "FanovaImportanceEvaluator", "seed": fanova_seed(cfg), **FANOVA_SETTINGS},
            "ped_anova": {"class": "PedAnovaImportanceEvaluator", **PED_ANOVA_SETTINGS}}


def importance_table(trials: pd.DataFrame, cfg: Mapping) -> pd.DataFrame:
    """Parameter importances from both evaluators, side by side.

    Returns
    -------
    DataFrame
        ``evaluator``, ``parameter``, ``importance`` (normalised: sums to 1 per
        evaluator), ``importance_raw`` (the evaluator's own scale: fANOVA's fraction of
        variance, PED-ANOVA's divergence), ``rank`` (1 = most important),
        ``n_complete``. Empty when fewer than 2 trials completed.
    """
    import optuna

    columns = ["evaluator", "parameter", "importance", "importance_raw", "rank", "n_complete"]
    n_complete = int((trials["state"] == "COMPLETE").sum())
    if n_complete < 2:
        return pd.DataFrame({c: pd.Series(dtype=t) for c, t in zip(columns, [str, str, float, float, "int64", "int64"])})
    study = study_from_trials(trials, cfg)
    rows = []
    for name, evaluator in evaluators(cfg).items():
        with warnings.catch_warnings(), optuna_quiet():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            raw = optuna.importance.get_param_importances(study, evaluator=evaluator, params=list(PARAMETERS),
                                                          normalize=False)
        total = float(sum(raw.values()))
        order = sorted(PARAMETERS, key=lambda p: (-raw[p], PARAMETERS.index(p)))
        for param in PARAMETERS:
            rows.append({"evaluator": name, "parameter": param,
                         "importance": float(raw[param]) / total if total > 0 else float("nan"),
                         "importance_raw": float(raw[param]), "rank": order.index(param) + 1,
                         "n_complete": n_complete})
    return pd.DataFrame(rows, columns=columns)


def importance_ratio_table(importances: pd.DataFrame) -> pd.DataFrame:
    """The paper's question as numbers: importance(lambda) / importance(stiffness).

    Returns
    -------
    DataFrame
        Per evaluator: ``importance_gain``, ``importance_arm_stiffness``, ``ratio``
        (``inf`` when the stiffness's importance is 0), ``rank_gain``,
        ``rank_arm_stiffness``, ``n_complete``.
    """
    rows = []
    for name in EVALUATORS:
        sub = importances[importances.evaluator == name].set_index("parameter")
        if sub.empty:
            continue
        g, k = float(sub.loc["gain", "importance"]), float(sub.loc["arm_stiffness", "importance"])
        ratio = g / k if k > 0 else (float("inf") if g > 0 else float("nan"))
        rows.append({"evaluator": name, "importance_gain": g, "importance_arm_stiffness": k, "ratio": ratio,
                     "rank_gain": int(sub.loc["gain", "rank"]), "rank_arm_stiffness": int(sub.loc["arm_stiffness", "rank"]),
                     "n_complete": int(sub["n_complete"].iloc[0])})
    return pd.DataFrame(rows, columns=["evaluator", "importance_gain", "importance_arm_stiffness", "ratio",
                                       "rank_gain", "rank_arm_stiffness", "n_complete"])


def _axis(dist, num):
    return np.geomspace(dist.low, dist.high, num) if dist.log else np.linspace(dist.low, dist.high, num)


def _uniform_samples(cfg, space, n, rng):
    out = {}
    for name in PARAMETERS:  # fixed order: the random stream depends on it
        d = space[name]
        u = rng.random(n)
        out[name] = np.exp(np.log(d.low) + u * (np.log(d.high) - np.log(d.low))) if d.log else d.low + u * (d.high - d.low)
    return out


def _summary(x, values, method, parameter):
    ok = np.isfinite(values)
    v = values[ok]
    return {"method": method, "parameter": parameter, "x": float(x),
            "spectral_radius": float(v.mean()) if v.size else float("nan"),
            "std": float(v.std(ddof=1)) if v.size > 1 else float("nan"),
            "q10": float(np.quantile(v, 0.1)) if v.size else float("nan"),
            "q90": float(np.quantile(v, 0.9)) if v.size else float("nan"),
            "count": int(v.size), "failed": int((~ok).sum())}


def partial_dependence_table(cfg: Mapping, sym, trials: pd.DataFrame | None = None, *, points: int = PD_POINTS,
                             samples: int = PD_SAMPLES, bins: int = PD_BINS,
                             parameters=PD_PARAMETERS) -> pd.DataFrame:
    """Dependence of the spectral radius on lambda and on the stiffness, three ways.

    ``sweep_at_defaults``
        A 1-D sweep over the search range, every other parameter at its config value.
    ``uniform_average``
        At each of the same points, the mean (and 10/90 % quantiles) over ``samples``
        uniform draws of the other parameters from the search space (Friedman's partial
        dependence under the uniform distribution; seeded by
        ``derived_seed(cfg, "sensitivity", "partial_dependence")``, common draws for every
        point).
    ``trial_bins``
        Means over the completed trials in ``bins`` equal bins of the parameter (biased
        towards where the sampler looked).

    Returns
    -------
    DataFrame
        ``method``, ``parameter``, ``x``, ``spectral_radius`` (mean), ``std``, ``q10``,
        ``q90``, ``count`` (values averaged), ``failed`` (points without a value).
    """
    space = search_space(cfg)
    rows = []
    rng = np.random.default_rng(derived_seed(cfg, "sensitivity", "partial_dependence"))
    draws = _uniform_samples(cfg, space, samples, rng)
    for param in parameters:
        xs = _axis(space[param], points)
        sweep = evaluate_batch(cfg, {param: xs}, sym)
        for x, r in zip(xs, sweep.spectral_radius.to_numpy()):
            rows.append(_summary(x, np.array([r]), "sweep_at_defaults", param))
        batch = {k: np.tile(v, points) for k, v in draws.items()}
        batch[param] = np.repeat(xs, samples)
        radius = evaluate_batch(cfg, batch, sym).spectral_radius.to_numpy().reshape(points, samples)
        for x, r in zip(xs, radius):
            rows.append(_summary(x, r, "uniform_average", param))
        if trials is not None and len(trials):
            d = space[param]
            edges = _axis(d, bins + 1)
            centres = np.sqrt(edges[:-1] * edges[1:]) if d.log else 0.5 * (edges[:-1] + edges[1:])
            xv = trials[param].to_numpy(float)
            idx = np.clip(np.searchsorted(edges, xv, side="right") - 1, 0, bins - 1)
            val = np.where(trials["state"].to_numpy() == "COMPLETE", trials["spectral_radius"].to_numpy(float), np.nan)
            for b in range(bins):
                rows.append(_summary(centres[b], val[idx == b], "trial_bins", param))
    return pd.DataFrame(rows, columns=["method", "parameter", "x", "spectral_radius", "std", "q10", "q90", "count",
                                       "failed"])


def dependence_ranges(pd_table: pd.DataFrame) -> pd.DataFrame:
    """Max minus min of the mean spectral radius along each parameter, per method."""
    rows = []
    for (method, param), grp in pd_table.groupby(["method", "parameter"], sort=False):
        v = grp.spectral_radius.to_numpy(float)
        v = v[np.isfinite(v)]
        rows.append({"method": method, "parameter": param, "range": float(v.max() - v.min()) if v.size else float("nan"),
                     "min": float(v.min()) if v.size else float("nan"), "max": float(v.max()) if v.size else float("nan")})
    return pd.DataFrame(rows, columns=["method", "parameter", "range", "min", "max"])


def grid_table(cfg: Mapping, sym, points: int = GRID_POINTS) -> pd.DataFrame:
    """Spectral radius on a lambda x stiffness grid, the other parameters at the defaults."""
    space = search_space(cfg)
    g = _axis(space["gain"], points)
    k = _axis(space["arm_stiffness"], points)
    G, K = np.meshgrid(g, k, indexing="ij")
    return evaluate_batch(cfg, {"gain": G.ravel(), "arm_stiffness": K.ravel()}, sym)


# --------------------------------------------------------------------------- export


def provenance_extra(cfg: Mapping, stage: str, spec: StorageSpec | None = None, **more) -> dict:
    """Provenance entries of a sensitivity table (the storage masked)."""
    extra = {"stage": stage, "study_name": study_name(cfg), "sampler": sampler_settings(cfg),
             "objective_version": OBJECTIVE_VERSION}
    if spec is not None:
        extra["storage"] = spec.describe()
    extra.update(more)
    return extra


def export_tables(cfg: Mapping, trials_list, out_dir, sym, *, spec: StorageSpec | None = None,
                  extra: Mapping | None = None, points: int = PD_POINTS, samples: int = PD_SAMPLES,
                  grid_points: int = GRID_POINTS) -> dict[str, Path]:
    """Write every table of :data:`TABLE_FILES` for a finished study into ``out_dir``."""
    from bbstudy.io.tables import write_table

    out_dir = Path(out_dir)
    paths = {k: out_dir / v for k, v in TABLE_FILES.items()}
    trials, timing = trials_tables(trials_list)
    base = provenance_extra(cfg, "sensitivity", spec, **dict(extra or {}))
    seed = sampler_seed(cfg)
    write_table(trials, paths["trials"], cfg, seed=seed, extra=base)
    write_table(timing, paths["timing"], cfg, seed=seed, extra={**base, "deterministic": False})
    imp = importance_table(trials, cfg)
    ev = {**base, "evaluators": evaluator_settings(cfg)}
    write_table(imp, paths["importances"], cfg, seed=fanova_seed(cfg), extra=ev)
    write_table(importance_ratio_table(imp), paths["ratio"], cfg, seed=fanova_seed(cfg), extra=ev)
    pd_seed = derived_seed(cfg, "sensitivity", "partial_dependence")
    write_table(partial_dependence_table(cfg, sym, trials, points=points, samples=samples), paths["partial_dependence"],
                cfg, seed=pd_seed, extra={**base, "points": points, "samples": samples, "bins": PD_BINS})
    write_table(grid_table(cfg, sym, grid_points), paths["grid"], cfg, extra={**base, "points": grid_points})
    return paths
