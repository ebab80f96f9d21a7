"""Every claim's verdict from a run's tables, with the what-if checks (issue 8)."""

from __future__ import annotations

from dataclasses import asdict

import pandas as pd

from bbstudy.claims.verdicts import (
    claim_c1,
    claim_c2,
    claim_c3,
    claim_c4,
    claim_c5,
    claim_c6,
    claim_c7,
    claim_c8,
    claim_c9,
)
from bbstudy.claims.whatifs import what_if_checks


def evaluate_claims(tables, cfg, jacobian=None, cache_dir=None):
    """Every claim's row, from a run's tables.

    Parameters
    ----------
    tables : dict of DataFrame
        ``fig3_differences``, ``phase_plane_fixed_points``, ``eigen_sweep``,
        ``limit_cases``, ``stability_highest``, and when their stages exist
        ``sensitivity_importances``, ``matsuoka_highest``. Missing ones make their claims
        ``not_testable``.
    cfg : dict
        The run's config (thresholds in ``claims``).
    jacobian : callable, optional
        For the what-if checks (``claims.what_if``).
    cache_dir : path-like, optional
        The symbolic artifact's cache root, for the what-if rerun of the Optuna study.

    Returns
    -------
    DataFrame
    """
    th = cfg["claims"]
    wi = what_if_checks(cfg, jacobian, cache_dir) if (th["what_if"] and jacobian is not None) else None
    rows = [
        claim_c1(tables, th),
        claim_c2(tables, th),
        claim_c3(tables, th),
        claim_c4(tables, th, wi),
        claim_c5(tables, th, wi),
        claim_c6(tables, th, wi),
        claim_c7(tables, th, wi),
        claim_c8(tables, th, wi),
        claim_c9(tables, th),
    ]
    return pd.DataFrame([asdict(r) for r in rows])
