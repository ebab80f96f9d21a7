"""The Matsuoka closed loop of paper Fig. 1 as a racket reference generator (MODEL.md 8).

Design notes: ``docs/design.md``, section ``bbstudy.model.matsuoka``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

from bbstudy.model import status as st
from bbstudy.model.integration import MAX_STEPS_CPG, integrate
from bbstudy.model.parameters import configured_arm_damping, impact_parameters
from bbstudy.model.readings import matsuoka_pins, option_values

PERIOD_LAWS = ("fixed", "filtered", "naive")
SCHEDULES = option_values("matsuoka.arm.stiffness_schedule")

#: generator state layout
STATE_NAMES = ("u1", "u2", "v1", "v2", "x_u", "v_u", "e", "e_dot")
N_STATES = len(STATE_NAMES)


# ----------------------------------------------------------------------------- CPG


def cpg_rhs(u1, u2, v1, v2, c, tau, tau_ratio, beta, w, s1=0.0, s2=0.0):
    """Time derivatives of the Matsuoka neurons (works on scalars and arrays).

    Returns
    -------
    (du1, du2, dv1, dv2), zeta
    """
    y1, y2 = np.maximum(u1, 0.0), np.maximum(u2, 0.0)
    taup = tau_ratio * tau
    du1 = (c - u1 - beta * v1 - w * y2 + s1) / tau
    du2 = (c - u2 - beta * v2 - w * y1 + s2) / tau
    dv1 = (-v1 + y1) / taup
    dv2 = (-v2 + y2) / taup
    return (du1, du2, dv1, dv2), y1 - y2


def oscillates(tau_ratio, beta, w):
    """Matsuoka's oscillation condition ``1 + tau/tau' < w < 1 + beta`` (MODEL 8)."""
    return 1.0 + 1.0 / tau_ratio < w < 1.0 + beta


#: How :func:`measure_cpg` measures the CPG's constants (and the fast engine's
#: ``cpg_constants_fast`` the same way): from ``initial`` (times c), ``settle`` nominal
#: periods of 12 tau, then the crossings over ``periods`` more; the amplitude on
#: ``samples`` points of the last period; DOP853 at ``rtol``, ``atol``; no rhythm when
#: the amplitude is below ``min_amplitude``.
CPG_MEASUREMENT: dict[str, Any] = {
    "initial": (0.1, 0.0, 0.0, 0.0),
    "nominal_period": 12.0,
    "settle": 40,
    "periods": 40,
    "samples": 20001,
    "min_amplitude": 1e-6,  # [c] below it zeta does not oscillate: (nan, 0)
    "rtol": 1e-11,
    "atol": 1e-12,
}


def cpg_alone(
    tau,
    c,
    tau_ratio,
    beta,
    w,
    duration,
    initial=CPG_MEASUREMENT["initial"],
    rtol=CPG_MEASUREMENT["rtol"],
    atol=CPG_MEASUREMENT["atol"],
):
    """Integrate the CPG alone (DOP853, at most :data:`~bbstudy.model.integration.MAX_STEPS_CPG`
    steps); returns the dense solution (``status`` -1 if it failed)."""

    def rhs(t, y):
        u1, u2, v1, v2 = y
        d, _ = cpg_rhs(u1, u2, v1, v2, c, tau, tau_ratio, beta, w)
        return d

    return integrate(
        rhs,
        (0.0, duration),
        np.asarray(initial, float) * c,
        max_steps=MAX_STEPS_CPG,
        rtol=rtol,
        atol=atol,
        dense_output=True,
    )


def measure_cpg(tau, c, tau_ratio, beta, w, periods=CPG_MEASUREMENT["periods"], settle=CPG_MEASUREMENT["settle"]):
    """Period [s] and amplitude of ``zeta`` of the CPG alone; (nan, 0) without oscillation.

    The period is the mean spacing of the upward zero crossings of ``zeta`` over the last
    ``periods`` nominal periods (after ``settle``); the amplitude half the peak-to-peak.
    ``(nan, nan)`` when the integration fails (its step limit: CPG constants so extreme
    that the neurons are stiff).
    """
    nominal = CPG_MEASUREMENT["nominal_period"] * tau
    T = (settle + periods) * nominal
    sol = cpg_alone(tau, c, tau_ratio, beta, w, T)
    if sol.status != 0:
        return np.nan, np.nan
    t = np.linspace(settle * nominal, T, 200 * periods + 1)
    Y = sol.sol(t)
    zeta = np.maximum(Y[0], 0) - np.maximum(Y[1], 0)
    amp = 0.5 * (zeta.max() - zeta.min())
    if amp < CPG_MEASUREMENT["min_amplitude"] * max(abs(c), 1e-300):
        return np.nan, 0.0
    # refine each upward crossing of zeta on the dense solution
    idx = np.nonzero((zeta[:-1] < 0) & (zeta[1:] >= 0))[0]
    if idx.size < 3:
        return np.nan, amp

    def z(tt):
        y = sol.sol(tt)
        return max(y[0], 0) - max(y[1], 0)

    tc = np.array([brentq(z, t[i], t[i + 1], xtol=1e-14 * T) for i in idx])
    # fine amplitude: maximum of zeta over one period on a dense grid
    tt = np.linspace(tc[-2], tc[-1], CPG_MEASUREMENT["samples"])
    Z = sol.sol(tt)
    zz = np.maximum(Z[0], 0) - np.maximum(Z[1], 0)
    return float(np.mean(np.diff(tc))), float(0.5 * (zz.max() - zz.min()))


@functools.lru_cache(maxsize=256)
def cpg_constants(tau_ratio, beta, w):
    """``(P, a)``: CPG period / tau and amplitude of zeta / c (measured at tau = c = 1)."""
    period, amp = measure_cpg(1.0, 1.0, float(tau_ratio), float(beta), float(w))
    return period, amp


# --------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class MatsuokaParameters:
    """Everything the closed loop needs besides the impact (MODEL.md 8).

    Attributes
    ----------
    tau_ratio, beta, w : float
        CPG constants ``tau'/tau``, adaptation, inhibition [-].
    period_ratio, amplitude_ratio : float
        Measured ``P`` and ``a`` (:func:`cpg_constants`) [-].
    initial_cpg : tuple of 4 float
        ``u1, u2, v1, v2`` at the start of the warm-up, in units of ``c_0`` [-].
    warmup : float
        [s].
    arm_gain : float
        ``G`` [m].
    filter_stiffness : float
        ``K_low`` of the reference filter [N/m].
    filter_damping : float
        The reference filter's damper [N s/m]: ``arm.damping_rule`` at ``filter_stiffness``
        (MODEL 9 item 2; ``arm.damping`` under ``fixed``).
    schedule : {'contact', 'always'}
    tonic_input : float
        ``c_0`` [-].
    law_gain : float
        ``lambda`` on ``c`` [1/m].
    period_law : {'fixed', 'filtered', 'naive'}
    period_filter, period_rate_limit : float
        [-].
    coupling_gain : float
        ``kappa`` [-].
    target_height : float
        ``h_p`` [m].
    """

    tau_ratio: float
    beta: float
    w: float
    period_ratio: float
    amplitude_ratio: float
    initial_cpg: tuple
    warmup: float
    arm_gain: float
    filter_stiffness: float
    filter_damping: float
    schedule: str
    tonic_input: float
    law_gain: float
    period_law: str
    period_filter: float
    period_rate_limit: float
    coupling_gain: float
    target_height: float


#: the arm stiffness levels of the study (``study.stiffness_low``, ``stiffness_high``)
LEVELS = ("low", "high")


def matsuoka_parameters(cfg, constants=None, *, level="low", **replacements):
    """:class:`MatsuokaParameters` from a config with a ``matsuoka`` section.

    ``level`` (:data:`LEVELS`): the arm stiffness the loop runs at; with
    ``matsuoka.calibration.per_stiffness`` (MODEL 9 item 6) the ``high`` level runs on the
    values calibrated for it (``matsuoka.calibration.high_stiffness``), else every level
    on the one calibration (section 8). ``replacements`` override fields
    (``target_height``, ``law_gain``, ``tau_ratio``, ...); ``period_ratio`` and
    ``amplitude_ratio`` are measured for the CPG constants in force, by
    ``constants(tau_ratio, beta, w)`` (default :func:`cpg_constants`, the reference), and
    ``filter_damping`` is the damping rule's at the filter stiffness in force
    (:func:`bbstudy.model.parameters.configured_arm_damping`) unless it is replaced too.
    """
    if level not in LEVELS:
        raise ValueError(f"level {level!r} is not one of {LEVELS}")
    m = cfg["matsuoka"]
    cp, arm, laws = m["cpg"], m["arm"], m["laws"]
    fields: dict[str, Any] = {
        "tau_ratio": float(cp["tau_ratio"]),
        "beta": float(cp["beta"]),
        "w": float(cp["w"]),
        "initial_cpg": tuple(float(x) for x in cp["initial_states"]),
        "warmup": float(cp["warmup"]),
        "arm_gain": float(arm["gain"]),
        "filter_stiffness": float(arm["filter_stiffness"]),
        "schedule": str(arm["stiffness_schedule"]),
        "tonic_input": float(laws["tonic_input"]),
        "law_gain": float(laws["gain"]),
        "period_law": str(laws["period_law"]),
        "period_filter": float(laws["period_filter"]),
        "period_rate_limit": float(laws["period_rate_limit"]),
        "coupling_gain": float(m["coupling"]["gain"]),
        "target_height": float(cfg["control"]["target_height"]),
    }
    calibration = m.get("calibration") or {}
    if level == "high" and calibration.get("per_stiffness"):
        # search-space names are MatsuokaParameters fields (bbstudy.studies.calibration)
        values = {k: v for k, v in calibration["high_stiffness"].items() if k != "calibrated_for"}
        fields.update({k: (v if isinstance(v, str) else float(v)) for k, v in values.items()})
    fields.update(replacements)
    if "filter_damping" not in replacements:
        fields["filter_damping"] = float(configured_arm_damping(cfg, fields["filter_stiffness"]))
    if not oscillates(fields["tau_ratio"], fields["beta"], fields["w"]):
        # no rhythm: the period (and with it tau_0) is undefined and the loop cannot run
        raise ValueError(
            f"the CPG does not oscillate: w = {fields['w']:g} is outside "
            f"(1 + tau/tau', 1 + beta) = ({1 + 1 / fields['tau_ratio']:g}, {1 + fields['beta']:g})"
        )
    measure = cpg_constants if constants is None else constants
    fields["period_ratio"], fields["amplitude_ratio"] = measure(fields["tau_ratio"], fields["beta"], fields["w"])
    if fields["period_law"] not in PERIOD_LAWS:
        raise ValueError(f"period_law {fields['period_law']!r} is not one of {PERIOD_LAWS}")
    if fields["schedule"] not in SCHEDULES:
        raise ValueError(f"stiffness_schedule {fields['schedule']!r} is not one of {SCHEDULES}")
    return MatsuokaParameters(**fields)


def cycle_period(height, impact):
    """``T_b = 2 sqrt(2 (h - r) / g) + T_c`` [s]: the cycle of a ball with apex ``h``."""
    rise = np.maximum(np.asarray(height, float) - impact.ball_radius, 0.0)
    return 2.0 * np.sqrt(2.0 * rise / impact.gravity) + impact.contact_time


def initial_tau(mp, impact):
    """``tau_0``: the CPG period equals the target's cycle period [s]."""
    return float(cycle_period(mp.target_height, impact)) / mp.period_ratio


