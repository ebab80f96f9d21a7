"""The Matsuoka loop on a compiled DOP853 (engine ``fast``): the loop's right-hand sides,
scipy's DOP853 (its tableau, error norm, step control, dense output, brentq on events),
and the kernels of a batch of runs, of the warm-up and of the CPG's measurement. The
parameter row and the laws shared with the exact engine: :mod:`.loop_law`.

Every kernel has ``error_model="numpy"``: a float division by zero gives ``inf``/NaN, as
in scipy and numpy, which the step control then rejects (the run fails with reason
``solver``), instead of a ``ZeroDivisionError`` that escapes the ``prange`` loop as a
``SystemError`` (``gravity = 1e308``).
"""

from __future__ import annotations

from collections import namedtuple

import numba as nb
import numpy as np
from scipy.integrate._ivp import dop853_coefficients as _dop

from bbstudy.engines.fast.loop_law import (
    FLIGHT,
    NO_SEP,
    OK,
    SETTLED,
    SOLVER,
    LoopStarts,
    _at_apex,
    _contact_end,
    _fail,
    _flight_end,
    _run_rows,
)
from bbstudy.engines.ode import MAX_CONTACT_FACTOR
from bbstudy.model.matsuoka import N_STATES

_NS = _dop.N_STAGES
_B = np.ascontiguousarray(_dop.B)
_E3 = np.ascontiguousarray(_dop.E3)
_E5 = np.ascontiguousarray(_dop.E5)

_EPS = float(np.finfo(float).eps)
_NSE = _dop.N_STAGES_EXTENDED
_AF = np.ascontiguousarray(_dop.A)  # 16 x 16, rows 13..15 are the dense-output stages
_D = np.ascontiguousarray(_dop.D)  # 4 x 16
_NF = _dop.INTERPOLATOR_POWER  # 7


def _nonzero_columns(rows):
    """Per row, the columns of its nonzero coefficients (ascending, padded with -1), and
    their count: the kernels sum only those terms, in scipy's order. A zero coefficient
    adds an exact zero to a finite sum, so skipping it changes no bit."""
    rows = np.atleast_2d(rows)
    idx = np.full(rows.shape, -1, dtype=np.int64)
    cnt = np.zeros(rows.shape[0], dtype=np.int64)
    for i, row in enumerate(rows):
        nz = np.flatnonzero(row)
        idx[i, : nz.size] = nz
        cnt[i] = nz.size
    return idx, cnt


# stage s sums K[q] A[s, q] over q < s only (the tableau is strictly lower triangular)
_A_IDX, _A_CNT = _nonzero_columns(np.tril(_AF, -1))
(_B_IDX,), (_B_CNT,) = _nonzero_columns(_B)
(_E5_IDX,), (_E5_CNT,) = _nonzero_columns(_E5)
(_E3_IDX,), (_E3_CNT,) = _nonzero_columns(_E3)
_D_IDX, _D_CNT = _nonzero_columns(_D)

# phases (state layouts of the reference simulator)
FLIGHT_PHASE, CONTACT_PHASE, WARMUP_PHASE = 0, 1, 2  # warm-up: the generator alone, ball at rest
CPG_PHASE = 3  # the CPG's four neurons alone (bbstudy.model.matsuoka.cpg_alone), for its constants
# events: contact start (flight, down), apex (flight, down), separation (contact, up),
# zeta = max(u1, 0) - max(u2, 0) crossing zero upwards (CPG phase)
EV_CONTACT, EV_APEX, EV_SEPARATION, EV_ZETA_UP = 0, 1, 2, 3

#: one solve's right-hand side and tolerances: the tonic input ``c``, the period ``tau``,
#: the parameter record ``P``, ``rtol`` and ``atol``
Solve = namedtuple("Solve", ("c", "tau", "P", "rtol", "atol"))
#: the largest state of a solve (the contact's)
N_MAX = 12
#: a solve's arrays, one record (in an array of one, :func:`_segment`): the state ``y``
#: and its derivative ``f``, a step's new state and derivative, scratch (``tmp``, ``f1``),
#: the state before the last step, the error estimates' components (``a5``, ``a3``), the
#: stages ``K`` (rows 0..12, then the dense output's 13..15) and the dense output's
#: coefficients ``F``, each of N_MAX states, of which a solve uses its ``n``. The kernels
#: read a record's arrays without the atomic reference counts that a tuple's arrays and an
#: array's row views cost on every read (a quarter of a bounce's time when a step read
#: them from a tuple).
SEGMENT_DTYPE = np.dtype(
    [(name, np.float64, (N_MAX,)) for name in ("y", "f", "ynew", "fnew", "tmp", "f1", "y_old", "a5", "a3")]
    + [("K", np.float64, (_NSE, N_MAX)), ("F", np.float64, (_NF, N_MAX))],
    align=True,
)


