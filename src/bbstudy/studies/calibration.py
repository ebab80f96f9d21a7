"""Calibration of the Matsuoka loop (MODEL.md 8: "calibration is part of the model").

Design notes: ``docs/design.md``, section ``bbstudy.studies.calibration``.
"""

from __future__ import annotations

import logging
from dataclasses import replace
from typing import Any

import numpy as np
import optuna
import pandas as pd

from bbstudy.analysis.early_stop import certified_runs
from bbstudy.analysis.success import judge
from bbstudy.analysis.uncertainty import wilson_interval
from bbstudy.config import derived_seed
from bbstudy.config.calibration import CALIBRATED_KEYS, calibration_current, calibration_fingerprint
from bbstudy.engines.fast import cpg_constants_on, param_row, release_states, simulate_loop
from bbstudy.model.matsuoka import LEVELS, matsuoka_impact, matsuoka_parameters
from bbstudy.studies.grids import random_releases, stiffness_levels
from bbstudy.studies.sensitivity import optuna_quiet

log = logging.getLogger(__name__)


def batch_inputs(cfg, cases):
    """The arrays :func:`~bbstudy.engines.fast.simulate_loop` takes for several
    ``(mp, impact, x_b0 array, v_b0 array)`` cases: ``(states, tonic, tau, params, t0,
    case_index)``, one row per start, warmed up on the config's ``matsuoka.engine``."""
    contact_end = cfg["simulation"]["contact_end"]
    engine = cfg["matsuoka"]["engine"]
    Y, C, T, P, idx, W = [], [], [], [], [], []
    for i, (mp, impact, x0, v0) in enumerate(cases):
        y0, c0, t0 = release_states(mp, impact, x0, v0, engine)
        W.append(np.full(len(y0), mp.warmup))
        Y.append(y0)
        C.append(np.full(len(y0), c0))
        T.append(np.full(len(y0), t0))
        P.append(np.tile(param_row(mp, impact, contact_end), len(y0)))  # one record per start
        idx.append(np.full(len(y0), i))
    return np.vstack(Y), np.concatenate(C), np.concatenate(T), np.concatenate(P), np.concatenate(W), np.concatenate(idx)


def batch_runs(cfg, cases, n_bounces=None, settle=False):
    """Runs of several ``(mp, impact, x_b0 array, v_b0 array)`` cases in one batch, on the
    config's ``matsuoka.engine`` (:func:`~bbstudy.engines.fast.simulate_loop`).

    ``settle``: stop each run once its success is certified
    (:func:`bbstudy.analysis.early_stop.certified_runs`, with the config's success
    tolerance and judged bounces; the same verdicts). Returns ``(runs, case_index)`` with
    one row per start.
    """
    n = int(n_bounces or cfg["success"]["bounces"])
    Y0, C0, T0, P0, W0, case = batch_inputs(cfg, cases)
    rtol, atol = cfg["simulation"]["rtol"], cfg["simulation"]["atol"]
    engine = cfg["matsuoka"]["engine"]
    if settle:
        succ = cfg["success"]
        runs, _ = certified_runs(
            Y0,
            C0,
            T0,
            P0,
            n,
            rtol=rtol,
            atol=atol,
            t0=W0,
            tolerance=succ["tolerance"],
            judged=succ["judged"],
            case=case,
            engine=engine,
        )
    else:
        runs = simulate_loop(engine, Y0, C0, T0, P0, n, rtol=rtol, atol=atol, t0=W0)
    return runs, case


def success_table(cfg, mp, heights, count, arm_stiffness=None, label="matsuoka_calibration"):
    """Per target height: starts, successes, success rate, outcome counts."""
    impact = matsuoka_impact(cfg, arm_stiffness=arm_stiffness)
    cases = []
    for h in heights:
        x0, v0 = random_releases(cfg, label, h, count)
        cases.append((replace(mp, target_height=float(h)), impact, x0, v0))
    runs, idx = batch_runs(cfg, cases)
    succ = cfg["success"]
    target = np.asarray(heights, float)[idx]
    outcome, worst = judge(runs.apex, runs.status, target, succ["judged"], succ["tolerance"])
    rows = []
    for i, h in enumerate(heights):
        m = idx == i
        o = outcome[m]
        rows.append(
            {
                "target_height": float(h),
                "starts": int(m.sum()),
                "successes": int((o == "success").sum()),
                "success_rate": float((o == "success").mean()),
                "median_worst_error": float(np.nanmedian(worst[m])) if np.isfinite(worst[m]).any() else np.nan,
                **{f"n_{k}": int((o == k).sum()) for k in sorted(set(o))},
            }
        )
    return pd.DataFrame(rows).fillna({c: 0 for c in set().union(*[r.keys() for r in rows]) if c.startswith("n_")})


def _score(table):
    """Success rate, ties broken by the typical remaining error (smaller is better)."""
    err = np.nan_to_num(table.median_worst_error.to_numpy(), nan=1.0)
    return float(table.successes.sum() / table.starts.sum() - 1e-3 * np.mean(np.minimum(err, 1.0)))