def tau_update(tau, apex, mp, impact):
    """The period law at an apex (works on arrays): the new ``tau`` [s]."""
    if mp.period_law == "fixed":
        return tau
    goal = cycle_period(apex, impact) / mp.period_ratio
    if mp.period_law == "naive":
        return goal
    step = mp.period_filter * (goal - tau)
    lim = mp.period_rate_limit * tau
    return tau + np.clip(step, -lim, lim)


def coupling_input(v_b, mp, impact):
    """Visual coupling ``s_1 = -s_2`` [-] from the ball's velocity."""
    return mp.coupling_gain * v_b / np.sqrt(2.0 * impact.gravity * mp.target_height)


def flight_arm(mp, impact):
    """``(k, c)``: the stiffness [N/m] and damping [N s/m] the deviation ``e`` relaxes
    under in flight (MODEL 8): the filter's ``K_low`` and its damping under the schedule
    ``contact``, the studied ``k_r`` and the contact's damping (``impact.arm_damping``,
    the damping rule at ``k_r``) under ``always``."""
    if mp.schedule == "contact":
        return mp.filter_stiffness, mp.filter_damping
    return impact.arm_stiffness, impact.arm_damping


def generator_rhs(s, c, tau, v_b, mp, impact):
    """Derivatives of the generator states ``(u1, u2, v1, v2, x_u, v_u, e, e')``.

    ``s`` has shape (8, ...) (arrays vectorise). The reference filter's damper is
    ``mp.filter_damping``; the deviation follows the flight law (:func:`flight_arm`; in
    contact the simulator uses the absolute racket, by ``impact.arm_law`` with the
    contact's damping ``impact.arm_damping``, and re-initialises ``e``).
    Returns ``(ds, x_u, v_u, a_u)``.
    """
    u1, u2, v1, v2, x_u, v_u, e, ed = s
    s1 = coupling_input(v_b, mp, impact)
    (du1, du2, dv1, dv2), zeta = cpg_rhs(u1, u2, v1, v2, c, tau, mp.tau_ratio, mp.beta, mp.w, s1, -s1)
    m_r = impact.racket_mass
    a_u = (mp.filter_stiffness * (mp.arm_gain * zeta - x_u) - mp.filter_damping * v_u) / m_r
    k, c_e = flight_arm(mp, impact)
    a_e = (-k * e - c_e * ed) / m_r
    return np.array([du1, du2, dv1, dv2, v_u, a_u, ed, a_e]), x_u, v_u, a_u


