"""Exact integration of the Matsuoka loop: piecewise-affine propagation, event to event.

Between events the loop is linear in its augmented state (the ball, the CPG in one sign
pattern of ``(u1, u2)``, the arm, the tonic input ``c`` and a constant 1), so a step is
a matrix exponential computed once per parameter set, and every event is the first zero
of a linear function of the state, found by a bracketing that cannot skip a crossing.
The design, the bound it rests on and the checks: ``docs/design.md``, section
``bbstudy.engines.fast``, "The exact engine".
"""

from __future__ import annotations

# Cached although these kernels call loop_law's (_contact_end, _at_apex, ...) and freeze
# other modules' constants, which numba's own check of a cached kernel (its file) misses:
# numba's cache folder is keyed on every module a kernel reads (bbstudy.io.kernel_sources).
import functools
from collections import namedtuple

import numba as nb
import numpy as np

from bbstudy.engines.fast.batch import batch_arrays, batch_runs
from bbstudy.engines.fast.loop_law import (
    FLIGHT,
    NO_SEP,
    OK,
    PARAM_NAMES,
    SETTLED,
    SOLVER,
    LoopStarts,
    _at_apex,
    _contact_end,
    _fail,
    _flight_end,
    _run_rows,
    param_record,
)
from bbstudy.engines.ode import MAX_CONTACT_FACTOR

#: augmented state: ball, CPG, reference filter, then (e, e') in flight or (x_r, v_r) in
#: contact, the tonic input c and the constant 1
XB, VB, U1, U2, V1, V2, XU, VU, P8, Q9, CC, ONE = range(12)
NZ = 12
NDYN = 10  # the states that move (c and 1 are constant between apexes)

#: phases; a piece is a phase in one sign pattern: 4 * phase + 2 * (u1 > 0) + (u2 > 0)
FLIGHT_PHASE, CONTACT_PHASE, WARMUP_PHASE = 0, 1, 2
N_PIECES = 12

#: events: their linear functions of the state, per phase (at most 4)
EV_CONTACT, EV_APEX, EV_U1, EV_U2, EV_SEPARATION, EV_ZETA = 0, 1, 2, 3, 4, 5
N_EV = 4

#: Taylor degree of a step (its remainder below 1e-17 of the state at THETA)
DEGREE = 18
#: [-] a piece's step h makes ||D^-1 A D|| h = THETA (D: the piece's balancing scale)
THETA = 1.0

#: a run's scratch, one record (in an array of one, :func:`new_work`): the propagated state
#: ``state``, a product ``tmp``, the rate, a Taylor term, the search's interval ends (a
#: stack of up to WORK_WIDTH), an event's polynomial ``poly`` and its values at the ends
#: of an interval (``ga``, ``gb``) and Newton's (``newton``), the phase's event kinds (as
#: floats), which are armed, their sides, and the events' values and first derivatives at
#: a step's start (``lanes``). The kernels read a record's arrays without the atomic
#: reference counts an array's row views cost.
WORK_WIDTH = 64
WORK_DTYPE = np.dtype(
    [(name, np.float64, (NZ,)) for name in ("state", "tmp", "rate", "term")]
    + [("left", np.float64, (WORK_WIDTH,)), ("right", np.float64, (WORK_WIDTH,))]
    + [("poly", np.float64, (DEGREE + 1,)), ("ga", np.float64, (3,)), ("gb", np.float64, (3,))]
    + [("newton", np.float64, (3,))]
    + [(name, np.float64, (N_EV,)) for name in ("kinds", "armed", "sides")]
    + [("lanes", np.float64, (5 * N_EV,))],
    align=True,
)

_EPS = float(np.finfo(float).eps)

#: a piece (:func:`build_piece`), one record: its matrix ``At`` and its step's ``e^{A h}``
#: ``Phi`` (both transposed), the events' Taylor rows ``R``, their derivatives' bounds
#: ``Beta`` (the balancing scales in its last row), the step ``h``, the propagator's bound
#: ``E``, and whether it is built. A parameter set's pieces are an array of N_PIECES of them
#: (:func:`new_pieces`, a batch's per group; :func:`_own_pieces`): a kernel reads a
#: record's fields without the reference counts an array's views and a tuple's arrays cost.
PIECE_DTYPE = np.dtype(
    [
        ("At", np.float64, (NZ, NZ)),
        ("Phi", np.float64, (NZ, NZ)),
        ("R", np.float64, (NZ, (DEGREE + 1) * N_EV)),
        ("Beta", np.float64, (N_EV + 1, NDYN)),
        ("h", np.float64),
        ("E", np.float64),
        ("built", np.bool_),
    ],
    align=True,
)
#: what a run's segments share: its parameter record ``P``, the steps' size ``theta``, its
#: pieces (records of :data:`PIECE_DTYPE`), its counters ``stats`` (``ST_*``) and its
#: scratch ``work`` (:data:`WORK_DTYPE`, :func:`new_work`)
Solver = namedtuple("Solver", ("P", "theta", "pieces", "stats", "work"))
#: what a run's flights and contacts share: its :data:`Solver`, the batch's rules
#: (:data:`~.loop_law.LoopRules`) and its rows (:data:`~.loop_law.LoopRows`)
Run = namedtuple("Run", ("solver", "rules", "rows"))
#: one step of :func:`advance`: its start ``t``, its ``length`` and the scaled rate
#: ``||D^-1 (A z)_dyn||_inf`` of the moving states there
Step = namedtuple("Step", ("t", "length", "rate"))


