"""Which model would the paper's claims need? The nearest parameters that reproduce each
cheap claim, judged by the claims' own rules.

The search (:mod:`bbstudy.studies.nearest.search`) maximises each target's margin
(:mod:`bbstudy.claims.margins`) against the distance from the configured model
(:mod:`bbstudy.studies.nearest.space`); this module supplies the margins of a parameter
set (:func:`evaluator`), refines each answer (:func:`polish`: every change the claim does
not need undone, each remaining one moved back towards the configured value as far as
the claim stays reproduced), judges it again by the specs themselves on the recomputed
cheap tables (:func:`judge_values`), and writes the answers as tables
(:func:`nearest_table`, :func:`pareto_table`, :func:`single_table`) and as words
(:func:`nearest_findings`).
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import optuna
import pandas as pd

from bbstudy.claims.margins import cheap_checks, claim_margins, fast_margins, is_proxy
from bbstudy.claims.rules import judge
from bbstudy.claims.specs import BY_ID
from bbstudy.config import derived_seed, validate_config
from bbstudy.config.errors import ConfigError
from bbstudy.studies.nearest.cheap import cheap_grid
from bbstudy.studies.nearest.readings import nearest_reading_name
from bbstudy.studies.nearest.search import (
    ALL,
    margin_attr,
    pareto_mask,
    target_claims,
    trials_table,
)
from bbstudy.studies.nearest.space import (
    Dimension,
    apply_values,
    changes,
    dimensions,
    distance,
    overrides,
    reference_values,
    trial_problem,
)
from bbstudy.studies.sensitivity.storage import optuna_quiet

__all__ = [
    "NEAREST_COLUMNS",
    "POLISH_BISECTIONS",
    "SINGLE_POINTS",
    "evaluator",
    "finite_or_none",
    "judge_values",
    "nearest_findings",
    "nearest_table",
    "pareto_table",
    "polish",
    "row_values",
    "single_table",
]

#: bisections of each change towards the configured value (:func:`polish`) and of a
#: single dimension's boundary (:func:`single_table`): 2^-12 of the range
POLISH_BISECTIONS = 12
#: points of each continuous dimension's scan over its range (:func:`single_table`)
SINGLE_POINTS = 17

#: the columns of :func:`nearest_table`, before the dimensions' and the claims' columns
NEAREST_COLUMNS = (
    "target",
    "claims",
    "reproduced",
    "proxy",
    "model_distance",
    "margin",
    "trial",
    "trial_target",
    "overrides",
    "changes",
    "stated_changes",
    "stated_changed",
    "limiting",
    "limiting_importance",
    "limiting_direction",
    "limiting_claim",
)

#: words for the dimensions of the default search: label, unit shown, factor to it
WORDS: dict[str, tuple[str, str, float]] = {
    "racket.mass": ("racket (arm) mass", "kg", 1.0),
    "impact.contact_time": ("contact time", "ms", 1e3),
    "study.stiffness_low": ("K_low", "N/m", 1.0),
    "study.stiffness_high": ("K_high", "N/m", 1.0),
    "arm.damping": ("arm damping", "N s/m", 1.0),
    "ball.quality_factor": ("ball quality factor Q", "", 1.0),
    "eigen_sweep.ball_mass.start": ("lightest ball of the eigen grid", "g", 1e3),
    "eigen_sweep.ball_mass.stop": ("heaviest ball of the eigen grid", "g", 1e3),
    "control.gain": ("gain lambda (the grid's gains with it)", "", 1.0),
    "control.target_height": ("target height (the grid's with it)", "m", 1.0),
}


def _searched(cfg: Mapping) -> tuple[str, ...]:
    return tuple(cfg["nearest"]["claims"])


def _needs_band(claims: Sequence[str]) -> bool:
    return any("boundary_curves" in c.tables for claim in claims for c in cheap_checks(BY_ID[claim]))


def _grid(cfg: Mapping, values: Mapping[str, Any], dims: Sequence[Dimension], sym, claims: Sequence[str]):
    """The CheapGrid of the config under ``values`` (ValueError: an invalid trial)."""
    trial = apply_values(cfg, values, dims)
    why = trial_problem(trial)
    if why:
        raise ValueError(why)
    return trial, cheap_grid(trial, sym, band=_needs_band(claims))


def evaluator(cfg: Mapping, sym, claims: Sequence[str] | None = None) -> Callable[[Mapping[str, Any]], dict]:
    """``evaluate(values) -> {claim: margin}`` of the search: every claim of ``claims``
    (default ``nearest.claims``) on the cheap grid of ``cfg`` under the values, by the
    fast path of the margins (:func:`bbstudy.claims.margins.fast_margins`)."""
    dims = dimensions(cfg)
    claims = tuple(claims or _searched(cfg))

    def evaluate(values: Mapping[str, Any]) -> dict:
        trial, grid = _grid(cfg, values, dims, sym, claims)
        return fast_margins(grid, trial["claims"], claims)

    return evaluate


def judge_values(cfg: Mapping, values: Mapping[str, Any], sym, claims: Sequence[str] | None = None) -> dict:
    """A parameter set judged by the claims' own rules on its recomputed cheap tables.

    Returns
    -------
    dict
        ``overrides`` (dotted keys to values, the grid axes that follow included),
        ``distance``, ``margins`` (by the spec metrics, :func:`bbstudy.claims.margins.
        claim_margins`), ``verdicts`` (claim -> verdict of :func:`bbstudy.claims.rules.
        judge`: C7, decided by Monte Carlo, is ``not_testable`` on the cheap tables),
        ``valid`` (the whole config validates), ``points`` (:meth:`CheapGrid.points`).
    """
    dims = dimensions(cfg)
    claims = tuple(claims or _searched(cfg))
    trial, grid = _grid(cfg, values, dims, sym, claims)
    try:
        validate_config(trial)
        valid = ""
    except ConfigError as error:
        valid = error.detail()
    tables = grid.tables()
    th = trial["claims"]
    return {
        "overrides": overrides(cfg, values, dims),
        "distance": distance(values, reference_values(cfg, dims), dims, cfg["nearest"]["weights"]),
        "margins": claim_margins(tables, th, claims),
        "verdicts": {c: judge(BY_ID[c], tables, th, None)["verdict"] for c in claims},
        "invalid": valid,
        "points": grid.points(),
    }


def _target_margin(margins: Mapping[str, float], claims: Sequence[str]) -> float:
    return float(min(margins[c] for c in claims))


def polish(
    cfg: Mapping, values: Mapping[str, Any], claims: Sequence[str], evaluate: Callable
) -> tuple[dict, dict[str, float]]:
    """A parameter set made as near as it stays as good.

    A reproducing set: each change, the costliest first, is undone where the target (the
    worst of ``claims``) stays reproduced without it; then each remaining continuous
    change is moved back towards the configured value by :data:`POLISH_BISECTIONS`
    bisections on its scale, to where the target still is reproduced, and a change that
    has become unnecessary is undone. Reproduced here
    means a margin of at least ``nearest.keep_margin`` (or the set's own, if smaller),
    not merely above 0: the readings stage judges the answer again on tables it
    recomputes, and an answer on the threshold itself would turn on their last digit.
    A set that does not
    reproduce the target (the best margin reached): each change is undone where the
    target's margin does not fall without it, so that what is left is what the margin
    needs. Deterministic. Returns the values and their margins (``evaluate``'s)."""
    dims = {d.key: d for d in dimensions(cfg)}
    reference = reference_values(cfg, dims.values())
    weights = cfg["nearest"]["weights"]
    x = dict(values)
    best = evaluate(x)
    start = _target_margin(best, claims)
    keep = min(float(cfg["nearest"]["keep_margin"]), start)  # a reproducing set keeps this much

    def attempt(y):
        try:
            m = evaluate(y)
        except ValueError:
            return None
        margin = _target_margin(m, claims)
        ok = margin >= keep and margin > 0 if start > 0 else margin >= start
        return m if ok else None

    if start <= 0:
        for change in changes(x, reference, dims.values(), weights):
            y = {**x, change["key"]: reference[change["key"]]}
            if (m := attempt(y)) is not None:
                x, best = y, m
        return x, best

    for change in changes(x, reference, dims.values(), weights):
        y = {**x, change["key"]: reference[change["key"]]}
        if (m := attempt(y)) is not None:
            x, best = y, m
    for change in changes(x, reference, dims.values(), weights):
        d = dims[change["key"]]
        if d.categorical:
            continue
        lo, hi = d.position(float(reference[d.key])), d.position(float(x[d.key]))
        for _ in range(POLISH_BISECTIONS):
            mid = 0.5 * (lo + hi)
            y = {**x, d.key: d.at(mid)}
            if (m := attempt(y)) is not None:
                x, best, hi = y, m, mid
            else:
                lo = mid
    # a change the others' moving back made unnecessary (one bisection step from the
    # configured value, say) is undone
    for change in changes(x, reference, dims.values(), weights):
        y = {**x, change["key"]: reference[change["key"]]}
        if (m := attempt(y)) is not None:
            x, best = y, m
    return x, best


def _all_trials(table: pd.DataFrame) -> pd.DataFrame:
    return table[table.state == "COMPLETE"]


def _target_margins(table: pd.DataFrame, cfg: Mapping, target: str) -> pd.Series:
    claims = target_claims(cfg, target)
    return table[[margin_attr(c) for c in claims]].min(axis=1)


def _values_of(row, dims: Sequence[Dimension]) -> dict[str, Any]:
    out = {}
    for d in dims:
        v = row[d.key]
        if d.categorical:  # the configured value itself (1.25, not numpy's float64(1.25))
            out[d.key] = next((c for c in d.options if c == v), v)
        else:
            out[d.key] = float(v)
    return out


def _change_text(cfg: Mapping, c: Mapping) -> str:
    _, unit, factor = WORDS.get(c["key"], (c["key"], "", 1.0))
    if isinstance(c["value"], str | bool) or c["relative"] is None:
        return f"{c['key']} {c['reference']} -> {c['value']}"
    unit = f" {unit}" if unit else ""
    return (
        f"{c['key']} {factor * float(c['reference']):.4g} -> {factor * float(c['value']):.4g}{unit} "
        f"({100 * c['relative']:+.0f} %)"
    )


def _margin_of(trial) -> float:
    """A finished trial's first objective: the target's margin."""
    return float(trial.values[0])  # noqa: PD011 - an Optuna trial's objective values, not pandas


def _importance(cfg: Mapping, trials: Sequence, target: str) -> tuple[str, float, str]:
    """The dimension that moves the target's margin most over its search's trials (fANOVA
    on the margin, seeded), its importance and how it moves the margin."""
    done = [t for t in trials if t.state == optuna.trial.TrialState.COMPLETE]
    if len(done) < 4:
        return "", math.nan, ""
    try:
        with optuna_quiet(), warnings.catch_warnings():  # no line for the in-memory study
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            storage = optuna.storages.InMemoryStorage()
            study = optuna.create_study(directions=["maximize", "minimize"], storage=storage)
            study.add_trials(done)
            seed = derived_seed(cfg, "nearest", target, "fanova")
            evaluator = optuna.importance.FanovaImportanceEvaluator(seed=seed)
            imp = optuna.importance.get_param_importances(study, evaluator=evaluator, target=_margin_of)
    except (RuntimeError, ValueError):
        return "", math.nan, ""
    if not imp:
        return "", math.nan, ""
    key, value = max(imp.items(), key=lambda kv: (kv[1], kv[0]))
    margins = np.array([_margin_of(t) for t in done], float)
    params = [t.params[key] for t in done]
    d = next(d for d in dimensions(cfg) if d.key == key)
    if d.categorical:
        means = {v: float(np.mean(margins[[p == v for p in params]])) for v in d.options if v in params}
        best = max(means, key=lambda v: means[v])
        return key, float(value), f"highest mean margin at {key} = {best}"
    rank = pd.Series([d.position(float(p)) for p in params]).rank()
    rho = float(np.corrcoef(rank, pd.Series(margins).rank())[0, 1])
    if not abs(rho) >= 0.1:
        return key, float(value), f"no monotone trend with {key} (rank correlation {rho:+.2f})"
    return key, float(value), f"the margin {'rises' if rho > 0 else 'falls'} with {key} (rank correlation {rho:+.2f})"


def nearest_table(
    cfg: Mapping, trials: Mapping[str, Sequence], sym, *, evaluate: Callable | None = None
) -> pd.DataFrame:
    """For each target of ``trials`` (``{target: its search's trials}``): the nearest
    reproducing parameter set over every search's trials (each records every claim's
    margin), polished (:func:`polish`) and judged again by the specs; or, where none
    reproduces, the best margin reached and the dimension that moves it most.

    Columns: :data:`NEAREST_COLUMNS` (``overrides`` JSON of dotted keys; ``changes`` and
    ``stated_changes`` as text, ``key reference -> value (+x %)``), each dimension's
    value (its dotted key), ``margin_<claim>`` and ``verdict_<claim>`` of every searched
    claim under the set."""
    dims = dimensions(cfg)
    reference = reference_values(cfg, dims)
    weights = cfg["nearest"]["weights"]
    searched = _searched(cfg)
    evaluate = evaluate or evaluator(cfg, sym)
    table = _all_trials(trials_table(cfg, trials))
    rows = []
    for target in trials:
        claims = target_claims(cfg, target)
        m = _target_margins(table, cfg, target)
        reproducing = table[m > 0]
        row: dict[str, Any] = {
            "target": target,
            "claims": "+".join(claims),
            "proxy": any(is_proxy(BY_ID[c]) for c in claims),
            "limiting": "",
            "limiting_importance": math.nan,
            "limiting_direction": "",
            "limiting_claim": "",
        }
        if len(reproducing):
            pick = reproducing.sort_values(["model_distance", "target", "number"], kind="stable").iloc[0]
            values, _ = polish(cfg, _values_of(pick, dims), claims, evaluate)
        elif len(table):
            pick = (
                table.assign(_m=m).sort_values(["_m", "model_distance"], ascending=[False, True], kind="stable").iloc[0]
            )
            values, _ = polish(cfg, _values_of(pick, dims), claims, evaluate)
            row["limiting"], row["limiting_importance"], row["limiting_direction"] = _importance(
                cfg, trials[target], target
            )
        else:
            continue
        judged = judge_values(cfg, values, sym, searched)
        moved = changes(values, reference, dims, weights)
        if _target_margin(judged["margins"], claims) <= 0:  # the claim the set still misses most
            row["limiting_claim"] = min(claims, key=lambda c: (judged["margins"][c], c))
        row |= {
            "reproduced": bool(_target_margin(judged["margins"], claims) > 0),
            "model_distance": judged["distance"],
            "margin": _target_margin(judged["margins"], claims),
            "trial": int(pick["number"]),
            "trial_target": str(pick["target"]),
            "overrides": json.dumps(judged["overrides"], sort_keys=False),
            "changes": "; ".join(_change_text(cfg, c) for c in moved),
            "stated_changes": "; ".join(_change_text(cfg, c) for c in moved if c["status"] == "stated"),
            "stated_changed": sum(c["status"] == "stated" for c in moved),
            **{d.key: values[d.key] for d in dims},
            **{margin_attr(c): judged["margins"][c] for c in searched},
            **{f"verdict_{c}": judged["verdicts"][c] for c in searched},
        }
        rows.append(row)
    columns = [*NEAREST_COLUMNS, *(d.key for d in dims)]
    columns += [margin_attr(c) for c in searched] + [f"verdict_{c}" for c in searched]
    out = pd.DataFrame(rows, columns=columns)
    return _typed(out, dims)


def _typed(table: pd.DataFrame, dims: Sequence[Dimension]) -> pd.DataFrame:
    for d in dims:
        if d.key in table.columns:
            numeric = not d.categorical or all(isinstance(v, float) for v in d.options)
            table[d.key] = table[d.key].astype(float if numeric else object)
    return table


def pareto_table(cfg: Mapping, trials: Mapping[str, Sequence]) -> pd.DataFrame:
    """Every Pareto point of every target's search (its margin, maximised, against the
    distance, minimised): the trials table's columns (:func:`bbstudy.studies.nearest.
    search.trials_table`), ``reproduced`` (the target's margin above 0) and
    ``claims_reproduced`` (how many searched claims have a positive margin there), by
    target and distance (``model_distance``)."""
    table = _all_trials(trials_table(cfg, trials))
    parts = []
    for target in trials:
        own = table[table.target == target]
        keep = own[pareto_mask(own.margin.to_numpy(), own.model_distance.to_numpy())]
        parts.append(keep)
    out = pd.concat(parts, ignore_index=True) if parts else table.iloc[:0]
    out = out.drop(columns=["state", "failure_reason"])
    out["reproduced"] = out.margin > 0
    out["claims_reproduced"] = (out[[margin_attr(c) for c in _searched(cfg)]] > 0).sum(axis=1).astype("int64")
    return out.sort_values(["target", "model_distance", "number"], kind="stable").reset_index(drop=True)


def single_table(cfg: Mapping, sym, *, evaluate: Callable | None = None) -> pd.DataFrame:
    """Each dimension alone, the others at their configured values: does some value in
    its range reproduce each target (each searched claim, and all together)?

    A continuous dimension is scanned at :data:`SINGLE_POINTS` points of its range (on
    its scale) and, where a scanned value reproduces, the boundary nearest the configured
    value is refined by :data:`POLISH_BISECTIONS` bisections; a categorical one is tried
    at each value. Columns: ``target``, ``key``, ``status``, ``reproduced``,
    ``dimension_value`` and ``option`` (the reproducing value nearest the configured
    one, or that of the best margin: a number, or an option's value), the same of the
    configured value (``configured_value``, ``configured_option``), ``side`` (``below``
    or ``above`` the configured value, ``option``, or ``configured``: the configured
    model reproduces it already), ``to_the_end`` (every scanned
    value beyond it reproduces too), ``model_distance``, ``margin`` (at the value) and
    ``best_margin`` (over the scan)."""
    dims = dimensions(cfg)
    reference = reference_values(cfg, dims)
    weights = cfg["nearest"]["weights"]
    evaluate = evaluate or evaluator(cfg, sym)
    tgts = {**{c: (c,) for c in _searched(cfg)}, ALL: _searched(cfg)}

    def margins_at(key, value):
        try:
            return evaluate({**reference, key: value})
        except ValueError:
            return None

    rows = []
    base = evaluate(dict(reference))
    for d in dims:
        if d.categorical:
            candidates = [v for v in d.options if v != reference[d.key]]
        else:
            candidates = [d.at(float(p)) for p in np.linspace(0.0, 1.0, SINGLE_POINTS)]
        scanned = [(v, margins_at(d.key, v)) for v in candidates]
        for target, claims in tgts.items():
            rows.append(_single_row(d, target, claims, scanned, base, reference, weights, margins_at))
    columns = ["target", "key", "status", "reproduced", "dimension_value", "option", "configured_value"]
    columns += ["configured_option", "side", "to_the_end", "model_distance", "margin", "best_margin"]
    return pd.DataFrame(rows, columns=columns)


def _split(d: Dimension, value) -> tuple[float, str]:
    """A dimension's value as (number, option): an option's value as text, NaN number."""
    if d.categorical:
        return (float(value), "") if isinstance(value, float) else (math.nan, str(value))
    return float(value), ""


def _single_row(d, target, claims, scanned, base, reference, weights, margins_at):
    r = reference[d.key]

    def tm(m):
        return -math.inf if m is None else _target_margin(m, claims)

    ok = [(v, m) for v, m in scanned if m is not None]
    best_v, best_m = max(ok, key=lambda vm: tm(vm[1]), default=(r, None))
    found = [(v, m) for v, m in ok if tm(m) > 0]
    configured = _split(d, r)
    row = {"target": target, "key": d.key, "status": d.status}
    row |= {"configured_value": configured[0], "configured_option": configured[1]}
    best = tm(best_m) if best_m is not None else math.nan

    def answer(reproduced, v, side, to_end, margin, best_margin):
        value = _split(d, v)
        return row | {
            "reproduced": reproduced,
            "dimension_value": value[0],
            "option": value[1],
            "side": side,
            "to_the_end": bool(to_end),
            "model_distance": weights[d.status] * d.step(v, r),
            "margin": margin,
            "best_margin": best_margin,
        }

    if not found:
        return answer(False, best_v, "", False, best, best)
    if tm(base) > 0:  # the configured model reproduces it already
        return answer(True, r, "configured", False, tm(base), max(best, tm(base)))
    v, m = min(found, key=lambda vm: d.step(vm[0], r))
    side, to_end = "option", True
    if not d.categorical:
        side = "below" if v < r else "above"
        to_end = all(tm(mm) > 0 for vv, mm in scanned if (vv <= v if side == "below" else vv >= v))
        # refine towards the configured value (which does not reproduce it)
        lo, hi = d.position(float(r)), d.position(float(v))
        for _ in range(POLISH_BISECTIONS):
            mid = 0.5 * (lo + hi)
            mm = margins_at(d.key, d.at(mid))
            if mm is not None and tm(mm) > 0:
                v, m, hi = d.at(mid), mm, mid
            else:
                lo = mid
    return answer(True, v, side, to_end, tm(m), best)


# ------------------------------------------------------------------------ findings


def _g(x, digits=3) -> str:
    return "nan" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}g}"


