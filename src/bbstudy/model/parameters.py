"""Model parameters as plain numbers, resolved from the config.

The physics modules take a :class:`ImpactParameters` (and the control gains) instead of
the config dict, so they stay free of I/O and of config layout. Every field may be a
float or an array broadcastable against a batch (one parameter set per row), which is how
parameter sweeps are vectorised.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from bbstudy.model.ball import ball_damping, ball_stiffness
from bbstudy.model.flight import FLIGHT_STIFFNESS_RULES
from bbstudy.model.readings import actuator_caps, arm_damping


@dataclass(frozen=True)
class ImpactParameters:
    """Parameters of the ball-racket contact and the flight (MODEL.md 1-3).

    Attributes
    ----------
    ball_mass : float or ndarray
        ``m_b`` [kg].
    ball_radius : float or ndarray
        ``r`` [m].
    ball_stiffness : float or ndarray
        ``k_b`` [N/m], from :func:`bbstudy.model.ball.ball_stiffness`.
    ball_damping : float or ndarray
        ``c_b`` [N s/m], from :func:`bbstudy.model.ball.ball_damping`.
    racket_mass : float or ndarray
        ``m_r`` [kg].
    arm_stiffness : float or ndarray
        ``k_r`` [N/m], impedance stiffness during contact.
    arm_damping : float or ndarray
        ``c_r`` [N s/m].
    contact_time : float or ndarray
        ``T_c`` [s], the map's contact duration (MODEL.md 4).
    gravity : float
        ``g`` [m/s^2].
    arm_law : str
        The arm's law in contact, one of :data:`bbstudy.model.contact.ARM_LAWS` (MODEL 9
        item 3): one law for every row of a batch.
    racket_flight : str
        The racket in flight, one of :data:`bbstudy.model.flight.RACKET_FLIGHTS` (MODEL 9
        item 1): one for every row of a batch.
    flight_stiffness : float or ndarray
        ``k_f`` [N/m], the arm's stiffness in flight, which the deviation relaxes under
        (``persist``; :func:`bbstudy.model.flight.relaxed_deviation`, with ``c_r``).
    """

    ball_mass: float
    ball_radius: float
    ball_stiffness: float
    ball_damping: float
    racket_mass: float
    arm_stiffness: float
    arm_damping: float
    contact_time: float
    gravity: float
    arm_law: str = "impedance"
    racket_flight: str = "reset"
    flight_stiffness: float = math.nan

    @classmethod
    def from_physical(
        cls,
        *,
        ball_mass,
        ball_radius,
        quality_factor,
        racket_mass,
        arm_stiffness,
        arm_damping,
        contact_time,
        gravity,
        rule="paper",
        arm_law="impedance",
        racket_flight="reset",
        flight_stiffness=math.nan,
    ):
        """Build the parameters, deriving ``k_b`` and ``c_b`` from ``m_b`` (MODEL.md 2)."""
        k_b = ball_stiffness(ball_mass, arm_stiffness, racket_mass, contact_time, rule)
        c_b = ball_damping(k_b, ball_mass, quality_factor)
        return cls(
            ball_mass=ball_mass,
            ball_radius=ball_radius,
            ball_stiffness=k_b,
            ball_damping=c_b,
            racket_mass=racket_mass,
            arm_stiffness=arm_stiffness,
            arm_damping=arm_damping,
            contact_time=contact_time,
            gravity=gravity,
            arm_law=arm_law,
            racket_flight=racket_flight,
            flight_stiffness=flight_stiffness,
        )


@dataclass(frozen=True)
class ControlParameters:
    """The amplitude law, eq. (1): ``A_{k+1} = A_k + gain (target_height - h_a(k))``, and
    the actuator's caps on it (MODEL 9 item 4, :func:`bbstudy.model.control.saturated`).

    Attributes
    ----------
    gain : float or ndarray
        ``lambda`` [-].
    target_height : float or ndarray
        ``h_p`` [m], apex height of the ball's centre.
    amplitude_cap : float
        [m] ``A_{k+1} <= amplitude_cap``; ``inf``: none.
    velocity_cap : float
        [m/s] ``A_{k+1} omega_k <= velocity_cap``; ``inf``: none.
    """

    gain: float
    target_height: float
    amplitude_cap: float = math.inf
    velocity_cap: float = math.inf

    @property
    def limit(self) -> str:
        """The actuator limit in force: ``none``, ``amplitude`` or ``velocity``."""
        if math.isfinite(self.amplitude_cap) and math.isfinite(self.velocity_cap):
            raise ValueError("an actuator limit caps the amplitude or the velocity, not both")
        return (
            "amplitude"
            if math.isfinite(self.amplitude_cap)
            else "velocity"
            if math.isfinite(self.velocity_cap)
            else "none"
        )


def impact_parameters(
    cfg,
    *,
    arm_stiffness=None,
    ball_mass=None,
    contact_time=None,
    rule=None,
    damping_rule=None,
    arm_law=None,
    racket_flight=None,
):
    """:class:`ImpactParameters` from a validated config, with optional replacements.

    Parameters
    ----------
    cfg : dict
        Resolved config (see ``config.yaml``).
    arm_stiffness, ball_mass, contact_time : float or ndarray, optional
        Replace ``arm.stiffness`` [N/m], ``ball.mass`` [kg], ``impact.contact_time`` [s]
        (sweeps pass arrays here); ``k_b`` and ``c_b`` follow.
    rule : str, optional
        Replace ``impact.ball_stiffness_rule``.
    damping_rule : str, optional
        Replace ``arm.damping_rule`` (:func:`bbstudy.model.readings.arm_damping`: the arm
        damping ``c_r`` from ``k_r``).
    arm_law : str, optional
        Replace ``arm.law`` (MODEL 9 item 3).
    racket_flight : str, optional
        Replace ``racket.flight`` (MODEL 9 item 1); the Matsuoka loop passes ``reset``
        (its arm carries its own deviation, section 8).
    """
    k_r = cfg["arm"]["stiffness"] if arm_stiffness is None else arm_stiffness
    c_r = configured_arm_damping(cfg, k_r, rule=damping_rule)
    return ImpactParameters.from_physical(
        **_racket_in_flight(cfg, k_r, racket_flight),
        ball_mass=cfg["ball"]["mass"] if ball_mass is None else ball_mass,
        ball_radius=cfg["ball"]["radius"],
        quality_factor=cfg["ball"]["quality_factor"],
        racket_mass=cfg["racket"]["mass"],
        arm_stiffness=k_r,
        arm_damping=c_r,
        contact_time=cfg["impact"]["contact_time"] if contact_time is None else contact_time,
        gravity=cfg["gravity"],
        rule=cfg["impact"]["ball_stiffness_rule"] if rule is None else rule,
        arm_law=cfg["arm"]["law"] if arm_law is None else arm_law,
    )


def _racket_in_flight(cfg, arm_stiffness, racket_flight=None):
    """``racket_flight`` and ``flight_stiffness`` [N/m] of :class:`ImpactParameters` from
    the config (MODEL 9 item 1): ``k_f`` is the studied ``k_r`` (``racket.flight_stiffness:
    arm``) or ``K_low`` (``low``); NaN under ``reset``, which reads none."""
    flight = cfg["racket"]["flight"] if racket_flight is None else racket_flight
    if flight != "persist":
        return {"racket_flight": flight}
    rule = cfg["racket"]["flight_stiffness"]
    if rule not in FLIGHT_STIFFNESS_RULES:
        raise ValueError(f"racket.flight_stiffness {rule!r} is not one of {FLIGHT_STIFFNESS_RULES}")
    k_f = arm_stiffness if rule == "arm" else cfg["study"]["stiffness_low"]
    return {"racket_flight": flight, "flight_stiffness": k_f}


def swept_impact_parameters(cfg, *, ball_mass, quality_factor, arm_stiffness, contact_time, arm_damping=None):
    """:class:`ImpactParameters` of swept or sampled values (scalars, or arrays of one
    shape), the rest from the config: ``m_b`` [kg], ``Q`` [-], ``k_r`` [N/m], ``T_c`` [s],
    and ``c_r0`` [N s/m] (``arm_damping``, default ``arm.damping``) through the damping
    rule (:func:`configured_arm_damping`). The Optuna study's and the boundaries' builder."""
    return ImpactParameters.from_physical(
        **_racket_in_flight(cfg, arm_stiffness),
        ball_mass=ball_mass,
        ball_radius=cfg["ball"]["radius"],
        quality_factor=quality_factor,
        racket_mass=cfg["racket"]["mass"],
        arm_stiffness=arm_stiffness,
        arm_damping=configured_arm_damping(cfg, arm_stiffness, damping=arm_damping),
        contact_time=contact_time,
        gravity=cfg["gravity"],
        rule=cfg["impact"]["ball_stiffness_rule"],
        arm_law=cfg["arm"]["law"],
    )


def configured_arm_damping(cfg, arm_stiffness, *, damping=None, rule=None):
    """The arm damping ``c_r`` [N s/m] at ``arm_stiffness`` [N/m] by the config's
    ``arm.damping_rule`` (or ``rule``) from ``arm.damping`` (or ``damping``, ``c_r0``, as a
    sweep samples it): :func:`bbstudy.model.readings.arm_damping`. Every builder of
    :class:`ImpactParameters` from a config goes through it."""
    return arm_damping(
        cfg["arm"]["damping_rule"] if rule is None else rule,
        cfg["arm"]["damping"] if damping is None else damping,
        arm_stiffness,
        damping_ratio=cfg["arm"]["damping_ratio"],
        racket_mass=cfg["racket"]["mass"],
        stiffness_low=cfg["study"]["stiffness_low"],
    )


def control_parameters(cfg, *, gain=None, target_height=None):
    """:class:`ControlParameters` from a validated config, with optional replacements
    (sweeps pass arrays), the caps of ``actuator`` (:func:`bbstudy.model.readings.
    actuator_caps`; a cap ``{needed_at_height: h}`` must be computed first, by
    :func:`bbstudy.studies.actuator.resolve_actuator`). Every builder of the control from a
    config goes through it."""
    amplitude_cap, velocity_cap = actuator_caps(cfg["actuator"]["limit"], cfg["actuator"]["max"])
    return ControlParameters(
        gain=cfg["control"]["gain"] if gain is None else gain,
        target_height=cfg["control"]["target_height"] if target_height is None else target_height,
        amplitude_cap=amplitude_cap,
        velocity_cap=velocity_cap,
    )