@nb.njit(cache=True, error_model="numpy")
def _cpg(s, o, c, tau, v_b, P, out, q):
    """CPG derivatives (bbstudy.model.matsuoka.cpg_rhs) of s[o:o+4] into out[q:q+4]; returns zeta."""
    u1, u2, v1, v2 = s[o], s[o + 1], s[o + 2], s[o + 3]
    s1 = P.coupling_gain * v_b / np.sqrt(2.0 * P.g * P.target)
    y1 = max(0.0, u1)
    y2 = max(0.0, u2)
    taup = P.tau_ratio * tau
    out[q] = (c - u1 - P.beta * v1 - P.w * y2 + s1) / tau
    out[q + 1] = (c - u2 - P.beta * v2 - P.w * y1 - s1) / tau
    out[q + 2] = (-v1 + y1) / taup
    out[q + 3] = (-v2 + y2) / taup
    return y1 - y2


@nb.njit(cache=True, error_model="numpy")
def _gen(s, o, c, tau, v_b, P, out, q):
    """Generator derivatives (bbstudy.model.matsuoka.generator_rhs) of s = y[o:o+8] into out[q:q+8]."""
    zeta = _cpg(s, o, c, tau, v_b, P, out, q)
    x_u, v_u, e, ed = s[o + 4], s[o + 5], s[o + 6], s[o + 7]
    out[q + 4] = v_u
    a_u = (P.K_filter * (P.G * zeta - x_u) - P.c_r * v_u) / P.m_r
    out[q + 5] = a_u
    k = P.k_r if P.schedule_always > 0.5 else P.K_filter
    out[q + 6] = ed
    out[q + 7] = (-k * e - P.c_r_flight * ed) / P.m_r
    return a_u


@nb.njit(cache=True, error_model="numpy")
def _rhs(y, phase, c, tau, P, out):
    """The reference's right-hand sides: flight (x_b, v_b, s), contact (x_b, x_r, v_b, v_r, s)
    and the warm-up (s alone, with the ball's velocity 0: MatsuokaRacket.warmup_states)."""
    if phase == FLIGHT_PHASE:
        out[0] = y[1]
        out[1] = -P.g
        _gen(y, 2, c, tau, y[1], P, out, 2)
    elif phase == WARMUP_PHASE:
        _gen(y, 0, c, tau, 0.0, P, out, 0)
    elif phase == CPG_PHASE:
        _cpg(y, 0, c, tau, 0.0, P, out, 0)
    else:
        x_b, x_r, v_b, v_r = y[0], y[1], y[2], y[3]
        a_u = _gen(y, 4, c, tau, v_b, P, out, 4)
        x_u, v_u = y[8], y[9]
        F = P.k_b * (x_b - x_r - P.r) + P.c_b * (v_b - v_r)
        out[0] = v_b
        out[1] = v_r
        out[2] = -P.g - F / P.m_b
        # the arm law's coefficients (bbstudy.model.contact.contact_rhs), c_r the contact's damper
        arm = P.k_r * (P.arm_reference * x_u - P.arm_spring * x_r) + P.arm_damper * P.c_r_contact * (v_u - v_r)
        out[3] = P.arm_feedforward * a_u + (arm + F) / P.m_r


@nb.njit(cache=True, error_model="numpy")
def _event(kind, y, P):
    if kind == EV_APEX:
        return y[1]
    if kind == EV_CONTACT:
        return y[0] - P.r - (y[6] + y[8])
    if kind == EV_ZETA_UP:
        return max(y[0], 0.0) - max(y[1], 0.0)
    return y[0] - y[1] - P.r


@nb.njit(cache=True, error_model="numpy")
def _rms(x, n):
    acc = 0.0
    for j in range(n):
        acc += x[j] * x[j]
    return np.sqrt(acc) / np.sqrt(n)


