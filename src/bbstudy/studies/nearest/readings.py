"""The nearest sets as readings: a row of ``nearest/nearest.parquet`` as a reading's
``{dotted key: value}`` overrides, for the readings stage to judge with every claim
(the Monte Carlo ones included)."""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the Snakefile reads PREFIX at parse time: no pandas for it
    import pandas as pd

__all__ = ["PREFIX", "nearest_reading", "nearest_reading_name", "nearest_readings"]

#: the name of a target's reading: ``nearest_<target>`` in lower case (``nearest_c5``,
#: ``nearest_all``, ``nearest_c5_c6``)
PREFIX = "nearest_"


def nearest_reading_name(target: str) -> str:
    """The reading name of a target (a valid ``readings`` name: lower case, digits, _)."""
    return PREFIX + re.sub(r"[^a-z0-9]+", "_", str(target).lower()).strip("_")


def nearest_reading(row: Mapping[str, Any] | pd.Series) -> dict[str, object]:
    """The dotted config overrides of one row of the nearest table (its ``overrides``
    column, JSON): the dimensions its set changes and the eigen-grid axes that follow
    them, ready for ``readings.<name>`` (numbers, strings and lists only)."""
    value = row["overrides"]
    overrides = json.loads(value) if isinstance(value, str) else dict(value)
    if not isinstance(overrides, dict):
        raise TypeError(f"overrides of target {row.get('target')!r} is not a mapping: {value!r}")
    return {str(k): v for k, v in overrides.items()}


def nearest_readings(table: pd.DataFrame) -> dict[str, dict[str, object]]:
    """The readings the nearest sets make (:func:`nearest_reading_name` -> overrides), in
    the table's order: every target a set reproduces by changing the configured model
    (a target the configured model reproduces needs no reading: the main claims judge
    it; a target none reproduces holds the best margin reached, not an answer)."""
    rows = table[table.reproduced.astype(bool) & (table.model_distance > 0)]
    return {nearest_reading_name(r["target"]): nearest_reading(r) for _, r in rows.iterrows()}
