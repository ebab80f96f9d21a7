"""The discretized cycle of the simplified (sinusoidal-racket) model, batched.

Design notes: ``docs/design.md``, section ``bbstudy.engines.map``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bbstudy.model import status as st
from bbstudy.model.contact import contact_modes, contact_propagator
from bbstudy.model.control import (
    amplitude_law,
    apex_height,
    flight_time,
    period_law,
    racket_phase,
    saturated,
)
from bbstudy.model.flight import contact_start_time, racket_flight, relaxed_deviation

#: the fields of :class:`MapRun` that only ``racket.flight: persist`` fills
PERSIST_ONLY = ("deviation", "deviation_rate", "contact_start")

#: above this size [m or m/s] a state is taken as diverged
DIVERGENCE_BOUND = 1.0e3


@dataclass(frozen=True)
class CycleResult:
    """One cycle from the end of contact ``k`` to the end of contact ``k + 1``.

    All fields are arrays of the batch shape; NaN where the row failed.
    """

    omega: np.ndarray  #: omega_k [rad/s], eq. (9)
    apex: np.ndarray  #: h_a(k) [m]
    amplitude_next: np.ndarray  #: A_{k+1} [m], eq. (1)
    x_b: np.ndarray  #: x_b(k+1) [m]
    x_r: np.ndarray  #: x_r(k+1) [m]
    v_b: np.ndarray  #: v_b(k+1) [m/s]
    v_r: np.ndarray  #: v_r(k+1) [m/s] (dropped by the next re-phasing under ``reset``)
    #: ``persist`` only (MODEL 9 item 1), else None: the deviation ``e = x_r - x_u`` [m]
    #: and its rate [m/s] at the end of contact k+1, and the flight's measured length [s]
    #: (from the end of contact k to the start of contact k+1; NaN: no contact found)
    deviation: np.ndarray | None = None
    deviation_rate: np.ndarray | None = None
    contact_start: np.ndarray | None = None


def contact_cycle(amplitude, phase, flight, x_b, v_b, params, control, modes=None, deviation=None):
    """Flight ``k`` and contact ``k + 1`` (MODEL.md 5 steps 2-4; MODEL 9 item 1 under ``persist``).

    Parameters
    ----------
    amplitude : ndarray
        ``A_k`` [m], the amplitude in force during flight ``k`` and contact ``k + 1``.
    phase : ndarray
        ``phi_k`` [rad], eq. (7).
    flight : ndarray
        ``dt_k`` [s], eq. (8).
    x_b, v_b : ndarray
        Ball position [m] and velocity [m/s] at the end of contact ``k``.
    params : ImpactParameters
    control : ControlParameters
    modes : ContactModes, optional
        Eigen-decomposition of the contact matrix; computed from ``params`` if omitted.
    deviation : (ndarray, ndarray), optional
        ``persist``: ``(e, e')`` [m, m/s] at the end of contact ``k`` (``phase`` is then
        the reference's, eq. (7) through ``x_u = x_r - e``); zeros when omitted.

    Returns
    -------
    CycleResult
    """
    if modes is None:
        modes = contact_modes(params)
    g, r, T = params.gravity, params.ball_radius, params.contact_time
    omega = period_law(phase, flight)
    apex = apex_height(x_b, v_b, g)
    # eq. (1) under the actuator's caps (MODEL 9 item 4), omega_k the cycle's frequency
    amplitude_next = saturated(amplitude_law(amplitude, apex, control.gain, control.target_height), omega, control)
    # contact k+1 starts where the ball's bottom meets the racket, y = x_b - x_u = r + e:
    # under reset at phase 2 pi, the racket on its reference (e = e' = 0); under persist
    # (MODEL 9 item 1) the deviation relaxes in flight (bbstudy.model.flight.
    # relaxed_deviation) and the contact starts where the ball meets x_u + e
    # (contact_start_time, from the period law's dt), the reference at the phase it has
    # reached then
    persist = racket_flight(params) == "persist"
    t_c, e, rate, theta = flight, 0.0, 0.0, 0.0
    if persist:
        e0, rate0 = (np.zeros(np.shape(amplitude)),) * 2 if deviation is None else deviation
        arm = (params.flight_stiffness, params.arm_damping, params.racket_mass)
        t_c = contact_start_time(x_b - r, v_b, amplitude, phase, omega, e0, rate0, g, *arm, guess=flight)
        e, rate = relaxed_deviation(e0, rate0, t_c, *arm)
        theta = phase + omega * t_c - 2.0 * np.pi
    v_u0 = amplitude * omega * np.cos(theta)
    z0 = np.stack(np.broadcast_arrays(r + e, e, v_b - g * t_c - v_u0, rate), axis=-1)
    z = contact_propagator(modes, z0, amplitude, omega, T, phase=theta)
    x_u = amplitude * np.sin(omega * T + theta)
    v_u = amplitude * omega * np.cos(omega * T + theta)
    return CycleResult(
        omega=omega,
        apex=apex,
        amplitude_next=amplitude_next,
        x_b=x_u + z[..., 0],
        x_r=x_u + z[..., 1],
        v_b=v_u + z[..., 2],
        v_r=v_u + z[..., 3],
        **({"deviation": z[..., 1], "deviation_rate": z[..., 3], "contact_start": t_c} if persist else {}),
    )


def classify_cycle(phase, flight, amplitude, v_b):
    """Status of a cycle's inputs, first failure wins (eqs. 7-8)."""
    code = np.full(np.shape(phase), st.OK, dtype=np.int8)
    finite = np.isfinite(amplitude) & np.isfinite(v_b)
    code[~finite | (amplitude <= 0) | (np.abs(v_b) > DIVERGENCE_BOUND)] = st.DIVERGED
    code[(code == st.OK) & np.isnan(phase)] = st.PHASE
    code[(code == st.OK) & (v_b <= 0)] = st.NOT_RISING
    code[(code == st.OK) & ~(flight > 0)] = st.FLIGHT  # NaN or non-positive
    return code


@dataclass(frozen=True)
class MapRun:
    """Per-bounce arrays of a batched map simulation, each of shape ``(N, K)``.

    Row ``k`` holds the end-of-contact state of contact ``k`` and the flight after it:
    ``amplitude`` A_k [m], ``phase`` phi_k [rad], ``flight`` dt_k [s], ``omega``
    omega_k [rad/s], ``apex`` h_a(k) [m], ``x_b, x_r`` [m], ``v_b, v_r`` [m/s];
    ``status`` is the code of the row (:mod:`bbstudy.model.status`), sticky after a failure.
    Under ``persist`` (MODEL 9 item 1) also ``deviation`` ``e`` [m] and ``deviation_rate``
    ``e'`` [m/s] at the end of contact ``k`` (``phase`` is then the reference's, through
    ``x_u = x_r - e``) and ``contact_start`` [s], the flight's measured length (``flight``
    stays the period law's ``dt``, which under ``reset`` is the same), else None.
    """

    amplitude: np.ndarray
    phase: np.ndarray
    flight: np.ndarray
    omega: np.ndarray
    apex: np.ndarray
    x_b: np.ndarray
    x_r: np.ndarray
    v_b: np.ndarray
    v_r: np.ndarray
    status: np.ndarray
    deviation: np.ndarray | None = None
    deviation_rate: np.ndarray | None = None
    contact_start: np.ndarray | None = None

    @property
    def final_status(self):
        """Status of each run: its first failure, or OK (shape ``(N,)``)."""
        return self.status[:, -1]


def map_step(amplitude, x_b, v_b, x_r, params, control, modes=None, deviation=None):
    """One step of the full map from the end of contact ``k``.

    Parameters
    ----------
    amplitude : ndarray, shape (N,)
        ``A_k`` [m].
    x_b, v_b, x_r : ndarray, shape (N,)
        End-of-contact state [m, m/s, m].
    params, control, modes, deviation
        As :func:`contact_cycle`.

    Returns
    -------
    phase, flight : ndarray
        ``phi_k`` [rad] and ``dt_k`` [s] of this cycle.
    cycle : CycleResult
        The state at the end of contact ``k + 1``.
    code : ndarray of int8
        Status of the cycle.
    """
    if modes is None:
        modes = contact_modes(params)
    with np.errstate(all="ignore"):  # an overflow is a failure of the row, classified here
        # eq. (7) through the racket (reset) or through its reference (persist: x_u = x_r - e)
        phase = racket_phase(x_r if deviation is None else x_r - deviation[0], amplitude)
        flight = flight_time(x_b - params.ball_radius, v_b, params.gravity)
        code = classify_cycle(phase, flight, amplitude, v_b)
        cycle = contact_cycle(amplitude, phase, flight, x_b, v_b, params, control, modes, deviation)
    if cycle.contact_start is not None:  # persist: no contact found after the release
        code = np.where((code == st.OK) & np.isnan(cycle.contact_start), st.FLIGHT, code).astype(np.int8)
    return phase, flight, cycle, _undefined_contact(code, modes)


def _undefined_contact(code, modes):
    """``code`` with ``diverged`` where the cycle's contact is undefined (first failure wins).

    A parameter set whose contact dynamics overflow (:func:`bbstudy.model.contact.contact_defined`)
    or cannot be decomposed has no contact ``k + 1``: the cycle fails at row ``k``, as the
    continuous simulator fails it before integrating the contact.
    """
    bad = np.broadcast_to(~np.asarray(modes.valid), np.shape(code))
    return np.where((code == st.OK) & bad, st.DIVERGED, code).astype(np.int8)


def start_state(amplitude, phase, ball_velocity, ball_radius):
    """End-of-contact state from reduced coordinates (eq. 12).

    Returns ``(A, x_b, v_b, x_r)`` with ``x_r = A sin(phi)`` and ``x_b = x_r + r``.
    """
    A = np.asarray(amplitude, float)
    x_r = A * np.sin(np.asarray(phase, float))
    return A, x_r + ball_radius, np.asarray(ball_velocity, float) * np.ones_like(A), x_r


def simulate_map(amplitude, x_b, v_b, x_r, n_bounces, params, control, schedule=None, deviation=None):
    """Iterate the full map ``n_bounces`` times for ``N`` runs at once.

    Parameters
    ----------
    amplitude, x_b, v_b, x_r : ndarray, shape (N,)
        State at the end of contact 0 (see :func:`start_state`).
    n_bounces : int
        Number of rows ``K`` per run.
    params : ImpactParameters
        Fields scalar or of shape ``(N,)``.
    control : ControlParameters
    schedule : callable, optional
        ``schedule(k) -> ImpactParameters`` for the flight after contact ``k`` and contact
        ``k + 1`` (perturbations); ``params`` throughout when omitted.
    deviation : (ndarray, ndarray), optional
        ``persist`` (MODEL 9 item 1): ``(e, e')`` [m, m/s] at the end of contact 0; zeros
        (the racket on its reference) when omitted. Ignored under ``reset``.

    Returns
    -------
    MapRun
    """
    A = np.array(amplitude, float, ndmin=1)
    xb, vb, xr = (np.broadcast_to(np.asarray(a, float), A.shape).copy() for a in (x_b, v_b, x_r))
    vr = np.full(A.shape, np.nan)
    N, K = A.shape[0], int(n_bounces)
    persist = racket_flight(params) == "persist"
    if persist:
        dev = tuple(np.broadcast_to(np.asarray(d, float), A.shape).copy() for d in (deviation or (0.0, 0.0)))
    names = [n for n in MapRun.__dataclass_fields__ if n != "status" and (persist or n not in PERSIST_ONLY)]
    out = {name: np.full((N, K), np.nan) for name in names}
    status = np.zeros((N, K), dtype=np.int8)
    code_now = np.zeros(N, dtype=np.int8)
    modes_cache = {}
    for k in range(K):
        p = params if schedule is None else schedule(k)
        key = id(p)
        if key not in modes_cache:
            modes_cache = {key: (p, contact_modes(p))}  # keep p alive with its modes
        modes = modes_cache[key][1]
        phase, flight, cycle, code = map_step(A, xb, vb, xr, p, control, modes, dev if persist else None)
        code_now = np.where(code_now != st.OK, code_now, code)
        alive = code_now == st.OK
        rows = [
            ("amplitude", A),
            ("phase", phase),
            ("flight", flight),
            ("omega", cycle.omega),
            ("apex", cycle.apex),
            ("x_b", xb),
            ("x_r", xr),
            ("v_b", vb),
            ("v_r", vr),
        ]
        if persist:
            rows += [("deviation", dev[0]), ("deviation_rate", dev[1]), ("contact_start", cycle.contact_start)]
        for name, value in rows:
            out[name][:, k] = np.where(alive, value, np.nan)
        status[:, k] = code_now
        nan = np.nan
        A = np.where(alive, cycle.amplitude_next, nan)
        xb, xr = np.where(alive, cycle.x_b, nan), np.where(alive, cycle.x_r, nan)
        vb, vr = np.where(alive, cycle.v_b, nan), np.where(alive, cycle.v_r, nan)
        if persist:
            dev = (np.where(alive, cycle.deviation, nan), np.where(alive, cycle.deviation_rate, nan))
    return MapRun(status=status, **out)


def reduced_map(state, params, control, modes=None):
    """The reduced Poincare map ``f(A, phi, dt, v_b)``, eq. (12) (MODEL.md 5); under
    ``persist`` (MODEL 9 item 1) ``f(A, phi, dt, v_b, e, e')``.

    Parameters
    ----------
    state : ndarray, shape (N, 4) or (N, 6)
        ``(A_k [m], phi_k [rad], dt_k [s], v_b(k) [m/s])``, and under ``persist`` the
        deviation ``(e_k [m], e'_k [m/s])`` at the end of contact ``k``, with ``phi_k``
        the reference's phase (``x_u = A sin phi``, ``x_r = x_u + e``).
    params : ImpactParameters
        Fields scalar or of shape ``(N,)``.
    control : ControlParameters
    modes : ContactModes, optional

    Returns
    -------
    next_state : ndarray, shape of ``state``
        ``(A_{k+1}, phi_{k+1}, dt_{k+1}, v_b(k+1)[, e_{k+1}, e'_{k+1}])``; NaN where the
        row failed.
    code : ndarray of int8, shape (N,)
        Status (:mod:`bbstudy.model.status`).
    """
    state = np.asarray(state, float)
    if modes is None:
        modes = contact_modes(params)
    persist = racket_flight(params) == "persist"
    size = 6 if persist else 4
    if state.shape[-1] != size:
        raise ValueError(
            f"the reduced map under racket.flight {params.racket_flight!r} has {size} states, not {state.shape[-1]}"
        )
    A, phi, dt, v = (state[..., i] for i in range(4))
    deviation = (state[..., 4], state[..., 5]) if persist else None
    with np.errstate(all="ignore"):  # an overflow is a failure of the row, classified here
        x_r = A * np.sin(phi) + (deviation[0] if deviation is not None else 0.0)
        cycle = contact_cycle(A, phi, dt, x_r + params.ball_radius, v, params, control, modes, deviation)
        x_u_next = cycle.x_r - cycle.deviation if persist else cycle.x_r
        phi_next = racket_phase(x_u_next, cycle.amplitude_next)
        # reduced coordinates: the ball leaves at its radius, x_b - r = x_r (eq. 12)
        dt_next = flight_time(cycle.x_r, cycle.v_b, params.gravity)
        code = classify_cycle(phi, dt, A, v)
        if persist:  # no contact found, before an undefined contact (as map_step)
            code = np.where((code == st.OK) & np.isnan(cycle.contact_start), st.FLIGHT, code)
        code = _undefined_contact(code, modes)
        next_code = classify_cycle(phi_next, dt_next, cycle.amplitude_next, cycle.v_b)
    code = np.where(code != st.OK, code, next_code).astype(np.int8)
    columns = [cycle.amplitude_next, phi_next, dt_next, cycle.v_b]
    if persist:
        columns += [cycle.deviation, cycle.deviation_rate]
    nxt = np.stack(columns, axis=-1)
    nxt[code != st.OK] = np.nan
    return nxt, code