@nb.njit(cache=True, error_model="numpy")
def _piece_matrix(P, tau, phase, s1, s2, A):
    """The augmented matrix ``A`` (12 x 12) of ``phase`` with ``y_i = s_i u_i``."""
    for i in range(NZ):
        for j in range(NZ):
            A[i, j] = 0.0
    taup = P.tau_ratio * tau
    kap = P.coupling_gain / np.sqrt(2.0 * P.g * P.target)
    if phase == WARMUP_PHASE:
        kap = 0.0  # the ball at rest
    # CPG: tau u1' = c - u1 - beta v1 - w y2 + kap v_b, tau' v1' = -v1 + y1
    A[U1, CC] = 1.0 / tau
    A[U1, U1] = -1.0 / tau
    A[U1, V1] = -P.beta / tau
    A[U1, U2] = -P.w * s2 / tau
    A[U1, VB] = kap / tau
    A[U2, CC] = 1.0 / tau
    A[U2, U2] = -1.0 / tau
    A[U2, V2] = -P.beta / tau
    A[U2, U1] = -P.w * s1 / tau
    A[U2, VB] = -kap / tau
    A[V1, V1] = -1.0 / taup
    A[V1, U1] = s1 / taup
    A[V2, V2] = -1.0 / taup
    A[V2, U2] = s2 / taup
    # reference filter: m_r x_u'' = K_f (G zeta - x_u) - c_f x_u', zeta = y1 - y2 (c_f: its damper)
    A[XU, VU] = 1.0
    A[VU, U1] = P.K_filter * P.G * s1 / P.m_r
    A[VU, U2] = -P.K_filter * P.G * s2 / P.m_r
    A[VU, XU] = -P.K_filter / P.m_r
    A[VU, VU] = -P.c_r / P.m_r
    if phase == CONTACT_PHASE:
        # ball and racket (absolute x_r), F = k_b (x_b - x_r - r) + c_b (v_b - v_r)
        kb, cb, mb, mr = P.k_b, P.c_b, P.m_b, P.m_r
        A[XB, VB] = 1.0
        A[VB, XB] = -kb / mb
        A[VB, P8] = kb / mb
        A[VB, VB] = -cb / mb
        A[VB, Q9] = cb / mb
        A[VB, ONE] = -P.g + kb * P.r / mb
        A[P8, Q9] = 1.0
        # the arm law's coefficients (bbstudy.model.contact.contact_rhs), c_r the contact's
        # damper: v_r' = ff a_u + (k_r (ref x_u - spr x_r) + dmp c_r (v_u - v_r) + F) / m_r
        if P.arm_feedforward != 0.0:  # a_u's row, fed forward
            for j in range(NZ):
                A[Q9, j] = P.arm_feedforward * A[VU, j]
        if P.arm_reference != 0.0:
            A[Q9, XU] += P.arm_reference * P.k_r / mr
        A[Q9, VU] += P.arm_damper * P.c_r_contact / mr
        A[Q9, P8] += -P.arm_spring * P.k_r / mr - kb / mr
        A[Q9, Q9] += -P.arm_damper * P.c_r_contact / mr - cb / mr
        A[Q9, XB] += kb / mr
        A[Q9, VB] += cb / mr
        A[Q9, ONE] += -kb * P.r / mr
    else:
        if phase == FLIGHT_PHASE:
            A[XB, VB] = 1.0
            A[VB, ONE] = -P.g
        # deviation e = x_r - x_u: m_r e'' = -k e - c e' (k, c: bbstudy.model.matsuoka.flight_arm)
        k = P.k_r if P.schedule_always > 0.5 else P.K_filter
        A[P8, Q9] = 1.0
        A[Q9, P8] = -k / P.m_r
        A[Q9, Q9] = -P.c_r_flight / P.m_r


@nb.njit(cache=True, error_model="numpy")
def _event_row(kind, P, s1, s2, a):
    """The event's linear function ``g = a . z`` (in the piece with ``y_i = s_i u_i``)."""
    for j in range(NZ):
        a[j] = 0.0
    if kind == EV_CONTACT:  # x_b - r - (x_u + e), downward
        a[XB], a[ONE], a[XU], a[P8] = 1.0, -P.r, -1.0, -1.0
    elif kind == EV_APEX:
        a[VB] = 1.0
    elif kind == EV_U1:
        a[U1] = 1.0
    elif kind == EV_U2:
        a[U2] = 1.0
    elif kind == EV_SEPARATION:  # x_b - x_r - r, upward
        a[XB], a[P8], a[ONE] = 1.0, -1.0, -P.r
    elif kind == EV_ZETA:  # zeta = y1 - y2, upward (the CPG's measurement)
        a[U1], a[U2] = s1, -s2


@nb.njit(cache=True, error_model="numpy")
def phase_events(phase, out):
    """The event kinds of ``phase`` into ``out`` (-1: none)."""
    for i in range(N_EV):
        out[i] = -1
    if phase == FLIGHT_PHASE:
        out[0], out[1], out[2], out[3] = EV_CONTACT, EV_APEX, EV_U1, EV_U2
    elif phase == CONTACT_PHASE:
        out[0], out[1], out[2] = EV_SEPARATION, EV_U1, EV_U2
    else:
        out[0], out[1], out[2] = EV_U1, EV_U2, EV_ZETA


@nb.njit(cache=True, error_model="numpy")
def _balance(A, d):
    """Powers-of-two scales ``d`` of the moving states such that ``D^-1 A D`` has rows and
    columns of similar size (Parlett and Reinsch's balancing; states without a row or a
    column keep 1). Any ``d > 0`` keeps the bounds valid; balancing keeps them tight."""
    for i in range(NDYN):
        d[i] = 1.0
    for _sweep in range(40):
        done = True
        for i in range(NDYN):
            c = 0.0
            r = 0.0
            for j in range(NDYN):
                if j != i:
                    c += abs(A[j, i]) * d[i] / d[j]  # column i of D^-1 A D
                    r += abs(A[i, j]) * d[j] / d[i]  # row i
            if c == 0.0 or r == 0.0:
                continue
            f = 1.0
            s = c + r
            while c < r / 2.0:
                c *= 2.0
                r /= 2.0
                f *= 2.0
            while c >= r * 2.0:
                c /= 2.0
                r *= 2.0
                f /= 2.0
            if c + r < 0.95 * s:
                done = False
                d[i] *= f
        if done:
            break


@nb.njit(cache=True, error_model="numpy")
def _taylor_matrix(A, h, out, tmp, term):
    """``out = e^{A h}`` by its Taylor series to :data:`DEGREE` (``||A h||`` about 1)."""
    for i in range(NZ):
        for j in range(NZ):
            term[i, j] = 1.0 if i == j else 0.0
            out[i, j] = term[i, j]
    for k in range(1, DEGREE + 1):
        for i in range(NZ):
            for j in range(NZ):
                acc = 0.0
                for q in range(NZ):
                    acc += A[i, q] * term[q, j]
                tmp[i, j] = acc * (h / k)
        for i in range(NZ):
            for j in range(NZ):
                term[i, j] = tmp[i, j]
                out[i, j] += tmp[i, j]


