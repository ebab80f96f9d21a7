"""The claims of the paper, the generated sections of docs/results.md, what-if runs side by
side, and the run's Markdown report."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import pandas as pd

from bbstudy.claims.evaluate import evaluate_claims
from bbstudy.claims.findings import (
    FINDINGS_END,
    FINDINGS_START,
    NEAREST_END,
    NEAREST_START,
    compare_runs,
    findings_markdown,
    replace_block,
)
from bbstudy.claims.readings import READINGS_END, READINGS_START, SUMMARY_END, SUMMARY_START, readings_summary
from bbstudy.claims.verdicts import README_END, README_START, TABLE_PATHS, claims_markdown, update_readme
from bbstudy.config import config_hash
from bbstudy.io.atomic import atomic_output
from bbstudy.io.paths import OUTPUTS
from bbstudy.io.provenance import git_info
from bbstudy.io.tables import read_table, write_table
from bbstudy.report.markdown import write_report
from bbstudy.report.runs import RUN_COLUMNS, VERDICT_MARKS, run_index
from bbstudy.stages.common import PathLike, provenance, resolved

__all__ = [
    "README_END",
    "README_START",
    "RUN_COLUMNS",
    "TABLE_PATHS",
    "VERDICT_MARKS",
    "claims",
    "claims_readme",
    "claims_what_ifs",
    "compare",
    "report",
    "runs",
]


def claims(
    stage: Mapping | None,
    config: Mapping,
    table: PathLike,
    markdown: PathLike,
    *,
    command: str | None = None,
    **tables: PathLike,
) -> tuple[pd.DataFrame, str]:
    """Every claim's verdict from the run's tables: the claims table and its Markdown.

    Only reads tables and applies the declared rules (:data:`bbstudy.claims.specs.CLAIMS`),
    so a change of a threshold reruns this stage alone, in about a second; the what-if
    checks come from :func:`claims_what_ifs`.

    Parameters
    ----------
    table, markdown : path-like
        The outputs.
    **tables : path-like
        The run's tables, by their name in :data:`bbstudy.claims.verdicts.TABLE_PATHS`
        (those the run has; the rule's named inputs), ``claims_what_ifs`` among them.

    Returns
    -------
    table : pandas.DataFrame
    markdown : str
    """
    cfg = resolved(config, stage)
    frames = {name: read_table(path)[0] for name, path in tables.items()}
    what_ifs = frames.pop("claims_what_ifs", None)
    verdicts = evaluate_claims(frames, cfg, what_ifs=what_ifs)
    write_table(verdicts, table, cfg, extra=provenance("claims", command))
    text = claims_markdown(verdicts, cfg["run"], config_hash(config), git_info()[0])
    with atomic_output(markdown) as tmp:
        Path(tmp).write_text(text)
    return verdicts, text


def claims_what_ifs(
    stage: Mapping | None,
    config: Mapping,
    pointer: PathLike,
    table: PathLike,
    *,
    command: str | None = None,
) -> pd.DataFrame:
    """The what-if checks behind the claims (:func:`bbstudy.studies.whatifs.what_if_table`),
    cached in their own table so that the verdicts rerun without them.

    Parameters
    ----------
    pointer : path-like
        The symbolic Jacobian's pointer file.
    table : path-like
        The output: ``claim, what_if``.
    """
    # imported here: the what-ifs load the studies (Optuna, sympy), which the verdicts do not need
    from bbstudy.stages.symbolic import symbolic_cache_dir, symbolic_map
    from bbstudy.studies.whatifs import what_if_table

    cfg = resolved(config, stage)
    sym = symbolic_map(pointer)
    out = what_if_table(cfg, sym.jacobian, symbolic_cache_dir(pointer))
    write_table(out, table, cfg, extra=provenance("claims_what_ifs", command))
    return out


def claims_readme(claims: PathLike, run: PathLike, readme: PathLike) -> None:
    """Rewrite the generated sections of a Markdown file (docs/results.md, README.md): the
    claims (from the ``claims`` Markdown of :func:`claims`) and, when it has their
    markers, the findings of the run folder ``run``, its nearest model's, its readings study's findings and
    their summary (when it has them)."""
    text = update_readme(Path(readme).read_text(), Path(claims).read_text())
    if FINDINGS_START in text and FINDINGS_END in text:
        text = replace_block(text, FINDINGS_START, FINDINGS_END, findings_markdown(run))
    readings = Path(run) / OUTPUTS["readings_findings"]
    if READINGS_START in text and READINGS_END in text and readings.is_file():
        text = replace_block(text, READINGS_START, READINGS_END, readings.read_text())
    if SUMMARY_START in text and SUMMARY_END in text and readings.is_file():
        text = replace_block(text, SUMMARY_START, SUMMARY_END, readings_summary(readings.read_text()))
    nearest = Path(run) / OUTPUTS["nearest_findings"]
    if NEAREST_START in text and NEAREST_END in text and nearest.is_file():
        text = replace_block(text, NEAREST_START, NEAREST_END, nearest.read_text())
    with atomic_output(readme) as tmp:
        Path(tmp).write_text(text)


def compare(runs: Mapping[str, PathLike]) -> str:
    """What-if runs side by side (run name to run folder, the first the base): each
    claim's metric and verdict per run, as Markdown (writes nothing)."""
    return compare_runs({name: Path(folder) for name, folder in runs.items()})


def report(
    stage: Mapping,
    config: Mapping,
    captions: Sequence[Sequence[str]],
    figures: Sequence[PathLike],
    tables: Sequence[PathLike],
    claims: PathLike,
    markdown: PathLike,
    readings: Sequence[PathLike] = (),
    nearest: Sequence[PathLike] = (),
) -> None:
    """The run's Markdown report (:func:`bbstudy.report.markdown.write_report`).

    ``stage`` is the whole config (the report's hash is the run's); ``figures`` the PNGs
    (inputs), ``captions`` their ``(png, caption)`` pairs in report order; ``readings``
    the readings study's findings and ``nearest`` the nearest model's, when the run has
    them (one path or none each).
    """
    missing = {os.fspath(p) for p in figures} - {os.fspath(png) for png, _ in captions}
    if missing:
        raise ValueError(f"figures without a caption: {sorted(missing)}")
    for name, given in (("readings", readings), ("nearest", nearest)):
        if len(given) > 1:
            raise ValueError(f"one {name} findings file or none, not {list(given)}")
    write_report(
        markdown,
        captions,
        tables,
        stage["run"],
        stage,
        claims,
        readings[0] if readings else None,
        nearest[0] if nearest else None,
    )


def runs(config: Mapping | None, results: PathLike) -> pd.DataFrame:
    """The index of the runs under ``results`` (:func:`bbstudy.report.runs.run_index`),
    their configs compared with ``config`` (writes nothing)."""
    return run_index(results, config)
