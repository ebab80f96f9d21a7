"""Fixed points of the reduced map (paper eq. 14 corrected, MODEL.md 5), batched.

Design notes: ``docs/design.md``, section ``bbstudy.analysis.fixed_point``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from bbstudy.engines.map import reduced_map
from bbstudy.model import status as st
from bbstudy.model.contact import contact_modes
from bbstudy.model.control import period_law, saturated
from bbstudy.model.flight import racket_flight

#: the residual every fixed point must reach, in every map coordinate
RESIDUAL_TOLERANCE = 1e-12


def state_from_unknowns(phi, V, params, control):
    """Reduced state ``(A, phi, dt, V)`` from the unknowns, eq. (14) corrected.

    Returns
    -------
    state : ndarray, shape (..., 4)
    """
    g, r = params.gravity, params.ball_radius
    with np.errstate(all="ignore"):  # overflow: a NaN or inf state, which the map then fails
        A = (control.target_height - V * V / (2.0 * g) - r) / np.sin(phi)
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
    state : ndarray, (N, 4) or (N, 6)
        ``(A [m], phi [rad], dt [s], V [m/s])``, and under ``racket.flight: persist``
        the deviation ``(e [m], e' [m/s])`` at the end of contact; NaN where not found.
    residual : ndarray, (N,)
        ``max |f(C) - C|`` over the coordinates.
    converged : ndarray of bool
        Residual at most :data:`RESIDUAL_TOLERANCE`.
    reason : ndarray of str
        ``ok`` or why no fixed point was found: ``invalid_parameters`` (the contact of
        the parameter set is not finite: :func:`bbstudy.model.contact.contact_defined`),
        ``outside_domain`` (the fixed point would need ``A <= 0``), ``map_failed`` (the
        map fails at the last iterate, e.g. overflow to a non-finite state),
        ``no_convergence`` (the residual stayed above the tolerance).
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
    with np.errstate(all="ignore"):  # extreme g, h_p: a non-finite guess, which the solver fails
        h = np.maximum(control.target_height - r, 1e-3)
        V0 = np.sqrt(2.0 * g * h)
        A0 = (1 - 0.75) / (1 + 0.75) * V0 * V0 / (np.pi * g)
        phi = 0.17
        V = np.sqrt(2.0 * g * np.maximum(h - A0 * np.sin(phi), 1e-4))
        return np.stack(np.broadcast_arrays(np.full(shape, phi), V * np.ones(shape)), axis=-1)


def _solve_rows(J, rhs):
    """``J x = rhs`` for a stack of 2x2 systems; NaN for a row LAPACK finds singular.

    The stack at once, and only if that raises row by row, so that one singular Jacobian
    does not fail the batch.
    """
    try:
        return np.linalg.solve(J, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        out = np.full(rhs.shape, np.nan)
        for i in range(J.shape[0]):
            try:
                out[i] = np.linalg.solve(J[i], rhs[i])
            except np.linalg.LinAlgError:
                continue
        return out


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
        One row per parameter set, always: a set the solver cannot handle (its contact
        undefined, its map overflowing, a singular Newton system) keeps its row with the
        reason, never an exception and never a floating-point warning.
    """
    with np.errstate(all="ignore"):  # overflow is a failure of a row, recorded in its reason
        if racket_flight(params) == "persist":
            return _persistent_fixed_points(params, control, guess, max_iter, modes)
        if control.limit == "none":
            return _solve_fixed_points(params, control, guess, max_iter, modes)
        # an actuator cap (MODEL 9 item 4): the free law's fixed point where it keeps the
        # cap (min(A*, cap) = A*), else the one where the cap binds
        free = dataclasses.replace(control, amplitude_cap=math.inf, velocity_cap=math.inf)
        return _saturated_fixed_points(_solve_fixed_points(params, free, guess, max_iter, modes), params, control)


