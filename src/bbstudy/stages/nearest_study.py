"""The nearest model that reproduces each cheap claim: the searches, their tables and findings."""

from __future__ import annotations

import json
import re
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from bbstudy.claims import nearest as near
from bbstudy.claims.margins import cheap_claims
from bbstudy.config import derived_seed
from bbstudy.config.errors import ConfigError
from bbstudy.io.atomic import atomic_output
from bbstudy.io.paths import output
from bbstudy.io.progress import progress
from bbstudy.io.tables import read_table, write_table
from bbstudy.stages.common import PathLike, provenance, resolved
from bbstudy.stages.symbolic import symbolic_map
from bbstudy.studies.nearest import search
from bbstudy.studies.nearest.readings import nearest_readings
from bbstudy.studies.nearest.space import dimensions
from bbstudy.studies.sensitivity.journal import check_journal

__all__ = ["nearest", "nearest_findings", "nearest_search", "nearest_study_journal"]

#: a dimension's unit from its ``source``'s leading ``[unit]`` (``[-]``: dimensionless)
_UNIT = re.compile(r"^\[([^\]]+)\]")


def nearest_study_journal(cfg: Mapping, out_dir: PathLike | None = None) -> Path:
    """The searches' journal: ``nearest.journal`` in ``out_dir`` (default
    ``results/<run>/nearest``)."""
    folder = Path(out_dir) if out_dir is not None else output("nearest_table", cfg["run"]).parent
    return folder / cfg["nearest"]["journal"]


def _units(cfg: Mapping) -> dict[str, str]:
    """Each dimension's unit from its source (for a dimension the registry does not know)."""
    out = {}
    for d in dimensions(cfg):
        m = _UNIT.match(d.source)
        if m and not d.categorical:
            out[d.key] = "1" if m[1].strip() in ("-", "") else m[1].strip()
    return out


def _check_claims(cfg: Mapping) -> None:
    known = cheap_claims()
    for i, claim in enumerate(cfg["nearest"]["claims"]):
        if claim not in known:
            raise ConfigError(f"nearest.claims.{i}", claim, f"must be a claim with a cheap margin: {', '.join(known)}")


def _run(cfg, journal, targets, sym, n_trials, label) -> dict[str, search.SearchReport]:
    evaluate = near.evaluator(cfg, sym)
    reports = {}
    with progress(label, "trial") as update:
        done = {}

        def tracker(target):
            def call(k, n):
                done[target] = k
                update(sum(done.values()), n * len(targets))

            return call

        for target in targets:
            reports[target] = search.run_search(cfg, journal, target, evaluate, n_trials, progress=tracker(target))
    return reports


def nearest(
    stage: Mapping | None,
    config: Mapping,
    pointer: PathLike,
    journal: PathLike,
    trials: PathLike,
    pareto: PathLike,
    table: PathLike,
    single: PathLike,
    readings: PathLike,
) -> None:
    """Every search of ``nearest.claims`` (each claim alone, then all together) on the
    journal, resumed where it stopped, and their tables: every trial, the Pareto points,
    the nearest reproducing set of each target (polished, judged again by the claims'
    rules), each dimension alone; and the readings those sets make (``readings``, JSON:
    ``nearest_<target>`` -> dotted overrides, :func:`bbstudy.studies.nearest.readings.
    nearest_readings`), for the readings stage to judge with every claim."""
    cfg = resolved(config, stage)
    _check_claims(cfg)
    sym = symbolic_map(pointer)
    targets = search.targets(cfg)
    _run(cfg, journal, targets, sym, None, "nearest")
    _export(cfg, journal, targets, sym, trials, pareto, table, single, readings, stage="nearest")


def nearest_findings(
    stage: Mapping | None,
    config: Mapping,
    table: PathLike,
    single: PathLike,
    findings: PathLike,
    matrix: PathLike | None = None,
) -> None:
    """The nearest model's findings in words (Markdown, :func:`bbstudy.claims.nearest.
    nearest_findings`) from its tables and, when the readings stage judged the nearest
    sets (``matrix``, the readings matrix), what the whole pipeline says of each."""
    cfg = resolved(config, stage)
    judged = read_table(matrix)[0] if matrix is not None else None
    text = near.nearest_findings(read_table(table)[0], read_table(single)[0], cfg, judged)
    with atomic_output(findings) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")


