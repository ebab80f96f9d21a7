"""Tables derived from the eigen sweep's, pure pandas: a column at the two arm stiffnesses
side by side, and the stiffness ratio of the spectral radius."""

from __future__ import annotations

import pandas as pd

__all__ = ["GRID", "paired_at_stiffnesses", "stiffness_ratio"]

#: the columns that name a point of the eigen grid
GRID = ["ball_mass", "gain", "target_height"]


def paired_at_stiffnesses(sweep: pd.DataFrame, column: str) -> pd.DataFrame:
    """``column`` at K_low and K_high on the converged points of the eigen sweep, side by
    side (columns ``low``, ``high``; a point converged at one stiffness only is left out)."""
    ok = sweep[sweep.converged]
    lo = ok[ok.stiffness_level == "low"].set_index(GRID)[column]
    hi = ok[ok.stiffness_level == "high"].set_index(GRID)[column]
    return pd.concat({"low": lo, "high": hi}, axis=1, join="inner")


def stiffness_ratio(sweep: pd.DataFrame) -> pd.DataFrame:
    """``(rho_high - rho_low) / rho_low`` per converged point of an eigen sweep (NaN kept)."""
    p = paired_at_stiffnesses(sweep, "spectral_radius")
    return ((p.high - p.low) / p.low).rename("ratio").reset_index()