@nb.njit(cache=True, error_model="numpy")
def _initial_step(interval, n, phase, s, work):
    """scipy.integrate._ivp.common.select_initial_step (order 7, no max step) from ``y``,
    ``f`` of ``work`` (the solve's record, :data:`SEGMENT_DTYPE`, in an array of one)."""
    w = work[0]
    y0, f0, tmp, f1 = w.y, w.f, w.tmp, w.f1
    sc = np.empty(n)
    for j in range(n):
        sc[j] = s.atol + abs(y0[j]) * s.rtol
        tmp[j] = y0[j] / sc[j]
    d0 = _rms(tmp, n)
    for j in range(n):
        tmp[j] = f0[j] / sc[j]
    d1 = _rms(tmp, n)
    if d0 < 1e-5 or d1 < 1e-5:  # noqa: SIM108  # numba kernel: kept statement for statement with scipy's
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, interval)
    for j in range(n):
        tmp[j] = y0[j] + h0 * f0[j]
    _rhs(tmp, phase, s.c, s.tau, s.P, f1)
    for j in range(n):
        tmp[j] = (f1[j] - f0[j]) / sc[j]
    d2 = _rms(tmp, n) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:  # noqa: SIM108  # numba kernel: kept statement for statement with scipy's
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    return min(100.0 * h0, h1, interval)


@nb.njit(cache=True, error_model="numpy")
def _weighted_sum(K, idx, cnt, coef, n, out):
    """out[j] = sum over the ``cnt`` rows q in ``idx`` of K[q, j] coef[q], q ascending: for
    every j the sum scipy's dot over all rows forms, term by term, without its zero terms
    (the loop over j innermost runs along K's rows)."""
    for j in range(n):
        out[j] = 0.0
    for i in range(cnt):
        q = idx[i]
        a = coef[q]
        for j in range(n):
            out[j] += K[q, j] * a


@nb.njit(cache=True, error_model="numpy")
def _stage_sum(K, s, n, out):
    """out[j] = sum over q < s of K[q, j] A[s, q] (stage ``s``'s increment over h)."""
    _weighted_sum(K, _A_IDX[s], _A_CNT[s], _AF[s], n, out)


@nb.njit(cache=True, error_model="numpy")
def _rk_step(h, n, phase, s, work):
    """scipy's rk_step with the DOP853 tableau from ``y``, ``f`` of ``work`` into ``ynew``,
    ``fnew``; ``K`` rows 0..12 are the stages."""
    w = work[0]
    y, K, ynew, fnew, tmp = w.y, w.K, w.ynew, w.fnew, w.tmp
    for j in range(n):
        K[0, j] = w.f[j]
    for st in range(1, _NS):
        _stage_sum(K, st, n, tmp)
        for j in range(n):
            tmp[j] = y[j] + tmp[j] * h
        _rhs(tmp, phase, s.c, s.tau, s.P, K[st])
    _weighted_sum(K, _B_IDX, _B_CNT, _B, n, ynew)
    for j in range(n):
        ynew[j] = y[j] + h * ynew[j]
    _rhs(ynew, phase, s.c, s.tau, s.P, fnew)
    for j in range(n):
        K[_NS, j] = fnew[j]


@nb.njit(cache=True, error_model="numpy")
def _err_norm(y, ynew, K, h, n, rtol, atol, a5, a3):
    """scipy's DOP853 error norm; ``a5``, ``a3``: work arrays of length ``n``."""
    _weighted_sum(K, _E5_IDX, _E5_CNT, _E5, n, a5)
    _weighted_sum(K, _E3_IDX, _E3_CNT, _E3, n, a3)
    e5 = 0.0
    e3 = 0.0
    for j in range(n):
        sc = atol + max(abs(y[j]), abs(ynew[j])) * rtol
        x5 = a5[j] / sc
        x3 = a3[j] / sc
        e5 += x5 * x5
        e3 += x3 * x3
    if e5 == 0.0 and e3 == 0.0:
        return 0.0
    return abs(h) * e5 / np.sqrt((e5 + 0.01 * e3) * n)


