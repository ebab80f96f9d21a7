"""The Matsuoka loop's parameter record, a batch's starts, rows and rules as its kernels
read them (:data:`LoopStarts`, :data:`LoopRows`, :data:`LoopRules`), and what every engine
of the loop decides and records alike, whatever integrates it: an end of contact (its
record and status, :func:`_contact_end`), a flight's time limit (:func:`_flight_end`), an
apex (the laws there, :func:`_tau_law`, its record and the early stop's certified
settling bound, :func:`_at_apex`, :func:`_settled_bound`) and a failure
(:func:`_fail`). The compiled DOP853 (:mod:`.dop853`) and the exact engine
(:mod:`.exact`) call these kernels.

A run's parameters are one record of :data:`PARAM_DTYPE` (fields :data:`PARAM_NAMES`),
which every kernel reads by name (``P.k_r``). The reference's step limit
(:data:`bbstudy.model.integration.MAX_STEPS`) comes in the record (``max_steps``), at run
time, as the reference reads it at each call. Every kernel has ``error_model="numpy"``,
as in :mod:`.dop853`.
"""

from __future__ import annotations

from collections import namedtuple

import numba as nb
import numpy as np

from bbstudy.model import status as st
from bbstudy.model.matsuoka import N_STATES

#: full state: ball (x_b, v_b) then the generator's 8 states
NY = 2 + N_STATES

#: the fields of a run's parameter record (:data:`PARAM_DTYPE`), in their order
PARAM_NAMES = (
    "g",
    "r",
    "m_b",
    "k_b",
    "c_b",
    "m_r",
    "k_r",
    "c_r",  # the reference filter's damper (MatsuokaParameters.filter_damping)
    "c_r_flight",  # the deviation's damper in flight (bbstudy.model.matsuoka.flight_arm)
    "c_r_contact",  # the arm's damper in contact (ImpactParameters.arm_damping: the rule at k_r)
    # the arm's law in contact (bbstudy.model.contact.arm_law of ImpactParameters.arm_law):
    # m_r a_r = F + arm_feedforward m_r a_u + k_r (arm_reference x_u - arm_spring x_r)
    #           + arm_damper c_r_contact (v_u - v_r)
    "arm_feedforward",
    "arm_reference",
    "arm_spring",
    "arm_damper",
    "T_c",
    "tau_ratio",
    "beta",
    "w",
    "period_ratio",
    "G",
    "K_filter",
    "schedule_always",
    "law_gain",
    "period_law",
    "period_filter",
    "rate_limit",
    "coupling_gain",
    "target",
    "contact_fixed",
    "max_steps",  # bbstudy.model.integration.MAX_STEPS: a run-time value, so the cache never holds a stale one
    "contact_defined",  # 1.0 when bbstudy.model.contact.contact_defined, else the run fails (diverged)
)
#: a run's parameters: a record with a float64 field per name of PARAM_NAMES, which the
#: kernels read by name (``P.k_r``). Aligned, and the one dtype every row is built with
#: (:func:`param_record`, the batches' tables), so that numba types every row alike and
#: compiles one signature per kernel.
PARAM_DTYPE = np.dtype([(name, np.float64) for name in PARAM_NAMES], align=True)
_LAW_CODES = {"fixed": 0, "filtered": 1, "naive": 2}


def param_record(fill=0.0, **values):
    """One run's parameters: a record of :data:`PARAM_DTYPE` (a ``numpy.void`` that numba
    reads by field), the fields ``values`` name set and every other field ``fill``."""
    unknown = sorted(set(values) - set(PARAM_NAMES))
    if unknown:
        raise KeyError(f"no parameter fields {unknown}: the fields are PARAM_NAMES")
    row = np.full((), fill, PARAM_DTYPE)[()]
    for name, value in values.items():
        row[name] = float(value)
    return row


OK, NOT_RISING, DIVERGED, FLIGHT, NO_SEP, SOLVER = (
    st.OK,
    st.NOT_RISING,
    st.DIVERGED,
    st.FLIGHT,
    st.NO_SEPARATION,
    st.SOLVER,
)
MAX_FLIGHT = 4.0  # [s] the reference's t_stop without a planned flight: 3 * 1 + 1
#: not a status: what a run's step returns when the early stop ends the run at an apex
SETTLED = -1