def _export(cfg, journal, targets, sym, trials, pareto, table, single, readings, *, stage, command=None):
    n_trials = int(cfg["nearest"]["trials"])
    loaded = {t: search.load_trials(cfg, journal, t, n_trials) for t in targets}
    evaluate = near.evaluator(cfg, sym)
    seeds = {t: derived_seed(cfg, cfg["nearest"]["seed_label"], t, 0) for t in targets}
    extra = provenance(
        stage,
        command,
        n_trials=n_trials,
        targets=list(targets),
        studies={t: search.study_name(cfg, t) for t in targets},
        first_trial_seeds=seeds,
        symbolic_structure_hash=sym.structure_hash,
    )
    units = _units(cfg)
    write_table(search.trials_table(cfg, loaded), trials, cfg, extra=extra, units=units)
    write_table(near.pareto_table(cfg, loaded), pareto, cfg, extra=extra, units=units)
    nearest_rows = near.nearest_table(cfg, loaded, sym, evaluate=evaluate)
    write_table(nearest_rows, table, cfg, extra=extra, units=units)
    singles = near.single_table(cfg, sym, evaluate=evaluate)
    write_table(singles, single, cfg, extra=extra)
    with atomic_output(readings) as tmp:
        Path(tmp).write_text(json.dumps(nearest_readings(nearest_rows), indent=2) + "\n", encoding="utf-8")


def nearest_search(
    config: Mapping,
    claims: Sequence[str],
    *,
    cache: PathLike,
    trials: int | None = None,
    out_dir: PathLike | None = None,
) -> dict[str, Any]:
    """One search (``bbstudy nearest --claims ...``): the target of ``claims`` (one
    claim, several together, or ``all``) on the journal in ``out_dir``, resumed where it
    stopped; its nearest reproducing set (or the best margin reached), judged again by
    the claims' rules on the recomputed cheap tables. Writes the journal only.

    Raises
    ------
    ConfigError
        A claim without a cheap margin, a search space the schema cannot reject, or a
        damaged journal (key ``journal``: remove it to start afresh).

    Returns
    -------
    dict
        JSON-ready: ``target``, ``claims``, ``reproduced``, ``overrides`` (dotted keys to
        values), ``distance``, ``margin``, ``margins`` and ``verdicts`` (every searched
        claim under the overrides), ``changes``, ``stated_changes``, ``limiting`` (where
        none reproduces), ``points`` (the eigen-grid points judged, each with
        ``ball.mass``, ``control.gain``, ``control.target_height``, ``rho_low``,
        ``rho_high``), ``trials`` (the search's), ``seconds`` and ``evaluation_ms``.
    """
    _check_claims(config)
    for i, claim in enumerate(claims):
        if claim not in cheap_claims():
            raise ConfigError(
                f"--claims[{i}]", claim, f"must be a claim with a cheap margin: {', '.join(cheap_claims())}"
            )
    target = search.target_name(config, claims)
    cfg = _scoped(config, target)
    dimensions(cfg)  # ConfigError for a search space the schema cannot reject
    n_trials = int(cfg["nearest"]["trials"] if trials is None else trials)
    journal = _intact_journal(nearest_study_journal(cfg, out_dir))
    sym = symbolic_map(cache=cache)
    t0 = time.perf_counter()
    report = _run(cfg, journal, [target], sym, n_trials, f"nearest {target}")[target]
    loaded = {target: search.load_trials(cfg, journal, target, n_trials)}
    row = near.nearest_table(cfg, loaded, sym).iloc[0]
    judged = near.judge_values(cfg, near.row_values(cfg, row), sym)
    return {
        "target": target,
        "claims": list(search.target_claims(cfg, target)),
        "reproduced": bool(row["reproduced"]),
        "overrides": judged["overrides"],
        "distance": judged["distance"],
        "margin": float(row["margin"]),
        "margins": judged["margins"],
        "verdicts": judged["verdicts"],
        "changes": row["changes"],
        "stated_changes": row["stated_changes"],
        "limiting": None
        if row["reproduced"]
        else {
            "key": row["limiting"],
            "importance": near.finite_or_none(row["limiting_importance"]),
            "direction": row["limiting_direction"],
        },
        "invalid": judged["invalid"] or None,
        "points": judged["points"],
        "trials": {
            "journal": str(journal),
            "study": report.study_name,
            "total": report.total,
            "complete": report.complete,
            "failed": report.failed,
            "evaluated_now": report.evaluated,
            "lost": report.lost,
        },
        "seconds": time.perf_counter() - t0,
        "evaluation_ms": near.finite_or_none(report.evaluation_ms),
    }


def _intact_journal(journal: Path) -> Path:
    """``journal``, or a :class:`ConfigError` naming it when it is damaged."""
    damage = check_journal(journal)
    if damage is not None:
        raise ConfigError("journal", str(journal), f"{damage.what()}; remove it to start the search afresh")
    return journal


def _with_targets(cfg: Mapping, target: str) -> tuple[str, ...]:
    """The claims judged for a target: the searched ones and the target's own."""
    return tuple(dict.fromkeys([*cfg["nearest"]["claims"], *search.target_claims(cfg, target)]))


def _scoped(cfg: Mapping, target: str) -> dict:
    """``cfg`` with ``nearest.claims`` covering the target's claims (a CLI target may name
    a cheap claim the config does not search)."""
    claims = list(_with_targets(cfg, target))
    if claims == list(cfg["nearest"]["claims"]):
        return dict(cfg)
    return {**cfg, "nearest": {**cfg["nearest"], "claims": claims}}
