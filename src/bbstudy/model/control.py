"""The sensorimotor laws of the simplified model (paper eqs. 1-2, 7-9; MODEL.md 5).

Pure functions over arrays; a row that cannot be computed comes back as NaN (or, for an
overflow, ``inf``) and the caller turns that into a status code
(:mod:`bbstudy.model.status`). Overflow is an expected outcome of schema-valid extremes
(a gain of 1e308, a gravity of 1e308), so these functions compute under
``np.errstate(all="ignore")``: no floating-point warning escapes them.
"""

from __future__ import annotations

import numpy as np


def apex_height(x_b, v_b, gravity):
    """Apex of the ball's centre after leaving at ``(x_b, v_b)``, eq. (1) input.

    ``h_a = x_b + v_b^2 / (2 g)`` [m] (MODEL.md 5 step 3).
    """
    with np.errstate(all="ignore"):
        return x_b + v_b * v_b / (2.0 * gravity)


def amplitude_law(amplitude, apex, gain, target_height):
    """Amplitude law, eq. (1): ``A_{k+1} = A_k + lambda (h_p - h_a(k))`` [m]."""
    with np.errstate(all="ignore"):
        return amplitude + gain * (target_height - apex)


def saturated(amplitude_next, omega, control):
    """The amplitude command ``A_{k+1}`` under the actuator's caps (MODEL 9 item 4):
    ``min(A_{k+1}, amplitude_cap)`` and, with a velocity cap, ``min(A_{k+1},
    velocity_cap / omega_k)``, ``omega_k`` the frequency of the cycle whose apex eq. (1)
    read [m]. Without a cap, ``amplitude_next`` itself (the same bits); NaN stays NaN."""
    with np.errstate(all="ignore"):
        capped = np.minimum(amplitude_next, control.amplitude_cap)
        if np.isfinite(control.velocity_cap):
            capped = np.minimum(capped, control.velocity_cap / np.asarray(omega, float))
        return capped


def racket_phase(x_r, amplitude):
    """Racket phase at the end of contact, eq. (7): ``phi = asin(x_r / A)`` [rad].

    NaN where ``|x_r| > A`` (the cycle fails: reason ``phase``).
    """
    with np.errstate(all="ignore"):
        ratio = np.asarray(x_r, float) / np.asarray(amplitude, float)
        return np.where(np.abs(ratio) <= 1.0, np.arcsin(np.clip(ratio, -1.0, 1.0)), np.nan)


def flight_time(height, v_b, gravity):
    """Time until the ball's bottom is back at the racket's mean level, eq. (8).

    The positive root of ``height + v_b t - g t^2 / 2 = 0`` on the way down,
    ``t = (v_b + sqrt(v_b^2 + 2 g height)) / g`` (MODEL.md 5 step 2).

    Parameters
    ----------
    height : ndarray
        Height of the ball's bottom above the racket's mean position, ``x_b - r`` [m].
    v_b : ndarray
        Ball velocity [m/s].
    gravity : float
        ``g`` [m/s^2].

    Returns
    -------
    dt : ndarray
        Flight time [s]; NaN when there is no positive root (reason ``flight``).
    """
    with np.errstate(all="ignore"):
        disc = v_b * v_b + 2.0 * gravity * height
        dt = (v_b + np.sqrt(disc)) / gravity
        return np.where((disc >= 0.0) & (dt > 0.0), dt, np.nan)


def period_law(phase, flight):
    """Period law, eqs. (2) and (9): ``omega_k = (2 pi - phi_k) / dt_k`` [rad/s].

    The racket reference reaches phase ``2 pi`` (``x_u = 0``, moving up) exactly when the
    ball's bottom returns to height 0.
    """
    with np.errstate(all="ignore"):
        return (2.0 * np.pi - phase) / flight
