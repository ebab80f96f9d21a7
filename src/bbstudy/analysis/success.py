"""The success criterion of a bounce sequence (MODEL 7): apexes within tolerance of the target."""

from __future__ import annotations

import numpy as np

from bbstudy.model import status as st

#: outcome of a run that did not fail numerically but missed the target band
OFF_TARGET = "off_target"


OUTCOMES = ("success", OFF_TARGET, *(st.NAMES[c] for c in sorted(st.NAMES) if c != st.OK))


def judge(apex, status, target_height, judged, tolerance, settled=None):
    """Outcome of each run (MODEL.md 7).

    Parameters
    ----------
    apex, status : ndarray, (N, K)
        Per-bounce apex [m] and status codes.
    target_height : float or ndarray (N,)
    judged : int
        Number of final bounces judged.
    tolerance : float
        [m].
    settled : ndarray (N,), optional
        [m] Runs stopped early (``bbstudy.engines.fast.simulate_fast``'s ``settle``): a
        finite value bounds every apex after the stop, within ``tolerance`` of the target;
        NaN for a run simulated to the end. A settled run succeeds; its worst error is the
        larger of that bound and the judged errors before the stop.

    Returns
    -------
    outcome : ndarray of str, (N,)
        ``success``, ``off_target`` or the status name of the numerical failure.
    worst_error : ndarray, (N,)
        Largest ``|h_a - h_p|`` over the judged bounces [m] (NaN if failed).
    """
    final = status[:, -1]
    err = np.abs(apex[:, -judged:] - np.asarray(target_height, float).reshape(-1, 1))
    worst = err.max(axis=1)
    if settled is not None:
        early = np.isfinite(settled)
        before = np.where(np.isnan(err), -np.inf, err).max(axis=1)  # the judged apexes before the stop
        worst = np.where(early, np.maximum(settled, before), worst)
    outcome = np.where(
        final != st.OK,
        np.vectorize(st.name, otypes=[object])(final),
        np.where(worst <= tolerance, "success", OFF_TARGET),
    )
    return outcome.astype(object), np.where(final == st.OK, worst, np.nan)