#: a batch's starts as the loop's kernels read them, one entry per run ``i`` (or one run's,
#: which a batch's kernel builds in its loop: numba returns no record inside a tuple): the
#: state ``y0`` (``x_b, v_b`` and the generator's 8 states), the tonic input ``c0`` and
#: period ``tau0`` in force, the parameter record ``params`` (:data:`PARAM_DTYPE`), the
#: time ``t0`` [s] and the first flight's end ``deadline`` [s] (NaN: ``t0 + MAX_FLIGHT``;
#: bbstudy.engines.fast.simulate_fast's arguments)
LoopStarts = namedtuple("LoopStarts", ("y0", "c0", "tau0", "params", "t0", "deadline"))
#: a batch's outputs, one entry per run ``i`` (one run's: :func:`_run_rows`), a row per
#: bounce: the apex [m], the status, the tonic input and period in force from the end of
#: contact, its time [s], the apex's time [s] and state (``NY`` states after the laws,
#: then ``c`` and ``tau``), and where the early stop ended the run (bounce, bound)
LoopRows = namedtuple("LoopRows", ("apex", "status", "tonic", "tau", "t_end", "t_apex", "apex_state", "stop"))
#: what every run of a batch follows: its bounces, whether it starts at an apex whose laws
#: ran, and the early stop ``settle`` (tolerance [m], judged, window, ratio; tolerance 0:
#: none; :func:`_settled_bound`)
LoopRules = namedtuple("LoopRules", ("n_bounces", "start_at_apex", "settle"))


@nb.njit(cache=True, error_model="numpy")
def _run_rows(rows, i):
    """Run ``i``'s rows of a batch's :data:`LoopRows`."""
    return LoopRows(
        rows.apex[i],
        rows.status[i],
        rows.tonic[i],
        rows.tau[i],
        rows.t_end[i],
        rows.t_apex[i],
        rows.apex_state[i],
        rows.stop[i],
    )


@nb.njit(cache=True, error_model="numpy")
def _tau_law(tau, apex, P):
    law = int(P.period_law)
    if law == 0:
        return tau
    rise = apex - P.r
    rise = max(rise, 0.0)
    goal = (2.0 * np.sqrt(2.0 * rise / P.g) + P.T_c) / P.period_ratio
    if law == 2:
        return goal
    stp = P.period_filter * (goal - tau)
    lim = P.rate_limit * tau
    if stp > lim:
        stp = lim
    elif stp < -lim:
        stp = -lim
    return tau + stp


@nb.njit(cache=True, error_model="numpy")
def _settled_bound(apex, apex_state, k, n_bounces, target, tol, judged, window, ratio):
    """Whether every apex after apex ``k`` stays within ``tol`` of ``target``, if the
    apex-to-apex map keeps contracting as over the last ``2 window`` apexes.

    With d_i = max_j |z_i - z_(i-1)| over the state at each apex (ball, generator, c,
    tau), M the largest d of the last ``window`` apexes and M' of the ``window`` before:
    if r = M / M' <= ``ratio`` and each later block of ``window`` apexes contracts by r
    too, every later apex lies within e + window M r / (1 - r) of apex k, e = |h_k - h_p|.
    Returns that bound when it is at most ``tol`` and the judged apexes so far are all
    within ``tol``; else -1. NaN anywhere (a flight without an apex) gives -1.
    """
    if k < 2 * window:
        return -1.0
    big = 0.0
    prev = 0.0
    for i in range(k - 2 * window + 1, k + 1):
        d = 0.0
        for j in range(apex_state.shape[1]):
            dj = abs(apex_state[i, j] - apex_state[i - 1, j])
            if not np.isfinite(dj):
                return -1.0
            d = max(d, dj)
        if i > k - window:
            big = max(big, d)
        else:
            prev = max(prev, d)
    if not prev > 0.0:
        return -1.0
    r = big / prev
    if not r <= ratio:
        return -1.0
    for i in range(max(n_bounces - judged, 0), k + 1):
        if not abs(apex[i] - target) <= tol:
            return -1.0
    bound = abs(apex[k] - target) + window * big * r / (1.0 - r)
    return bound if bound <= tol else -1.0


