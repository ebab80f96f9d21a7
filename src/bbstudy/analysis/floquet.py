"""Floquet multipliers of the Matsuoka loop's bouncing orbit (MODEL.md 8, paper III).

Design notes: ``docs/design.md``, section ``bbstudy.analysis.floquet``.
"""

from __future__ import annotations

import numpy as np

from bbstudy.engines.fast import NY, param_row, release_states, simulate_loop
from bbstudy.model import status as st

#: section coordinates (tau appended when dynamic)
SECTION_NAMES = ("x_b", "u1", "u2", "v1", "v2", "x_u", "v_u", "e", "e_dot", "c")


def _dynamic_tau(mp):
    return mp.period_law != "fixed"


def section_names(mp):
    return SECTION_NAMES + (("tau",) if _dynamic_tau(mp) else ())


def to_section(apex_state, mp):
    """Full apex state (NY + 2: x_b, v_b, 8 generator states, c, tau) -> section vector."""
    return section_of(apex_state, _dynamic_tau(mp))


def section_of(apex_state, dynamic):
    """Section coordinates of apex states ``(..., NY + 2)``: ``x_b``, the 8 generator
    states, ``c``, and ``tau`` when ``dynamic`` (``v_b = 0`` at an apex)."""
    a = np.asarray(apex_state, float)
    z = np.concatenate([a[..., :1], a[..., 2:NY], a[..., NY : NY + 1]], axis=-1)
    return np.concatenate([z, a[..., NY + 1 :]], axis=-1) if dynamic else z


def apex_to_apex(Z, tau, P, dynamic, rtol, atol, engine="fast"):
    """The apex-to-apex map of section states ``Z`` ``(N, n)`` on ``engine``
    (:func:`~bbstudy.engines.fast.simulate_loop`); ``P`` one parameter row or one per
    state, ``tau`` (N,) when not ``dynamic``. Returns the next apexes' section states
    ``(N, n)`` and whether each map succeeded."""
    Z = np.atleast_2d(Z)
    Y = np.zeros((Z.shape[0], NY))
    Y[:, 0] = Z[:, 0]
    Y[:, 2:] = Z[:, 1 : NY - 1]
    taus = Z[:, NY] if dynamic else tau
    runs = simulate_loop(engine, Y, Z[:, NY - 1], taus, P, 2, rtol=rtol, atol=atol, start_at_apex=True)
    out = section_of(runs.apex_state[:, 1], dynamic)
    return out, (runs.status[:, -1] == st.OK) & np.isfinite(out).all(axis=1)


class ApexMap:
    """The apex-to-apex map of one parameter set, batched over section states."""

    def __init__(self, mp, impact, contact_end="separation", rtol=1e-13, atol=1e-13, tau=None, engine="fast"):
        self.mp, self.impact, self.engine = mp, impact, engine
        self.P = param_row(mp, impact, contact_end)
        self.rtol, self.atol = rtol, atol
        self.tau_fixed = tau

    def __call__(self, Z):
        N = np.atleast_2d(Z).shape[0]
        tau = None if _dynamic_tau(self.mp) else np.full(N, self.tau_fixed)
        return apex_to_apex(Z, tau, self.P, _dynamic_tau(self.mp), self.rtol, self.atol, self.engine)


def orbit_guess(mp, impact, x_b0, v_b0, bounces, contact_end="separation", engine="fast"):
    """Section state at the last apex after ``bounces`` bounces from a release, and tau."""
    Y0, c0, tau0 = release_states(mp, impact, [x_b0], [v_b0], engine)
    runs = simulate_loop(engine, Y0, c0, tau0, param_row(mp, impact, contact_end), bounces, t0=mp.warmup)
    if runs.status[0, -1] != st.OK:
        return None, np.nan, runs
    a = runs.apex_state[0, -1]
    return to_section(a, mp), float(a[NY + 1]), runs


def jacobian_fd(pmap, z, fd_step, scale):
    """Central-difference Jacobian of ``pmap`` at ``z`` (one batch of 2n maps)."""
    n = z.size
    h = fd_step * np.maximum(np.abs(z), scale)
    Z = np.repeat(z[None, :], 2 * n, axis=0)
    Z[np.arange(n), np.arange(n)] += h
    Z[n + np.arange(n), np.arange(n)] -= h
    out, ok = pmap(Z)
    if not ok.all():
        return np.full((n, n), np.nan)
    return ((out[:n] - out[n:]) / (2 * h)[:, None]).T


