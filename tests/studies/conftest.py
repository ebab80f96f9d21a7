"""Shared checks of the Monte Carlo studies' tests."""

import pandas as pd
import pytest

from bbstudy.analysis.success import OUTCOMES


def _first_success_matches(full, highest, first, first_highest):
    """A first-success sweep (``first``, ``first_highest``) against the full sweep of the
    same config: the same highest heights, row for row; every cell with the full sweep's
    verdict; a cell without a success ran every start, with the full sweep's outcomes, and
    one with a success made some of the full sweep's runs, ending at its one success.
    Returns both region tables merged (suffix ``_first``)."""
    pd.testing.assert_frame_equal(first_highest, highest)
    keys = ["ball_mass", "stiffness_level", "replicate", "target_height"]
    both = full.merge(first, on=keys, suffixes=("", "_first"), validate="one_to_one")
    assert len(both) == len(full) == len(first)
    assert (both.success == both.success_first).all()
    assert (first.successes <= 1).all()
    counts = [f"n_{o}" for o in OUTCOMES]
    failed = both[~both.success]
    assert len(failed)
    for c in ["starts", *counts]:
        assert (failed[c] == failed[f"{c}_first"]).all(), c
    won = both[both.success]
    for c in counts:
        assert (won[f"{c}_first"] <= won[c]).all(), c
    assert first.starts.sum() < 0.6 * full.starts.sum()
    assert (won.starts_first > 1).any()  # cells whose first start failed and a later one succeeded
    return both


@pytest.fixture
def first_success_matches():
    """:func:`_first_success_matches`."""
    return _first_success_matches
