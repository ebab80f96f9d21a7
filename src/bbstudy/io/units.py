"""Units of the columns of the pipeline's tables, for the Parquet field metadata.

:func:`bbstudy.io.tables.write_table` puts ``unit`` and ``description`` into the Arrow
field metadata of every column this registry knows; ``bbstudy inspect FILE`` shows them.

A column is *physical* when it is numeric (integer or floating point, not boolean) and not
in :data:`NON_PHYSICAL` (indices, trial numbers, ranks, status codes: numbers that are
labels, not quantities). Every physical column needs a unit: SI symbols (``m``, ``m/s``,
``kg``, ``N/m``, ``N s/m``, ``s``, ``rad``, ``rad/s``, ``1/m``), ``1`` for a dimensionless
quantity, ``count`` for a number of things, and :data:`MIXED` for a column whose unit
changes from row to row (its description names the column that says which). Strings and
booleans need none. A physical column without a unit is reported by
:func:`missing_units`; ``write_table`` then warns (:class:`MissingUnitWarning`, an error
under the test suite's ``filterwarnings = error``), so a new column gets its unit here.
"""

from __future__ import annotations

import re
from collections.abc import Mapping

import pyarrow as pa

__all__ = [
    "MIXED",
    "NON_PHYSICAL",
    "UNITS",
    "MissingUnitWarning",
    "column_unit",
    "field_metadata",
    "is_physical",
    "missing_units",
]

#: unit of a column whose unit depends on the row
MIXED = "mixed"


class MissingUnitWarning(UserWarning):
    """A physical column of a table has no unit in :data:`UNITS` (nor in the caller's)."""


def _u(unit: str, description: str) -> tuple[str, str]:
    return unit, description


