"""Stability boundaries of the simplified model: the curves lambda_c(m_b),
lambda_c(k_r), lambda_c(T_c), lambda_c(Q) of the first loss of stability along the gain,
their type and how the stability is lost (Lyapunov coefficient, checked by iterating
the map past the boundary)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import cast

import numpy as np
import pandas as pd

from bbstudy.analysis.boundaries import (
    FLIP,
    NEIMARK_SACKER,
    BoundaryPoint,
    MapFamily,
    continue_boundary,
    finite_difference_jacobian,
    flip_coefficient,
    invariant_circle_radius,
    locate,
    lyapunov_coefficient,
    orbit_amplitudes,
)
from bbstudy.analysis.eigen import PERSIST_STATE_NAMES, STATE_NAMES, reduced_jacobian_fd
from bbstudy.analysis.fixed_point import solve_fixed_points
from bbstudy.engines.map import reduced_map
from bbstudy.model.parameters import control_parameters, swept_impact_parameters
from bbstudy.model.restitution import open_loop_map, period_one_orbit
from bbstudy.studies.grids import linear_grid, stiffness_levels

#: the parameters of the simplified model's map family, and the config key of each
PARAMETERS = {
    "gain": ("control", "gain"),
    "ball_mass": ("ball", "mass"),
    "arm_stiffness": ("arm", "stiffness"),
    "contact_time": ("impact", "contact_time"),
    "quality_factor": ("ball", "quality_factor"),
    "target_height": ("control", "target_height"),
}


def configured_values(cfg: Mapping) -> dict[str, np.ndarray]:
    """The family's parameters at the config's values (arrays of one element)."""
    return {name: np.array([float(cfg[s][k])], float) for name, (s, k) in PARAMETERS.items()}


def _physics(cfg, p):
    params = swept_impact_parameters(
        cfg,
        ball_mass=p["ball_mass"],
        quality_factor=p["quality_factor"],
        arm_stiffness=p["arm_stiffness"],
        contact_time=p["contact_time"],
    )
    return params, control_parameters(cfg, gain=p["gain"], target_height=p["target_height"])


def simplified_family(cfg: Mapping, jacobian: Callable | None = None) -> MapFamily:
    """The reduced map of MODEL 5 (eq. 12) as a :class:`MapFamily`.

    ``jacobian(state, params, control)``: the symbolic Jacobian (eq. 13) in the
    pipeline; central differences of the map when omitted.
    """
    jac = jacobian or reduced_jacobian_fd

    def step(x, p):
        params, control = _physics(cfg, p)
        return reduced_map(x, params, control)[0]

    def jacobian_of(x, p):
        params, control = _physics(cfg, p)
        return jac(np.asarray(x, float), params, control)

    def fixed_point(p, guess):
        params, control = _physics(cfg, p)
        fp = solve_fixed_points(params, control, guess=None if guess is None else np.asarray(guess)[:, [1, 3]])
        return np.where(fp.converged[:, None], fp.state, np.nan)

    values = configured_values(cfg)
    return MapFamily(
        step=step,
        jacobian=jacobian_of,
        fixed_point=fixed_point,
        parameters=tuple(PARAMETERS),
        state_names=PERSIST_STATE_NAMES if cfg["racket"]["flight"] == "persist" else STATE_NAMES,
        scales={k: max(abs(float(v[0])), 1e-3) for k, v in values.items()},
    )


def normal_form(family: MapFamily, point: BoundaryPoint, p: Mapping) -> tuple[float, float, str]:
    """``(lyapunov_coefficient, flip_coefficient, criticality)`` at a boundary point: the
    first Lyapunov coefficient at a Neimark-Sacker point (negative: supercritical), the
    flip coefficient at a flip (positive: supercritical); a fold has neither."""
    q = {**p, "gain": np.array([point.value])}
    if point.kind == NEIMARK_SACKER:
        d = lyapunov_coefficient(family, point.state, q)
        return d, np.nan, _criticality(-d)
    if point.kind == FLIP:
        c = flip_coefficient(family, point.state, q)
        return np.nan, c, _criticality(c)
    return np.nan, np.nan, ""


def _criticality(sign_value: float) -> str:
    if not np.isfinite(sign_value) or sign_value == 0:
        return "degenerate"
    return "supercritical" if sign_value > 0 else "subcritical"


def _row(curve, level, stiffness, along_name, cp, family, p):
    row = {
        "curve": curve,
        "stiffness_level": level,
        "parameter": along_name,
        "parameter_value": cp.along,
        **{f"base_{k}": float(v[0]) for k, v in p.items() if k != "gain"},
        "stiffness": stiffness,
        "step": cp.step,
        "reason": cp.reason,
        "switch_from": cp.switch_from,
    }
    point = cp.point
    if point is None:
        return row | {
            "gain_critical": np.nan,
            "type": "",
            "angle": np.nan,
            "modulus": np.nan,
            "lyapunov_coefficient": np.nan,
            "flip_coefficient": np.nan,
            "criticality": "",
            "residual": np.nan,
            "newton_iterations": 0,
            **dict.fromkeys(family.state_names, np.nan),
        }
    q = {**p, along_name: np.array([cp.along])}
    d, c, crit = normal_form(family, point, q)
    return row | {
        "gain_critical": point.value,
        "type": point.kind,
        "angle": float(abs(np.angle(point.eigenvalue))) if point.kind == NEIMARK_SACKER else np.nan,
        "modulus": float(abs(point.eigenvalue)),
        "lyapunov_coefficient": d,
        "flip_coefficient": c,
        "criticality": crit,
        "residual": point.residual,
        "newton_iterations": point.iterations,
        **{s: float(x) for s, x in zip(family.state_names, point.state, strict=True)},
    }


def _curve(cfg, family, base, along_name, along, curve, level, stiffness):
    g = cfg["boundaries"]["gain"]
    points = continue_boundary(family, base, "gain", along_name, along, g["low"], g["high"], g["scan"])
    return [_row(curve, level, stiffness, along_name, cp, family, {**base}) for cp in points]


def boundary_curves(cfg: Mapping, jacobian: Callable | None = None) -> pd.DataFrame:
    """Every boundary curve of the config, one row per point.

    ``ball_mass`` curves: eigen_sweep's masses, each stiffness level and target height;
    the side curves (``boundaries.arm_stiffness``, ``contact_time``, ``quality_factor``):
    at the configured ball and target, each stiffness level (the stiffness curve once, at
    the configured values). Columns: the curve, its parameter and value, ``gain_critical``
    lambda_c, ``type``, ``angle`` [rad] of a Neimark-Sacker pair, ``modulus`` of the
    critical eigenvalue, ``lyapunov_coefficient``, ``flip_coefficient``, ``criticality``,
    the fixed point, the continuation ``step``, Newton ``residual`` and iterations,
    ``reason`` (``ok``, ``switch`` or why there is no point) and ``switch_from``.
    """
    family = simplified_family(cfg, jacobian)
    base0 = configured_values(cfg)
    rows = []
    masses = linear_grid(cfg["eigen_sweep"]["ball_mass"])
    for level, k in stiffness_levels(cfg).items():
        for h in cfg["eigen_sweep"]["target_heights"]:
            base = {**base0, "arm_stiffness": np.array([k]), "target_height": np.array([float(h)])}
            rows += _curve(cfg, family, base, "ball_mass", masses, "ball_mass", level, k)
    b = cfg["boundaries"]
    rows += _curve(cfg, family, base0, "arm_stiffness", linear_grid(b["arm_stiffness"]), "arm_stiffness", "", np.nan)
    for name in ("contact_time", "quality_factor"):
        for level, k in stiffness_levels(cfg).items():
            base = {**base0, "arm_stiffness": np.array([k])}
            rows += _curve(cfg, family, base, name, linear_grid(b[name]), name, level, k)
    table = pd.DataFrame(rows)
    table["stiffness"] = np.where(
        table.parameter == "arm_stiffness", table.parameter_value, table.stiffness.astype(float)
    )
    return table


def configured_boundary(cfg: Mapping, jacobian: Callable | None = None) -> dict:
    """The first critical gain at the config's point (``bbstudy boundary --json``)."""
    family = simplified_family(cfg, jacobian)
    p = configured_values(cfg)
    g = cfg["boundaries"]["gain"]
    bracket, point = locate(family, p, "gain", g["low"], g["high"], g["scan"])
    out = {name: float(v[0]) for name, v in p.items() if name != "gain"}
    if point is None or not point.converged:
        return out | {"found": False, "reason": bracket.kind if point is None else "newton_failed"}
    d, c, crit = normal_form(family, point, p)
    return out | {
        "found": True,
        "reason": "ok",
        "gain_critical": point.value,
        "type": point.kind,
        "angle": float(abs(np.angle(point.eigenvalue))) if point.kind == NEIMARK_SACKER else None,
        "modulus": float(abs(point.eigenvalue)),
        "lyapunov_coefficient": None if not np.isfinite(d) else d,
        "flip_coefficient": None if not np.isfinite(c) else c,
        "criticality": crit,
        "residual": point.residual,
        "fixed_point": dict(zip(family.state_names, map(float, point.state), strict=True)),
    }


