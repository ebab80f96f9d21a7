"""The racket in flight (MODEL 9 item 1, ``racket.flight``): on its reference (``reset``)
or carrying the contact's deviation ``e = x_r - x_u``, which relaxes under the arm's
impedance without the ball (``persist``).

Design notes: ``docs/design.md``, section ``bbstudy.model.flight``.
"""

from __future__ import annotations

import numpy as np

from bbstudy.model.readings import option_values

__all__ = [
    "CONTACT_START_ITERATIONS",
    "FLIGHT_STIFFNESS_RULES",
    "RACKET_FLIGHTS",
    "contact_start_time",
    "racket_flight",
    "relaxation",
    "relaxed_deviation",
]

#: ``racket.flight``, the default first: ``reset`` (MODEL 5 step 5: re-phased through the
#: racket's position, the deviation dropped), ``persist`` (the deviation carries over)
RACKET_FLIGHTS = option_values("racket.flight")

#: ``racket.flight_stiffness`` under ``persist``: the arm's stiffness in flight ``k_f`` is
#: the studied ``k_r`` (``arm``) or ``K_low`` (``low``, as the Matsuoka loop's schedule)
FLIGHT_STIFFNESS_RULES = ("arm", "low")

#: Newton steps of :func:`contact_start_time` at most (it converges in 3-5 from ``dt``)
CONTACT_START_ITERATIONS = 40


def racket_flight(params):
    """``params.racket_flight``, checked against :data:`RACKET_FLIGHTS`; ``persist`` needs a
    flight stiffness ``k_f`` (``ImpactParameters.flight_stiffness``)."""
    if params.racket_flight not in RACKET_FLIGHTS:
        raise ValueError(f"racket.flight {params.racket_flight!r} is not one of {RACKET_FLIGHTS}")
    if params.racket_flight == "persist" and np.isnan(np.asarray(params.flight_stiffness, float)).any():
        raise ValueError("racket.flight 'persist' needs flight_stiffness, k_f [N/m], not NaN")
    return params.racket_flight


def relaxation(t, stiffness, damping, mass):
    """The impulse-response pair of ``m e'' + c e' + k e = 0``: ``(E_c, E_s)``, with
    ``e(t) = e0 E_c + (e0' + gamma e0) E_s``.

    ``E_c = exp(-gamma t) C(t)`` and ``E_s = exp(-gamma t) S(t)``, ``gamma = c / (2 m)``,
    ``d = k / m - gamma^2``, ``C'' = -d C`` with ``C(0) = 1, C'(0) = 0`` and ``S = ...``
    with ``S(0) = 0, S'(0) = 1``: cos and sin (under-damped), cosh and sinh (over-damped,
    written as sums of decaying exponentials so that they cannot overflow), ``1`` and
    ``t`` (critical). Their rates: ``E_c' = -d E_s - gamma E_c``, ``E_s' = E_c - gamma E_s``.

    Parameters
    ----------
    t : ndarray
        [s] since the deviation was ``(e0, e0')``.
    stiffness, damping, mass : ndarray
        ``k_f`` [N/m], ``c_r`` [N s/m], ``m_r`` [kg].

    Returns
    -------
    E_c, E_s, gamma, d : ndarray
        [-], [s], [1/s], [1/s^2].
    """
    t = np.asarray(t, float)
    with np.errstate(all="ignore"):  # extreme parameters: NaN rows, failed by the engines
        gamma = np.asarray(damping, float) / (2.0 * np.asarray(mass, float))
        d = np.asarray(stiffness, float) / np.asarray(mass, float) - gamma * gamma
        w = np.sqrt(np.abs(d))
        decay = np.exp(-gamma * t)
        over_slow, over_fast = np.exp(-(gamma - w) * t), np.exp(-(gamma + w) * t)
        E_c = np.where(d > 0, decay * np.cos(w * t), np.where(d < 0, 0.5 * (over_slow + over_fast), decay))
        safe_w = np.where(w > 0, w, 1.0)
        E_s = np.where(
            d > 0,
            decay * np.sin(w * t) / safe_w,
            np.where(d < 0, 0.5 * (over_slow - over_fast) / safe_w, decay * t),
        )
    return E_c, E_s, gamma, d