@nb.njit(cache=True, error_model="numpy")
def _contact_end_code(s, o, c, tau, v_b, P, first, start_at_apex, k):
    """The status at the end of contact ``k`` (MatsuokaRacket.on_contact_end), the
    generator's 8 states at ``s[o:o+8]``; every engine of the loop asks this."""
    finite_s = True
    for j in range(8):
        if not np.isfinite(s[o + j]):
            finite_s = False
    finite = finite_s and np.isfinite(c) and np.isfinite(tau)
    if first and not start_at_apex and not finite_s:
        return SOLVER  # the release state is the warm-up's: its integration failed
    if (k > 0 or not start_at_apex) and (not finite or c <= 0.0 or tau <= 0.0):
        return DIVERGED  # checked at an end of contact: not at an apex start (see above)
    if (not first) and v_b <= 0.0:
        return NOT_RISING
    if P.contact_defined < 0.5:
        return DIVERGED  # the contact dynamics overflow: the reference fails it here too
    return OK


@nb.njit(cache=True, error_model="numpy")
def _contact_end(rows, rules, k, t, y, c, tau, P):
    """The end of contact ``k`` at ``t`` (the release for ``k = 0``), ``y`` the state then
    (``x_b, v_b`` and the generator's 8 states): its record in ``rows`` (the tonic input and
    period in force, the time) and its status (:func:`_contact_end_code`)."""
    rows.tonic[k] = c
    rows.tau[k] = tau
    rows.t_end[k] = t
    return _contact_end_code(y, 2, c, tau, y[1], P, k == 0, rules.start_at_apex, k)


@nb.njit(cache=True, error_model="numpy")
def _flight_end(rules, k, t, deadline):
    """The time limit of flight ``k`` from ``t``: ``MAX_FLIGHT`` later, or at an apex start
    the recorded flight's own (``deadline``, when finite)."""
    if rules.start_at_apex and k == 0 and np.isfinite(deadline):
        return deadline
    return t + MAX_FLIGHT


@nb.njit(cache=True, error_model="numpy")
def _at_apex(rows, rules, k, t, y, c, tau, P):
    """Apex ``k`` at ``t``, ``y`` the state there (``x_b, v_b`` and the generator's 8
    states): the laws (the tonic input's, the period's :func:`_tau_law`), the apex's record
    in ``rows`` (height, time, the state then ``c`` and ``tau`` after the laws) and the
    early stop (:func:`_settles`). Returns ``(c, tau, settled)``."""
    rows.apex[k] = y[0]
    rows.t_apex[k] = t
    c = c + P.law_gain * (P.target - y[0])
    tau = _tau_law(tau, y[0], P)
    for j in range(NY):
        rows.apex_state[k, j] = y[j]
    rows.apex_state[k, NY] = c
    rows.apex_state[k, NY + 1] = tau
    return c, tau, _settles(rows, rules, k, P)


@nb.njit(cache=True, error_model="numpy")
def _settles(rows, rules, k, P):
    """Whether the early stop (``rules.settle``) ends the run at apex ``k``: its bound
    (:func:`_settled_bound`) holds; then ``rows.stop`` is (``k``, the bound)."""
    settle = rules.settle
    if settle[0] > 0.0:
        tol, judged, window, ratio = settle[0], int(settle[1]), int(settle[2]), settle[3]
        bound = _settled_bound(rows.apex, rows.apex_state, k, rules.n_bounces, P.target, tol, judged, window, ratio)
        if bound >= 0.0:
            rows.stop[0] = k
            rows.stop[1] = bound
            return True
    return False


@nb.njit(cache=True, error_model="numpy")
def _fail(status, k, n_bounces, code):
    """A run that fails at bounce ``k`` with ``code``: that bounce's status and every later one."""
    for q in range(k, n_bounces):
        status[q] = code