@nb.njit(cache=True, error_model="numpy")
def _propagator_bound(A, d, h, theta):
    """A bound on ``sup ||D^-1 e^{A s} D||_inf`` over ``0 <= s <= h`` (the moving states):
    ``sum_k ||(D^-1 A D h)^k|| / k!`` to DEGREE, each power's own norm (far below
    ``e^theta`` where the modes decay or turn), plus the rest of ``e^theta``'s series."""
    B = np.empty((NDYN, NDYN))
    term = np.eye(NDYN)
    nxt = np.empty((NDYN, NDYN))
    for i in range(NDYN):
        for j in range(NDYN):
            B[i, j] = A[i, j] * d[j] / d[i] * h
    total = 1.0
    for k in range(1, DEGREE + 1):
        worst = 0.0
        for i in range(NDYN):
            row = 0.0
            for j in range(NDYN):
                acc = 0.0
                for q in range(NDYN):
                    acc += B[i, q] * term[q, j]
                nxt[i, j] = acc / k
                row += abs(nxt[i, j])
            worst = max(worst, row)
        for i in range(NDYN):
            for j in range(NDYN):
                term[i, j] = nxt[i, j]
        total += worst
    rest = 0.0  # theta^k / k! for k > DEGREE bounds the powers beyond
    f = 1.0
    for k in range(1, DEGREE + 30):
        f *= theta / k
        if k > DEGREE:
            rest += f
    return total * (1.0 + 1e-12) + rest


@nb.njit(cache=True, error_model="numpy")
def build_piece(P, tau, piece, pieces, theta=THETA):
    """Everything the steps of ``piece`` (phase ``piece // 4``, the neurons' signs its low
    bits) need, into its record of ``pieces`` (:data:`PIECE_DTYPE`): its matrix ``At`` and
    step ``h`` and ``e^{A h}`` ``Phi`` (both transposed), the events' rows
    (:func:`_event_rows`), with ``E >= sup ||D^-1 e^{A s} D||`` over a step."""
    phase, s1, s2 = piece // 4, float((piece >> 1) & 1), float(piece & 1)
    A = np.empty((NZ, NZ))
    _piece_matrix(P, tau, phase, s1, s2, A)
    d = np.empty(NDYN)
    _balance(A, d)
    nu = 0.0  # ||D^-1 A D||_inf over the moving states
    for i in range(NDYN):
        row = 0.0
        for j in range(NDYN):
            row += abs(A[i, j]) * d[j] / d[i]
        nu = max(nu, row)
    h = theta / nu if nu > 0.0 else 1.0
    pc = pieces[piece]
    pc.h = h
    pc.E = _propagator_bound(A, d, h, nu * h)
    tmp = np.empty((NZ, NZ))
    term = np.empty((NZ, NZ))
    step = np.empty((NZ, NZ))
    _taylor_matrix(A, h, step, tmp, term)
    # stored transposed (a column of A contiguous), so that a product A z sums along
    # independent lanes: the kernels' loops vectorise without reordering any sum
    At, Phi = pc.At, pc.Phi
    for i in range(NZ):
        for j in range(NZ):
            At[j, i] = A[i, j]
            Phi[j, i] = step[i, j]
    _event_rows(P, phase, s1, s2, A, d, pc)


@nb.njit(cache=True, error_model="numpy")
def _event_rows(P, phase, s1, s2, A, d, pc):
    """Per event of ``phase`` the rows ``a A^k`` (k <= DEGREE, the event's Taylor
    coefficients; ``pc.R[:, k * N_EV + e]``: events last, so that one pass over the
    state gives every event's first derivatives in independent lanes) and the bounds
    ``beta_k = ||(a A^(k-1)) D||_1`` of its derivatives (k = 1..4) on the scaled moving
    state (``d``: the balancing scales, which ride along in ``Beta``'s last row)."""
    R, Beta = pc.R, pc.Beta
    kinds = np.empty(N_EV, dtype=np.int64)
    phase_events(phase, kinds)
    a = np.empty(NZ)
    rows = np.empty((DEGREE + 1, NZ))
    for e in range(N_EV):
        if kinds[e] < 0:
            for j in range(NZ):
                for k in range(DEGREE + 1):
                    R[j, k * N_EV + e] = 0.0
            continue
        _event_row(kinds[e], P, s1, s2, a)
        for j in range(NZ):
            rows[0, j] = a[j]
        for k in range(1, DEGREE + 1):
            for j in range(NZ):
                acc = 0.0
                for q in range(NZ):
                    acc += rows[k - 1, q] * A[q, j]
                rows[k, j] = acc
        for k in range(DEGREE + 1):
            for j in range(NZ):
                R[j, k * N_EV + e] = rows[k, j]
        # beta_k = ||(a A^(k-1))_dyn D||_1: |g^(k)| <= beta_k ||D^-1 y||, y = the moving part of A z
        for k in range(1, 5):
            acc = 0.0
            for j in range(NDYN):
                acc += abs(rows[k - 1, j]) * d[j]
            Beta[e, k] = acc
        Beta[e, 0] = 0.0
    for j in range(NDYN):
        Beta[N_EV, j] = d[j]  # the scales ride along in the last row


@nb.njit(cache=True, error_model="numpy")
def _scaled_rate(AT, z, d, y):
    """``||D^-1 y||_inf``, ``y`` the moving part of ``A z`` (``AT``: ``A`` transposed)."""
    for i in range(NZ):
        y[i] = 0.0
    for q in range(NZ):
        zq = z[q]
        for i in range(NZ):
            y[i] += AT[q, i] * zq
    n = 0.0
    for i in range(NDYN):
        n = max(n, abs(y[i]) / d[i])
    return n


@nb.njit(cache=True, error_model="numpy")
def _poly(c, x, out):
    """``G(x), G'(x), G''(x)`` of ``G = sum c_k x^k`` into ``out``."""
    p0 = 0.0
    p1 = 0.0
    p2 = 0.0
    for k in range(c.size - 1, -1, -1):
        p2 = p2 * x + 2.0 * p1
        p1 = p1 * x + p0
        p0 = p0 * x + c[k]
    out[0], out[1], out[2] = p0, p1, p2


@nb.njit(cache=True, error_model="numpy")
def _stays_above(g0, g1, g2, M, floor, span):
    """Whether ``g0 + g1 s + g2 s^2 / 2 - M s^3 / 6 > floor`` for every ``s`` in
    ``[0, span]`` (its value at both ends and at its interior critical points)."""
    if not g0 > floor:
        return False
    if not g0 + span * (g1 + span * (0.5 * g2 - span * M / 6.0)) > floor:
        return False
    # interior critical points: g1 + g2 s - M s^2 / 2 = 0
    if M > 0.0:
        disc = g2 * g2 + 2.0 * M * g1
        if disc >= 0.0:
            sq = np.sqrt(disc)
            for s in ((g2 - sq) / M, (g2 + sq) / M):
                if 0.0 < s < span and not g0 + s * (g1 + s * (0.5 * g2 - s * M / 6.0)) > floor:
                    return False
    elif g2 > 0.0:
        s = -g1 / g2
        if 0.0 < s < span and not g0 + 0.5 * g1 * s > floor:
            return False
    return True


