"""Eigen-analysis of the reduced map's Jacobian at its fixed points (paper IV.A.1).

Design notes: ``docs/design.md``, section ``bbstudy.analysis.eigen``.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from bbstudy.engines.map import reduced_map
from bbstudy.model.contact import contact_modes, eig_with_inverse

STATE_NAMES = ("A", "phi", "dt", "v_b")
#: under ``racket.flight: persist`` (MODEL 9 item 1), with the deviation at the end of contact
PERSIST_STATE_NAMES = (*STATE_NAMES, "e", "e_rate")

#: eigenvalues with modulus below this are the structural zero
ZERO_TOLERANCE = 1e-12


def reduced_jacobian_fd(state, params, control, modes=None, rel_step=1e-6):
    """Jacobian of :func:`bbstudy.engines.map.reduced_map` by central differences.

    The independent numeric check of the symbolic Jacobian (:mod:`bbstudy.analysis.symbolic`).

    Parameters
    ----------
    state : ndarray, shape (N, 4) or (N, 6) (``persist``)
    rel_step : float
        Step relative to ``max(|x_j|, 1e-2)``; 1e-6 balances truncation (``h^2``) and
        round-off (``eps / h``) errors for this map's scales.

    Returns
    -------
    J : ndarray, shape (N, n, n)
    """
    state = np.atleast_2d(np.asarray(state, float))
    if modes is None:  # once, not in each of the 2 n map calls
        modes = contact_modes(params)
    n = state.shape[-1]
    J = np.empty((*state.shape, n))
    with np.errstate(all="ignore"):  # a failed or overflowing row gives a non-finite column
        for j in range(n):
            h = rel_step * np.maximum(np.abs(state[:, j]), 1e-2)
            xp, xm = state.copy(), state.copy()
            xp[:, j] += h
            xm[:, j] -= h
            J[:, :, j] = (reduced_map(xp, params, control, modes)[0] - reduced_map(xm, params, control, modes)[0]) / (
                2 * h[:, None]
            )
    return J


def eigen_decomposition(J):
    """Eigenvalues with right and left eigenvectors (``L @ R = I``).

    Returns
    -------
    eigenvalues : ndarray, (N, 4) complex
    right : ndarray, (N, 4, 4) complex, columns are eigenvectors
    left : ndarray, (N, 4, 4) complex, rows are left eigenvectors
    """
    J = np.asarray(J, float)
    bad = ~np.isfinite(J).all(axis=(-2, -1))
    Jsafe = np.where(bad[..., None, None], np.eye(J.shape[-1]), J)
    with np.errstate(all="ignore"):
        ev, R, L = eig_with_inverse(Jsafe)
        # a huge (finite) Jacobian can decompose into non-finite parts: that row fails too
        bad |= ~(np.isfinite(ev).all(axis=-1) & np.isfinite(R).all(axis=(-2, -1)) & np.isfinite(L).all(axis=(-2, -1)))
    ev[bad] = np.nan
    return ev, R, L


def participation_factors(right, left):
    """Share of each state variable in each eigenvalue, ``|l_ki r_ik|`` normalised.

    Returns
    -------
    P : ndarray, (N, 4 eigenvalues, 4 states)
        Rows sum to 1.
    """
    with np.errstate(all="ignore"):  # a failed (NaN) or degenerate row stays NaN
        P = np.abs(np.swapaxes(right, -1, -2) * left)  # P[k, i] = |r_ik l_ki|
        return P / P.sum(axis=-1, keepdims=True)


def classify_eigenvalues(ev, imag_tol=1e-9):
    """Label each eigenvalue: ``zero``, ``complex``, ``real``.

    The smallest in modulus is ``zero`` (checked against :data:`ZERO_TOLERANCE` by the
    caller); of the others, those with an imaginary part are ``complex``.

    Returns
    -------
    labels : ndarray of str, (N, 4)
    """
    ev = np.atleast_2d(ev)
    with np.errstate(all="ignore"):  # |ev| of a huge eigenvalue overflows to inf: labelled as usual
        labels = np.where(np.abs(ev.imag) > imag_tol * np.maximum(np.abs(ev), 1e-300), "complex", "real").astype(object)
    idx = np.nanargmin(np.where(np.isfinite(ev), np.abs(ev), np.inf), axis=-1)
    labels[np.arange(ev.shape[0]), idx] = "zero"
    return labels


def follow_branches(eigenvalues, right):
    """Order eigenvalues along a sweep by eigenvector continuity.

    Parameters
    ----------
    eigenvalues : ndarray, (S, 4) complex
        Along the sweep (S steps).
    right : ndarray, (S, 4, 4)
        Right eigenvectors (columns).

    Returns
    -------
    order : ndarray of int, (S, 4)
        ``eigenvalues[s, order[s, b]]`` is branch ``b`` at step ``s``. Branch ``b`` at the
        first step is the ``b``-th eigenvalue by decreasing modulus; later steps assign
        each eigenvector to the branch whose previous eigenvector it is most parallel to
        (largest ``|cos|``, solved as an assignment problem).
    """
    S, n = eigenvalues.shape
    order = np.zeros((S, n), dtype=int)
    prev: np.ndarray | None = None  # the previous step's eigenvectors and eigenvalues, in branch order
    prev_ev: np.ndarray | None = None
    for s in range(S):
        ev, R = eigenvalues[s], right[s]
        if not np.isfinite(ev).all():
            order[s] = order[s - 1] if s else np.arange(n)
            continue
        with np.errstate(all="ignore"):
            Rn = R / np.linalg.norm(R, axis=0, keepdims=True)
            if prev is not None and prev_ev is not None:
                cos = np.abs(prev.conj().T @ Rn)  # [branch, candidate]
                # ties (a conjugate pair shares |cos|) are broken by eigenvalue closeness
                closeness = -np.abs(prev_ev[:, None] - ev[None, :]) * 1e-6
                cost = -(cos + closeness)
        if not np.isfinite(Rn).all():  # degenerate eigenvectors: keep the previous order
            order[s] = order[s - 1] if s else np.arange(n)
            continue
        if prev is None:
            order[s] = np.argsort(-np.abs(ev), kind="stable")
        elif np.isfinite(cost).all():
            rows, cols = linear_sum_assignment(cost)
            order[s, rows] = cols
        else:  # an overflowing distance between eigenvalues: by modulus
            order[s] = np.argsort(-np.abs(ev), kind="stable")
        prev = Rn[:, order[s]]
        prev_ev = ev[order[s]]
    return order


def analyse(J):
    """Everything the eigen tables need, for a batch of Jacobians.

    Returns
    -------
    dict
        ``eigenvalues`` (N, 4) complex sorted by decreasing modulus, ``right``, ``left``,
        ``spectral_radius`` (N,), ``stable`` (N,) bool, ``labels`` (N, 4),
        ``participation`` (N, 4, 4), ``dominant_state`` (N, 4) name of the state with the
        largest participation in each eigenvalue.
    """
    ev, R, L = eigen_decomposition(J)
    with np.errstate(all="ignore"):  # |ev| may overflow to inf for a huge Jacobian: unstable
        order = np.argsort(-np.where(np.isfinite(ev), np.abs(ev), -1.0), axis=-1, kind="stable")
        ev = np.take_along_axis(ev, order, axis=-1)
        R = np.take_along_axis(R, order[:, None, :], axis=-1)
        L = np.take_along_axis(L, order[:, :, None], axis=-2)
        P = participation_factors(R, L)
        radius = np.abs(ev).max(axis=-1)
    return {
        "eigenvalues": ev,
        "right": R,
        "left": L,
        "spectral_radius": radius,
        "stable": radius < 1.0,
        "labels": classify_eigenvalues(ev),
        "participation": P,
        "dominant_state": np.array(STATE_NAMES if ev.shape[-1] == 4 else PERSIST_STATE_NAMES, dtype=object)[
            np.nanargmax(np.nan_to_num(P, nan=-1.0), axis=-1)
        ],
    }