def _single_words(row) -> str:
    label, unit, factor = WORDS.get(row.key, (row.key, "", 1.0))
    if row.side not in ("below", "above"):
        value = row.option or _g(row.dimension_value)
        configured = row.configured_option or _g(row.configured_value)
        return f"`{row.key}: {value}` (configured: {configured})"
    unit = f" {unit}" if unit else ""
    value, ref = factor * float(row.dimension_value), factor * float(row.configured_value)
    direction = row.side if row.to_the_end else f"{row.side}, not at every value beyond it,"
    return f"the {label} {direction} {value:.3g}{unit} (configured: {ref:.3g}{unit})"


def _confirmation(row, claims: Sequence[str], matrix: pd.DataFrame) -> str:
    """What the readings stage says of a target's nearest set (its reading's rows of the
    readings ``matrix``): the target's own claims, confirmed or not, and every claim's
    verdict, the Monte Carlo ones first."""
    name = nearest_reading_name(row.target)
    cells = matrix[matrix.reading == name]
    if not len(cells):
        return f" The readings stage did not judge it (no reading `{name}` in its matrix)."
    verdict = {c: v.replace("_", " ") for c, v in zip(cells.claim, cells.verdict, strict=True)}
    reason = dict(zip(cells.claim, cells.reason, strict=True))
    missed = [c for c in claims if verdict.get(c) != "reproduced"]
    monte_carlo = [c for c in verdict if c in BY_ID and any(ch.monte_carlo for ch in BY_ID[c].deciding)]
    rest = [c for c in verdict if c not in monte_carlo]
    others = ", ".join(f"{c} {verdict[c]}" for c in [*monte_carlo, *rest] if c not in claims)
    n = sum(v == "reproduced" for v in verdict.values())
    text = f" Judged by the whole pipeline as the reading `{name}` (every claim, its Monte Carlo runs included): "
    if missed:
        # the reason's first clause: its check's number (the matrix holds the rest)
        why = "; ".join(f"{c} {verdict.get(c, 'not judged')} ({reason.get(c, 'no row').split(';')[0]})" for c in missed)
        text += f"**not confirmed**: {why}."
    else:
        text += f"confirmed, {' and '.join(claims)} reproduced."
    return text + f" Under it {n} of {len(verdict)} claims are reproduced ({others})."


