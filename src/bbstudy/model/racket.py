"""Racket reference generators: what the arm would do without the ball (MODEL.md 3, 5).

Design notes: ``docs/design.md``, section ``bbstudy.model.racket``.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from bbstudy.model import status as st
from bbstudy.model.control import amplitude_law, flight_time, period_law, racket_phase, saturated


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