# ---------------------------------------------------------------------- generator


class MatsuokaRacket:
    """The Fig. 1 loop as a :class:`bbstudy.model.racket.RacketReference`.

    Parameters
    ----------
    mp : MatsuokaParameters
    impact : ImpactParameters
        Scalar fields; ``arm_stiffness`` is the studied ``k_r``.
    states : array (8,), optional
        Generator states at the start (default: after :meth:`warmup`).
    tonic, tau : float, optional
        Controller state at the start (default ``c_0``, :func:`initial_tau`).
    record_rate : float, optional
        When given, the CPG signals are recorded on this sample grid [Hz] (MCAP).
    """

    n_states = N_STATES

    def __init__(self, mp, impact, states=None, tonic=None, tau=None, record_rate=None):
        self.mp, self.impact = mp, impact
        self.tonic = float(mp.tonic_input if tonic is None else tonic)
        self.tau = float(initial_tau(mp, impact) if tau is None else tau)
        self.started = False
        self.t_contact_end = np.nan
        self.record_rate = record_rate
        self.samples = {}
        self._s0 = np.asarray(self.warmup_states() if states is None else states, float)

    # -- start
    def warmup_states(self):
        """CPG and arm run alone for ``warmup`` seconds from ``initial_cpg * c_0``.

        NaN states when the integration fails (DOP853's failure, or its step limit
        :data:`~bbstudy.model.integration.MAX_STEPS`: a stiff arm filter, e.g. a racket
        of 1e-12 kg, or a very long warm-up): the run then fails at its release with
        reason ``solver`` (:meth:`on_contact_end`), in both engines.
        """
        s0 = np.zeros(N_STATES)
        s0[:4] = np.asarray(self.mp.initial_cpg) * self.tonic
        if self.mp.warmup <= 0:
            return s0
        sol = integrate(
            lambda t, s: generator_rhs(s, self.tonic, self.tau, 0.0, self.mp, self.impact)[0],
            (0.0, self.mp.warmup),
            s0,
            rtol=1e-12,
            atol=1e-12,
        )
        if sol.status != 0:  # the state where it stopped is not the warmed-up state
            return np.full(N_STATES, np.nan)
        return sol.y[:, -1]

    def initial_states(self):
        return self._s0.copy()

    # -- continuous part
    def derivatives(self, t, s, ball):
        return generator_rhs(s, self.tonic, self.tau, ball[1], self.mp, self.impact)[0]

    def kinematics(self, t, s):
        _, x_u, v_u, a_u = generator_rhs(s, self.tonic, self.tau, 0.0, self.mp, self.impact)
        if self.record_rate:
            i = round(t * self.record_rate)
            if abs(t * self.record_rate - i) < 1e-6:
                self.samples[i] = (np.array(s, float), self.tonic, self.tau)
        return float(x_u), float(v_u), float(a_u)

    def racket_in_flight(self, t, s):
        return float(s[4] + s[6]), float(s[5] + s[7])

    # -- hybrid hooks
    def on_contact_end(self, t, ball, racket, s):
        s = np.array(s, float)
        s[6] = racket[0] - s[4]
        s[7] = racket[1] - s[5]
        self.t_contact_end = t
        first, self.started = not self.started, True
        if first and not np.all(np.isfinite(s)):
            # the release state is the warm-up's: its integration failed (warmup_states)
            return s, st.SOLVER
        if not (np.all(np.isfinite(s)) and np.isfinite(self.tonic) and np.isfinite(self.tau)):
            return s, st.DIVERGED
        if self.tonic <= 0 or self.tau <= 0:
            return s, st.DIVERGED
        if not first and ball[1] <= 0:
            return s, st.NOT_RISING
        return s, st.OK

    def on_apex(self, t, apex, s):
        self.tonic = float(self.tonic + self.mp.law_gain * (self.mp.target_height - apex))
        self.tau = float(tau_update(self.tau, apex, self.mp, self.impact))
        return s

    def log(self):
        return {
            "amplitude": self.tonic,
            "phase": np.nan,
            "omega": 2 * np.pi / (self.mp.period_ratio * self.tau),
            "flight_planned": np.nan,
            "tonic": self.tonic,
            "tau": self.tau,
        }

    def cpg_signals(self, t):
        """CPG channel for the MCAP log on the recorded sample times ``t``."""
        keys = np.round(np.asarray(t) * self.record_rate).astype(int)
        out = {
            k: np.full(len(keys), np.nan)
            for k in ("u1", "u2", "v1", "v2", "y1", "y2", "zeta", "tonic", "tau", "period", "deviation")
        }
        for j, key in enumerate(keys):
            if key in self.samples:
                s, c, tau = self.samples[key]
                out["u1"][j], out["u2"][j], out["v1"][j], out["v2"][j] = s[:4]
                out["y1"][j], out["y2"][j] = max(s[0], 0), max(s[1], 0)
                out["zeta"][j] = out["y1"][j] - out["y2"][j]
                out["tonic"][j], out["tau"][j] = c, tau
                out["period"][j] = self.mp.period_ratio * tau
                out["deviation"][j] = s[6]
        return out


# ----------------------------------------------------------------------- one run


def params_from_config(cfg, arm_stiffness=None, ball_mass=None, level="low", **replacements):
    """``(MatsuokaParameters, ImpactParameters)`` for a config with a ``matsuoka`` section,
    the loop's parameters those of the stiffness ``level`` (:func:`matsuoka_parameters`)."""
    return matsuoka_parameters(cfg, level=level, **replacements), matsuoka_impact(
        cfg, arm_stiffness=arm_stiffness, ball_mass=ball_mass
    )


def matsuoka_impact(cfg, **replacements):
    """The Matsuoka loop's :class:`~bbstudy.model.parameters.ImpactParameters`: the
    config's (the arm's contact damping by ``arm.damping_rule`` at the studied ``k_r``,
    its law in contact ``arm.law``: the same arm in contact), with the options that do
    not reach the loop at their defaults (:func:`bbstudy.model.readings.matsuoka_pins`:
    the racket reset in flight whatever ``racket.flight``, as the loop's arm carries its
    own deviation, section 8)."""
    return impact_parameters(cfg, **(matsuoka_pins() | replacements))


# ------------------------------------------------------------------ bounce tables