@nb.njit(cache=True, error_model="numpy")
def _first_zero(c, side, M, margin, length, t_scale, work):
    """The first ``x`` in ``(0, length]`` where ``side * G`` crosses zero and goes on below
    ``-margin`` (past its round-off), NaN if it does not: ``G`` the event's Taylor
    polynomial over the step, ``M`` the bound on the magnitude of its third derivative.

    Intervals are examined left first; one is dismissed when the cubic lower bound
    (:func:`_stays_above`) keeps ``side * g`` above ``-margin`` on it, and a crossing is
    taken from one where ``side * g`` ends below ``-margin`` and provably decreases
    throughout, then refined by safeguarded Newton steps to round-off. The bound holds
    for the exact ``g``, so no crossing that goes past round-off is skipped; a function
    that only grazes zero within round-off (or settles on it) has none. ``work``: the
    scratch of :func:`new_work`."""
    w = work[0]
    sa = w.left
    sb = w.right
    n = 1
    sa[0], sb[0] = 0.0, length
    ga = w.ga
    gb = w.gb
    resolution = 4.0 * _EPS * t_scale  # the time's round-off, in the step's variable
    while n > 0:
        n -= 1
        a, b = sa[n], sb[n]
        _poly(c, a, ga)
        g0, g1, g2 = side * ga[0], side * ga[1], side * ga[2]
        span = b - a
        if _stays_above(g0, g1, g2, M, -margin, span):
            continue
        _poly(c, b, gb)
        gend = side * gb[0]
        # a crossing past round-off, side g' < 0 throughout [a, b]: the one zero there
        slope_max = g1 + abs(g2) * span + 0.5 * M * span * span
        if gend <= -margin and slope_max < 0.0:
            return _refine(c, side, a, b, w.newton)
        if span <= resolution or n >= 62:
            if gend <= -margin:
                return _refine(c, side, a, b, w.newton) if g0 > 0.0 else b
            continue  # nothing past round-off here
        mid = 0.5 * (a + b)
        # right half below, left half on top: it is taken first
        sa[n], sb[n] = mid, b
        sa[n + 1], sb[n + 1] = a, mid
        n += 2
    return np.nan


@nb.njit(cache=True, error_model="numpy")
def _refine(c, side, a, b, out):
    """The zero of ``G`` in ``[a, b]`` (``side G(a) > 0 >= side G(b)``, one zero): Newton's
    steps, bisection where they would leave the bracket, until the bracket is round-off.
    Returns its right end: the state there has crossed (to round-off). ``out``: three
    floats of scratch."""
    x = 0.5 * (a + b)
    for _ in range(200):
        _poly(c, x, out)
        f = side * out[0]
        if f > 0.0:
            a = x
        else:
            b = x
            if f == 0.0:
                break
        if b - a <= 2.0 * _EPS * b:
            break
        df = side * out[1]
        x_new = x - f / df if df != 0.0 else 0.5 * (a + b)
        if not (a < x_new < b):
            x_new = 0.5 * (a + b)
        if x_new in (a, b):
            break
        x = x_new
    return b


@nb.njit(cache=True, error_model="numpy")
def _taylor_state(AT, z, s, d, out, tmp, term):
    """``out = e^{A s} z`` by the Taylor series (``s <= h``; ``AT``: ``A`` transposed),
    summed until a term is below 1e-18 of the sum in the scaled norm ``||D^-1 .||_inf``
    (``d``: the piece's balancing scales; a norm-wise test, as a component that is zero
    at an event would otherwise hold the sum to the last term; ``tmp``, ``term``:
    scratch)."""
    for j in range(NZ):
        out[j] = z[j]
        term[j] = z[j]
    for k in range(1, DEGREE + 1):
        f = s / k
        for i in range(NZ):
            tmp[i] = 0.0
        for q in range(NZ):
            tq = term[q] * f
            for i in range(NZ):
                tmp[i] += AT[q, i] * tq
        for i in range(NZ):
            term[i] = tmp[i]
            out[i] += tmp[i]
        size = 0.0
        norm = 0.0
        for i in range(NDYN):
            size = max(size, abs(tmp[i]) / d[i])
            norm = max(norm, abs(out[i]) / d[i])
        if size <= 1e-18 * norm:
            break


#: at most this many steps between two events (a segment that needs more fails: solver)
MAX_EXACT_STEPS = 100_000
ADVANCE_LIMIT, ADVANCE_FAILED = -1, -2
#: the counters of a run's work (``stats``): full steps, steps cut at a time limit, event tests
#: dismissed by the first-order bound, by the cubic bound, polynomial searches, events
ST_STEP, ST_PARTIAL, ST_FAR, ST_CUBIC, ST_SEARCH, ST_EVENT = range(6)
N_STATS = 6


@nb.njit(cache=True, error_model="numpy")
def advance(z, t, t_limit, piece, just, solver):
    """Propagate ``z`` from ``t`` in ``piece`` to its first armed event or to ``t_limit``.

    The phase's events are in the scratch (``kinds``; ``armed[e]``: whether event ``e``
    counts; ``sides[e]``: the sign of its function now, +1 or -1); ``just``: the slot of the
    event just taken (its function is zero at the start), or -1. Returns ``(slot,
    t_event)``, ``z`` the state there; ``slot`` :data:`ADVANCE_LIMIT` at ``t_limit``,
    :data:`ADVANCE_FAILED` for a non-finite state or more than :data:`MAX_EXACT_STEPS` steps."""
    pc, work, stats = solver.pieces[piece], solver.work, solver.stats
    AT, PT, RP, B, h, E = pc.At, pc.Phi, pc.R, pc.Beta, pc.h, pc.E
    d = B[N_EV]
    w = work[0]
    kinds, armed, sides = w.kinds, w.armed, w.sides
    znew, y = w.state, w.rate
    # g_e and its first three derivatives now (lane 4 k + e), and |terms| of g_e (16 + e)
    lanes = w.lanes
    first = True
    for _step in range(MAX_EXACT_STEPS):
        length = h
        last = False
        if t + h >= t_limit:
            length = t_limit - t
            last = True
        Ny = _scaled_rate(AT, z, d, y)
        if not np.isfinite(Ny):
            return ADVANCE_FAILED, t
        _event_lanes(RP, z, lanes)
        step = Step(t, length, Ny)
        best = np.inf
        slot = -1
        for e in range(N_EV):
            if kinds[e] < 0 or not armed[e] > 0.0:
                continue
            if kinds[e] == EV_ZETA and piece & 3 == 0:
                continue  # both neurons off: zeta is zero throughout
            zero = first and just == e  # the event just taken: its function is zero here, to round-off
            verdict, M, margin = _bound(e, 0.0 if zero else lanes[e], sides[e], lanes, B, E, step)
            stats[verdict] += 1
            if verdict == ST_SEARCH:
                root = _search(RP, e, z, sides[e], M, margin, zero, step, work)
                if not np.isnan(root) and root < best:
                    best = root
                    slot = e
        if slot >= 0:
            stats[ST_EVENT] += 1
            _move(AT, z, best * length, d, work)
            return slot, t + best * length
        if last:
            stats[ST_PARTIAL] += 1
            _move(AT, z, length, d, work)
            return ADVANCE_LIMIT, t_limit
        _full_step(PT, z, znew)
        t = t + h
        stats[ST_STEP] += 1
        first = False
    return ADVANCE_FAILED, t


