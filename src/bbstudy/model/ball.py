"""Ball stiffness and damping of the compliant impact (paper eq. 3, MODEL.md section 2).

Design notes: ``docs/design.md``, section ``bbstudy.model.ball``.
"""

from __future__ import annotations

import numpy as np

from bbstudy.model.readings import option_values

#: ``impact.ball_stiffness_rule`` (MODEL 2), the default first
BALL_STIFFNESS_RULES = option_values("impact.ball_stiffness_rule")


def contact_frequency(contact_time):
    """Angular frequency whose half period is the contact time.

    Parameters
    ----------
    contact_time : float or array_like
        Contact time ``T_c`` [s].

    Returns
    -------
    omega_c : float or ndarray
        ``pi / T_c`` [rad/s].
    """
    return np.pi / np.asarray(contact_time, dtype=float)


def ball_stiffness(ball_mass, arm_stiffness, racket_mass, contact_time, rule="paper"):
    """Ball stiffness ``k_b`` from the contact time (paper eq. 3, MODEL.md 2).

    Parameters
    ----------
    ball_mass : float or array_like
        Ball mass ``m_b`` [kg].
    arm_stiffness : float or array_like
        Arm stiffness at impact ``k_r`` [N/m].
    racket_mass : float or array_like
        Racket (arm) mass ``m_r`` [kg].
    contact_time : float or array_like
        Contact time ``T_c`` [s].
    rule : {'paper', 'modal'}
        ``paper``: ``w^2 m_b (k_r + w^2 m_r) / (k_r + w^2 (m_r + m_b))`` (eq. 3);
        ``modal``: ``w^2 m_b (k_r - w^2 m_r) / (k_r - w^2 (m_r + m_b))``, with
        ``w = pi / T_c``.

    Returns
    -------
    k_b : float or ndarray
        Ball stiffness [N/m]. For ``modal`` inside its forbidden window
        (:func:`modal_forbidden_window`) the value is not positive; callers reject it.
        Where the arithmetic overflows (schema-valid extremes such as ``m_b = 1e308`` kg
        or ``T_c = 1e-308`` s) it is ``inf`` or NaN, without a warning: the contact is then
        undefined and the engines fail the run (:func:`bbstudy.model.contact.contact_defined`).
    """
    if rule not in BALL_STIFFNESS_RULES:
        raise ValueError(f"ball stiffness rule {rule!r} is not one of {BALL_STIFFNESS_RULES}")
    with np.errstate(all="ignore"):
        w2 = contact_frequency(contact_time) ** 2
        m_b = np.asarray(ball_mass, dtype=float)
        k_r = np.asarray(arm_stiffness, dtype=float)
        m_r = np.asarray(racket_mass, dtype=float)
        if rule == "paper":
            return w2 * m_b * (k_r + w2 * m_r) / (k_r + w2 * (m_r + m_b))
        return w2 * m_b * (k_r - w2 * m_r) / (k_r - w2 * (m_r + m_b))


def modal_forbidden_window(ball_mass, racket_mass, contact_time):
    """Arm stiffnesses for which the ``modal`` rule has no positive ball stiffness.

    Parameters
    ----------
    ball_mass, racket_mass : float
        ``m_b``, ``m_r`` [kg].
    contact_time : float
        ``T_c`` [s].

    Returns
    -------
    (low, high) : tuple of float
        ``(w^2 m_r, w^2 (m_r + m_b))`` [N/m]; ``k_r`` in ``[low, high]`` is invalid.
        ``inf`` where the arithmetic overflows (a tiny ``T_c``), never an exception.
    """
    with np.errstate(all="ignore"):
        w2 = np.square(contact_frequency(contact_time))
        return float(w2 * racket_mass), float(w2 * (racket_mass + ball_mass))


def ball_damping(ball_stiffness, ball_mass, quality_factor):
    """Ball damping from its quality factor, ``c_b = sqrt(k_b m_b) / Q`` (MODEL.md 2).

    Parameters
    ----------
    ball_stiffness : float or array_like
        ``k_b`` [N/m].
    ball_mass : float or array_like
        ``m_b`` [kg].
    quality_factor : float or array_like
        ``Q`` [-].

    Returns
    -------
    c_b : float or ndarray
        Ball damping [N s/m]; ``inf`` or NaN, without a warning, where the arithmetic
        overflows (as :func:`ball_stiffness`).
    """
    with np.errstate(all="ignore"):
        return np.sqrt(np.asarray(ball_stiffness) * np.asarray(ball_mass)) / np.asarray(quality_factor)


def rigid_floor_restitution(quality_factor):
    """Restitution of the ball spring-damper on a rigid floor, without gravity.

    The contact ends when the spring is back to its rest length, half a damped period
    after it began: ``e = exp(-zeta pi / sqrt(1 - zeta^2))`` with ``zeta = 1 / (2 Q)``.
    This is the closed form behind the default ``Q = 5.48`` (``e = 0.75``).

    Parameters
    ----------
    quality_factor : float or array_like
        ``Q`` [-], above 0.5 (underdamped).

    Returns
    -------
    e : float or ndarray
        Coefficient of restitution [-].
    """
    zeta = 0.5 / np.asarray(quality_factor, dtype=float)
    return np.exp(-zeta * np.pi / np.sqrt(1.0 - zeta**2))
