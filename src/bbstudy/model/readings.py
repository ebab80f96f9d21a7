"""The readings of the paper (MODEL 9): each model option, its values and the config
keys each value needs, once.

Design notes: ``docs/design.md``, section ``bbstudy.model.readings``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "CONTRADICTS",
    "MODELS",
    "NOT_MATSUOKA",
    "OPTIONS",
    "OPTION_VALUES",
    "SCOPE",
    "UNREACHED",
    "OptionValue",
    "actuator_caps",
    "arm_damping",
    "contradicted_sentences",
    "matsuoka_pins",
    "option_values",
]

#: the models an option can reach: ``simplified`` (the map, the continuous simulator and
#: the symbolic Jacobian) and ``matsuoka`` (the Matsuoka loop, in its three engines)
MODELS = ("simplified", "matsuoka")
_BOTH = MODELS

_ARM_DAMPING = '"The damping of the arm c_r remains unchanged as an abrupt change leads to instability" (II.A)'


@dataclass(frozen=True)
class OptionValue:
    """One value of one model option (MODEL 9), the one place it is declared.

    ``option`` is its dotted config key, ``value`` the value; ``needs`` the config keys
    the value reads; ``models`` those it reaches (:data:`MODELS`); ``contradicts`` the
    sentence or equation of the paper it goes against (empty: none, the paper is silent
    or the value is the paper's own); ``implements`` the dotted name of the function
    that implements it; ``parameter`` the keyword of
    :func:`bbstudy.model.parameters.impact_parameters` that carries it (a model it does
    not reach is given the option's default there: :func:`matsuoka_pins`)."""

    option: str
    value: object
    implements: str
    models: tuple[str, ...] = _BOTH
    needs: tuple[str, ...] = ()
    contradicts: str = ""
    parameter: str | None = None


#: every value of every model option, the default of each option first
OPTION_VALUES: tuple[OptionValue, ...] = (
    # MODEL 9 item 1: the simplified model's racket in flight
    OptionValue(
        "racket.flight", "reset", "bbstudy.model.flight.racket_flight", ("simplified",), parameter="racket_flight"
    ),
    OptionValue(
        "racket.flight",
        "persist",
        "bbstudy.model.flight.relaxed_deviation",
        ("simplified",),
        ("racket.flight_stiffness",),
        parameter="racket_flight",
    ),
    # MODEL 9 item 1: persist's arm stiffness in flight k_f
    OptionValue(
        "racket.flight_stiffness",
        "arm",
        "bbstudy.model.parameters.impact_parameters",
        ("simplified",),
        ("arm.stiffness",),
    ),
    OptionValue(
        "racket.flight_stiffness",
        "low",
        "bbstudy.model.parameters.impact_parameters",
        ("simplified",),
        ("study.stiffness_low",),
    ),
    # MODEL 9 item 2: the arm's damping from the stiffness it acts with
    OptionValue(
        "arm.damping_rule",
        "fixed",
        "bbstudy.model.readings.arm_damping",
        needs=("arm.damping",),
        parameter="damping_rule",
    ),
    OptionValue(
        "arm.damping_rule",
        "damping_ratio",
        "bbstudy.model.readings.arm_damping",
        needs=("arm.damping_ratio", "racket.mass"),
        contradicts=_ARM_DAMPING,
        parameter="damping_rule",
    ),
    OptionValue(
        "arm.damping_rule",
        "proportional",
        "bbstudy.model.readings.arm_damping",
        needs=("arm.damping", "study.stiffness_low"),
        contradicts=_ARM_DAMPING,
        parameter="damping_rule",
    ),
    # MODEL 9 item 3: the arm's law in contact
    *(
        OptionValue("arm.law", law, "bbstudy.model.contact.arm_law", parameter="arm_law")
        for law in ("impedance", "anchored", "printed")
    ),
    # MODEL 2: the ball's stiffness
    OptionValue("impact.ball_stiffness_rule", "paper", "bbstudy.model.ball.ball_stiffness", parameter="rule"),
    OptionValue(
        "impact.ball_stiffness_rule",
        "modal",
        "bbstudy.model.ball.ball_stiffness",
        contradicts="eq. (3) as printed, k_b = w^2 m_b (k_r + w^2 m_r) / (k_r + w^2 (m_r + m_b)) (MODEL 2)",
        parameter="rule",
    ),
    # MODEL 9 item 4: a cap on the simplified model's amplitude command
    OptionValue("actuator.limit", "none", "bbstudy.model.readings.actuator_caps", ("simplified",)),
    *(
        OptionValue("actuator.limit", cap, "bbstudy.model.readings.actuator_caps", ("simplified",), ("actuator.max",))
        for cap in ("amplitude", "velocity")
    ),
    # MODEL 8: the Matsuoka arm's stiffness in flight (K_low, or k_r throughout)
    *(
        OptionValue("matsuoka.arm.stiffness_schedule", v, "bbstudy.model.matsuoka.generator_rhs", ("matsuoka",))
        for v in ("contact", "always")
    ),
    # MODEL 9 item 6: the Matsuoka loop's calibration, one (at K_low) or one per stiffness
    OptionValue(
        "matsuoka.calibration.per_stiffness", False, "bbstudy.model.matsuoka.params_from_config", ("matsuoka",)
    ),
    OptionValue(
        "matsuoka.calibration.per_stiffness",
        True,
        "bbstudy.model.matsuoka.params_from_config",
        ("matsuoka",),
        ("matsuoka.calibration.high_stiffness",),
    ),
)

#: option -> model -> why the option does not reach that model (every option that leaves
#: a model out says why; ``tests/model/test_readings.py``)
UNREACHED: dict[str, dict[str, str]] = {
    "racket.flight": {
        "matsuoka": (
            "the Matsuoka loop always carries its deviation and relaxes it in flight (MODEL 8): under "
            "matsuoka.arm.stiffness_schedule: contact it is racket.flight: persist with flight_stiffness: low, "
            "the reading persist_low, and under always persist with arm (persist_arm sets both); reset has "
            "no counterpart in the loop"
        ),
    },
    "racket.flight_stiffness": {"matsuoka": "the loop's stiffness in flight is matsuoka.arm.stiffness_schedule"},
    "actuator.limit": {
        "matsuoka": (
            "the Matsuoka loop commands the tonic input c, not an amplitude: its racket's amplitude follows c "
            "through the CPG and the arm's frequency response, so a cap on A or A omega has no one-to-one "
            "counterpart on c"
        ),
    },
    "matsuoka.arm.stiffness_schedule": {"simplified": "the simplified model has no arm in flight (MODEL 5)"},
    "matsuoka.calibration.per_stiffness": {"simplified": "the simplified model has no calibrated controller"},
}


def option_values(option: str) -> tuple[object, ...]:
    """The values of ``option`` (a dotted config key), its default first."""
    return tuple(v.value for v in OPTION_VALUES if v.option == option)


#: option (config key) -> value -> the config keys that value reads; the default first.
#: The config schema's enums list the same values (``tests/model/test_readings.py``).
OPTIONS: dict[str, dict[object, tuple[str, ...]]] = {}
for _v in OPTION_VALUES:
    OPTIONS.setdefault(_v.option, {})[_v.value] = _v.needs

#: option -> the models it reaches; every other config key reaches every model that reads it
SCOPE: dict[str, tuple[str, ...]] = {
    option: tuple(m for m in MODELS if any(m in v.models for v in OPTION_VALUES if v.option == option))
    for option in OPTIONS
}

#: option (config key) -> value -> the sentence or equation of the paper that value goes
#: against (MODEL 9 quotes them); a value missing here contradicts no sentence. Findings name them.
CONTRADICTS: dict[str, dict[object, str]] = {}
for _v in OPTION_VALUES:
    if _v.contradicts:
        CONTRADICTS.setdefault(_v.option, {})[_v.value] = _v.contradicts


def _parent(key: str) -> str:
    return key.rpartition(".")[0]


def _keys_left_out(model: str) -> tuple[str, ...]:
    """The options that do not reach ``model``, and the keys their values own: those
    they need in their own config section (``actuator.max`` of ``actuator.limit``), as
    opposed to the physics every model reads (``arm.stiffness``)."""
    out = [o for o, models in SCOPE.items() if model not in models]
    out += [k for v in OPTION_VALUES if v.option in out for k in v.needs if _parent(k) == _parent(v.option)]
    return tuple(dict.fromkeys(out))


#: config keys (dotted) the Matsuoka loop does not read: the options that do not reach
#: it and the keys only they read (the calibration's fingerprint and the loop's stages
#: leave them out, so changing one reruns nothing of the loop)
NOT_MATSUOKA: tuple[str, ...] = _keys_left_out("matsuoka")


def matsuoka_pins() -> dict[str, object]:
    """The :func:`bbstudy.model.parameters.impact_parameters` keywords the Matsuoka loop
    fixes to their option's default: the options that do not reach it."""
    return {
        v.parameter: option_values(v.option)[0]
        for v in OPTION_VALUES
        if v.parameter and "matsuoka" not in SCOPE[v.option]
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