def apex_error(cfg: Mapping, target_height: float):
    """``|h_a - h_p|`` [m] of reduced states (eq. 12: the ball leaves at ``x_r + r``, with
    ``x_r = A sin(phi) + e`` under ``persist``)."""
    g, r = float(cfg["gravity"]), float(cfg["ball"]["radius"])

    def observable(z):
        x_r = z[:, 0] * np.sin(z[:, 1]) + (z[:, 4] if z.shape[1] == 6 else 0.0)
        return np.abs(x_r + r + z[:, 3] ** 2 / (2.0 * g) - target_height)

    return observable


#: relative size of the start's offset from the fixed point in the check (the orbit then
#: needs fewer e-foldings, at a growth rate of about 1e-4 per bounce, to reach its circle)
KICK = 0.02
#: a bounded orbit agrees with a supercritical verdict when its size is the predicted one to this
CIRCLE_TOLERANCE = 0.1


def criticality_agrees(criticality: str, size: float, predicted: float) -> bool:
    """Whether the simulated orbit past the boundary says what the coefficient does:
    supercritical, bounded and of the predicted size (to :data:`CIRCLE_TOLERANCE`);
    subcritical, escaped."""
    if criticality == "supercritical":
        return bool(np.isfinite(size) and abs(size - predicted) <= CIRCLE_TOLERANCE * predicted)
    if criticality == "subcritical":
        return bool(size == np.inf)
    return False


