"""Fixed points of the reduced map (paper eq. 14 corrected, MODEL.md 5), batched.

At a fixed point the apex is the target, so eq. (14) fixes ``A`` and ``dt`` from
``(phi, V)``::

    A  = (h_p - V^2/(2 g) - r) / sin(phi)
    dt = (V + sqrt(V^2 + 2 g A sin(phi))) / g

and the search is two equations in two unknowns: ``phi_{k+1} = phi``,
``v_b(k+1) = V``. (``A_{k+1} = A`` then holds by construction, and ``dt_{k+1} = dt``
follows from the other three.) Note the fixed point does not depend on the gain
``lambda``: only its stability does.

The solver is a damped Newton iteration vectorised over many parameter sets, with
continuation: :func:`solve_along` walks a grid axis and starts each point from its
neighbour's solution, so whole grids solve without hand-tuned guesses. A point where
Newton fails is returned with a reason, never dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bbstudy.model import status as st
from bbstudy.model.contact import contact_modes
from bbstudy.engines.map import reduced_map

#: the residual every fixed point must reach, in every map coordinate
RESIDUAL_TOLERANCE = 1e-12


def state_from_unknowns(phi, V, params, control):
    """Reduced state ``(A, phi, dt, V)`` from the unknowns, eq. (14) corrected.

    Returns
    -------
    state : ndarray, shape (..., 4)
    """
    g, r = params.gravity, params.ball_radius
    A = (control.target_height - V * V / (2.0 * g) - r) / np.sin(phi)
    with np.errstate(invalid="ignore"):
        dt = (V + np.sqrt(V * V + 2.0 * g * A * np.sin(phi))) / g
    return np.stack(np.broadcast_arrays(A, phi, dt, V), axis=-1)


def _max_abs(F):
    """Largest absolute coordinate per row (NaN rows give NaN, without warnings)."""
    return np.abs(F).max(axis=-1)


def _residual(x, params, control, modes):
    state = state_from_unknowns(x[..., 0], x[..., 1], params, control)
    nxt, code = reduced_map(state, params, control, modes)
    return nxt - state, code, state


@dataclass(frozen=True)
class FixedPoints:
    """Fixed points of a batch of parameter sets (arrays of shape ``(N,)`` / ``(N, 4)``).

    Attributes
    ----------
    state : ndarray, (N, 4)
        ``(A [m], phi [rad], dt [s], V [m/s])``; NaN where not found.
    residual : ndarray, (N,)
        ``max |f(C) - C|`` over the four coordinates.
    converged : ndarray of bool
        Residual at most :data:`RESIDUAL_TOLERANCE`.
    reason : ndarray of str
        ``ok`` or why no fixed point was found.
    iterations : ndarray of int
    """

    state: np.ndarray
    residual: np.ndarray
    converged: np.ndarray
    reason: np.ndarray
    iterations: np.ndarray


def initial_guess(params, control, shape):
    """A physical guess for ``(phi, V)``.

    The racket amplitude of the restitution model with ``alpha = 0.75``
    (:func:`bbstudy.model.restitution.closed_loop_fixed_point`), the ball leaving at phase 0.17
    with the speed that takes it from there to ``h_p``.
    """
    g, r = params.gravity, params.ball_radius
    h = np.maximum(control.target_height - r, 1e-3)
    V0 = np.sqrt(2.0 * g * h)
    A0 = (1 - 0.75) / (1 + 0.75) * V0 * V0 / (np.pi * g)
    phi = 0.17
    V = np.sqrt(2.0 * g * np.maximum(h - A0 * np.sin(phi), 1e-4))
    return np.stack(np.broadcast_arrays(np.full(shape, phi), V * np.ones(shape)), axis=-1)


def solve_fixed_points(params, control, guess=None, max_iter=60, modes=None):
    """Damped Newton on ``(phi, V)`` for ``N`` parameter sets at once.

    Parameters
    ----------
    params : ImpactParameters
        Fields scalar or of shape ``(N,)``.
    control : ControlParameters
        Fields scalar or of shape ``(N,)``.
    guess : ndarray, shape (N, 2), optional
        Starting ``(phi, V)``; :func:`initial_guess` when omitted.
    max_iter : int

    Returns
    -------
    FixedPoints
    """
    shape = np.broadcast(*(np.asarray(v) for v in (params.ball_mass, params.arm_stiffness, params.contact_time,
                                                     control.gain, control.target_height))).shape
    N = int(np.prod(shape)) if shape else 1
    if guess is None:
        guess = initial_guess(params, control, shape or (1,))
    x = np.array(guess, float).reshape(N, 2)
    modes = modes if modes is not None else contact_modes(params)
    iters = np.zeros(N, dtype=int)
    active = np.isfinite(x).all(axis=1)
    for it in range(max_iter):
        F, code, _ = _residual(x, params, control, modes)
        res = np.where(code == st.OK, _max_abs(F), np.inf)
        active &= ~(res <= RESIDUAL_TOLERANCE * 0.1)
        if not active.any():
            break
        iters[active] = it + 1
        # Jacobian of the two equations (phi' - phi, V' - V) by central differences;
        # the step is relative so it suits both unknowns' scales.
        J = np.empty((N, 2, 2))
        for j in range(2):
            h = 1e-7 * np.maximum(np.abs(x[:, j]), 1e-3)
            xp, xm = x.copy(), x.copy()
            xp[:, j] += h
            xm[:, j] -= h
            Fp = _residual(xp, params, control, modes)[0][:, [1, 3]]
            Fm = _residual(xm, params, control, modes)[0][:, [1, 3]]
            J[:, :, j] = (Fp - Fm) / (2 * h[:, None])
        rhs = F[:, [1, 3]]
        with np.errstate(all="ignore"):
            ok = active & np.isfinite(J).all(axis=(1, 2)) & np.isfinite(rhs).all(axis=1) & (np.abs(np.linalg.det(np.where(np.isfinite(J), J, 0.0))) > 0)
            step = np.zeros_like(x)
            if ok.any():
                step[ok] = np.linalg.solve(J[ok], -rhs[ok][..., None])[..., 0]
        # backtracking: halve the step until the residual decreases (at most 8 times)
        t = np.ones(N)
        base = np.where(np.isfinite(res), res, np.inf)
        for _ in range(8):
            trial = x + t[:, None] * step
            Ft, ct, _ = _residual(trial, params, control, modes)
            rt = np.where(ct == st.OK, _max_abs(Ft), np.inf)
            better = rt < base
            if better[ok].all():
                break
            t = np.where(better | ~ok, t, t / 2)
        x = np.where(ok[:, None], x + t[:, None] * step, x)
        active &= ok
    F, code, state = _residual(x, params, control, modes)
    res = np.where(code == st.OK, _max_abs(F), np.nan)
    converged = res <= RESIDUAL_TOLERANCE
    reason = np.where(converged, "ok", np.where(code != st.OK, "map_failed", "no_convergence"))
    reason = np.where(~converged & (state[:, 0] <= 0), "outside_domain", reason)
    state = np.where(converged[:, None], state, np.nan)
    return FixedPoints(state=state, residual=res, converged=converged, reason=reason.astype(object), iterations=iters)


def solve_along(params_list, control_list, guess=None):
    """Continuation: solve a sequence of batches, each started from the previous solution.

    Parameters
    ----------
    params_list, control_list : sequence
        One ``ImpactParameters`` / ``ControlParameters`` per step of the continuation
        axis, each with fields of a common batch shape ``(N,)`` or scalar.
    guess : ndarray, shape (N, 2), optional
        Start of the first step.

    Returns
    -------
    list of FixedPoints
        One per step. Where a step fails, the next starts from the last success of that
        row (and from the default guess if there is none).
    """
    out, last = [], guess
    for p, c in zip(params_list, control_list):
        fp = solve_fixed_points(p, c, guess=last)
        if not fp.converged.all():
            # a fresh start for the rows that failed from their neighbour's solution
            retry = solve_fixed_points(p, c, guess=None)
            take = ~fp.converged & retry.converged
            if take.any():
                fp = FixedPoints(*(np.where(take[:, None] if a.ndim == 2 else take, b, a)
                                   for a, b in zip((fp.state, fp.residual, fp.converged, fp.reason, fp.iterations),
                                                   (retry.state, retry.residual, retry.converged, retry.reason, retry.iterations))))
        out.append(fp)
        x_new = fp.state[:, [1, 3]]
        last = x_new if last is None else np.where(fp.converged[:, None], x_new, last)
    return out
