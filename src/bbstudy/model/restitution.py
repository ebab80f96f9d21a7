"""Instantaneous-impact baseline: the restitution model of [1] (MODEL.md 6).

Design notes: ``docs/design.md``, section ``bbstudy.model.restitution``.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from bbstudy.model import status as st
from bbstudy.model.control import amplitude_law, flight_time, period_law


def closed_loop_map(amplitude, ball_velocity, alpha, control, gravity, ball_radius):
    """One cycle of the controlled restitution model, batched.

    Parameters
    ----------
    amplitude : ndarray
        ``A_k`` [m].
    ball_velocity : ndarray
        Release velocity after impact ``k`` [m/s] (ball at ``x_b = r``, racket at 0).
    alpha : float
        Restitution [-].
    control : ControlParameters
    gravity, ball_radius : float
        [m/s^2], [m].

    Returns
    -------
    amplitude_next, velocity_next, apex : ndarray
        ``A_{k+1}`` [m], release velocity after impact ``k + 1`` [m/s], apex ``h_a(k)``
        of the ball's centre [m]. NaN where the ball does not rise.
    """
    A = np.asarray(amplitude, float)
    v = np.where(np.asarray(ball_velocity, float) > 0, ball_velocity, np.nan)
    dt = 2.0 * v / gravity
    omega = 2.0 * np.pi / dt
    apex = ball_radius + v * v / (2.0 * gravity)
    v_next = alpha * v + (1.0 + alpha) * A * omega  # incoming speed is -v (same level)
    return amplitude_law(A, apex, control.gain, control.target_height), v_next, apex


def closed_loop_fixed_point(alpha, control, gravity, ball_radius):
    """Fixed point ``(A*, V*)`` of :func:`closed_loop_map`.

    ``V* = sqrt(2 g (h_p - r))`` and ``(1 + alpha) A* omega* = (1 - alpha) V*`` with
    ``omega* = pi g / V*``.
    """
    V = np.sqrt(2.0 * gravity * (control.target_height - ball_radius))
    omega = np.pi * gravity / V
    return (1.0 - alpha) * V / ((1.0 + alpha) * omega), V


def closed_loop_jacobian(amplitude, ball_velocity, alpha, control, gravity):
    """Jacobian of :func:`closed_loop_map` in ``(A, v)`` (analytic).

    ``v' = alpha v + (1 + alpha) pi g A / v`` and ``A' = A + lambda (h_p - r - v^2 / 2g)``.
    """
    A, v, lam = np.asarray(amplitude, float), np.asarray(ball_velocity, float), control.gain
    J = np.empty((*np.broadcast(A, v).shape, 2, 2))
    J[..., 0, 0] = 1.0
    J[..., 0, 1] = -lam * v / gravity
    J[..., 1, 0] = (1.0 + alpha) * np.pi * gravity / v
    J[..., 1, 1] = alpha - (1.0 + alpha) * np.pi * gravity * A / (v * v)
    return J


def open_loop_map(impact_time, velocity, amplitude, omega, alpha, gravity):
    """Exact open-loop bouncing-ball map on the racket ``s(t) = A sin(omega t)``.

    The ball leaves the racket at ``impact_time`` with ``velocity`` (both scalars); the
    next impact is the first time after it where ``s(t_k) + v tau - g tau^2 / 2 = s(t)``.

    Returns
    -------
    (t_next, v_next) : float
        Next impact time [s] and release velocity [m/s].
    """
    s = lambda t: amplitude * np.sin(omega * t)  # noqa: E731 - one-line racket motion
    gap = lambda t: s(impact_time) + velocity * (t - impact_time) - 0.5 * gravity * (t - impact_time) ** 2 - s(t)  # noqa: E731
    # The gap opens (ball faster than racket) and closes on the way down; bracket the
    # first sign change on a fine grid, then polish with brentq.
    t_max = impact_time + 2.0 * (abs(velocity) + amplitude * omega) / gravity + 4.0 * np.pi / omega
    grid = np.linspace(impact_time, t_max, 20001)[1:]
    values = gap(grid)
    idx = np.flatnonzero(values < 0)
    if idx.size == 0:
        raise ValueError("no next impact found")
    i = idx[0]
    lo = grid[i - 1] if i > 0 else impact_time + 1e-12
    t_next = brentq(gap, lo, grid[i], xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
    tau = t_next - impact_time
    v_in = velocity - gravity * tau
    v_next = -alpha * v_in + (1.0 + alpha) * amplitude * omega * np.cos(omega * t_next)
    return t_next, v_next


def period_one_orbit(amplitude, omega, alpha, gravity, branch="stable"):
    """Period-1 orbit of the open-loop map (period ``T = 2 pi / omega``), closed form.

    ``v* = g T / 2``, racket velocity at impact ``v_r* = ((1 - alpha)/(1 + alpha)) g T / 2``,
    so ``cos(omega t*) = v_r* / (A omega)``; the ``stable`` branch has the racket
    decelerating at impact (``a* < 0``, ``sin(omega t*) > 0``).

    Returns
    -------
    dict
        ``impact_time`` t* in [0, T) [s], ``velocity`` v* [m/s], ``racket_velocity`` [m/s],
        ``racket_acceleration`` a* [m/s^2]. Raises ``ValueError`` if ``A`` is too small.
    """
    T = 2.0 * np.pi / omega
    v_r = (1.0 - alpha) / (1.0 + alpha) * gravity * T / 2.0
    ratio = v_r / (amplitude * omega)
    if abs(ratio) > 1:
        raise ValueError("amplitude too small for a period-1 orbit")
    theta = np.arccos(ratio) if branch == "stable" else 2 * np.pi - np.arccos(ratio)
    return {
        "impact_time": theta / omega,
        "velocity": gravity * T / 2.0,
        "racket_velocity": v_r,
        "racket_acceleration": -amplitude * omega**2 * np.sin(theta),
    }


def period_one_jacobian(racket_acceleration, alpha, gravity):
    """Closed-form Jacobian of the open-loop map at a period-1 orbit (MODEL.md 6).

    In (impact time, release velocity):
    ``[[1, (1 + alpha)/g], [(1 + alpha) a*, alpha^2 + (1 + alpha)^2 a*/g]]``, determinant
    ``alpha^2``; stable iff ``-2 g (1 + alpha^2)/(1 + alpha)^2 < a* < 0``.
    """
    a = racket_acceleration
    return np.array([[1.0, (1.0 + alpha) / gravity], [(1.0 + alpha) * a, alpha**2 + (1.0 + alpha) ** 2 * a / gravity]])


def period_one_stability_bounds(alpha, gravity):
    """``(a_low, a_high) = (-2 g (1 + alpha^2)/(1 + alpha)^2, 0)`` [m/s^2]."""
    return -2.0 * gravity * (1.0 + alpha**2) / (1.0 + alpha) ** 2, 0.0


def simulate_closed_loop(amplitude, phase, ball_velocity, n_bounces, alpha, control, gravity, ball_radius):
    """Iterate the controlled restitution model from an end-of-contact start, batched.

    The first flight starts from ``x_b = A_0 sin(phi_0) + r`` with ``phi_0`` (as the
    compliant model's starts); every later impact is at phase ``2 pi`` with the racket at
    0 (eqs. 7-9 with an instantaneous impact).

    Returns
    -------
    apex : ndarray, (N, K)
        ``h_a(k)`` [m] (NaN after a failure).
    status : ndarray of int8, (N, K)
        :mod:`bbstudy.model.status` codes, sticky.
    """

    A = np.array(amplitude, float, ndmin=1)
    phi = np.broadcast_to(np.asarray(phase, float), A.shape).copy()
    v = np.broadcast_to(np.asarray(ball_velocity, float), A.shape).copy()
    height = A * np.sin(phi)  # ball bottom above the racket's mean position
    N, K = A.shape[0], int(n_bounces)
    apex = np.full((N, K), np.nan)
    status = np.zeros((N, K), dtype=np.int8)
    code = np.zeros(N, dtype=np.int8)
    for k in range(K):
        with np.errstate(invalid="ignore", over="ignore"):
            dt = flight_time(height, v, gravity)
            omega = period_law(phi, dt)
            h = height + ball_radius + v * v / (2.0 * gravity)
            A_next = amplitude_law(A, h, control.gain, control.target_height)
            v_next = -alpha * (v - gravity * dt) + (1.0 + alpha) * A * omega
        new = np.where(
            ~np.isfinite(A) | (A <= 0),
            st.DIVERGED,
            np.where(v <= 0, st.NOT_RISING, np.where(~(dt > 0), st.FLIGHT, st.OK)),
        )
        code = np.where(code != st.OK, code, new).astype(np.int8)
        alive = code == st.OK
        apex[:, k] = np.where(alive, h, np.nan)
        status[:, k] = code
        A, v = np.where(alive, A_next, np.nan), np.where(alive, v_next, np.nan)
        height, phi = np.zeros(N), np.zeros(N)
    return apex, status