def criticality_check(cfg: Mapping, table: pd.DataFrame, jacobian: Callable | None = None) -> pd.DataFrame:
    """The Lyapunov coefficient checked by iterating the map just past the boundary, at
    the configured ball's point (the nearest mass) of each ``ball_mass`` curve.

    At ``lambda = lambda_c (1 + distance)`` (``boundaries.check.distances``) the map runs
    from next to the fixed point until the size of its attractor settles
    (:func:`bbstudy.analysis.boundaries.orbit_amplitudes`); the size is the largest
    apex error ``|h_a - h_p|`` [m], the success criterion's quantity. Supercritical
    (``d < 0``): bounded, of the size the normal form predicts (``predicted_size``:
    ``2 r |grad h_a . q|``, :func:`bbstudy.analysis.boundaries.invariant_circle_radius`),
    growing like the square root of the distance; subcritical: it escapes (``inf``).
    """
    family = simplified_family(cfg, jacobian)
    base0 = configured_values(cfg)
    distances = np.asarray(cfg["boundaries"]["check"]["distances"], float)
    g = float(cfg["gravity"])
    rows = []
    curves = table[(table.curve == "ball_mass") & (table.reason == "ok") & (table.type == NEIMARK_SACKER)]
    for (level, h), grp in curves.groupby(["stiffness_level", "base_target_height"], sort=True):
        height = float(cast(float, h))  # a group's key (to pandas-stubs a Hashable): its target height
        r = grp.iloc[int(np.argmin(np.abs(grp.parameter_value.to_numpy() - base0["ball_mass"][0])))]
        p = {
            **base0,
            "ball_mass": np.array([r.parameter_value]),
            "arm_stiffness": np.array([r.stiffness]),
            "target_height": np.array([h]),
        }
        x = r[list(family.state_names)].to_numpy(float)
        size = orbit_amplitudes(
            family,
            x,
            p,
            "gain",
            r.gain_critical * (1.0 + distances),
            kick=KICK,
            window=500,
            max_windows=200,
            escape=height,
            observable=apex_error(cfg, height),
        )
        radius, q = invariant_circle_radius(family, x, p, "gain", r.gain_critical, distances)
        grad = np.array([np.sin(x[1]), x[0] * np.cos(x[1]), 0.0, x[3] / g])  # d h_a / d (A, phi, dt, v_b)
        grad = np.concatenate([grad, [1.0, 0.0][: len(x) - 4]])  # and d / d (e, e_rate) under persist
        predicted = 2.0 * radius * abs(grad @ q)
        for dist, s, pred in zip(distances, size, predicted, strict=True):
            rows.append(
                {
                    "stiffness_level": level,
                    "target_height": h,
                    "ball_mass": r.parameter_value,
                    "gain_critical": r.gain_critical,
                    "lyapunov_coefficient": r.lyapunov_coefficient,
                    "criticality": r.criticality,
                    "distance": dist,
                    "gain": r.gain_critical * (1.0 + dist),
                    "apex_amplitude": s,
                    "predicted_apex_amplitude": pred,
                    "simulated": "bounded" if np.isfinite(s) else ("escaped" if s == np.inf else "undecided"),
                    "agrees": criticality_agrees(r.criticality, s, pred),
                }
            )
    return pd.DataFrame(rows)


