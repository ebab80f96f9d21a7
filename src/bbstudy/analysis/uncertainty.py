"""Uncertainty of Monte Carlo results: intervals over replicates and of success fractions."""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import special  # the t and normal quantiles scipy.stats uses, without its 0.5 s import


def replicate_interval(values, confidence: float = 0.95) -> tuple[float, float, float]:
    """Student-t confidence interval of the mean over independent replicates.

    Parameters
    ----------
    values : array_like, (R,)
        One value per replicate (e.g. the highest height [m] of each replicate); NaN and
        infinite entries are ignored (a replicate without a result carries no value).
    confidence : float
        Two-sided confidence level in (0, 1).

    Returns
    -------
    mean, low, high : float
        Mean of the finite values and ``mean -+ t_{(1+c)/2, n-1} s / sqrt(n)`` with ``s``
        the sample standard deviation (ddof 1). With fewer than 2 finite values the spread
        is unknown, so ``low`` and ``high`` are NaN (``mean`` is the single value, or NaN
        when there is none). Equal values give a zero-width interval.
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence {confidence!r} must be in (0, 1)")
    x = np.asarray(values, dtype=float).ravel()
    x = x[np.isfinite(x)]
    n = x.size
    if n == 0:
        return float("nan"), float("nan"), float("nan")
    mean = float(x.mean())
    if n < 2:
        return mean, float("nan"), float("nan")
    half = float(special.stdtrit(n - 1, 0.5 + confidence / 2.0) * x.std(ddof=1) / np.sqrt(n))
    return mean, mean - half, mean + half


def wilson_interval(successes, trials, confidence: float = 0.95):
    """Wilson score interval of a binomial proportion (element-wise).

    Chosen over the normal (Wald) interval because success fractions here are often 0 or 1,
    where Wald collapses to a zero-width interval; Wilson stays inside [0, 1].

    Parameters
    ----------
    successes, trials : array_like of int
        Counts; ``trials == 0`` gives NaN bounds.
    confidence : float
        Two-sided level in (0, 1).

    Returns
    -------
    low, high : ndarray
        Bounds of the proportion [1].
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence {confidence!r} must be in (0, 1)")
    k = np.asarray(successes, dtype=float)
    n = np.asarray(trials, dtype=float)
    z = float(special.ndtri(0.5 + confidence / 2.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / n
        denom = 1.0 + z**2 / n
        centre = (p + z**2 / (2.0 * n)) / denom
        half = z * np.sqrt(p * (1.0 - p) / n + z**2 / (4.0 * n**2)) / denom
    # exact ends: centre - half is 0 at k = 0 (and centre + half 1 at k = n) up to round-off
    low = np.where(k <= 0, 0.0, np.clip(centre - half, 0.0, 1.0))
    high = np.where(k >= n, 1.0, np.clip(centre + half, 0.0, 1.0))
    return np.where(n > 0, low, np.nan), np.where(n > 0, high, np.nan)


def highest_summary(highest, confidence=0.95):
    """Mean highest height over replicates with its Student-t interval
    (:func:`replicate_interval`), per ball mass, stiffness
    level and definition; ``censored_replicates`` counts replicates at the grid top."""
    rows = []
    for (m, level, definition), g in highest.groupby(["ball_mass", "stiffness_level", "definition"], sort=True):
        mean, low, high = replicate_interval(g.highest_height.to_numpy(float), confidence)
        rows.append(
            {
                "ball_mass": m,
                "stiffness_level": level,
                "definition": definition,
                "stiffness": g.stiffness.iloc[0],
                "replicates": len(g),
                "highest_height_mean": mean,
                "highest_height_low": low,
                "highest_height_high": high,
                "censored_replicates": int(g.censored.sum()),
            }
        )
    return pd.DataFrame(rows)