@nb.njit(cache=True, error_model="numpy")
def _dense(t_old, h, n, phase, s, work):
    """DOP853 dense output coefficients ``F`` of ``work``, of the step from its ``y_old`` at
    ``t_old`` to its ``y`` (scipy's _dense_output_impl)."""
    w = work[0]
    y_old, y, f, K, F, tmp = w.y_old, w.y, w.f, w.K, w.F, w.tmp
    for st in range(_NS + 1, _NSE):
        _stage_sum(K, st, n, tmp)
        for j in range(n):
            tmp[j] = y_old[j] + tmp[j] * h
        _rhs(tmp, phase, s.c, s.tau, s.P, K[st])
    for j in range(n):
        dy = y[j] - y_old[j]
        F[0, j] = dy
        F[1, j] = h * K[0, j] - dy
        F[2, j] = 2.0 * dy - h * (f[j] + K[0, j])
    for r in range(_NF - 3):
        _weighted_sum(K, _D_IDX[r], _D_CNT[r], _D[r], n, tmp)
        for j in range(n):
            F[3 + r, j] = h * tmp[j]


@nb.njit(cache=True, error_model="numpy")
def _interp(t, t_old, h, y_old, F, n, out):
    x = (t - t_old) / h
    for j in range(n):
        out[j] = 0.0
    for i in range(_NF):
        row = _NF - 1 - i
        for j in range(n):
            out[j] += F[row, j]
            if i % 2 == 0:
                out[j] *= x
            else:
                out[j] *= 1.0 - x
    for j in range(n):
        out[j] += y_old[j]


@nb.njit(cache=True, error_model="numpy")
def _brentq(kind, xa, xb, t_old, h, n, P, work):
    """scipy's brentq (xtol = rtol = 4 eps, 100 iterations) on event(sol(t)), ``sol`` the
    dense output of the step from ``t_old`` (:func:`_dense`)."""
    w = work[0]
    y_old, F, tmp = w.y_old, w.F, w.tmp
    xtol = 4.0 * _EPS
    rtol = 4.0 * _EPS
    xpre, xcur = xa, xb
    xblk, fblk, spre, scur = 0.0, 0.0, 0.0, 0.0
    _interp(xpre, t_old, h, y_old, F, n, tmp)
    fpre = _event(kind, tmp, P)
    _interp(xcur, t_old, h, y_old, F, n, tmp)
    fcur = _event(kind, tmp, P)
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    for _ in range(100):
        if fpre != 0.0 and fcur != 0.0 and (np.signbit(fpre) != np.signbit(fcur)):
            xblk = xpre
            fblk = fpre
            spre = xcur - xpre
            scur = spre
        if abs(fblk) < abs(fcur):
            xpre = xcur
            xcur = xblk
            xblk = xpre
            fpre = fcur
            fcur = fblk
            fblk = fpre
        delta = (xtol + rtol * abs(xcur)) / 2.0
        sbis = (xblk - xcur) / 2.0
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
                spre = scur
                scur = stry
            else:
                spre = sbis
                scur = sbis
        else:
            spre = sbis
            scur = sbis
        xpre = xcur
        fpre = fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0 else -delta
        _interp(xcur, t_old, h, y_old, F, n, tmp)
        fcur = _event(kind, tmp, P)
    return xcur


@nb.njit(cache=True, error_model="numpy")
def _step(t, h_abs, t_bound, n, phase, s, work):
    """One accepted step from ``y`` of ``work`` at ``t`` (scipy's _step_impl): the step
    ``h_abs`` cut until the error norm is below 1, into ``ynew`` and ``fnew``. Returns
    ``(ok, t_new, h, h_abs)``, ``h_abs`` the next step's size; not ``ok`` when the step
    falls below the smallest or the norm is not finite."""
    w = work[0]
    min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
    h_abs = max(h_abs, min_step)
    rejected = False
    while True:
        if h_abs < min_step:
            return False, t, 0.0, h_abs
        h = h_abs
        t_new = t + h
        if t_new - t_bound > 0:
            t_new = t_bound
        h = t_new - t
        h_abs = abs(h)
        _rk_step(h, n, phase, s, work)
        err = _err_norm(w.y, w.ynew, w.K, h, n, s.rtol, s.atol, w.a5, w.a3)
        if not np.isfinite(err):
            return False, t, h, h_abs
        if err < 1.0:
            if err == 0.0:  # noqa: SIM108  # numba kernel: kept statement for statement with scipy's
                factor = 10.0
            else:
                factor = min(10.0, 0.9 * err ** (-1.0 / 8.0))
            if rejected:
                factor = min(1.0, factor)
            return True, t_new, h, h_abs * factor
        h_abs *= max(0.2, 0.9 * err ** (-1.0 / 8.0))
        rejected = True