@nb.njit(cache=True, error_model="numpy", inline="always")
def _event_lanes(RP, z, lanes):
    """Each event's function and its first three derivatives at ``z`` (lane ``4 k + e``),
    and the sum of the magnitudes of its terms (lane ``16 + e``, its round-off's scale)."""
    for m in range(5 * N_EV):
        lanes[m] = 0.0
    for j in range(NZ):
        zj = z[j]
        for m in range(4 * N_EV):
            lanes[m] += RP[j, m] * zj
        for e in range(N_EV):
            lanes[4 * N_EV + e] += abs(RP[j, e] * zj)


@nb.njit(cache=True, error_model="numpy", inline="always")
def _bound(e, g0, side, lanes, B, E, step):
    """Whether event ``e``'s function ``g`` (``g0`` now, on ``side``) may reach zero over
    ``step``: :data:`ST_FAR` when the first-order bound, or the slope now with a bound on
    the curvature, keeps it away; :data:`ST_CUBIC` when the cubic bound in x = s / length
    does (:func:`_stays_above`); else :data:`ST_SEARCH`. Returns ``(verdict, M, margin)``,
    ``M`` the bound on the third derivative over the step and ``margin`` the round-off
    and truncation of ``g``'s polynomial, both in x. ``B``: the piece's ``Beta``, ``E``
    its propagator's bound."""
    length, Ny = step.length, step.rate
    size = lanes[4 * N_EV + e]
    slope = B[e, 1] * E * Ny  # |g'| <= slope over the step
    margin = 64.0 * _EPS * size
    # far from zero: the first-order bound dismisses the step
    if side * g0 - slope * length > -margin:
        return ST_FAR, 0.0, margin
    g1 = lanes[N_EV + e]
    g2 = lanes[2 * N_EV + e]
    g3 = lanes[3 * N_EV + e]
    # or the slope now and a bound on the curvature over the step
    if side * g0 - length * (abs(g1) + 0.5 * length * B[e, 2] * E * Ny) > -margin:
        return ST_FAR, 0.0, margin
    # near: the cubic bound, in x = s / length
    g1 *= length
    g2 *= length * length
    # the third derivative over the step: its value now and a bound on the fourth's
    M = min(B[e, 3] * E * Ny, abs(g3) + length * B[e, 4] * E * Ny) * length**3
    # round-off of G, and its truncation (below 1e-17 of its first-order change at THETA)
    margin += 64.0 * _EPS * (abs(g1) + 0.5 * abs(g2)) + 1e-15 * slope * length
    if _stays_above(side * g0, side * g1, side * g2, M, -margin, 1.0):
        return ST_CUBIC, M, margin
    return ST_SEARCH, M, margin


@nb.njit(cache=True, error_model="numpy")
def _search(RP, e, z, side, M, margin, zero, step, work):
    """The first zero of event ``e``'s Taylor polynomial over ``step`` (in x = s / length,
    :func:`_first_zero`; NaN if none), ``M`` and ``margin`` from :func:`_bound`; ``zero``:
    its function is zero at the start (the event just taken)."""
    length = step.length
    coef = work[0].poly
    for k in range(DEGREE + 1):
        coef[k] = 0.0
    for j in range(NZ):
        zj = z[j]
        for k in range(DEGREE + 1):
            coef[k] += RP[j, k * N_EV + e] * zj
    fact = 1.0
    for k in range(1, DEGREE + 1):
        fact *= length / k
        coef[k] *= fact
        margin += 64.0 * _EPS * abs(coef[k])
    # the terms that cannot move G by a thousandth of its round-off are left out
    deg = DEGREE
    while deg > 3 and abs(coef[deg]) <= 1e-3 * margin:
        deg -= 1
    if zero:
        coef[0] = 0.0
    return _first_zero(coef[: deg + 1], side, M, margin, 1.0, (step.t + length) / length, work)


@nb.njit(cache=True, error_model="numpy")
def _move(AT, z, s, d, work):
    """``z = e^{A s} z`` by the Taylor series (:func:`_taylor_state`), to an event or a
    time limit within the step."""
    w = work[0]
    znew = w.state
    _taylor_state(AT, z, s, d, znew, w.tmp, w.term)
    for j in range(NZ):
        z[j] = znew[j]


@nb.njit(cache=True, error_model="numpy", inline="always")
def _full_step(PT, z, znew):
    """``z = e^{A h} z``: a full step by the piece's propagator (``PT``, transposed)."""
    for i in range(NZ):
        znew[i] = 0.0
    for q in range(NZ):
        zq = z[q]
        for i in range(NZ):
            znew[i] += PT[q, i] * zq
    for j in range(NZ):
        z[j] = znew[j]


@nb.njit(cache=True, error_model="numpy")
def _init_sides(z, piece, kinds, RP, sides):
    """Each event's side from its function's sign (``RP``: the piece's rows); a neuron's
    from the piece's pattern."""
    for e in range(N_EV):
        if kinds[e] < 0:
            continue
        if kinds[e] == EV_U1:
            sides[e] = 1.0 if (piece & 2) else -1.0
        elif kinds[e] == EV_U2:
            sides[e] = 1.0 if (piece & 1) else -1.0
        else:
            g = 0.0
            for j in range(NZ):
                g += RP[j, e] * z[j]
            sides[e] = 1.0 if g >= 0.0 else -1.0