#: column name -> (unit, description); the same name means the same quantity in every table
UNITS: dict[str, tuple[str, str]] = {
    # --- parameters of the simplified model and of the studies
    "gain": _u("1", "lambda of the amplitude law A_{k+1} = A_k + lambda (h_p - h_a), eq. (1)"),
    "ball_mass": _u("kg", "ball mass m_b"),
    "stiffness": _u("N/m", "arm stiffness at impact k_r"),
    "arm_stiffness": _u("N/m", "arm stiffness at impact k_r"),
    "arm_damping": _u("N s/m", "arm damping c_r"),
    "contact_time": _u("s", "contact time T_c"),
    "quality_factor": _u("1", "ball quality factor Q = sqrt(k_b m_b) / c_b"),
    "target_height": _u("m", "target apex height h_p of the ball's centre"),
    "mc_ball_mass": _u("kg", "ball mass of the Monte Carlo point compared with"),
    "mc_target_height": _u("m", "target height of the Monte Carlo point compared with"),
    # --- bounce by bounce (Fig. 3, Matsuoka runs, phase plane)
    "t": _u("s", "simulation time at the end of contact k"),
    "amplitude": _u("m", "racket amplitude command A_k"),
    "phase": _u("rad", "racket phase at the end of the contact phi_k"),
    "omega": _u("rad/s", "racket angular frequency omega_k"),
    "flight": _u("s", "flight time from contact k to the next dt_k"),
    "apex": _u("m", "apex height of the ball's centre h_a"),
    "x_b": _u("m", "ball centre height at the end of contact k"),
    "v_b": _u("m/s", "ball velocity at the end of contact k"),
    "x_r": _u("m", "racket position at the end of contact k"),
    "v_r": _u("m/s", "racket velocity at the end of contact k"),
    "x_b0": _u("m", "released ball height"),
    "v_b0": _u("m/s", "released ball velocity"),
    "contact_duration": _u("s", "duration of contact k + 1"),
    "tonic": _u("1", "tonic input c of the CPG"),
    "tau": _u("s", "CPG time constant tau"),
    "amplitude_difference": _u("m", "amplitude minus the map's at the same gain, start and bounce"),
    "apex_difference": _u("m", "apex minus the map's at the same gain, start and bounce"),
    "max_amplitude_difference": _u("m", "largest |amplitude - the map's| of the run"),
    "max_apex_difference": _u("m", "largest |apex - the map's| of the run"),
    "failed_bounces": _u("count", "bounces that did not end ok"),
    # --- fixed points and eigen-analysis (reduced map, eq. 13-14)
    "A": _u("m", "fixed point: racket amplitude A*"),
    "phi": _u("rad", "fixed point: racket phase phi*"),
    "dt": _u("s", "fixed point: flight time dt*"),
    "V": _u("m/s", "fixed point: ball velocity after contact v_b*"),
    "e": _u("m", "fixed point (racket.flight: persist): the racket's deviation x_r - x_u at the end of contact"),
    "e_rate": _u("m/s", "fixed point (racket.flight: persist): the deviation's rate at the end of contact"),
    "residual": _u(MIXED, "max norm of the fixed-point equations, over state components of different units"),
    "spectral_radius": _u("1", "largest eigenvalue modulus of the map's Jacobian (Floquet: of the multipliers)"),
    "simplified_spectral_radius": _u("1", "the simplified map's spectral radius at the same point"),
    "max_participation": _u("1", "largest participation factor"),
    "mean_participation": _u("1", "mean participation factor"),
    "min_participation": _u("1", "smallest participation factor"),
    "eigenvalues": _u("count", "eigenvalues averaged over"),
    # --- Floquet multipliers (Matsuoka loop)
    "re": _u("1", "real part of the multiplier"),
    "im": _u("1", "imaginary part of the multiplier"),
    "abs": _u("1", "modulus of the multiplier"),
    "fd_step": _u("1", "relative finite-difference step of the Jacobian"),
    "step_halving_difference": _u("1", "largest change of a multiplier when the step is halved"),
    "releases_tried": _u("count", "releases tried to find the periodic orbit"),
    "newton_iterations": _u("count", "Newton iterations"),
    # --- stability boundaries
    "parameter_value": _u(
        MIXED,
        "value of the curve's parameter (column parameter: ball_mass kg, arm_stiffness N/m, "
        "contact_time s, quality_factor 1)",
    ),
    "base_ball_mass": _u("kg", "ball mass of the curve's other parameters"),
    "base_arm_stiffness": _u("N/m", "arm stiffness of the curve's other parameters"),
    "base_contact_time": _u("s", "contact time of the curve's other parameters"),
    "base_quality_factor": _u("1", "ball quality factor Q of the curve's other parameters"),
    "base_target_height": _u("m", "target height h_p of the curve's other parameters"),
    "gain_critical": _u("1", "critical gain lambda_c: the first loss of stability along lambda"),
    "angle": _u("rad", "argument of the critical complex pair at a Neimark-Sacker point"),
    "modulus": _u("1", "modulus of the critical eigenvalue (1 on the boundary)"),
    "lyapunov_coefficient": _u(
        MIXED,
        "first Lyapunov coefficient d of the map at a Neimark-Sacker point, raw state coordinates, "
        "|q| = 1 (d < 0: supercritical)",
    ),
    "flip_coefficient": _u(
        MIXED, "normal form coefficient c of a flip point, raw state coordinates, |q| = 1 (c > 0: supercritical)"
    ),
    "distance": _u("1", "distance past the boundary, relative to lambda_c"),
    "apex_amplitude": _u("m", "largest |h_a - h_p| of the settled orbit past the boundary (inf: it escaped)"),
    "predicted_apex_amplitude": _u("m", "the same from the normal form: 2 r |grad h_a . q|"),
    # --- perturbation study (Fig. 6)
    "worst_error_low": _u("m", "largest |apex - h_p| over the judged bounces at K_low (NaN: none)"),
    "worst_error_high": _u("m", "largest |apex - h_p| over the judged bounces at K_high (NaN: none)"),
    "judged_error_low": _u("m", "worst_error_low, infinite for a run that diverged"),
    "judged_error_high": _u("m", "worst_error_high, infinite for a run that diverged"),
    "closeness": _u("m", "judged error at K_low minus at K_high (each capped at 1000 m)"),
    "limit_cases_in_grid": _u("count", "limit cases found on the grid"),
    # --- stability regions (Fig. 7, 8)
    "starts": _u("count", "random starts"),
    "successes": _u("count", "starts that succeeded"),
    "n_success": _u("count", "starts that succeeded"),
    "n_off_target": _u("count", "starts whose apex missed the target"),
    "n_phase": _u("count", "starts that failed on the phase"),
    "n_flight": _u("count", "starts that failed on the flight"),
    "n_not_rising": _u("count", "starts whose ball left the racket moving down"),
    "n_diverged": _u("count", "starts that diverged"),
    "n_no_separation": _u("count", "starts whose ball never left the racket"),
    "n_solver": _u("count", "starts the integrator failed on"),
    "mc_successes": _u("count", "Monte Carlo starts that succeeded"),
    "mc_starts": _u("count", "Monte Carlo starts"),
    "points": _u("count", "grid points"),
    "highest_height": _u("m", "highest target height reached (column definition says which: paper or robust)"),
    "lowest_in_grid": _u("m", "the lowest target height of the configured height grid"),
    "highest_in_grid": _u("m", "highest_height within the configured height grid (the claims judge this)"),
    # --- Monte Carlo replicates and intervals
    "replicates": _u("count", "independent Monte Carlo replicates of the random starts pooled or averaged"),
    "success_fraction": _u("1", "share of the starts that succeeded, pooled over the replicates"),
    "success_fraction_low": _u("1", "lower bound of the Wilson interval of success_fraction (uncertainty.confidence)"),
    "success_fraction_high": _u("1", "upper bound of the Wilson interval of success_fraction (uncertainty.confidence)"),
    "highest_height_mean": _u("m", "highest_height, mean over the replicates"),
    "highest_height_low": _u("m", "lower bound of the Student-t interval of highest_height_mean"),
    "highest_height_high": _u("m", "upper bound of the Student-t interval of highest_height_mean"),
    "censored_replicates": _u("count", "replicates whose highest height is the top of the height grid"),
    "start_phase": _u("rad", "start phase phi_0 of the run"),
    "heights_succeeded": _u("count", "target heights that succeeded"),
    "heights_tried": _u("count", "target heights tried"),
    "highest_matsuoka": _u("m", "highest target height reached by the Matsuoka loop"),
    "highest_simplified": _u("m", "highest target height reached by the simplified model"),
    "masses": _u("count", "ball masses"),
    "masses_equal": _u("count", "ball masses with equal highest heights at K_low and K_high"),
    "masses_high_higher": _u("count", "ball masses where K_high reaches higher"),
    "masses_low_higher": _u("count", "ball masses where K_low reaches higher"),
    "mean_high_minus_low": _u("m", "mean over ball masses of highest height(K_high) - highest height(K_low)"),
    "mean_highest_low": _u("m", "mean highest height at K_low"),
    "mean_highest_high": _u("m", "mean highest height at K_high"),
    # --- Matsuoka calibration
    "success_rate_before": _u("1", "share of starts that succeed with the prototype values"),
    "success_rate_after": _u("1", "share of starts that succeed with the search's best values"),
    "validation_success_rate_before": _u("1", "the same on the validation starts, prototype values"),
    "validation_success_rate_after": _u("1", "the same on the validation starts, the search's best values"),
    "success_rate_prototype": _u("1", "share of the calibration's starts that succeed with the prototype values"),
    "success_rate_configured": _u("1", "share of the calibration's starts that succeed with the configured values"),
    "validation_success_rate_prototype": _u("1", "the same on the validation starts, prototype values"),
    "validation_success_rate_configured": _u("1", "the same on the validation starts, configured values"),
    "success_rate_configured_high": _u("1", "the same at K_high with its own values (per_stiffness)"),
    "validation_success_rate_configured_high": _u("1", "the same on the validation starts, K_high's values at K_high"),
    "value": _u("1", "objective of the trial (success rate, ties broken by the remaining error)"),
    "params_arm_gain": _u("m", "G, arm rest position per unit CPG output"),
    "params_coupling_gain": _u("1", "visual coupling gain"),
    "params_law_gain": _u("1/m", "lambda of the amplitude law on the tonic input"),
    "params_period_filter": _u("1", "filter weight of the filtered period law"),
    "params_tau_ratio": _u("1", "tau'/tau"),
    "params_tonic_input": _u("1", "c_0, initial tonic input"),
    "user_attrs_success_rate": _u("1", "share of starts that succeed"),
    # --- Optuna sensitivity study
    "importance": _u("1", "normalised importance (the evaluator's, summing to 1)"),
    "importance_raw": _u("1", "the evaluator's importance before normalisation"),
    "importance_gain": _u("1", "importance of lambda"),
    "importance_arm_stiffness": _u("1", "importance of the arm stiffness"),
    "ratio": _u("1", "importance(lambda) / importance(arm stiffness)"),
    "n_complete": _u("count", "completed trials"),
    "x": _u(MIXED, "value of the parameter named in column parameter, in that parameter's unit"),
    "std": _u("1", "standard deviation of the spectral radius"),
    "q10": _u("1", "10 % quantile of the spectral radius"),
    "q90": _u("1", "90 % quantile of the spectral radius"),
    "count": _u("count", "trials or samples averaged"),
    "failed": _u("count", "trials or samples that failed"),
    "range": _u("1", "max minus min of the mean spectral radius"),
    "min": _u("1", "smallest mean spectral radius"),
    "max": _u("1", "largest mean spectral radius"),
    "duration_seconds": _u("s", "wall-clock duration of the trial (not reproducible)"),
    # --- claims table
    "interval_low": _u(MIXED, "lower end of the metric's interval over replicates, in the unit of column metric"),
    "interval_high": _u(MIXED, "upper end of the metric's interval over replicates, in the unit of column metric"),
    # --- readings study
    "metric_value": _u(MIXED, "value of the check named in column check, in the unit its metric states"),
    # --- nearest model (bbstudy.studies.nearest, bbstudy.claims.nearest); a dimension's column is its dotted key
    "model_distance": _u("1", "weighted L1 distance from the configured model: each change over its range, by status"),
    "margin": _u("1", "the target's margin: the worst normalised margin of its claims, positive when reproduced"),
    "best_margin": _u("1", "the highest margin of the target over the scan"),
    "claims_reproduced": _u("count", "searched claims with a positive margin"),
    "stated_changed": _u("count", "values the paper states that the set changes"),
    "limiting_importance": _u("1", "fANOVA importance of the limiting dimension for the target's margin"),
    "dimension_value": _u(MIXED, "value of the dimension named in column key, in that key's unit (NaN: an option)"),
    "configured_value": _u(MIXED, "configured value of the dimension named in column key, in that key's unit"),
    "racket.mass": _u("kg", "racket (arm) mass m_r"),
    "impact.contact_time": _u("s", "contact time T_c"),
    "study.stiffness_low": _u("N/m", "K_low"),
    "study.stiffness_high": _u("N/m", "K_high"),
    "arm.damping": _u("N s/m", "arm damping c_r (c_r0 of the damping rule)"),
    "ball.quality_factor": _u("1", "ball quality factor Q"),
    "eigen_sweep.ball_mass.start": _u("kg", "lightest ball mass of the eigen grid"),
    "eigen_sweep.ball_mass.stop": _u("kg", "heaviest ball mass of the eigen grid"),
    "control.gain": _u("1", "gain lambda (the eigen grid's gains scaled with it)"),
    "control.target_height": _u("m", "target height h_p (the eigen grid's heights scaled with it)"),
    "perturbation.factor": _u("1", "Fig. 6's ball mass factor"),
}

