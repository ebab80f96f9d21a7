"""The objective of the sensitivity study: the spectral radius of the reduced map's
Jacobian, eq. (13), at its fixed point, eq. (14) corrected (MODEL.md 5).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from bbstudy.analysis.eigen import analyse
from bbstudy.analysis.fixed_point import solve_fixed_points, solve_fixed_points_two_pass, symbolic_newton
from bbstudy.model.contact import contact_modes
from bbstudy.studies.sensitivity.space import (
    PARAMETERS,
    default_values,
    parameter_problems,
    physical_parameters,
    search_space,
)

#: user attribute of a FAIL trial: why (``category: detail``)
FAILURE_ATTR = "failure_reason"


class TrialFailed(Exception):
    """A trial without a value: invalid parameters or no fixed point (``reason``)."""

    def __init__(self, reason: str):
        self.reason = str(reason)
        super().__init__(self.reason)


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
    p, c = physical_parameters(cfg, values)
    problem = parameter_problems(cfg, p)[0]
    if problem:
        raise TrialFailed(problem)
    modes = contact_modes(p)
    with np.errstate(all="ignore"):
        x = symbolic_newton(sym, p, c, modes)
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
    return {
        "spectral_radius": radius,
        "state": fp.state[0].copy(),
        "eigenvalues": a["eigenvalues"][0].copy(),
        "residual": float(fp.residual[0]),
    }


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
    shape = np.broadcast(*[np.asarray(v) for v in values.values()]).shape if values else ()
    n = int(np.prod(shape)) if shape else 1
    merged = {
        **default_values(cfg),
        **{k: np.broadcast_to(np.asarray(v, float), shape).reshape(n) for k, v in values.items()},
    }
    table = pd.DataFrame({name: np.broadcast_to(np.asarray(merged[name], float), (n,)).copy() for name in PARAMETERS})
    p, _c = physical_parameters(cfg, {name: table[name].to_numpy() for name in PARAMETERS})
    problems = parameter_problems(cfg, p)
    radius = np.full(n, np.nan)
    reason = np.where(problems != "", problems, "ok").astype(object)
    ok = problems == ""
    if ok.any():
        sub = {name: table[name].to_numpy()[ok] for name in PARAMETERS}
        ps, cs = physical_parameters(cfg, sub)
        with np.errstate(all="ignore"):
            fp = solve_fixed_points_two_pass(ps, cs)
            a = analyse(sym.jacobian(fp.state, ps, cs))
        r = np.where(fp.converged, a["spectral_radius"], np.nan)
        why = np.where(
            fp.converged,
            np.where(np.isfinite(r), "ok", "jacobian_failed"),
            np.char.add("no_fixed_point: ", fp.reason.astype(str)),
        ).astype(object)
        radius[ok] = np.where(np.isfinite(r), r, np.nan)
        reason[ok] = why
    table["spectral_radius"] = radius
    table["reason"] = reason.astype(str)
    return table


class Objective:
    """An Optuna objective (a callable of the trial) that keeps ``evaluation_seconds``:
    the time spent in :func:`evaluate_parameters` only (not the sampler, not the storage)."""

    def __init__(self, cfg: Mapping, sym: Any):
        self.cfg, self.sym = cfg, sym
        self.space = search_space(cfg)
        self.evaluation_seconds = 0.0

    def __call__(self, trial: Any) -> float:
        values = {name: trial.suggest_float(name, d.low, d.high, log=d.log) for name, d in self.space.items()}
        t0 = time.perf_counter()
        try:
            return evaluate_parameters(self.cfg, values, self.sym)["spectral_radius"]
        except TrialFailed as exc:
            trial.set_user_attr(FAILURE_ATTR, exc.reason)
            raise
        finally:
            self.evaluation_seconds += time.perf_counter() - t0


def make_objective(cfg: Mapping, sym: Any) -> Objective:
    """An Optuna objective: suggests :data:`PARAMETERS` and returns the spectral radius.

    A failed evaluation sets the trial's ``failure_reason`` user attribute and raises
    :class:`TrialFailed`: with ``study.optimize(objective, catch=(TrialFailed,))`` the
    trial is recorded as ``FAIL``; :func:`~bbstudy.studies.sensitivity.workers.run_worker` tells ``FAIL`` itself.
    """
    return Objective(cfg, sym)