def _scales(n):
    """Floor of each coordinate's FD scale: 0.1 (CPG states ~c ~1, x_u and e' ~0.1 m, m/s).

    A floor well above a coordinate's round-off keeps the FD noise (the map is exact to
    ~1e-12, the integration tolerance) at ~1e-12 / (fd_step * 0.1).
    """
    return np.full(n, 0.1)


def periodic_point(pmap, z0, fd_step=1e-5, tol=1e-9, max_iter=20):
    """Newton on ``P(z) = z``. Returns ``(z, residual, iterations, converged)``."""
    z = np.array(z0, float)
    scale = _scales(z.size)
    res = np.inf
    for it in range(max_iter):
        Pz, ok = pmap(z)
        if not ok[0]:
            return z, np.inf, it, False
        F = Pz[0] - z
        res = float(np.max(np.abs(F)))
        if res <= tol:
            return z, res, it, True
        J = jacobian_fd(pmap, z, fd_step, scale)
        if not np.isfinite(J).all():
            return z, res, it, False
        try:
            dz = np.linalg.solve(J - np.eye(z.size), -F)
        except np.linalg.LinAlgError:  # a multiplier at exactly 1: no Newton step
            return z, res, it, False
        if not np.isfinite(dz).all():
            return z, res, it, False
        # damped: never move more than 10 % of the state's scale at once
        lim = 0.1 * np.maximum(np.abs(z), 0.05)
        f = min(1.0, float(np.min(lim / np.maximum(np.abs(dz), 1e-300))))
        z = z + f * dz
    Pz, ok = pmap(z)
    res = float(np.max(np.abs(Pz[0] - z))) if ok[0] else np.inf
    return z, res, max_iter, res <= tol


def multipliers(pmap, z, fd_step):
    """Eigenvalues of the FD Jacobian at ``z`` (sorted by decreasing modulus).

    NaN multipliers when the Jacobian is not finite (a perturbed orbit failed) or LAPACK
    fails on it.
    """
    J = jacobian_fd(pmap, z, fd_step, _scales(z.size))
    if not np.isfinite(J).all():
        return np.full(z.size, np.nan, dtype=complex), J
    try:
        ev = np.linalg.eigvals(J)
    except np.linalg.LinAlgError:
        return np.full(z.size, np.nan, dtype=complex), J
    return ev[np.argsort(-np.abs(ev), kind="stable")], J


def floquet_analysis(
    mp, impact, x_b0, v_b0, fd_step=1e-5, tol=1e-9, warmup_bounces=60, contact_end="separation", engine="fast"
):
    """Periodic orbit and multipliers of one parameter set, on ``engine``
    (:func:`~bbstudy.engines.fast.simulate_loop`).

    Returns a dict: ``found``, ``reason``, ``z`` (section state), ``names``, ``residual``,
    ``iterations``, ``multipliers``, ``multipliers_half`` (step halved), ``step_difference``
    (max |difference| of the sorted multipliers), ``spectral_radius``, ``stable``,
    ``period`` [s] (the orbit's apex-to-apex time).
    """
    z0, tau, runs = orbit_guess(mp, impact, x_b0, v_b0, warmup_bounces, contact_end, engine)
    out = {"found": False, "reason": "", "names": section_names(mp)}
    if z0 is None:
        out["reason"] = "warmup_failed:" + st.name(runs.status[0, -1])
        return out
    pmap = ApexMap(mp, impact, contact_end, tau=tau, engine=engine)
    z, res, it, conv = periodic_point(pmap, z0, fd_step, tol)
    out.update(z=z, residual=res, iterations=it)
    if not conv:
        out["reason"] = "newton_not_converged"
        return out
    ev, J = multipliers(pmap, z, fd_step)
    ev2, _ = multipliers(pmap, z, fd_step / 2)
    if not (np.isfinite(ev).all() and np.isfinite(ev2).all()):
        out["reason"] = "multipliers_failed"
        return out
    out.update(
        found=True,
        reason="ok",
        multipliers=ev,
        multipliers_half=ev2,
        jacobian=J,
        step_difference=float(np.max(np.abs(ev - ev2))),
        spectral_radius=float(np.abs(ev).max()),
        stable=bool(np.abs(ev).max() < 1.0),
        tau=tau if not _dynamic_tau(mp) else float(z[-1]),
    )
    return out