def nearest_findings(
    nearest: pd.DataFrame,
    single: pd.DataFrame | None = None,
    cfg: Mapping | None = None,
    matrix: pd.DataFrame | None = None,
) -> str:
    """The findings of the search in words, Markdown: per target, whether a model within
    the declared ranges reproduces it, at what distance and by which changes, and which
    single parameter would do alone (``single``: :func:`single_table`); where none does,
    the best margin and what moves it most; and, with the readings ``matrix`` that judged
    the nearest sets as readings (``nearest_<target>``), whether the whole pipeline
    confirms each."""
    lines = [
        "**Which model would the paper's claims need?** The nearest parameters within the declared plausible "
        "ranges (config `nearest.dimensions`) under which each cheap claim is reproduced, by the claims' own "
        "rules on the recomputed eigen grid, fixed points and boundaries (`nearest/nearest.parquet`; distance: "
        "each change over its range's width, a value the paper states weighted "
        + (f"{_g(cfg['nearest']['weights']['stated'])}x" if cfg else "more")
        + ", a changed option 1):",
        "",
    ]
    row: Any  # a row of the nearest table: its fields are the columns
    for row in nearest.itertuples(index=False):
        name = "all the cheap claims together" if row.target == ALL else row.target
        proxy = (
            " (C7 by its boundary band: a necessary condition; its limit cases are Monte Carlo)" if row.proxy else ""
        )
        alone = None
        if single is not None and len(single):
            alone = single[(single.target == row.target) & single.reproduced & (single.side != "configured")]
        if row.reproduced and row.model_distance == 0:
            lines.append(f"- **{name}**{proxy}: reproduced by the configured model itself (margin {_g(row.margin)}).")
            continue
        if row.reproduced:
            stated = (
                f"; of the paper's stated values it changes {row.stated_changes}"
                if row.stated_changes
                else "; it changes no value the paper states"
            )
            changed = row.changes or "no change"
            text = f"- **{name}**{proxy}: reproduced at distance {_g(row.model_distance)} with {changed}{stated}."
        else:
            where = row.changes or "the configured model"
            misses = f", still missing {row.limiting_claim} most" if row.limiting_claim and row.target == ALL else ""
            limit = (
                f" Over the search the margin moves most with `{row.limiting}` (fANOVA importance "
                f"{_g(row.limiting_importance, 2)}; {row.limiting_direction})."
                if row.limiting
                else ""
            )
            text = (
                f"- **{name}**{proxy}: no parameter set within the ranges reproduces it. The best margin reached is "
                f"{_g(row.margin)}{misses}, with {where}.{limit}"
            )
        if alone is not None:
            if len(alone):
                words = [_single_words(r) for r in alone.sort_values("model_distance").itertuples(index=False)]
                subject = row.target if row.target != ALL else "they"
                text += f" One parameter alone would do it: {subject} needs " + ", or ".join(words) + "."
            else:
                text += " No single parameter within its range does it alone."
        if matrix is not None and row.reproduced:
            text += _confirmation(row, str(row.claims).split("+"), matrix)
        lines.append(text)
    return "\n".join(lines) + "\n"


def row_values(cfg: Mapping, row) -> dict[str, Any]:
    """The dimensions' values of a table row (its dotted-key columns) as plain Python
    values: numbers as ``float``, options as they are configured."""
    return _values_of(row, dimensions(cfg))


def finite_or_none(x) -> float | None:
    """``x`` as a float, None when it is NaN or infinite (for JSON)."""
    return float(x) if x is not None and math.isfinite(float(x)) else None