def relaxed_deviation(e0, rate0, t, stiffness, damping, mass):
    """The racket's deviation from its reference in flight, ``m_r e'' = -k_f e - c_r e'``
    (MODEL 9 item 1), in closed form.

    Parameters
    ----------
    e0, rate0 : ndarray
        ``e`` [m] and ``e'`` [m/s] at ``t = 0`` (the end of contact).
    t : ndarray
        [s] since then.
    stiffness, damping, mass : ndarray
        ``k_f`` [N/m], ``c_r`` [N s/m], ``m_r`` [kg].

    Returns
    -------
    e, rate : ndarray
        [m], [m/s] at ``t``.
    """
    E_c, E_s, gamma, d = relaxation(t, stiffness, damping, mass)
    with np.errstate(all="ignore"):
        u1 = rate0 + gamma * e0  # (e^{gamma t} e)' at 0
        e = e0 * E_c + u1 * E_s
        rate = e0 * (-d * E_s - gamma * E_c) + u1 * (E_c - gamma * E_s)
    return e, rate


def contact_start_time(height, v_b, amplitude, phase, omega, e0, rate0, gravity, stiffness, damping, mass, guess):
    """The time after the end of contact at which the ball's bottom meets the actual
    racket ``x_u + e`` on its way down (MODEL 9 item 1), by Newton's method from ``guess``.

    The root of ``G(t) = height + v_b t - g t^2 / 2 - A sin(phase + omega t) - e(t)``
    nearest ``guess`` (the period law's ``dt``, where ``G = -e(dt)``): with ``e`` of
    millimetres and a ball falling at metres per second it is the first crossing after
    the release, which the continuous simulator's event finds (the tests compare them).
    Each row iterates alone (a converged row stops moving), so its bits do not depend on
    its batch.

    Parameters
    ----------
    height : ndarray
        ``x_b - r`` [m] at the end of contact.
    v_b : ndarray
        [m/s] the ball's velocity then.
    amplitude, phase, omega : ndarray
        The reference in flight, ``x_u(t) = A sin(phase + omega t)`` [m, rad, rad/s].
    e0, rate0 : ndarray
        The deviation at the end of contact [m, m/s].
    gravity : float
        [m/s^2].
    stiffness, damping, mass : ndarray
        ``k_f``, ``c_r``, ``m_r`` (:func:`relaxed_deviation`).
    guess : ndarray
        [s] the start of the iteration.

    Returns
    -------
    t : ndarray
        [s]; NaN where the iteration did not converge, or found no crossing after the
        release with the ball approaching the racket (reason ``flight``).
    """
    t = np.array(guess, float, copy=True)
    shape = np.broadcast(height, v_b, amplitude, phase, omega, e0, rate0, stiffness, damping, mass, t).shape
    t = np.broadcast_to(t, shape).copy()
    done = ~np.isfinite(t)
    with np.errstate(all="ignore"):
        for _ in range(CONTACT_START_ITERATIONS):
            value, slope = _gap(t, height, v_b, amplitude, phase, omega, e0, rate0, gravity, stiffness, damping, mass)
            step = value / slope
            moving = ~done & np.isfinite(step)
            t = np.where(moving, t - step, t)
            done = done | ~np.isfinite(step) | (np.abs(step) <= 4.0 * np.finfo(float).eps * np.abs(t))
            if done.all():
                break
        _, slope = _gap(t, height, v_b, amplitude, phase, omega, e0, rate0, gravity, stiffness, damping, mass)
        converged = done & np.isfinite(t) & (t > 0.0) & (slope < 0.0)
    return np.where(converged, t, np.nan)


def _gap(t, height, v_b, amplitude, phase, omega, e0, rate0, gravity, stiffness, damping, mass):
    """``G(t)`` of :func:`contact_start_time` and its rate ``G'(t)``."""
    e, rate = relaxed_deviation(e0, rate0, t, stiffness, damping, mass)
    theta = phase + omega * t
    value = height + v_b * t - 0.5 * gravity * t * t - amplitude * np.sin(theta) - e
    slope = v_b - gravity * t - amplitude * omega * np.cos(theta) - rate
    return value, slope
