"""Dependence of the spectral radius on lambda and on the arm stiffness: partial
dependence three ways, and a lambda x stiffness grid at the config defaults.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from bbstudy.config import derived_seed
from bbstudy.studies.sensitivity.objective import evaluate_batch
from bbstudy.studies.sensitivity.space import PARAMETERS, PD_PARAMETERS, search_space

PD_POINTS = 41  #: grid points of the 1-D sweeps
PD_SAMPLES = 200  #: uniform samples of the other parameters per grid point
PD_BINS = 10  #: bins of the trial means
GRID_POINTS = 41  #: lambda x stiffness grid, per axis


def _axis(dist, num):
    return np.geomspace(dist.low, dist.high, num) if dist.log else np.linspace(dist.low, dist.high, num)


def uniform_samples(cfg, space, n, rng):
    """``n`` uniform draws of every searched parameter (log-uniform on a ``log`` axis).

    Returns
    -------
    dict of str to ndarray, shape (n,)
        Drawn from ``rng`` in :data:`PARAMETERS` order (the random stream depends on it).
    """
    out = {}
    for name in PARAMETERS:  # fixed order: the random stream depends on it
        d = space[name]
        u = rng.random(n)
        out[name] = (
            np.exp(np.log(d.low) + u * (np.log(d.high) - np.log(d.low))) if d.log else d.low + u * (d.high - d.low)
        )
    return out


def _summary(x, values, method, parameter):
    ok = np.isfinite(values)
    v = values[ok]
    return {
        "method": method,
        "parameter": parameter,
        "x": float(x),
        "spectral_radius": float(v.mean()) if v.size else float("nan"),
        "std": float(v.std(ddof=1)) if v.size > 1 else float("nan"),
        "q10": float(np.quantile(v, 0.1)) if v.size else float("nan"),
        "q90": float(np.quantile(v, 0.9)) if v.size else float("nan"),
        "count": int(v.size),
        "failed": int((~ok).sum()),
    }


def partial_dependence_table(
    cfg: Mapping,
    sym,
    trials: pd.DataFrame | None = None,
    *,
    points: int = PD_POINTS,
    samples: int = PD_SAMPLES,
    bins: int = PD_BINS,
    parameters=PD_PARAMETERS,
) -> pd.DataFrame:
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
        Means over the completed trials (of every study in ``trials``) in ``bins`` equal
        bins of the parameter (biased towards where the samplers looked).

    Returns
    -------
    DataFrame
        ``method``, ``parameter``, ``x``, ``spectral_radius`` (mean), ``std``, ``q10``,
        ``q90``, ``count`` (values averaged), ``failed`` (points without a value).
    """
    space = search_space(cfg)
    rows = []
    rng = np.random.default_rng(derived_seed(cfg, "sensitivity", "partial_dependence"))
    draws = uniform_samples(cfg, space, samples, rng)
    for param in parameters:
        xs = _axis(space[param], points)
        sweep = evaluate_batch(cfg, {param: xs}, sym)
        for x, r in zip(xs, sweep.spectral_radius.to_numpy(), strict=True):
            rows.append(_summary(x, np.array([r]), "sweep_at_defaults", param))
        batch = {k: np.tile(v, points) for k, v in draws.items()}
        batch[param] = np.repeat(xs, samples)
        radius = evaluate_batch(cfg, batch, sym).spectral_radius.to_numpy().reshape(points, samples)
        for x, r in zip(xs, radius, strict=True):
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
    return pd.DataFrame(
        rows, columns=["method", "parameter", "x", "spectral_radius", "std", "q10", "q90", "count", "failed"]
    )


def dependence_ranges(pd_table: pd.DataFrame) -> pd.DataFrame:
    """Max minus min of the mean spectral radius along each parameter, per method."""
    rows = []
    for (method, param), grp in pd_table.groupby(["method", "parameter"], sort=False):
        v = grp.spectral_radius.to_numpy(float)
        v = v[np.isfinite(v)]
        rows.append(
            {
                "method": method,
                "parameter": param,
                "range": float(v.max() - v.min()) if v.size else float("nan"),
                "min": float(v.min()) if v.size else float("nan"),
                "max": float(v.max()) if v.size else float("nan"),
            }
        )
    return pd.DataFrame(rows, columns=["method", "parameter", "range", "min", "max"])


def grid_table(cfg: Mapping, sym, points: int = GRID_POINTS) -> pd.DataFrame:
    """Spectral radius on a lambda x stiffness grid, the other parameters at the defaults."""
    space = search_space(cfg)
    g = _axis(space["gain"], points)
    k = _axis(space["arm_stiffness"], points)
    G, K = np.meshgrid(g, k, indexing="ij")
    return evaluate_batch(cfg, {"gain": G.ravel(), "arm_stiffness": K.ravel()}, sym)