@nb.njit(cache=True, error_model="numpy")
def pattern_piece(phase, z):
    """The piece of ``phase`` for the neurons' signs in ``z`` (``y_i = max(0, u_i)``)."""
    return 4 * phase + (2 if z[U1] > 0.0 else 0) + (1 if z[U2] > 0.0 else 0)


@nb.njit(cache=True, error_model="numpy")
def _ensure(solver, tau, piece):
    """``piece`` of the run's pieces, built now if it is not yet."""
    pieces = solver.pieces
    if not pieces[piece].built:
        build_piece(solver.P, tau, piece, pieces, solver.theta)
        pieces[piece].built = True


SEG_EVENT, SEG_LIMIT, SEG_FAILED = 0, 1, 2


@nb.njit(cache=True, error_model="numpy")
def segment(z, t, t_limit, phase, armed_mask, just_kind, tau, solver):
    """One phase from ``t``: through the neurons' switches to the first armed event of
    ``phase`` (``armed_mask``: a bit per slot; the switches are always armed) or to
    ``t_limit``. ``just_kind``: the event that started the phase (its function is zero
    now), or -1. Returns ``(code, t_end, kind)``: :data:`SEG_EVENT` and the event's kind,
    :data:`SEG_LIMIT` at ``t_limit``, or :data:`SEG_FAILED`. ``solver``: the run's
    :data:`Solver` (its scratch allocated once a run: a segment is too short to pay for
    its own)."""
    work = solver.work
    w = work[0]
    kinds, sides = w.kinds, w.sides  # the kinds held as floats
    just = _arm(phase, armed_mask, just_kind, w)
    piece = pattern_piece(phase, z)
    _ensure(solver, tau, piece)
    _init_sides(z, piece, kinds, solver.pieces[piece].R, sides)
    if just >= 0:
        # the function that started the phase is zero now, on its way to the other side
        sides[just] = 1.0 if kinds[just] == EV_CONTACT or kinds[just] == EV_ZETA else -1.0
    for _n in range(MAX_EXACT_STEPS):  # switches
        slot, t_new = advance(z, t, t_limit, piece, just, solver)
        t = t_new
        if slot == ADVANCE_FAILED:
            return SEG_FAILED, t, -1
        if slot == ADVANCE_LIMIT:
            return SEG_LIMIT, t, -1
        kind = int(kinds[slot])
        if kind not in (EV_U1, EV_U2):
            # contact and apex fire downward, separation upward; the other way is silent
            downward = sides[slot] > 0.0
            if downward == (kind not in (EV_SEPARATION, EV_ZETA)):
                return SEG_EVENT, t, kind
            sides[slot] = -sides[slot]
            just = slot
            continue
        piece, rises = _switch(z, piece, kind, slot, tau, solver)
        just = slot
        if rises:
            return SEG_EVENT, t, EV_ZETA  # zeta rises from its zero stretch
    return SEG_FAILED, t, -1


@nb.njit(cache=True, error_model="numpy")
def _arm(phase, armed_mask, just_kind, w):
    """The events of ``phase`` into the scratch ``w`` (:func:`phase_events`): the neurons'
    switches always armed, the others by their bit of ``armed_mask``, every side +1.
    Returns the slot of ``just_kind``, or -1."""
    kinds, armed, sides = w.kinds, w.armed, w.sides
    phase_events(phase, kinds)
    just = -1
    for e in range(N_EV):
        armed[e] = 0.0
        sides[e] = 1.0
        if kinds[e] == EV_U1 or kinds[e] == EV_U2:
            armed[e] = 1.0
        elif kinds[e] >= 0:
            armed[e] = float((armed_mask >> e) & 1)
        if just_kind >= 0 and kinds[e] == just_kind:
            just = e
    return just


@nb.njit(cache=True, error_model="numpy")
def _switch(z, piece, kind, slot, tau, solver):
    """A neuron switches (event ``slot`` of ``kind`` EV_U1 or EV_U2): ``y_i = max(0, u_i)``
    changes the piece (built if new), ``u_i`` is zero here, the switch's side flips, and
    zeta's function, armed, takes the new piece's side. Returns ``(piece, rises)``:
    ``rises`` when zeta leaves its zero stretch upward (the pattern was (0, 0))."""
    z[U1 if kind == EV_U1 else U2] = 0.0
    left = piece
    piece ^= 2 if kind == EV_U1 else 1
    _ensure(solver, tau, piece)
    w = solver.work[0]
    kinds, armed, sides = w.kinds, w.armed, w.sides
    RP = solver.pieces[piece].R
    sides[slot] = -sides[slot]
    for e in range(N_EV):
        # zeta's function changes with the piece; leaving (0, 0) it starts from zero
        if kinds[e] == EV_ZETA and armed[e] > 0.0 and piece & 3 != 0:
            g = 0.0
            g1 = 0.0
            for j in range(NZ):
                g += RP[j, e] * z[j]
                g1 += RP[j, N_EV + e] * z[j]
            new = (1.0 if g > 0.0 else -1.0) if g != 0.0 else (1.0 if g1 > 0.0 else -1.0)
            if left & 3 == 0 and sides[e] < 0.0 < new:
                return piece, True
            sides[e] = new
    return piece, False


@nb.njit(cache=True, error_model="numpy")
def new_work():
    """A run's scratch for :func:`segment` and what it calls (:data:`WORK_DTYPE`, in an
    array of one: a kernel holding it keeps the record alive)."""
    return np.zeros(1, WORK_DTYPE)


@nb.njit(cache=True, error_model="numpy")
def run_one(start, rules, theta, pieces, rows, stats):
    """One run, exactly: the same model, events, laws, statuses and outputs as the
    compiled DOP853's ``dop853._run_one``, from ``start`` (:data:`~.loop_law.LoopStarts`;
    ``y0``: ``x_b, v_b`` and the generator's 8 states) into ``rows``
    (:data:`~.loop_law.LoopRows`). ``pieces``: the run's pieces (:data:`PIECE_DTYPE`,
    :func:`build_piece`), shared by the runs of one parameter set under the fixed period
    law, else the run's own (rebuilt when an apex changes ``tau``)."""
    P = start.params
    solver = Solver(P, theta, pieces, stats, new_work())
    run = Run(solver, rules, rows)
    z = np.empty(NZ)
    c, tau, t = start.c0, start.tau0, start.t0
    for j in range(10):
        z[j] = start.y0[j]
    z[CC] = c
    z[ONE] = 1.0
    x_r = z[XU] + z[P8]
    v_r = z[VU] + z[Q9]
    for k in range(rules.n_bounces):
        # ---- end of contact k (at an apex start the state is already the flight's)
        if k > 0 or not rules.start_at_apex:
            z[P8] = x_r - z[XU]
            z[Q9] = v_r - z[VU]
        code = _contact_end(rows, rules, k, t, z, c, tau, P)
        if code == OK:
            code, t, c, tau = _flight(run, k, z, t, _flight_end(rules, k, t, start.deadline), c, tau)
        if code == OK:
            code, t = _contact(solver, z, t, tau)
            x_r, v_r = z[P8], z[Q9]
        if code != OK:
            if code != SETTLED:
                _fail(rows.status, k, rules.n_bounces, code)
            return