@nb.njit(cache=True, error_model="numpy")
def _crossed(g_old, g_new, direction):
    """Whether an event's function crossed zero in ``direction`` over a step (scipy's
    find_active_events)."""
    return ((g_old <= 0 and g_new >= 0) and direction > 0) or ((g_old >= 0 and g_new <= 0) and direction < 0)


@nb.njit(cache=True, error_model="numpy")
def _segment(t0, y0, n, phase, c, tau, P, t_bound, ev0, ev1, rtol, atol, yout):
    """One solve_ivp(DOP853) call of the reference with up to two terminal events.

    ``ev0``/``ev1``: event kinds in the reference's order (-1 = none; ``ev1`` crosses
    downward). Returns ``(code, t_end, kind)``: code 0 = terminal event ``kind`` at
    ``t_end`` (state interpolated, as scipy does), 1 = reached ``t_bound`` (state of the
    last step), 2 = step size too small / non-finite, or more than ``P.max_steps``
    accepted steps (the reference's :class:`bbstudy.model.integration.BoundedDOP853`).
    """
    # the solve's record, in an array that the integration takes as an argument: so it
    # lives as long as the views of the record do (numba frees an array after its last use)
    work = np.empty(1, SEGMENT_DTYPE)
    return _integrate(t0, y0, n, phase, Solve(c, tau, P, rtol, atol), t_bound, ev0, ev1, yout, work)


@nb.njit(cache=True, error_model="numpy")
def _integrate(t0, y0, n, phase, s, t_bound, ev0, ev1, yout, work):
    """The steps of :func:`_segment` in its ``work`` (:data:`SEGMENT_DTYPE`): from ``y0``
    at ``t0`` to the first terminal event or ``t_bound`` (its arguments and result)."""
    P = s.P
    w = work[0]
    y, f, ynew, fnew, y_old = w.y, w.f, w.ynew, w.fnew, w.y_old
    for j in range(n):
        y[j] = y0[j]
    _rhs(y, phase, s.c, s.tau, P, f)
    t = t0
    h_abs = _initial_step(abs(t_bound - t0), n, phase, s, work)
    dir0 = 1.0 if ev0 >= EV_SEPARATION else -1.0  # separation and zeta cross upwards, the others down
    g0 = _event(ev0, y, P) if ev0 >= 0 else 0.0
    g1 = _event(ev1, y, P) if ev1 >= 0 else 0.0
    steps = 0
    while True:
        if steps >= P.max_steps:
            return 2, t, -1
        steps += 1
        ok, t_new, h, h_abs = _step(t, h_abs, t_bound, n, phase, s, work)
        if not ok:
            return 2, t, -1
        t_old = t
        for j in range(n):
            y_old[j] = y[j]
            y[j] = ynew[j]
            f[j] = fnew[j]
        t = t_new
        # events (scipy's find_active_events, then the earliest terminal root)
        a0 = False
        a1 = False
        if ev0 >= 0:
            g = _event(ev0, y, P)
            a0 = _crossed(g0, g, dir0)
            g0 = g
        if ev1 >= 0:
            g = _event(ev1, y, P)
            a1 = _crossed(g1, g, -1.0)
            g1 = g
        if a0 or a1:
            _dense(t_old, h, n, phase, s, work)
            r0 = _brentq(ev0, t_old, t, t_old, h, n, P, work) if a0 else np.inf
            r1 = _brentq(ev1, t_old, t, t_old, h, n, P, work) if a1 else np.inf
            root, kind = (r0, ev0) if r0 <= r1 else (r1, ev1)
            _interp(root, t_old, h, y_old, w.F, n, yout)
            return 0, root, kind
        if t - t_bound >= 0:
            for j in range(n):
                yout[j] = y[j]
            return 1, t, -1


#: what a run's flights and contacts share: its parameter record, the batch's rules
#: (:data:`~.loop_law.LoopRules`), the tolerances, its rows (:data:`~.loop_law.LoopRows`)
#: and a segment's end state
Run = namedtuple("Run", ("P", "rules", "rtol", "atol", "rows", "out"))