#: numeric columns that are labels, not quantities: name -> description
NON_PHYSICAL: dict[str, str] = {
    "k": "bounce index",
    "step": "continuation step: index of the point along its stability boundary curve",
    "start": "index of the start",
    "replicate": "index of the Monte Carlo replicate of the random starts (0 keeps the one-replicate seed)",
    "index": "index of the multiplier",
    "number": "Optuna trial number",
    "study": "index of the independent Optuna sensitivity study (0 keeps the one-study seeds)",
    "worker": "worker that ran the trial",
    "rank": "rank of the importance (1 = most important)",
    "rank_gain": "rank of lambda's importance",
    "rank_arm_stiffness": "rank of the arm stiffness's importance",
    "status": "status code (bbstudy.model.status; the reason column names it)",
    "trial": "Optuna trial number the set was found from (column trial_target names its search)",
}

# Families of columns, one per eigenvalue i of the reduced map's Jacobian.
_PATTERNS: tuple[tuple[re.Pattern[str], str, str], ...] = (
    (re.compile(r"ev(\d+)_(re|im|abs)"), "1", "eigenvalue {0}: {1}"),
    (re.compile(r"branch(\d+)_(re|im)"), "1", "eigenvalue branch {0} followed along the sweep: {1}"),
    (re.compile(r"p(\d+)_(A|phi|dt|v_b|e|e_rate)"), "1", "participation factor of state {1} in eigenvalue {0}"),
    (re.compile(r"margin_(C\d+)"), "1", "normalised margin of claim {0}: positive when it is reproduced"),
)