def restitution_family(alpha: float, omega: float, gravity: float) -> MapFamily:
    """The open-loop bouncing-ball map of MODEL 6 (racket ``A sin(omega t)``,
    instantaneous impact of restitution ``alpha``) in (impact time modulo the period,
    release velocity), over the parameter ``amplitude`` [m]: the outside reference of the
    boundary machinery (its period-1 orbit flips at ``a* = -2 g (1 + alpha^2)/(1 + alpha)^2``).
    Jacobian by central differences; fixed point: the closed-form period-1 orbit."""
    period = 2.0 * np.pi / omega

    def step(x, p):
        out = np.full(np.shape(x), np.nan)
        for i, (t, v) in enumerate(np.asarray(x, float)):
            try:
                t1, v1 = open_loop_map(t, v, float(p["amplitude"][i]), omega, alpha, gravity)
            except ValueError:
                continue
            out[i] = (t1 - period, v1)
        return out

    def fixed_point(p, guess):
        out = np.full((len(p["amplitude"]), 2), np.nan)
        for i, a in enumerate(p["amplitude"]):
            try:
                orbit = period_one_orbit(float(a), omega, alpha, gravity)
            except ValueError:
                continue
            out[i] = (orbit["impact_time"], orbit["velocity"])
        return out

    return MapFamily(
        step=step,
        jacobian=finite_difference_jacobian(step),
        fixed_point=fixed_point,
        parameters=("amplitude",),
        state_names=("impact_time", "velocity"),
        scales={"amplitude": 0.01},
    )
