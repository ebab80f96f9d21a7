"""Every claim's verdict from a run's tables, by the declared specs."""

from __future__ import annotations

from collections.abc import Callable, Mapping

import pandas as pd

from bbstudy.analysis.uncertainty import replicate_interval
from bbstudy.claims.rules import REPRODUCED, judge
from bbstudy.claims.specs import CLAIMS

#: the columns of the claims table, in order
COLUMNS = (
    "claim",
    "section",
    "statement",
    "metric",
    "value",
    "interval_low",
    "interval_high",
    "verdict",
    "rule",
    "thresholds",
    "reason",
    "source",
    "what_if",
)


def replicate_interval_of(cfg: Mapping) -> Callable:
    """The interval over Monte Carlo replicates at the run's ``uncertainty.confidence``
    (:func:`bbstudy.analysis.uncertainty.replicate_interval`)."""
    confidence = cfg["uncertainty"]["confidence"]
    return lambda values: replicate_interval(values, confidence)


def evaluate_claims(
    tables: Mapping[str, pd.DataFrame],
    cfg: Mapping,
    what_ifs: pd.DataFrame | None = None,
    interval: Callable | None = None,
) -> pd.DataFrame:
    """Every claim's row, from a run's tables.

    Parameters
    ----------
    tables : dict of DataFrame
        By their name in :data:`bbstudy.io.paths.OUTPUTS`; a missing one makes the
        checks that read it ``not_testable``.
    cfg : dict
        The run's config (thresholds in ``claims``).
    what_ifs : DataFrame, optional
        ``claim, what_if`` of the ``claims_what_ifs`` stage, shown for the claims
        that are not reproduced.
    interval : callable, optional
        ``values -> (mean, low, high)`` over replicates; default
        :func:`replicate_interval_of` the config.

    Returns
    -------
    DataFrame
        One row per claim of :data:`bbstudy.claims.specs.CLAIMS`, columns :data:`COLUMNS`.
    """
    th = cfg["claims"]
    interval = replicate_interval_of(cfg) if interval is None else interval
    texts = {} if what_ifs is None else dict(zip(what_ifs.claim, what_ifs.what_if, strict=True))
    rows = []
    for spec in CLAIMS:
        row = judge(spec, tables, th, interval)
        if row["verdict"] != REPRODUCED and spec.what_if in texts:
            row["what_if"] = texts[spec.what_if]
        rows.append(row)
    return pd.DataFrame(rows, columns=list(COLUMNS))