@nb.njit(cache=True, error_model="numpy")
def _flight(run, k, z, t, t_stop, c, tau):
    """Flight ``k`` from ``z`` at ``t``: to the apex (slot 1, once; none in the first
    flight of an apex start), where the laws run and the apex is recorded
    (:func:`~.loop_law._at_apex`; a new ``tau`` rebuilds the run's own pieces), then to
    the contact (slot 0), ``z`` the state there. Returns ``(code, t, c, tau)``: code OK,
    :data:`~.loop_law.SETTLED` when the early stop ends the run at the apex, or the
    failure's status (``SOLVER``, ``FLIGHT``: no contact before ``t_stop``)."""
    solver = run.solver
    mask = 1 if (run.rules.start_at_apex and k == 0) else 3
    # after a separation the contact's function is zero (after a fixed contact time
    # it has its sign: the ball may still press on the racket)
    just = EV_CONTACT if (k > 0 and solver.P.contact_fixed < 0.5) else -1
    while True:
        res, t, kind = segment(z, t, t_stop, FLIGHT_PHASE, mask, just, tau, solver)
        if res != SEG_EVENT:
            return (SOLVER if res == SEG_FAILED else FLIGHT), t, c, tau
        if kind == EV_CONTACT:
            return OK, t, c, tau
        z[VB] = 0.0  # the apex: v_b is zero here
        c, tau_new, settled = _at_apex(run.rows, run.rules, k, t, z, c, tau, solver.P)
        z[CC] = c
        if tau_new != tau:
            tau = tau_new
            pieces = solver.pieces
            for q in range(N_PIECES):
                pieces[q].built = False  # the run's own pieces (never a shared set's)
        if settled:
            return SETTLED, t, c, tau
        mask = 1
        just = EV_APEX


@nb.njit(cache=True, error_model="numpy")
def _contact(solver, z, t, tau):
    """The contact from ``z`` at ``t``, the racket absolute (``x_r``, ``v_r`` in the slots of
    ``e``, ``e'``): to the separation, or for ``T_c`` under ``contact_fixed``. Returns
    ``(code, t)``, ``z`` the state at its end: code OK, or ``SOLVER``, ``NO_SEP``."""
    P = solver.P
    z[P8] = z[XU] + z[P8]
    z[Q9] = z[VU] + z[Q9]
    if P.contact_fixed > 0.5:
        res, t_hit, _ = segment(z, t, t + P.T_c, CONTACT_PHASE, 0, -1, tau, solver)
        ok = res == SEG_LIMIT
    else:
        res, t_hit, _ = segment(z, t, t + MAX_CONTACT_FACTOR * P.T_c, CONTACT_PHASE, 1, EV_SEPARATION, tau, solver)
        ok = res == SEG_EVENT
    if not ok:
        return (SOLVER if res == SEG_FAILED else NO_SEP), t
    return OK, t_hit


def new_pieces(count=1):
    """Empty pieces (:data:`PIECE_DTYPE`) for ``count`` parameter sets: ``(count, N_PIECES)``."""
    return np.zeros((count, N_PIECES), PIECE_DTYPE)


@nb.njit(cache=True, parallel=True, error_model="numpy")
def run_batch(starts, rules, theta, group, shared, rows, stats):
    """Runs ``i`` of :func:`run_one` (:func:`~.batch.batch_arrays`' ``starts``, ``rules``
    and ``rows``); ``group[i] >= 0``: the index of its shared, prebuilt pieces in
    ``shared`` (the fixed period law), -1: its own pieces, built as needed."""
    for i in nb.prange(starts.y0.shape[0]):
        gi = group[i]
        pieces = shared[gi] if gi >= 0 else _own_pieces()
        start = LoopStarts(
            starts.y0[i], starts.c0[i], starts.tau0[i], starts.params[i], starts.t0[i], starts.deadline[i]
        )
        # one call site: the kernel compiles (and inlines) run_one once
        run_one(start, rules, theta, pieces, _run_rows(rows, i), stats[i])


@nb.njit(cache=True, error_model="numpy")
def build_groups(P, tau, theta, pieces):
    """Every flight and contact piece of each parameter set ``P[g]`` at ``tau[g]``."""
    for g in range(P.shape[0]):  # microseconds a group: not worth a parallel kernel's compile
        for piece in range(8):
            build_piece(P[g], tau[g], piece, pieces[g], theta)
            pieces[g, piece].built = True


def simulate_exact(
    states, tonic, tau, params, n_bounces, *, start_at_apex=False, t0=0.0, deadline=None, settle=None, theta=THETA
):
    """:func:`bbstudy.engines.fast.loop.simulate_fast` on the exact engine (no tolerances;
    ``theta``: the steps' size, :data:`THETA`). The result has ``stats`` too: per run, the
    counters of :data:`ST_STEP` and the others."""
    b = batch_arrays(
        states, tonic, tau, params, n_bounces, start_at_apex=start_at_apex, t0=t0, deadline=deadline, settle=settle
    )
    P, T0 = b.starts.params, b.starts.tau0
    # runs of one parameter set and tau under the fixed law share their pieces
    fixed = P["period_law"] == 0.0
    values = P.view(np.float64).reshape(b.N, len(PARAM_NAMES))  # a record's fields, in order
    key = np.ascontiguousarray(np.concatenate([values, T0[:, None]], axis=1)[fixed])
    rows = key.view(np.dtype((np.void, key.dtype.itemsize * key.shape[1]))).ravel()
    _, first_row, inverse = np.unique(rows, return_index=True, return_inverse=True)
    group = np.full(b.N, -1, dtype=np.int64)
    group[fixed] = inverse.ravel()
    pieces = new_pieces(max(first_row.size, 1))
    if first_row.size:
        at = np.flatnonzero(fixed)[first_row]
        build_groups(P[at], T0[at], float(theta), pieces)
    stats = np.zeros((b.N, N_STATS), dtype=np.int64)
    run_batch(b.starts, b.rules, float(theta), group, pieces, b.rows, stats)
    return batch_runs(b, stats=stats)