def calibrate(cfg, progress=None, level="low"):
    """Run the calibration study (Optuna's per-trial log lines off; progress reports) at
    the arm stiffness ``level``: ``low`` (the loop's one calibration, MODEL 8, at
    ``arm.stiffness``) or ``high`` (``study.stiffness_high``, for
    ``matsuoka.calibration.per_stiffness``, MODEL 9 item 6; its own sampler seed).

    Returns
    -------
    best : dict
        Calibrated values by search-space name.
    report : DataFrame
        Per target height: success rate ``before`` (the prototype values), ``after`` (the
        search's) and ``configured`` (the values in force), on the training starts and
        (``validation_...``) on fresh ones; ``decision``: :func:`calibration_decision`.
    trials : DataFrame
        Every trial: parameters, score.
    """

    if level not in LEVELS:
        raise ValueError(f"level {level!r} is not one of {LEVELS}")
    with optuna_quiet():
        return _calibrate(cfg, progress, level)


def level_stiffness(cfg, level):
    """The arm stiffness [N/m] a calibration at ``level`` runs at: ``None`` (the config's
    ``arm.stiffness``, as ever) for ``low``, ``study.stiffness_high`` for ``high``."""
    return None if level == "low" else float(stiffness_levels(cfg)["high"])


def sampler_seed(cfg, level="low"):
    """The calibration sampler's seed at ``level`` (``low``: the one it always had)."""
    labels = ("matsuoka_calibration", "optuna") + (() if level == "low" else (level,))
    return derived_seed(cfg, *labels)


def parameters_with(cfg, values, constants=None):
    """The Matsuoka parameters of ``cfg`` with the calibrated fields set to ``values``
    (search-space names; a new ``tau_ratio`` re-measures the CPG's constants, by
    ``constants``: see :func:`bbstudy.model.matsuoka.matsuoka_parameters`)."""
    if "tau_ratio" in values:
        mp = matsuoka_parameters(cfg, constants, tau_ratio=float(values["tau_ratio"]))
    else:
        mp = matsuoka_parameters(cfg)
    # search-space names are MatsuokaParameters fields
    return replace(mp, **{k: (v if isinstance(v, str) else float(v)) for k, v in values.items() if k != "tau_ratio"})


def prototype_values(cfg):
    """The uncalibrated starting point (``calibration.initial``, MODEL 8's prototype
    values) of every searched field, the config's value where it names none. Not the
    values in force (the previous calibration's result): "before" stays "before"."""
    cal = cfg["matsuoka"]["calibration"]
    initial = dict(cal.get("initial") or {})
    current = matsuoka_parameters(cfg)
    for k in cal["search_space"]:
        initial.setdefault(k, getattr(current, k))
    return initial


def check_calibration(cfg):
    """The configured (in force) Matsuoka values against the prototype, without a search.

    The success rates over the calibration's heights, on the starts a search would train
    on and on its validation starts, and whether the values were calibrated for this
    config's physics (``matsuoka.calibration.calibrated_for`` against
    :func:`bbstudy.config.calibration.calibration_fingerprint`).

    Returns
    -------
    DataFrame
        Per target height: ``starts``, ``success_rate_prototype``,
        ``success_rate_configured``, ``validation_success_rate_prototype``,
        ``validation_success_rate_configured`` (with ``per_stiffness`` also
        ``..._configured_high``: K_high's values at K_high); and in every row ``fingerprint`` (this
        physics), ``calibrated_for`` (the config's, ``""`` if none) and
        ``physics_current`` (the two are equal).
    """
    cal = cfg["matsuoka"]["calibration"]
    heights = [float(h) for h in cal["target_heights"]]
    count = int(cal["starts"])
    sets = {"prototype": parameters_with(cfg, prototype_values(cfg)), "configured": matsuoka_parameters(cfg)}
    stiffness = dict.fromkeys(sets)
    if cal["per_stiffness"]:  # MODEL 9 item 6: K_high's own values, measured at K_high
        sets["configured_high"] = matsuoka_parameters(cfg, level="high")
        stiffness["configured_high"] = level_stiffness(cfg, "high")
    table = pd.DataFrame({"target_height": heights, "starts": count})
    for name, mp in sets.items():
        for prefix, label in (("", "matsuoka_calibration"), ("validation_", "matsuoka_validation")):
            table[f"{prefix}success_rate_{name}"] = success_table(
                cfg, mp, heights, count, arm_stiffness=stiffness[name], label=label
            ).success_rate
    fingerprint = calibration_fingerprint(cfg)
    calibrated_for = str(cal.get("calibrated_for") or "")
    table["fingerprint"] = fingerprint
    table["calibrated_for"] = calibrated_for
    table["physics_current"] = calibration_current(cfg)  # with per_stiffness, K_high's values too
    columns = ["target_height", "starts"] + [f"{p}success_rate_{n}" for p in ("", "validation_") for n in sets]
    return table[[*columns, "fingerprint", "calibrated_for", "physics_current"]]