def column_unit(name: str) -> tuple[str, str] | None:
    """``(unit, description)`` of a column name, or None if the registry has none."""
    if name in UNITS:
        return UNITS[name]
    for pattern, unit, description in _PATTERNS:
        m = pattern.fullmatch(name)
        if m:
            return unit, description.format(*m.groups())
    return None


def is_physical(name: str, arrow_type: pa.DataType) -> bool:
    """Numeric (integer or floating point), not boolean, and not in :data:`NON_PHYSICAL`."""
    numeric = pa.types.is_integer(arrow_type) or pa.types.is_floating(arrow_type)
    return numeric and name not in NON_PHYSICAL


def field_metadata(
    name: str, arrow_type: pa.DataType, units: Mapping[str, str | tuple[str, str]] | None = None
) -> dict[str, str]:
    """The Arrow field metadata of a column: ``unit`` and ``description``, as known.

    Parameters
    ----------
    name : str
    arrow_type : pyarrow.DataType
    units : mapping, optional
        The caller's units (name -> unit or ``(unit, description)``), before the registry.

    Returns
    -------
    metadata : dict of str to str
        For a physical column with a unit, ``{"unit": ..., "description": ...}``; for a
        column of :data:`NON_PHYSICAL`, ``{"description": ...}``; else empty (strings,
        booleans, and a physical column without a unit).
    """
    if name in NON_PHYSICAL:
        return {"description": NON_PHYSICAL[name]}
    if not is_physical(name, arrow_type):
        return {}
    given = (units or {}).get(name)
    entry = (given, "") if isinstance(given, str) else (tuple(given) if given is not None else column_unit(name))
    if entry is None:
        return {}
    unit, description = entry
    return {"unit": unit, "description": description} if description else {"unit": unit}


def missing_units(schema: pa.Schema, units: Mapping[str, str | tuple[str, str]] | None = None) -> list[str]:
    """Names of the physical columns of ``schema`` that have no unit."""
    return [
        f.name for f in schema if is_physical(f.name, f.type) and "unit" not in field_metadata(f.name, f.type, units)
    ]