@nb.njit(cache=True, error_model="numpy")
def _run_one(start, rules, rtol, atol, rows):
    """One run, step for step the reference (simulate_continuous + MatsuokaRacket), from
    ``start`` (:data:`~.loop_law.LoopStarts`) into ``rows`` (:data:`~.loop_law.LoopRows`).

    ``rules.start_at_apex``: the start is a run's state at an apex after the laws, at time
    ``t0``, and ``deadline`` (NaN: ``t0 + MAX_FLIGHT``) that flight's end; the run then
    goes on exactly as the run it was recorded from (the flight restarts its integration
    at every apex), row 0 being the rest of that flight and its contact.
    ``rules.settle``: (tolerance [m], judged, window, ratio); tolerance > 0 stops the run at
    the first apex whose :func:`~.loop_law._settled_bound` holds, with ``stop`` = (that
    apex's bounce, the bound); later apexes stay NaN.
    """
    run = Run(start.params, rules, rtol, atol, rows, np.empty(12))
    y = np.empty(10)  # x_b, v_b and the generator's 8 states (the arm's: x_u, v_u, e, e')
    for j in range(10):
        y[j] = start.y0[j]
    c, tau, t = start.c0, start.tau0, start.t0
    x_r = y[6] + y[8]
    v_r = y[7] + y[9]
    for k in range(rules.n_bounces):
        # ---- end of contact k: MatsuokaRacket.on_contact_end (at an apex start the state
        # is already the flight's; (a + b) - a would move its last bits)
        if k > 0 or not rules.start_at_apex:
            y[8] = x_r - y[6]
            y[9] = v_r - y[7]
        code = _contact_end(rows, rules, k, t, y, c, tau, run.P)
        if code == OK:
            code, t, c, tau = _flight(run, k, y, t, _flight_end(rules, k, t, start.deadline), c, tau)
        if code == OK:
            code, t, x_r, v_r = _contact(run, y, t, c, tau)
        if code != OK:
            if code != SETTLED:
                _fail(rows.status, k, rules.n_bounces, code)
            return


@nb.njit(cache=True, error_model="numpy")
def _flight(run, k, y, t, t_stop, c, tau):
    """Flight ``k`` from ``y`` at ``t``: to the apex, where the laws run and the apex is
    recorded (:func:`~.loop_law._at_apex`; none in the first flight of an apex start), then
    to the contact's start, ``y`` the state there. Returns ``(code, t, c, tau)``: code OK,
    :data:`~.loop_law.SETTLED` when the early stop ends the run at the apex, or the
    failure's status (``SOLVER``, ``FLIGHT``: no contact before ``t_stop``)."""
    out = run.out
    ev1 = -1 if (run.rules.start_at_apex and k == 0) else EV_APEX
    while True:
        res, t_hit, kind = _segment(
            t, y, 10, FLIGHT_PHASE, c, tau, run.P, t_stop, EV_CONTACT, ev1, run.rtol, run.atol, out
        )
        if res != 0:
            return (SOLVER if res == 2 else FLIGHT), t, c, tau
        for j in range(10):
            y[j] = out[j]
        t = t_hit
        if kind == EV_CONTACT:
            return OK, t, c, tau
        c, tau, settled = _at_apex(run.rows, run.rules, k, t, y, c, tau, run.P)
        if settled:
            return SETTLED, t, c, tau
        ev1 = -1


@nb.njit(cache=True, error_model="numpy")
def _contact(run, y, t, c, tau):
    """The contact from ``y`` (the flight's state at its start) at ``t``, the racket
    absolute (``x_r`` about the reference): to the separation, or for ``T_c`` under
    ``contact_fixed``. Returns ``(code, t, x_r, v_r)``, ``y`` the ball's and the
    generator's states at its end: code OK, or ``SOLVER``, ``NO_SEP``."""
    P, out = run.P, run.out
    x_r = y[6] + y[8]
    v_r = y[7] + y[9]
    yc = np.empty(12)
    yc[0], yc[1], yc[2], yc[3] = y[0], x_r, y[1], v_r
    for j in range(8):
        yc[4 + j] = y[2 + j]
    if P.contact_fixed > 0.5:
        res, t_hit, _ = _segment(t, yc, 12, CONTACT_PHASE, c, tau, P, t + P.T_c, -1, -1, run.rtol, run.atol, out)
        ok = res == 1
    else:
        t_bound = t + MAX_CONTACT_FACTOR * P.T_c
        res, t_hit, _ = _segment(
            t, yc, 12, CONTACT_PHASE, c, tau, P, t_bound, EV_SEPARATION, -1, run.rtol, run.atol, out
        )
        ok = res == 0
    if not ok:
        return (SOLVER if res == 2 else NO_SEP), t, x_r, v_r
    y[0], y[1] = out[0], out[2]
    for j in range(8):
        y[2 + j] = out[4 + j]
    return OK, t_hit, out[1], out[3]


