"""Racket reference generators: what the arm would do without the ball (MODEL.md 3, 5).

Design notes: ``docs/design.md``, section ``bbstudy.model.racket``.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from bbstudy.model import status as st
from bbstudy.model.control import amplitude_law, flight_time, period_law, racket_phase, saturated
from bbstudy.model.flight import racket_flight


class RacketReference(Protocol):
    """Interface of a racket reference generator (see the module docstring)."""

    n_states: int

    def initial_states(self) -> np.ndarray: ...

    def derivatives(self, t: float, s: np.ndarray, ball: tuple[float, float]) -> np.ndarray: ...

    def kinematics(self, t: float, s: np.ndarray) -> tuple[float, float, float]: ...

    def on_contact_end(self, t: float, ball, racket, s): ...

    def on_apex(self, t: float, apex: float, s: np.ndarray) -> np.ndarray: ...

    def log(self) -> dict: ...


class SinusoidRacket:
    """Sinusoidal reference with the laws of the simplified model (eqs. 1, 6-9).

    In flight ``k`` the reference is ``x_u(t) = A_k sin(omega_k (t - t_k) + phi_k)``,
    continuous through the racket's actual position at the end of contact ``k``
    (eq. 7) and reaching phase ``2 pi`` exactly when the ball's bottom is back at height 0
    (eqs. 8-9). The amplitude law (1) runs at each apex; its new command takes effect at
    the end of the next contact (MODEL.md 5).

    Parameters
    ----------
    amplitude : float
        ``A_0`` [m].
    control : ControlParameters
    gravity : float
        [m/s^2].
    ball_radius : float
        [m].
    """

    n_states = 0

    def __init__(self, amplitude, control, gravity, ball_radius):
        self.command = float(amplitude)  # A to use from the next end of contact on
        self.control = control
        self.gravity = float(gravity)
        self.radius = float(ball_radius)
        self.amplitude = self.phase = self.omega = self.planned_flight = np.nan
        self.t0 = 0.0

    def initial_states(self):
        return np.zeros(0)

    def derivatives(self, t, s, ball=None):
        return np.zeros(0)

    def kinematics(self, t, s):
        A, w = self.amplitude, self.omega
        th = w * (t - self.t0) + self.phase
        return A * np.sin(th), A * w * np.cos(th), -A * w * w * np.sin(th)

    def on_contact_end(self, t, ball, racket, s):
        """Re-phase through the racket's position and plan the flight (eqs. 7-9).

        Parameters
        ----------
        ball : (x_b, v_b)
            [m, m/s].
        racket : (x_r, v_r)
            [m, m/s]; the velocity deviation is dropped (MODEL.md 5 step 5).

        Returns
        -------
        s : ndarray
        code : int
            :mod:`bbstudy.model.status` code.
        """
        x_b, v_b = ball
        x_r = racket[0]
        self.amplitude = self.command
        self.t0 = t
        if not np.isfinite(self.amplitude) or self.amplitude <= 0:
            return s, st.DIVERGED
        self.phase = float(racket_phase(x_r, self.amplitude))
        if np.isnan(self.phase):
            return s, st.PHASE
        if v_b <= 0:
            return s, st.NOT_RISING
        self.planned_flight = float(flight_time(x_b - self.radius, v_b, self.gravity))
        if np.isnan(self.planned_flight):
            return s, st.FLIGHT
        self.omega = float(period_law(self.phase, self.planned_flight))
        return s, st.OK

    def on_apex(self, t, apex, s):
        """Amplitude law (1) on the measured apex [m], under the actuator's caps with this
        flight's omega_k (MODEL 9 item 4)."""
        law = amplitude_law(self.command, apex, self.control.gain, self.control.target_height)
        self.command = float(saturated(law, self.omega, self.control))
        return s

    def log(self):
        return {
            "amplitude": self.amplitude,
            "phase": self.phase,
            "omega": self.omega,
            "flight_planned": self.planned_flight,
        }


class PersistentSinusoidRacket(SinusoidRacket):
    """:class:`SinusoidRacket` whose racket carries its deviation ``e = x_r - x_u`` through
    the flight (MODEL 9 item 1, ``racket.flight: persist``).

    Its two states are ``(e, e')``: in flight they obey ``m_r e'' = -k_f e - c_r e'`` and
    the racket is at ``x_u + e`` (:meth:`racket_in_flight`, where the simulator's contact
    event looks for it). At the end of a contact they are set from the racket's actual
    state against the reference of the contact, and the new reference is re-phased
    through its own position ``x_u = x_r - e`` (eq. 7 with ``x_u``); during a contact the
    simulator integrates them along, unread.

    Parameters
    ----------
    amplitude, control, gravity, ball_radius
        As :class:`SinusoidRacket`.
    stiffness, damping, mass : float
        ``k_f`` [N/m], ``c_r`` [N s/m], ``m_r`` [kg] in flight.
    deviation : (float, float)
        ``(e, e')`` [m, m/s] at the end of contact 0, the first re-phasing's (no
        reference exists before it).
    """

    n_states = 2

    def __init__(self, amplitude, control, gravity, ball_radius, stiffness, damping, mass, deviation=(0.0, 0.0)):
        super().__init__(amplitude, control, gravity, ball_radius)
        self.stiffness, self.damping, self.mass = float(stiffness), float(damping), float(mass)
        self.initial_deviation = tuple(map(float, deviation))
        self.deviation = self.deviation_rate = np.nan

    def initial_states(self):
        return np.array(self.initial_deviation)

    def derivatives(self, t, s, ball=None):
        return np.array([s[1], (-self.stiffness * s[0] - self.damping * s[1]) / self.mass])

    def racket_in_flight(self, t, s):
        x_u, v_u, _ = self.kinematics(t, s)
        return x_u + s[0], v_u + s[1]

    def on_contact_end(self, t, ball, racket, s):
        """The deviation against the contact's reference, then :meth:`SinusoidRacket.on_contact_end`
        through the reference's position."""
        if np.isfinite(self.omega):
            x_u, v_u, _ = self.kinematics(t, s)
            e = np.array([racket[0] - x_u, racket[1] - v_u])
        else:
            e = np.array(self.initial_deviation)
        self.deviation, self.deviation_rate = map(float, e)
        s, code = super().on_contact_end(t, ball, (racket[0] - e[0], np.nan), s)
        return e, code

    def log(self):
        return {**super().log(), "deviation": self.deviation, "deviation_rate": self.deviation_rate}


def sinusoid_racket(amplitude, control, params):
    """The simplified model's racket reference for ``params.racket_flight`` (MODEL 9 item 1):
    :class:`SinusoidRacket` (``reset``) or :class:`PersistentSinusoidRacket` (``persist``,
    with ``k_f = params.flight_stiffness`` and ``c_r``, ``m_r``)."""
    if racket_flight(params) == "reset":
        return SinusoidRacket(amplitude, control, params.gravity, params.ball_radius)
    return PersistentSinusoidRacket(
        amplitude,
        control,
        params.gravity,
        params.ball_radius,
        params.flight_stiffness,
        params.arm_damping,
        params.racket_mass,
    )
