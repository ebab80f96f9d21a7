"""The success criterion of a bounce sequence (MODEL 7): apexes within tolerance of the target."""

from __future__ import annotations

import numpy as np

from bbstudy.model import status as st

#: outcome of a run that did not fail numerically but missed the target band
OFF_TARGET = "off_target"


OUTCOMES = ("success", OFF_TARGET, *(st.NAMES[c] for c in sorted(st.NAMES) if c != st.OK))


def judge(apex, status, target_height, judged, tolerance):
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
    outcome = np.where(
        final != st.OK,
        np.vectorize(st.name, otypes=[object])(final),
        np.where(worst <= tolerance, "success", OFF_TARGET),
    )
    return outcome.astype(object), np.where(final == st.OK, worst, np.nan)