@nb.njit(cache=True, error_model="numpy")
def _warm_generator(s0, c, tau, P, duration, rtol, atol, out):
    """The reference's warm-up (MatsuokaRacket.warmup_states): one DOP853 solve of the
    generator alone from ``s0`` over ``duration`` [s]; NaN states when it fails."""
    res, _t_end, _kind = _segment(0.0, s0, N_STATES, WARMUP_PHASE, c, tau, P, duration, -1, -1, rtol, atol, out)
    if res != 1:
        for j in range(N_STATES):
            out[j] = np.nan


@nb.njit(cache=True, error_model="numpy")
def _cpg_crossings(s0, P, t_settle, t_end, skip, rtol, atol, crossings, states):
    """Upward zero crossings of zeta of the CPG alone (tau = c = 1) in ``(t_settle, t_end]``:
    DOP853 from ``s0`` at t = 0, then from each crossing (brentq on the dense output)
    ``skip`` without events (no crossing found twice) and on to the next. Fills
    ``crossings`` and the states there ``states``; returns their number, -1 on failure."""
    y = np.empty(4)
    out = np.empty(4)
    res, t, _ = _segment(0.0, s0, 4, CPG_PHASE, 1.0, 1.0, P, t_settle, -1, -1, rtol, atol, out)
    if res != 1:
        return -1
    for j in range(4):
        y[j] = out[j]
    k = 0
    while k < crossings.size:
        res, t_hit, _ = _segment(t, y, 4, CPG_PHASE, 1.0, 1.0, P, t_end, EV_ZETA_UP, -1, rtol, atol, out)
        if res == 2:
            return -1
        if res == 1:
            return k
        crossings[k] = t_hit
        for j in range(4):
            states[k, j] = out[j]
            y[j] = out[j]
        k += 1
        res, t, _ = _segment(t_hit, y, 4, CPG_PHASE, 1.0, 1.0, P, min(t_hit + skip, t_end), -1, -1, rtol, atol, out)
        if res != 1:
            return -1
        for j in range(4):
            y[j] = out[j]
        if t >= t_end:
            return k
    return k


@nb.njit(cache=True, error_model="numpy")
def _cpg_zeta(s0, ts, P, rtol, atol, zs):
    """zeta of the CPG alone (tau = c = 1) at the times ``ts`` from ``s0`` at ``ts[0]``:
    one DOP853 segment to each next time (steps far below the tolerances' size)."""
    y = np.empty(4)
    out = np.empty(4)
    for j in range(4):
        y[j] = s0[j]
    zs[0] = max(y[0], 0.0) - max(y[1], 0.0)
    for i in range(1, ts.size):
        res, _t, _ = _segment(ts[i - 1], y, 4, CPG_PHASE, 1.0, 1.0, P, ts[i], -1, -1, rtol, atol, out)
        if res != 1:
            zs[i] = np.nan
            return
        for j in range(4):
            y[j] = out[j]
        zs[i] = max(y[0], 0.0) - max(y[1], 0.0)


@nb.njit(cache=True, parallel=True, error_model="numpy")
def _run_batch(starts, rules, rtol, atol, rows):
    """The runs of a batch (:func:`~.batch.batch_arrays`' ``starts``, ``rules`` and
    ``rows``), each :func:`_run_one` of its entries."""
    for i in nb.prange(starts.y0.shape[0]):
        start = LoopStarts(
            starts.y0[i], starts.c0[i], starts.tau0[i], starts.params[i], starts.t0[i], starts.deadline[i]
        )
        _run_one(start, rules, rtol, atol, _run_rows(rows, i))