def _persistent_fixed_points(params, control, guess, max_iter, modes):
    """Fixed points of the 6-state map of ``racket.flight: persist`` (MODEL 9 item 1):
    Newton on all six coordinates of ``f(C) - C``, from the ``reset`` fixed point (the
    same parameters, caps and ``guess``) with the deviation one persist cycle from it
    leaves at the end of contact."""
    # the contact's modes do not depend on the flight: one decomposition serves both solves
    modes = modes if modes is not None else contact_modes(params)
    reset = solve_fixed_points(dataclasses.replace(params, racket_flight="reset"), control, guess, max_iter, modes)
    N = reset.state.shape[0]
    x = np.concatenate([reset.state, np.zeros((N, 2))], axis=1)
    x[:, 4:] = reduced_map(x, params, control, modes)[0][:, 4:]
    state, residual, converged, iterations, code = _newton_on_state(x, params, control, modes, max_iter)
    reason = np.where(converged, "ok", np.where(code != st.OK, "map_failed", "no_convergence")).astype(object)
    reason = np.where(converged | reset.converged, reason, reset.reason)
    return FixedPoints(
        state=np.where(converged[:, None], state, np.nan),
        residual=residual,
        converged=converged,
        reason=reason,
        iterations=reset.iterations + iterations,
    )


def _exceeds_cap(state, control):
    """Rows whose amplitude, or peak racket velocity ``A omega``, is above the cap."""
    A, phi, dt = state[:, 0], state[:, 1], state[:, 2]
    return (control.amplitude_cap < A) | (control.velocity_cap < A * period_law(phi, dt))


def _saturated_fixed_points(free, params, control, max_iter=40):
    """Replace the rows of ``free`` (the uncapped law's fixed points) that are not fixed
    points under the caps: Newton on all four coordinates of the capped reduced map,
    from the free point with its amplitude on the cap (or the default guess)."""
    redo = ~free.converged | _exceeds_cap(free.state, control)
    if not redo.any():
        return free
    sub_p, sub_c = subset_rows(params, redo), subset_rows(control, redo)
    x = np.array(free.state[redo], float)
    fallback = ~np.isfinite(x).all(axis=1)
    if fallback.any():
        shape = (int(redo.sum()),)
        guess = initial_guess(sub_p, sub_c, shape)
        x[fallback] = state_from_unknowns(guess[:, 0], guess[:, 1], sub_p, sub_c)[fallback]
    x[:, 0] = saturated(x[:, 0], period_law(x[:, 1], x[:, 2]), control)
    state, residual, converged, iterations, code = _newton_on_state(x, sub_p, sub_c, contact_modes(sub_p), max_iter)
    out = {f.name: np.array(getattr(free, f.name), copy=True) for f in dataclasses.fields(FixedPoints)}
    out["state"][redo] = np.where(converged[:, None], state, np.nan)
    out["residual"][redo] = residual
    out["converged"][redo] = converged
    out["iterations"][redo] = free.iterations[redo] + iterations
    reason = np.where(converged, "ok", np.where(code != st.OK, "map_failed", "no_convergence")).astype(object)
    out["reason"][redo] = np.where(converged | free.converged[redo], reason, free.reason[redo])
    return FixedPoints(**out)


def _newton_on_state(x, params, control, modes, max_iter):
    """Damped Newton on ``f(C) - C`` in all coordinates (four, six under ``persist``)."""

    def equations(s):
        nxt, code = reduced_map(s, params, control, modes)
        F = nxt - s
        return F, np.where(code == st.OK, _max_abs(F), np.inf)

    x, iters = _damped_newton(x, equations, max_iter)
    nxt, code = reduced_map(x, params, control, modes)
    res = np.where(code == st.OK, _max_abs(nxt - x), np.nan)
    return x, res, res <= RESIDUAL_TOLERANCE, iters, code


