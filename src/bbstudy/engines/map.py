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
    v_r: np.ndarray  #: v_r(k+1) [m/s] (dropped by the next re-phasing)


def contact_cycle(amplitude, phase, flight, x_b, v_b, params, control, modes=None):
    """Flight ``k`` and contact ``k + 1`` (MODEL.md 5 steps 2-4).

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
    # Contact k+1 starts at phase 2 pi: x_u = 0, v_u = A omega; the racket is on its
    # reference (e = e' = 0) and the ball's bottom touches it (y = r).
    v_in = v_b - g * flight
    v_u0 = amplitude * omega
    z0 = np.stack(np.broadcast_arrays(r, 0.0, v_in - v_u0, 0.0), axis=-1)
    z = contact_propagator(modes, z0, amplitude, omega, T)
    x_u = amplitude * np.sin(omega * T)
    v_u = amplitude * omega * np.cos(omega * T)
    return CycleResult(
        omega=omega,
        apex=apex,
        amplitude_next=amplitude_next,
        x_b=x_u + z[..., 0],
        x_r=x_u + z[..., 1],
        v_b=v_u + z[..., 2],
        v_r=v_u + z[..., 3],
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

    @property
    def final_status(self):
        """Status of each run: its first failure, or OK (shape ``(N,)``)."""
        return self.status[:, -1]


def map_step(amplitude, x_b, v_b, x_r, params, control, modes=None):
    """One step of the full map from the end of contact ``k``.

    Parameters
    ----------
    amplitude : ndarray, shape (N,)
        ``A_k`` [m].
    x_b, v_b, x_r : ndarray, shape (N,)
        End-of-contact state [m, m/s, m].
    params, control, modes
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
        phase = racket_phase(x_r, amplitude)
        flight = flight_time(x_b - params.ball_radius, v_b, params.gravity)
        code = classify_cycle(phase, flight, amplitude, v_b)
        cycle = contact_cycle(amplitude, phase, flight, x_b, v_b, params, control, modes)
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


def simulate_map(amplitude, x_b, v_b, x_r, n_bounces, params, control, schedule=None):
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

    Returns
    -------
    MapRun
    """
    A = np.array(amplitude, float, ndmin=1)
    xb, vb, xr = (np.broadcast_to(np.asarray(a, float), A.shape).copy() for a in (x_b, v_b, x_r))
    vr = np.full(A.shape, np.nan)
    N, K = A.shape[0], int(n_bounces)
    out = {name: np.full((N, K), np.nan) for name in MapRun.__dataclass_fields__ if name != "status"}
    status = np.zeros((N, K), dtype=np.int8)
    code_now = np.zeros(N, dtype=np.int8)
    modes_cache = {}
    for k in range(K):
        p = params if schedule is None else schedule(k)
        key = id(p)
        if key not in modes_cache:
            modes_cache = {key: (p, contact_modes(p))}  # keep p alive with its modes
        modes = modes_cache[key][1]
        phase, flight, cycle, code = map_step(A, xb, vb, xr, p, control, modes)
        code_now = np.where(code_now != st.OK, code_now, code)
        alive = code_now == st.OK
        for name, value in (
            ("amplitude", A),
            ("phase", phase),
            ("flight", flight),
            ("omega", cycle.omega),
            ("apex", cycle.apex),
            ("x_b", xb),
            ("x_r", xr),
            ("v_b", vb),
            ("v_r", vr),
        ):
            out[name][:, k] = np.where(alive, value, np.nan)
        status[:, k] = code_now
        nan = np.nan
        A = np.where(alive, cycle.amplitude_next, nan)
        xb, xr = np.where(alive, cycle.x_b, nan), np.where(alive, cycle.x_r, nan)
        vb, vr = np.where(alive, cycle.v_b, nan), np.where(alive, cycle.v_r, nan)
    return MapRun(status=status, **out)


def reduced_map(state, params, control, modes=None):
    """The reduced Poincare map ``f(A, phi, dt, v_b)``, eq. (12) (MODEL.md 5).

    Parameters
    ----------
    state : ndarray, shape (N, 4)
        ``(A_k [m], phi_k [rad], dt_k [s], v_b(k) [m/s])``.
    params : ImpactParameters
        Fields scalar or of shape ``(N,)``.
    control : ControlParameters
    modes : ContactModes, optional

    Returns
    -------
    next_state : ndarray, shape (N, 4)
        ``(A_{k+1}, phi_{k+1}, dt_{k+1}, v_b(k+1))``; NaN where the row failed.
    code : ndarray of int8, shape (N,)
        Status (:mod:`bbstudy.model.status`).
    """
    state = np.asarray(state, float)
    if modes is None:
        modes = contact_modes(params)
    A, phi, dt, v = (state[..., i] for i in range(4))
    with np.errstate(all="ignore"):  # an overflow is a failure of the row, classified here
        x_r = A * np.sin(phi)
        cycle = contact_cycle(A, phi, dt, x_r + params.ball_radius, v, params, control, modes)
        phi_next = racket_phase(cycle.x_r, cycle.amplitude_next)
        # reduced coordinates: the ball leaves at its radius, x_b - r = x_r (eq. 12)
        dt_next = flight_time(cycle.x_r, cycle.v_b, params.gravity)
        code = _undefined_contact(classify_cycle(phi, dt, A, v), modes)
        next_code = classify_cycle(phi_next, dt_next, cycle.amplitude_next, cycle.v_b)
    code = np.where(code != st.OK, code, next_code).astype(np.int8)
    nxt = np.stack([cycle.amplitude_next, phi_next, dt_next, cycle.v_b], axis=-1)
    nxt[code != st.OK] = np.nan
    return nxt, code
