"""Certified early stop of Matsuoka runs: a run stops once the linearised apex-to-apex
map about the orbit it approaches bounds every remaining apex inside the success band.

Design notes: ``docs/design.md``, section ``bbstudy.analysis.early_stop``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bbstudy.analysis.floquet import apex_to_apex, section_of
from bbstudy.engines.fast import NY, FastRuns, simulate_loop
from bbstudy.engines.fast.loop_law import MAX_FLIGHT

#: relative central-difference step of the apex map's Jacobian, floor :data:`SCALE_FLOOR`
#: (as :mod:`bbstudy.analysis.floquet`: map noise ~1e-12 / 1e-6)
FD_STEP = 1e-5
#: floor of each section coordinate's scale (CPG states and c ~1, arm states ~0.1)
SCALE_FLOOR = 0.1
#: largest ``max |P(z*) - z*|`` of an accepted orbit; the residual itself enters the bound
NEWTON_TOL = 1e-9
#: quasi-Newton steps with the seed's Jacobian, before the Jacobian is taken again at
#: their result (the one the bound uses) for one last step
NEWTON_STEPS = 4
#: factor on the remainder of the linearisation measured on the run's last apex step
SAFETY = 4.0
#: apexes a refused run goes on before it is tried again, and how many times
ADVANCE = 4
ROUNDS = 6
#: largest scaled distance from the orbit, at the stop and predicted after it: near the
#: orbit the same events happen (its apex, contact and separation are transversal), so
#: no numerical failure can end the run; and the linearisation is measured there
MAX_DEVIATION = 1e-2


def dynamic_tau(P):
    """Whether the period law updates ``tau`` (every law but ``fixed``), per parameter
    record (:func:`~bbstudy.engines.fast.param_row`)."""
    return np.asarray(P)["period_law"] != 0.0


@dataclass(frozen=True)
class Orbits:
    """Periodic points of the apex-to-apex map, one per case (shape ``(C, ...)``).

    ``z`` the section state, ``residual`` ``P(z) - z``, ``jacobian`` the central-difference
    Jacobian (at the seed), ``scale`` the coordinates' scales, ``found`` whether Newton
    met :data:`NEWTON_TOL` with every map defined.
    """

    z: np.ndarray
    residual: np.ndarray
    jacobian: np.ndarray
    scale: np.ndarray
    found: np.ndarray


def _jacobians(Z, tau, P, dynamic, rtol, atol, engine):
    """``P(z)`` and its central-difference Jacobian at each row of ``Z`` ``(C, n)``: one
    batch of ``C (2 n + 1)`` maps. Returns ``(P(z), J, ok)``."""
    C, n = Z.shape
    h = FD_STEP * np.maximum(np.abs(Z), SCALE_FLOOR)
    W = np.repeat(Z[:, None, :], 2 * n + 1, axis=1)
    j = np.arange(n)
    W[:, 1 + j, j] += h
    W[:, 1 + n + j, j] -= h
    out, ok = apex_to_apex(
        W.reshape(-1, n), np.repeat(tau, 2 * n + 1), np.repeat(P, 2 * n + 1, axis=0), dynamic, rtol, atol, engine
    )
    out, ok = out.reshape(C, 2 * n + 1, n), ok.reshape(C, 2 * n + 1).all(axis=1)
    J = np.swapaxes((out[:, 1 : n + 1] - out[:, n + 1 :]) / (2 * h)[:, :, None], 1, 2)
    return out[:, 0], J, ok & np.isfinite(J).all(axis=(1, 2))


def periodic_orbits(seeds, tau, P, dynamic, rtol, atol, engine="fast"):
    """Newton on ``P(z) = z`` for ``C`` cases at once from ``seeds`` ``(C, n)``: the
    Jacobian at the seed, :data:`NEWTON_STEPS` quasi-Newton steps with it, the Jacobian
    again at the result (the one the bound uses) and a last Newton step."""
    n = seeds.shape[1]
    z = seeds.copy()
    Pz, J, ok = _jacobians(z, tau, P, dynamic, rtol, atol, engine)
    f = Pz - z
    with np.errstate(all="ignore"):
        for again in (True, False):
            A = np.where(ok[:, None, None], J - np.eye(n), np.eye(n))
            for _ in range(NEWTON_STEPS if again else 1):
                z = z - _solve_each(A, f)
                Pz, good = apex_to_apex(z, tau, P, dynamic, rtol, atol, engine)
                f = Pz - z
                ok &= good
            if again:
                _, J, good = _jacobians(z, tau, P, dynamic, rtol, atol, engine)
                ok &= good
    found = ok & (np.abs(f).max(axis=1) <= NEWTON_TOL)
    return Orbits(z=z, residual=f, jacobian=J, scale=np.maximum(np.abs(z), SCALE_FLOOR), found=found)


def _solve_each(A, b):
    """``A^-1 b`` for a stack; NaN for a singular matrix (a multiplier at 1), not an error."""
    try:
        return np.linalg.solve(A, b[..., None])[..., 0]
    except np.linalg.LinAlgError:
        pass
    x = np.full(b.shape, np.nan)
    for i in range(len(A)):
        try:
            x[i] = np.linalg.solve(A[i], b[i])
        except np.linalg.LinAlgError:
            continue
    return x


def power_norms(orbits, horizon):
    """``|D J^j D^-1|`` (infinity norm, scaled coordinates) of each orbit, ``j = 0 ..
    horizon - 1``: ``(C, horizon)``."""
    s = orbits.scale
    J = orbits.jacobian * s[:, None, :] / s[:, :, None]
    norms = np.empty((len(J), max(int(horizon), 1)))
    power = np.broadcast_to(np.eye(J.shape[1]), J.shape).copy()
    with np.errstate(all="ignore"):
        for j in range(norms.shape[1]):
            norms[:, j] = np.abs(power).sum(axis=2).max(axis=1)
            power = np.einsum("rij,rjk->rik", J, power)
    return norms


def horizon_bound(orbits, case, before, at, horizon, norms=None):
    """Bound on ``|h - h*|`` of the apexes after a stop, and on the distance from the orbit.

    In scaled coordinates (``D = diag(1 / scale)``) the error ``e = D (z - z*)`` of a run
    follows ``e' = J e + f + r``, with ``J`` the orbit's Jacobian, ``f`` its Newton
    residual and ``r`` the remainder of the linearisation. ``r`` is measured on the run's
    last step (``before`` -> ``at``), ``eps = SAFETY * |e_k - J e_{k-1} - f|``, and
    assumed at most ``eps * max(b / b_{k-1}, (b / b_{k-1})^2)`` at a distance ``b``
    (linear for the Jacobian's own error, quadratic for the map's curvature). Then
    ``e_{k+m} = p_m + q_m`` with ``p_m`` the linear prediction and
    ``|q_m| <= Q_m = sum_i |J^(m-1-i)| r_i``, norms infinity-norms.

    Parameters
    ----------
    orbits : Orbits
    case : ndarray of int, (R,)
        Each run's orbit.
    before, at : ndarray, (R, n)
        Section states at the apexes ``k - 1`` and ``k`` (the stop).
    horizon : int or ndarray of int, (R,)
        Apexes after the stop to bound.
    norms : ndarray, optional
        :func:`power_norms` of ``orbits`` to at least the largest horizon.

    Returns
    -------
    apex : ndarray, (R, H + 1)
        Bound on ``|h_{k+m} - h*|`` [m], ``m = 0 .. H`` (``m = 0``: the stop's own), ``H``
        the largest horizon; 0 past a run's own.
    distance : ndarray, (R,)
        Largest scaled distance ``|e| + Q`` from the orbit over the run's horizon.
    """
    horizon = np.broadcast_to(np.asarray(horizon, int), np.shape(case))
    H = int(horizon.max(initial=0))
    if norms is None:
        norms = power_norms(orbits, H)
    with np.errstate(all="ignore"):  # a run far from its orbit overflows the bound: refused
        return _horizon_bound(orbits, case, before, at, horizon, H, norms[case])


def _horizon_bound(orbits, case, before, at, horizon, H, norms):
    s = orbits.scale[case]
    J = orbits.jacobian[case] * s[:, None, :] / s[:, :, None]  # D J D^-1
    f = orbits.residual[case] / s
    e_prev, e = (before - orbits.z[case]) / s, (at - orbits.z[case]) / s
    eps = SAFETY * np.abs(e - np.einsum("rij,rj->ri", J, e_prev) - f).max(axis=1)
    b_prev = np.maximum(np.abs(e_prev).max(axis=1), np.finfo(float).tiny)
    apex = np.zeros((len(case), H + 1))
    p, Q = e, np.zeros(len(case))
    remainders = np.zeros((len(case), H + 1))
    distance = np.abs(e).max(axis=1)
    for m in range(H + 1):
        if m:
            p = np.einsum("rij,rj->ri", J, p) + f
            Q = (norms[:, m - 1 :: -1] * remainders[:, :m]).sum(axis=1)
        inside = m <= horizon
        apex[:, m] = np.where(inside, s[:, 0] * (np.abs(p[:, 0]) + Q), 0.0)
        b = np.abs(p).max(axis=1) + Q
        distance = np.where(inside, np.maximum(distance, b), distance)
        ratio = b / b_prev
        remainders[:, m] = eps * np.maximum(ratio, ratio * ratio)
    return apex, distance


def certified_runs(Y0, C0, T0, P, n_bounces, *, rtol, atol, t0, tolerance, judged, case, engine="fast"):
    """:func:`~bbstudy.engines.fast.simulate_loop` on ``engine`` with a run stopped early
    only where certified: the same verdicts as the full-length runs.

    The history rule of ``simulate_fast``'s ``settle`` proposes stops; each case's
    orbit (``case`` ``(N,)``: runs of one parameter row) is found by Newton from its
    closest proposal (:func:`periodic_orbits`). A proposed run is judged at its apex when
    :func:`horizon_bound` keeps every later apex within ``tolerance`` of the target and
    the run within :data:`MAX_DEVIATION` of the orbit, and the judged apexes so far are
    within ``tolerance``; otherwise it goes on from that apex (bit for bit the
    run never stopped: ``simulate_fast``'s ``deadline``) for :data:`ADVANCE` apexes and is
    tried again, at most :data:`ROUNDS` times, then to the end.

    Returns
    -------
    runs : FastRuns
        As ``simulate_fast``'s; ``stopped`` the certified stop, ``settled`` its bound on
        the judged apexes after it [m] (``bbstudy.analysis.success.judge``'s).
    info : dict
        ``proposed``, ``certified`` (runs), ``orbits`` (found, of ``cases`` tried),
        ``maps`` (apex-to-apex maps of the Newton solves), ``resumed`` (run segments
        simulated again from an apex).
    """
    N = len(Y0)
    t0 = np.broadcast_to(np.asarray(t0, float), (N,))
    runs = simulate_loop(engine, Y0, C0, T0, P, n_bounces, rtol=rtol, atol=atol, t0=t0, settle=(tolerance, judged))
    out = {name: getattr(runs, name).copy() for name in ("apex", "status", "tonic", "tau", "t", "t_apex", "apex_state")}
    stopped, settled = np.full(N, -1), np.full(N, np.nan)
    pending = np.flatnonzero(runs.stopped >= 0)
    k = runs.stopped.copy()
    info = {"proposed": int(pending.size), "certified": 0, "cases": 0, "orbits": 0, "maps": 0, "resumed": 0}
    orbit_of = np.full(N, -1)  # index into the orbits of the run's dynamic flag
    orbits = {}
    if pending.size:
        cases, which = np.unique(case[pending], return_inverse=True)
        seeds = np.array([pending[which == c][np.argmin(runs.settled[pending[which == c]])] for c in range(cases.size)])
        dyn_seed = dynamic_tau(P[seeds])
        for dyn in (False, True):
            sel = seeds[dyn_seed == dyn]
            if not sel.size:
                continue
            z = section_of(runs.apex_state[sel, k[sel]], dyn)
            orbit = periodic_orbits(z, runs.apex_state[sel, k[sel], NY + 1], P[sel], dyn, rtol, atol, engine)
            orbits[dyn] = (orbit, power_norms(orbit, n_bounces))
            info["cases"] += int(sel.size)
            info["orbits"] += int(orbit.found.sum())
            info["maps"] += int(sel.size * (2 * (2 * z.shape[1] + 1) + NEWTON_STEPS + 1))
            local = np.full(cases.size, -1)
            local[np.flatnonzero(dyn_seed == dyn)] = np.arange(sel.size)
            mine = pending[dyn_seed[which] == dyn]
            orbit_of[mine] = local[which[dyn_seed[which] == dyn]]
    dyn_run = dynamic_tau(P)
    for rnd in range(ROUNDS + 1):
        if not pending.size:
            break
        ok = _certify(out, orbits, orbit_of, dyn_run, pending, k, P, n_bounces, tolerance, judged)
        good = ok >= 0.0
        stopped[pending[good]], settled[pending[good]] = k[pending[good]], ok[good]
        pending = pending[~good]
        if not pending.size:
            break
        last = rnd == ROUNDS
        hopeless = (orbit_of[pending] < 0) | last
        step = np.where(hopeless, n_bounces - 1 - k[pending], np.minimum(ADVANCE, n_bounces - 1 - k[pending]))
        done = np.zeros(pending.size, bool)
        for d in np.unique(step):
            r = pending[step == d]
            _resume(out, r, k[r], int(d), P, rtol, atol, engine)
            info["resumed"] += int(r.size)
            failed = out["status"][r, k[r] + d] != 0
            done[step == d] = failed | (k[r] + d >= n_bounces - 1)
            k[r] += d
        pending = pending[~done]
    info["certified"] = int((stopped >= 0).sum())
    for name in ("apex", "apex_state", "t_apex"):  # after a certified stop, as simulate_fast's settle
        rows = np.arange(out[name].shape[1])[None, :] > stopped[:, None]
        out[name][(stopped >= 0)[:, None] & rows] = np.nan
    return FastRuns(**out, stopped=stopped, settled=settled), info


def _certify(out, orbits, orbit_of, dyn_run, runs, k, P, n_bounces, tolerance, judged):
    """The bound on the judged apexes after each run's apex ``k`` when certified, else -1."""
    result = np.full(runs.size, -1.0)
    for dyn, (orbit, norms) in orbits.items():
        sel = np.flatnonzero((k[runs] >= 1) & (dyn_run[runs] == dyn) & (orbit_of[runs] >= 0))
        if not sel.size:
            continue
        r, stop = runs[sel], k[runs[sel]]
        o = orbit_of[r]
        horizon = n_bounces - 1 - stop
        at = section_of(out["apex_state"][r, stop], dyn)
        before = section_of(out["apex_state"][r, stop - 1], dyn)
        apex, distance = horizon_bound(orbit, o, before, at, horizon, norms)
        target = P["target"][r]
        offset = np.abs(orbit.z[o, 0] - target)
        rows = np.arange(out["apex"].shape[1])[None, :]
        judged_rows = (rows >= n_bounces - judged) & (rows <= stop[:, None])
        so_far = np.where(judged_rows, np.abs(out["apex"][r] - target[:, None]), 0.0)
        m = np.arange(apex.shape[1])[None, :]
        # the judged apexes after the stop: m >= n - judged - k, m >= 1, m <= horizon
        after = np.where((m >= (n_bounces - judged - stop)[:, None]) & (m >= 1), apex, 0.0).max(axis=1)
        with np.errstate(invalid="ignore"):
            ok = (
                orbit.found[o]
                & ((offset + apex.max(axis=1)) <= tolerance)
                & (distance <= MAX_DEVIATION)
                & (so_far <= tolerance).all(axis=1)
            )
        result[sel] = np.where(ok, offset + after, -1.0)
    return result


def _resume(out, runs, k, d, P, rtol, atol, engine):
    """Go on with ``runs`` from their apex ``k`` for ``d`` apexes (rows ``k .. k + d``)."""
    a = out["apex_state"][runs, k]
    more = simulate_loop(
        engine,
        a[:, :NY].copy(),
        a[:, NY],
        a[:, NY + 1],
        P[runs],
        d + 1,
        rtol=rtol,
        atol=atol,
        start_at_apex=True,
        t0=out["t_apex"][runs, k],
        deadline=out["t"][runs, k] + MAX_FLIGHT,
    )
    # row 0 of the resumed run is the rest of row k: its status, not its bookkeeping
    cols = k[:, None] + np.arange(d + 1)[None, :]
    rows = runs[:, None]
    out["status"][rows, cols] = more.status
    failed = more.status[:, -1] != 0
    if failed.any():  # a failure is sticky: the rest of the rows too
        code = more.status[failed, -1]
        tail = np.arange(out["status"].shape[1])[None, :] > (k[failed] + d)[:, None]
        out["status"][runs[failed]] = np.where(tail, code[:, None], out["status"][runs[failed]])
    # the later rows: each apex, and the controller and time at each end of contact
    for name in ("apex", "t_apex", "apex_state", "tonic", "tau", "t"):
        out[name][rows, cols[:, 1:]] = getattr(more, name)[:, 1:]