def _damped_newton(x, equations, max_iter):
    """Damped Newton on ``equations(x) -> (G, residual)``, ``G`` of shape ``(N, m)`` for
    ``x`` of ``(N, m)``, every row at once: Jacobian by central differences (a relative
    step, suiting every unknown's scale), the step halved until the residual decreases (at
    most 8 times); a row stops at a tenth of :data:`RESIDUAL_TOLERANCE`, or when its
    Newton system is singular or not finite. Returns the iterate and each row's count."""
    N, m = x.shape
    iters = np.zeros(N, dtype=int)
    active = np.isfinite(x).all(axis=1)
    for it in range(max_iter):
        G, res = equations(x)
        active &= ~(res <= RESIDUAL_TOLERANCE * 0.1)
        if not active.any():
            break
        iters[active] = it + 1
        J = np.empty((N, m, m))
        for j in range(m):
            h = 1e-7 * np.maximum(np.abs(x[:, j]), 1e-3)
            xp, xm = x.copy(), x.copy()
            xp[:, j] += h
            xm[:, j] -= h
            J[:, :, j] = (equations(xp)[0] - equations(xm)[0]) / (2 * h[:, None])
        ok = (
            active
            & np.isfinite(J).all(axis=(1, 2))
            & np.isfinite(G).all(axis=1)
            & (np.abs(np.linalg.det(np.where(np.isfinite(J), J, 0.0))) > 0)
        )
        step = np.zeros_like(x)
        if ok.any():
            step[ok] = _solve_rows(J[ok], -G[ok])
        ok &= np.isfinite(step).all(axis=1)
        step[~ok] = 0.0
        t = np.ones(N)
        base = np.where(np.isfinite(res), res, np.inf)
        for _ in range(8):
            better = equations(x + t[:, None] * step)[1] < base
            if better[ok].all():
                break
            t = np.where(better | ~ok, t, t / 2)
        x = np.where(ok[:, None], x + t[:, None] * step, x)
        active &= ok
    return x, iters


def _solve_fixed_points(params, control, guess, max_iter, modes):
    shape = np.broadcast(
        *(
            np.asarray(v)
            for v in (params.ball_mass, params.arm_stiffness, params.contact_time, control.gain, control.target_height)
        )
    ).shape
    N = int(np.prod(shape)) if shape else 1
    if guess is None:
        guess = initial_guess(params, control, shape or (1,))
    x = np.array(guess, float).reshape(N, 2)
    modes = modes if modes is not None else contact_modes(params)

    def equations(x):  # (phi' - phi, V' - V) and the residual in every map coordinate
        F, code, _ = _residual(x, params, control, modes)
        return F[:, [1, 3]], np.where(code == st.OK, _max_abs(F), np.inf)

    x, iters = _damped_newton(x, equations, max_iter)
    F, code, state = _residual(x, params, control, modes)
    res = np.where(code == st.OK, _max_abs(F), np.nan)
    converged = res <= RESIDUAL_TOLERANCE
    reason = np.where(converged, "ok", np.where(code != st.OK, "map_failed", "no_convergence"))
    reason = np.where(~converged & (state[:, 0] <= 0), "outside_domain", reason)
    undefined = np.broadcast_to(~np.asarray(modes.valid), shape or (1,)).reshape(N)
    reason = np.where(~converged & undefined, "invalid_parameters", reason)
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
    for p, c in zip(params_list, control_list, strict=True):
        fp = solve_fixed_points(p, c, guess=last)
        if not fp.converged.all():
            # a fresh start for the rows that failed from their neighbour's solution
            retry = solve_fixed_points(p, c, guess=None)
            take = ~fp.converged & retry.converged
            if take.any():
                fp = FixedPoints(
                    *(
                        np.where(take[:, None] if a.ndim == 2 else take, b, a)
                        for a, b in zip(
                            (fp.state, fp.residual, fp.converged, fp.reason, fp.iterations),
                            (retry.state, retry.residual, retry.converged, retry.reason, retry.iterations),
                            strict=True,
                        )
                    )
                )
        out.append(fp)
        x_new = fp.state[:, [1, 3]]
        last = x_new if last is None else np.where(fp.converged[:, None], x_new, last)
    return out


