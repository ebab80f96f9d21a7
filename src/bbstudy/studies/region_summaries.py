"""What the merge and comparison stages compute from Monte Carlo region tables: the
replicates of a config, the highest reachable heights, the success fractions, the two
racket models compared, and whether the Floquet multipliers predict the Matsuoka region.

numpy and pandas only (with scipy's special functions for the intervals): the jobs that
merge shards and join tables import this module, not the simulations of
:mod:`bbstudy.studies.montecarlo` and :mod:`bbstudy.studies.floquet` (numba, sympy,
scipy's integrators), which import what they use of it.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from bbstudy.analysis.uncertainty import wilson_interval


def replicates(cfg):
    """Number of Monte Carlo replicates of the random starts (``uncertainty.replicates``)."""
    return int(cfg["uncertainty"]["replicates"])


#: the two definitions of the highest reachable height
DEFINITIONS = ("paper", "robust")


def _tops(h, ok):
    """Definition -> (heights counted, highest height or NaN) of sorted heights ``h``
    with their outcomes ``ok`` (:func:`highest_heights`)."""
    if not ok.any():
        return {"paper": (0, np.nan), "robust": (0, np.nan)}
    # the band: from the first success up to the height below the next failure
    first = int(np.argmax(ok))
    band = int(np.argmin(ok[first:])) if not ok[first:].all() else ok.size - first
    return {"paper": (int(ok.sum()), float(h[ok].max())), "robust": (band, float(h[first + band - 1]))}


def highest_heights(region, grid_top=None):
    """Highest reachable target height per ball mass, stiffness level, definition and replicate.

    Definitions (column ``definition``):

    ``paper``
        the highest height where at least one start of the replicate succeeds (the paper's
        Fig. 7/8; isolated successes above a failed band count);
    ``robust``
        the top of the contiguous band of successful heights that starts at the lowest
        successful height (NaN if none succeeds): isolated successes above a failed height
        do not count. The band starts where the system first succeeds, not at the grid's
        lowest height, because a loop may be unable to bounce very low (the Matsuoka arm
        at 0.1 m) and still hold a band above it.

    ``censored`` is True when that height is the top of the height grid: the true limit
    lies above the grid and the value is only a lower bound.

    ``highest_in_grid`` and ``censored_in_grid`` are the same within the configured grid
    (heights up to ``grid_top`` [m]; None: every height of the region), whatever the
    extension above it found: the paper's height range, where the claims are judged.

    Returns
    -------
    DataFrame
        ``ball_mass, stiffness_level, definition, replicate, stiffness, highest_height``
        [m] (NaN if none), ``heights_succeeded`` (paper: heights with a success; robust:
        heights in the band), ``heights_tried``, ``censored``, ``highest_in_grid`` [m],
        ``lowest_in_grid`` [m] (the grid's lowest height), ``censored_in_grid``.
    """
    rows = []
    keys = ["ball_mass", "stiffness_level", "replicate"]
    for (m, level, r), group in region.groupby(keys, sort=True):
        g = group.sort_values("target_height", kind="stable")
        h = g.target_height.to_numpy(float)
        ok = g.success.to_numpy(bool)
        inside = h <= (h.max() if grid_top is None else grid_top + 1e-9)
        every, grid = _tops(h, ok), _tops(h[inside], ok[inside])
        for definition in DEFINITIONS:
            (n, top), (_, top_in) = every[definition], grid[definition]
            rows.append(
                {
                    "ball_mass": m,
                    "stiffness_level": level,
                    "definition": definition,
                    "replicate": int(r),
                    "stiffness": g.stiffness.iloc[0],
                    "highest_height": top,
                    "heights_succeeded": n,
                    "heights_tried": len(g),
                    "censored": bool(np.isfinite(top) and top >= h.max()),
                    "highest_in_grid": top_in,
                    "lowest_in_grid": float(h[inside].min()) if inside.any() else np.nan,
                    "censored_in_grid": bool(inside.any() and np.isfinite(top_in) and top_in >= h[inside].max()),
                }
            )
    out = pd.DataFrame(rows)
    out = out.sort_values(["ball_mass", "stiffness_level", "definition", "replicate"], kind="stable")
    return out.reset_index(drop=True)


def success_fractions(region, confidence=0.95):
    """Share of starts that succeed per (ball_mass, stiffness_level, target_height), pooled
    over the replicates, with its Wilson interval (:func:`bbstudy.analysis.uncertainty.wilson_interval`).

    Returns
    -------
    DataFrame
        ``ball_mass, stiffness_level, target_height, stiffness, replicates, starts,
        successes, success_fraction, success_fraction_low, success_fraction_high``.
    """
    keys = ["ball_mass", "stiffness_level", "target_height"]
    out = (
        region.groupby(keys, sort=True)
        .agg(
            stiffness=("stiffness", "first"),
            replicates=("replicate", "nunique"),
            starts=("starts", "sum"),
            successes=("successes", "sum"),
        )
        .reset_index()
    )
    out["success_fraction"] = out.successes / out.starts
    low, high = wilson_interval(out.successes.to_numpy(), out.starts.to_numpy(), confidence)
    out["success_fraction_low"], out["success_fraction_high"] = low, high
    return out


def _paper_means(highest):
    """The paper definition's highest height, mean over replicates; censored if any replicate is."""
    paper = highest[highest.definition == "paper"]
    return (
        paper.groupby(["ball_mass", "stiffness_level"], sort=True)
        .agg(highest_height=("highest_height", "mean"), censored=("censored", "any"))
        .reset_index()
    )


def compare_regions(matsuoka, simplified):
    """Per ball mass and stiffness level: highest height of both models and the K_high gain.

    Both tables are :func:`highest_heights` tables; the paper definition is compared, as
    the mean over replicates (``top_*``: any replicate censored).

    Returns one row per (ball_mass, model) with ``highest_matsuoka``, ``highest_simplified``
    [m], and a summary DataFrame with the mean high-minus-low difference of each model
    (the paper: about +10 cm Matsuoka, more than +30 cm simplified).
    """
    keys = ["ball_mass", "stiffness_level"]
    a = _paper_means(matsuoka).rename(columns={"highest_height": "highest_matsuoka", "censored": "top_matsuoka"})
    b = _paper_means(simplified[simplified.stiffness_level.isin(["low", "high"])]).rename(
        columns={"highest_height": "highest_simplified", "censored": "top_simplified"}
    )
    for df in (a, b):
        df["ball_mass"] = df["ball_mass"].round(12)
    joined = a.merge(b, on=keys, how="outer").sort_values(keys, kind="stable").reset_index(drop=True)
    rows = []
    for name, col in (("matsuoka", "highest_matsuoka"), ("simplified", "highest_simplified")):
        # pivot, not pivot_table: a reshape that keeps the NaN masses and fails on duplicates, no aggregation
        piv = joined.pivot(index="ball_mass", columns="stiffness_level", values=col)  # noqa: PD010  # see above
        if {"low", "high"} <= set(piv.columns):
            d = (piv["high"] - piv["low"]).to_numpy(float)
            rows.append(
                {
                    "system": name,
                    "masses": int(np.isfinite(d).sum()),
                    "mean_high_minus_low": float(np.nanmean(d)) if np.isfinite(d).any() else np.nan,
                    "masses_high_higher": int((d > 0).sum()),
                    "masses_equal": int((d == 0).sum()),
                    "masses_low_higher": int((d < 0).sum()),
                    "mean_highest_low": float(np.nanmean(piv["low"])),
                    "mean_highest_high": float(np.nanmean(piv["high"])),
                }
            )
    return joined, pd.DataFrame(rows)


def floquet_against_monte_carlo(summary, region):
    """Do the multipliers predict the Monte Carlo region (Fig. 7)?

    For each Floquet row (stiffness level, target height), the Monte Carlo result of the
    Matsuoka region at the grid ball mass nearest the Floquet ball mass and the grid
    target height nearest the Floquet one, the starts of every replicate pooled:
    ``mc_success`` is True when at least one random start succeeded there. The orbit
    "predicts" the region when it exists and is stable exactly where the Monte Carlo
    finds success (``agree``).

    Parameters
    ----------
    summary : DataFrame
        :func:`bbstudy.studies.floquet.floquet_table`'s summary.
    region : DataFrame
        :func:`bbstudy.studies.montecarlo.stability_region`'s region table.

    Returns
    -------
    DataFrame
        One row per Floquet row, with ``mc_ball_mass``, ``mc_target_height``,
        ``mc_successes``, ``mc_starts``, ``mc_success``, ``floquet_stable`` and ``agree``.
    """
    rows = []
    masses = np.unique(region.ball_mass.to_numpy(float))
    for _, r in summary.iterrows():
        m = masses[np.argmin(np.abs(masses - r.ball_mass))]
        g = region[(region.ball_mass == m) & (region.stiffness_level == r.stiffness_level)]
        hs = g.target_height.to_numpy(float)
        h = hs[int(np.argmin(np.abs(hs - r.target_height)))]
        # every replicate's starts at that height, pooled
        near = g[g.target_height == h][["successes", "starts"]].sum()
        stable = bool(r.found and r.stable)
        rows.append(
            {
                "stiffness_level": r.stiffness_level,
                "stiffness": r.stiffness,
                "target_height": r.target_height,
                "found": bool(r.found),
                "spectral_radius": r.spectral_radius,
                "floquet_stable": stable,
                "mc_ball_mass": float(m),
                "mc_target_height": float(h),
                "mc_successes": int(near.successes),
                "mc_starts": int(near.starts),
                "mc_success": bool(near.successes > 0),
                "agree": stable == bool(near.successes > 0),
            }
        )
    return pd.DataFrame(rows)
