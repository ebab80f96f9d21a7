"""The readings of the paper (MODEL 9): each model option, its values and the config
keys each value needs, once.

Design notes: ``docs/design.md``, section ``bbstudy.model.readings``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["CONTRADICTS", "OPTIONS", "SCOPE", "actuator_caps", "arm_damping", "contradicted_sentences"]

#: option (config key) -> value -> the config keys that value reads; the default first.
#: The config schema's enums list the same values (``tests/model/test_readings.py``).
OPTIONS: dict[str, dict[object, tuple[str, ...]]] = {
    # MODEL 9 item 1: the simplified model's racket in flight (bbstudy.model.flight)
    "racket.flight": {
        "reset": (),
        "persist": ("racket.flight_stiffness",),
    },
    # MODEL 9 item 1: persist's arm stiffness in flight k_f
    "racket.flight_stiffness": {
        "arm": ("arm.stiffness",),
        "low": ("study.stiffness_low",),
    },
    # MODEL 9 item 2: the arm's damping from its stiffness (the studied k_r in contact; in the
    # Matsuoka loop also at the reference filter's and the flight's stiffness)
    "arm.damping_rule": {
        "fixed": ("arm.damping",),
        "damping_ratio": ("arm.damping_ratio", "racket.mass"),
        "proportional": ("arm.damping", "study.stiffness_low"),
    },
    # MODEL 9 item 3: the arm's law in contact (bbstudy.model.contact.arm_law_terms), both models
    "arm.law": {
        "impedance": (),
        "anchored": (),
        "printed": (),
    },
    # MODEL 9 item 6: the Matsuoka loop's calibration, one (at K_low) or one per stiffness
    "matsuoka.calibration.per_stiffness": {
        False: (),
        True: ("matsuoka.calibration.high_stiffness",),
    },
    # MODEL 9 item 4: a cap on the simplified model's amplitude command (not the Matsuoka loop)
    "actuator.limit": {
        "none": (),
        "amplitude": ("actuator.max",),
        "velocity": ("actuator.max",),
    },
}

#: option -> the models it reaches (``simplified``: the map, the continuous simulator and
#: the symbolic Jacobian; ``matsuoka``: the Matsuoka loop), where MODEL 9 limits it; every
#: other config key reaches every model that reads it
SCOPE: dict[str, tuple[str, ...]] = {
    "racket.flight": ("simplified",),  # item 1 does not name the Matsuoka loop, whose arm is section 8's
    "racket.flight_stiffness": ("simplified",),
    # arm.damping_rule and arm.law (items 2 and 3) reach both: the same arm in contact
    "matsuoka.calibration.per_stiffness": ("matsuoka",),
    "actuator.limit": ("simplified",),  # item 4: "simplified model"
}

#: option (config key) -> value -> the sentence or equation of the paper that value goes
#: against (MODEL 9 quotes them); a value missing here contradicts no sentence (the paper
#: is silent, or the value is the paper's own). Findings name them.
CONTRADICTS: dict[str, dict[object, str]] = {
    "arm.damping_rule": dict.fromkeys(
        ("damping_ratio", "proportional"),
        '"The damping of the arm c_r remains unchanged as an abrupt change leads to instability" (II.A)',
    ),
    "impact.ball_stiffness_rule": {
        "modal": "eq. (3) as printed, k_b = w^2 m_b (k_r + w^2 m_r) / (k_r + w^2 (m_r + m_b)) (MODEL 2)",
    },
}


def contradicted_sentences(overrides) -> list[str]:
    """The paper's sentences a reading's ``{dotted key: value}`` overrides go against
    (:data:`CONTRADICTS`), in the overrides' order, each once."""
    found = [
        CONTRADICTS.get(key, {}).get(value) if isinstance(value, str | bool | int | float) else None
        for key, value in dict(overrides).items()
    ]
    return list(dict.fromkeys(s for s in found if s))


def arm_damping(rule, damping, arm_stiffness, *, damping_ratio=None, racket_mass=None, stiffness_low=None):
    """The arm's damping ``c_r`` [N s/m] by ``rule`` (MODEL 9 item 2).

    Parameters
    ----------
    rule : str
        ``fixed``: ``c_r = damping``; ``damping_ratio``: ``c_r = 2 zeta sqrt(k_r m_r)``;
        ``proportional``: ``c_r = damping k_r / K_low``.
    damping : float
        ``arm.damping`` [N s/m], ``c_r0``.
    arm_stiffness : float or ndarray
        ``k_r`` [N/m].
    damping_ratio : float, optional
        ``zeta`` [-] (``damping_ratio``).
    racket_mass : float, optional
        ``m_r`` [kg] (``damping_ratio``).
    stiffness_low : float, optional
        ``K_low`` [N/m] (``proportional``).

    Returns
    -------
    c_r : float or ndarray
        The shape of ``arm_stiffness`` (``fixed``: ``damping`` itself).
    """
    given = {"arm.damping_ratio": damping_ratio, "racket.mass": racket_mass, "study.stiffness_low": stiffness_low}
    if rule not in OPTIONS["arm.damping_rule"]:
        raise ValueError(f"arm.damping_rule {rule!r} is not one of {tuple(OPTIONS['arm.damping_rule'])}")
    missing = [key for key in OPTIONS["arm.damping_rule"][rule] if key in given and given[key] is None]
    if missing:
        raise ValueError(f"arm.damping_rule {rule!r} needs {', '.join(missing)}")
    if rule == "fixed":
        return damping
    with np.errstate(all="ignore"):  # schema-valid extremes overflow: the engines fail those rows
        if rule == "damping_ratio":
            return 2.0 * damping_ratio * np.sqrt(np.asarray(arm_stiffness, float) * racket_mass)
        return damping * np.asarray(arm_stiffness, float) / stiffness_low


def actuator_caps(limit, maximum=None):
    """The caps of the amplitude command by ``actuator.limit`` (MODEL 9 item 4).

    Parameters
    ----------
    limit : str
        ``none``; ``amplitude``: ``A_{k+1} <= maximum``; ``velocity``:
        ``A_{k+1} omega_k <= maximum``, with ``omega_k`` the frequency of the cycle whose
        apex the law reads (eqs. 1-2 are computed together; at a fixed point this is the
        peak racket velocity ``A* omega*``).
    maximum : float, optional
        ``actuator.max`` [m or m/s], a number (``amplitude``, ``velocity``).

    Returns
    -------
    amplitude_cap, velocity_cap : float
        [m] and [m/s]; ``inf`` where there is none.
    """
    if limit not in OPTIONS["actuator.limit"]:
        raise ValueError(f"actuator.limit {limit!r} is not one of {tuple(OPTIONS['actuator.limit'])}")
    if limit == "none":
        return np.inf, np.inf
    if isinstance(maximum, bool) or not isinstance(maximum, int | float) or not maximum > 0:
        raise ValueError(f"actuator.limit {limit!r} needs actuator.max, a number > 0, not {maximum!r}")
    return (float(maximum), np.inf) if limit == "amplitude" else (np.inf, float(maximum))