@nb.njit(cache=True, error_model="numpy")
def cpg_measure(z, P, t_settle, t_end, crossings, states, samples, zs):
    """The CPG alone (the warm-up's pieces at ``tau = c = 1``) from ``z`` at t = 0: its
    upward zero crossings of zeta in ``(t_settle, t_end]`` into ``crossings`` (and the
    states there), then zeta at ``samples`` points of the last full period into ``zs``.
    Returns the number of crossings, -1 on failure."""
    solver = Solver(P, THETA, _own_pieces(), np.zeros(N_STATS, dtype=np.int64), new_work())
    zeta_slot = 4  # mask bit of EV_ZETA, the warm-up's third event
    code, t, _ = segment(z, 0.0, t_settle, WARMUP_PHASE, 0, -1, 1.0, solver)
    if code != SEG_LIMIT:
        return -1
    k = 0
    just = -1
    while k < crossings.size:
        code, t, _ = segment(z, t, t_end, WARMUP_PHASE, zeta_slot, just, 1.0, solver)
        if code == SEG_FAILED:
            return -1
        if code == SEG_LIMIT:
            break
        crossings[k] = t
        for j in range(4):
            states[k, j] = z[U1 + j]
        k += 1
        just = EV_ZETA
    if k < 3:
        return k
    # zeta on the sampling grid of the last full period, from the crossing that starts it
    for j in range(NZ):
        z[j] = 0.0
    for j in range(4):
        z[U1 + j] = states[k - 2, j]
    z[CC], z[ONE] = 1.0, 1.0
    ts = np.linspace(crossings[k - 2], crossings[k - 1], samples)
    zs[0] = max(z[U1], 0.0) - max(z[U2], 0.0)
    for i in range(1, samples):
        code, _t, _ = segment(z, ts[i - 1], ts[i], WARMUP_PHASE, 0, -1, 1.0, solver)
        if code != SEG_LIMIT:
            return -1
        zs[i] = max(z[U1], 0.0) - max(z[U2], 0.0)
    return k


@nb.njit(cache=True, error_model="numpy")
def cpg_sample(z, P, ts, zs):
    """zeta of the CPG alone (``tau = c = 1``) from ``z`` at t = 0 at the times ``ts``;
    returns 0, or -1 on failure."""
    solver = Solver(P, THETA, _own_pieces(), np.zeros(N_STATS, dtype=np.int64), new_work())
    t = 0.0
    for i in range(ts.size):
        if ts[i] > t:
            code, t, _ = segment(z, t, ts[i], WARMUP_PHASE, 0, -1, 1.0, solver)
            if code != SEG_LIMIT:
                return -1
        zs[i] = max(z[U1], 0.0) - max(z[U2], 0.0)
    return 0


@nb.njit(cache=True, error_model="numpy")
def _own_pieces():
    """A run's own pieces (:data:`PIECE_DTYPE`, one parameter set), none built."""
    return np.zeros(N_PIECES, PIECE_DTYPE)


@functools.lru_cache(maxsize=256)
def cpg_constants_exact(tau_ratio: float, beta: float, w: float) -> tuple[float, float]:
    """:func:`bbstudy.engines.fast.loop.cpg_constants_fast` on the exact engine: the same
    measurement (:data:`bbstudy.model.matsuoka.CPG_MEASUREMENT`: start, settling time,
    crossings of zeta, the amplitude on the sampling grid of the last period), the
    crossings exact instead of located on a DOP853 solution."""
    from bbstudy.model.matsuoka import CPG_MEASUREMENT

    m = CPG_MEASUREMENT
    nominal = m["nominal_period"]
    # the CPG alone: the generator's arm and deviation inert (a unit racket, no springs)
    p = param_record(g=1.0, target=1.0, m_r=1.0, tau_ratio=tau_ratio, beta=beta, w=w)
    z = np.zeros(NZ)
    z[U1 : U1 + 4] = m["initial"]
    z[CC], z[ONE] = 1.0, 1.0
    crossings = np.empty(4 * m["periods"])
    states = np.empty((crossings.size, 4))
    zs = np.empty(m["samples"])
    k = cpg_measure(
        z, p, m["settle"] * nominal, (m["settle"] + m["periods"]) * nominal, crossings, states, m["samples"], zs
    )
    if 0 <= k < 3:
        # no rhythm to time: the reference's coarse look over the window says why (its
        # amplitude below the floor: no oscillation, (nan, 0); else too few crossings)
        ts = np.linspace(m["settle"] * nominal, (m["settle"] + m["periods"]) * nominal, 200 * m["periods"] + 1)
        coarse = np.empty(ts.size)
        z[:] = 0.0
        z[U1 : U1 + 4] = m["initial"]
        z[CC], z[ONE] = 1.0, 1.0
        if cpg_sample(z, p, ts, coarse) < 0:
            return np.nan, np.nan
        amplitude = float(0.5 * (coarse.max() - coarse.min()))
        return np.nan, (0.0 if amplitude < m["min_amplitude"] else amplitude)
    if k < 3:
        return np.nan, np.nan
    amplitude = float(0.5 * (zs.max() - zs.min()))
    if not amplitude >= m["min_amplitude"]:
        return np.nan, 0.0 if np.isfinite(amplitude) else np.nan
    return float(np.mean(np.diff(crossings[:k]))), amplitude


@nb.njit(cache=True, error_model="numpy")
def warm_generator(s0, c, tau, P, duration, out):
    """The warm-up (``MatsuokaRacket.warmup_states``) exactly: the generator alone from
    ``s0`` (its 8 states) for ``duration`` [s], the ball at rest; NaN states on failure."""
    solver = Solver(P, THETA, _own_pieces(), np.zeros(N_STATS, dtype=np.int64), new_work())
    z = np.zeros(NZ)
    for j in range(8):
        z[U1 + j] = s0[j]
    z[CC], z[ONE] = c, 1.0
    code, _t, _ = segment(z, 0.0, duration, WARMUP_PHASE, 0, -1, tau, solver)
    for j in range(8):
        out[j] = z[U1 + j] if code == SEG_LIMIT else np.nan
