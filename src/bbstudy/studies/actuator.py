"""The actuator cap that a height needs (MODEL 9 item 4): ``actuator.max:
{needed_at_height: h}`` becomes the amplitude, or peak racket velocity, of K_low's fixed
point at the config's ball and gain for ``h_p = h``, computed, never typed."""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping

from bbstudy.analysis.fixed_point import solve_fixed_points
from bbstudy.model.control import period_law
from bbstudy.model.parameters import ControlParameters, impact_parameters

__all__ = ["needed_cap", "resolve_actuator"]


def needed_cap(cfg: Mapping, limit: str, height: float) -> float:
    """What K_low needs at the config's ball, gain and physics for the target ``height``
    [m], without a cap: its fixed point's amplitude ``A*`` [m] (``limit`` ``amplitude``)
    or peak racket velocity ``A* omega*`` [m/s] (``velocity``).

    Raises
    ------
    ValueError
        No fixed point there (the solver's reason), or an unknown ``limit``.
    """
    if limit not in ("amplitude", "velocity"):
        raise ValueError(f"a cap is needed for actuator.limit amplitude or velocity, not {limit!r}")
    params = impact_parameters(cfg, arm_stiffness=cfg["study"]["stiffness_low"])
    fp = solve_fixed_points(params, ControlParameters(gain=cfg["control"]["gain"], target_height=float(height)))
    if not fp.converged[0]:
        raise ValueError(f"K_low has no fixed point at h_p = {height} m ({fp.reason[0]}): no cap to compute")
    A, phi, dt = fp.state[0][:3]  # (and under racket.flight: persist the deviation after V)
    return float(A) if limit == "amplitude" else float(A * period_law(phi, dt))


def resolve_actuator(cfg: Mapping) -> Mapping:
    """``cfg`` with ``actuator.max: {needed_at_height: h}`` replaced by :func:`needed_cap`
    (a new dict); ``cfg`` itself when the cap is a number or there is none."""
    actuator = cfg["actuator"]
    if actuator["limit"] == "none" or not isinstance(actuator["max"], Mapping):
        return cfg
    out = copy.deepcopy(dict(cfg))
    value = needed_cap(cfg, actuator["limit"], actuator["max"]["needed_at_height"])
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"actuator.max {actuator['max']}: the computed cap {value} is not a positive number")
    out["actuator"]["max"] = value
    return out