def symbolic_newton(sym, params, control, modes, max_iter=30):
    """``(phi, V)`` of one fixed point by Newton with the exact symbolic Jacobian.

    Parameters
    ----------
    sym : bbstudy.analysis.symbolic.SymbolicMap
    params : ImpactParameters
        Scalar fields (one parameter set).
    control : ControlParameters
    modes : ContactModes
        :func:`bbstudy.model.contact.contact_modes` of ``params``.
    max_iter : int

    Returns
    -------
    ndarray, shape (2,), or None
        ``(phi, V)`` with a residual of at most :data:`RESIDUAL_TOLERANCE`, or None.

    Notes
    -----
    ``state = (A, phi, dt, V)(phi, V)`` by eq. (14); ``A sin(phi) = h_p - r - V^2/(2g)``
    does not depend on ``phi`` and ``V^2 + 2 g A sin(phi) = 2 g (h_p - r)`` is constant,
    so ``dA/dphi = -A cot(phi)``, ``dA/dV = -V / (g sin(phi))``, ``d dt/dphi = 0`` and
    ``d dt/dV = 1/g``. The result is only a starting point: :func:`solve_fixed_points`
    certifies it (or finds the fixed point itself). Under ``racket.flight: persist`` it is
    the ``reset`` map's (the same contact modes), where the persist solver starts.
    """
    params = dataclasses.replace(params, racket_flight="reset")
    g = float(params.gravity)
    x = np.asarray(initial_guess(params, control, (1,))[0], dtype=float)
    if not (np.all(np.asarray(modes.valid)) and np.isfinite(x).all()):
        return None  # no contact, or no finite guess: nothing to start Newton from

    def evaluate(x):
        # x is finite here (a non-finite iterate fails the map first): math.tan, math.sin
        # are safe, and A, x[1] are numpy scalars, whose divisions by zero give inf
        with np.errstate(all="ignore"):
            state = state_from_unknowns(x[0], x[1], params, control)
            nxt, J, code = sym.map_and_jacobian(state, params, control, modes=modes)
            if int(code) != 0 or not (np.isfinite(nxt).all() and np.isfinite(J).all()):
                return math.inf, None, None
            G = np.array([nxt[1] - x[0], nxt[3] - x[1]])
            A = state[0]
            dS = np.array([[-A / math.tan(x[0]), -x[1] / (g * math.sin(x[0]))], [1.0, 0.0], [0.0, 1.0 / g], [0.0, 1.0]])
            DG = J[[1, 3], :] @ dS - np.eye(2)
            r = float(np.abs(G).max())
        return (r, G, DG) if math.isfinite(r) and np.isfinite(DG).all() else (math.inf, None, None)

    r, G, DG = evaluate(x)
    for _ in range(max_iter):
        if r <= 0.1 * RESIDUAL_TOLERANCE:
            return x
        if G is None:
            return None
        try:
            step = np.linalg.solve(DG, -G)
        except np.linalg.LinAlgError:
            return None
        t = 1.0
        for _ in range(8):
            xn = x + t * step
            rn, Gn, DGn = evaluate(xn)
            if rn < r:
                break
            t /= 2
        else:  # no decrease: at the round-off floor, or stuck
            return x if r <= RESIDUAL_TOLERANCE else None
        x, r, G, DG = xn, rn, Gn, DGn
    return x if r <= RESIDUAL_TOLERANCE else None


def subset_rows(params, mask):
    """The rows ``mask`` of a batch of parameters.

    Parameters
    ----------
    params : ImpactParameters or ControlParameters
        Fields scalar or of shape ``(N,)``.
    mask : ndarray of bool, shape (N,)

    Returns
    -------
    The same dataclass, its ``(N,)`` fields reduced to the selected rows (scalars kept).
    """
    return dataclasses.replace(
        params,
        **{
            f.name: (
                np.asarray(getattr(params, f.name))[mask]
                if np.ndim(getattr(params, f.name)) == 1
                else getattr(params, f.name)
            )
            for f in dataclasses.fields(params)
        },
    )


def solve_fixed_points_two_pass(params, control, first_pass: int = 10):
    """:func:`solve_fixed_points` in two passes, with the same result, faster on large batches.

    Parameters
    ----------
    params : ImpactParameters
        Fields scalar or of shape ``(N,)``.
    control : ControlParameters
    first_pass : int
        Newton iterations of the first pass, for every row.

    Returns
    -------
    FixedPoints

    Notes
    -----
    The batched Newton iterates every row until the slowest converges, and its rows are
    independent (each row's iterates depend on that row only), so ``first_pass``
    iterations for all rows and then the full solve, from the default guess again, for
    the few rows not converged yet give exactly the rows of one full solve.
    """
    fp = solve_fixed_points(params, control, max_iter=first_pass)
    bad = ~fp.converged
    if not bad.any():
        return fp
    again = solve_fixed_points(subset_rows(params, bad), subset_rows(control, bad))
    fields = {}
    for f in dataclasses.fields(FixedPoints):
        a = np.array(getattr(fp, f.name), copy=True)
        a[bad] = getattr(again, f.name)
        fields[f.name] = a
    return FixedPoints(**fields)