def _calibrate(cfg, progress, level):

    cal = cfg["matsuoka"]["calibration"]
    k = level_stiffness(cfg, level)
    heights = [float(h) for h in cal["target_heights"]]
    space = cal["search_space"]

    def suggest(trial, k, b):
        if "choices" in b:
            return trial.suggest_categorical(k, list(b["choices"]))
        return trial.suggest_float(k, float(b["low"]), float(b["high"]))

    def objective(trial):
        values = {k: suggest(trial, k, b) for k, b in space.items()}
        try:
            # a trial's new tau'/tau: the CPG's constants measured on the loop's engine (the
            # reference's measurement, ~100x faster, the same to ~1e-10); the report's
            # tables use the reference
            mp = parameters_with(cfg, values, cpg_constants_on(cfg["matsuoka"]["engine"]))
        except ValueError as exc:  # e.g. a CPG that cannot oscillate: the trial fails, with why
            trial.set_user_attr("failure_reason", str(exc))
            raise
        table = success_table(cfg, mp, heights, int(cal["starts"]), arm_stiffness=k)
        trial.set_user_attr("success_rate", float(table.successes.sum() / table.starts.sum()))
        return _score(table)

    sampler = optuna.samplers.TPESampler(seed=sampler_seed(cfg, level), n_startup_trials=int(cal["startup_trials"]))
    study = optuna.create_study(direction="maximize", sampler=sampler)
    initial = prototype_values(cfg)
    base = parameters_with(cfg, initial)
    start = {
        k: (initial[k] if "choices" in space[k] else float(np.clip(initial[k], space[k]["low"], space[k]["high"])))
        for k in space
    }
    study.enqueue_trial(start)
    n = int(cal["trials"])
    if progress:
        progress(0, n)
    for i in range(n):
        # a parameter set whose CPG does not oscillate fails its trial (state FAIL, reason
        # in the trial's fail_reason); the study goes on
        study.optimize(objective, n_trials=1, catch=(ValueError,))
        if progress:
            progress(i + 1, n)
    if not any(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials):
        reasons = sorted({t.user_attrs.get("failure_reason", "error") for t in study.trials})
        raise ValueError(f"no calibration trial completed: {'; '.join(reasons)}")
    best = dict(study.best_params)
    sets = {"before": base, "after": parameters_with(cfg, best), "configured": matsuoka_parameters(cfg, level=level)}
    report = pd.DataFrame({"target_height": heights, "starts": int(cal["starts"])})
    for name, mp in sets.items():
        # validation on fresh starts (another seed label): not the starts the optimiser saw
        for prefix, label in (("", "matsuoka_calibration"), ("validation_", "matsuoka_validation")):
            table = success_table(cfg, mp, heights, int(cal["starts"]), arm_stiffness=k, label=label)
            report[f"{prefix}success_rate_{name}"] = table.success_rate.to_numpy()
    report["decision"] = calibration_decision(report)
    trials = study.trials_dataframe(attrs=("number", "state", "value", "params", "user_attrs"))
    return best, report, trials


def calibration_decision(report, confidence=0.95):
    """``adopt`` the search's values (``after``) over the values in force (``configured``)
    only when they are better beyond chance: their pooled success rate over the training
    starts or over the validation starts lies above the Wilson interval (``confidence``)
    of the values in force there, and neither lies below it; else ``keep``.

    ``report``: the per-height table of :func:`calibrate` (``starts`` and the success
    rates ``[validation_]success_rate_{after,configured}``)."""
    starts = int(report.starts.sum())
    sides = []
    for prefix in ("", "validation_"):
        configured = round(float((report[f"{prefix}success_rate_configured"] * report.starts).sum()))
        found = float((report[f"{prefix}success_rate_after"] * report.starts).sum()) / starts
        low, high = wilson_interval(configured, starts, confidence)
        sides.append(1 if found > high else -1 if found < low else 0)
    return "adopt" if max(sides) > 0 and min(sides) >= 0 else "keep"


def calibrated_fragment(best, cfg, high=None):
    """The calibrated values as a nested ``matsuoka`` dict (to merge into the config),
    with ``calibration.calibrated_for``, the fingerprint of the physics of ``cfg``; and
    ``high``, the values calibrated at K_high, as ``calibration.high_stiffness``."""
    out: dict[str, dict[str, Any]] = {"calibration": {"calibrated_for": calibration_fingerprint(cfg)}}
    for k, v in best.items():
        sec, key = CALIBRATED_KEYS[k]
        out.setdefault(sec, {})[key] = v if isinstance(v, str) else float(v)
    if high is not None:
        out["calibration"]["high_stiffness"] = {
            "calibrated_for": calibration_fingerprint(cfg, "high"),
            **{k: v if isinstance(v, str) else float(v) for k, v in high.items()},
        }
    return {"matsuoka": out}


# ------------------------------------------------------------ stability region (Fig. 7)
