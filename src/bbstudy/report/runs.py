"""The index of the runs under ``results/``: one row per run (what ``bbstudy runs`` lists and
``bbstudy compare`` takes its names from)."""

from __future__ import annotations

import datetime as dt
import os
from collections.abc import Mapping
from pathlib import Path

import pandas as pd
import pyarrow as pa

from bbstudy.config import config_differences
from bbstudy.io.paths import OUTPUTS, RESULTS, SYMBOLIC_DIR
from bbstudy.io.tables import read_table

__all__ = ["RUN_COLUMNS", "VERDICT_MARKS", "run_index"]

#: columns of the index, in order (then one column per claim, C1 ...)
RUN_COLUMNS = ("run", "config_hash", "commit", "when", "complete", "differs_from_base", "tables")
#: short form of each verdict in the text listing
VERDICT_MARKS = {
    "reproduced": "yes",
    "partly": "partly",
    "not_reproduced": "no",
    "inconclusive": "?",
    "not_testable": "n/t",
}
# folders under results/ that are not runs
_NOT_RUNS = {SYMBOLIC_DIR.relative_to(RESULTS).as_posix()}


#: what a run's DAG produces (its logs, benchmarks and Snakemake's report.html, written after
#: report.md, are not products)
_PRODUCTS = (".parquet", ".mcap", ".png", ".pdf", ".yaml", ".md", ".log", ".json")


def _outputs(run_dir: Path) -> list[Path]:
    return sorted(
        p
        for p in run_dir.rglob("*")
        if p.is_file()
        and p.suffix in _PRODUCTS
        and not p.name.startswith(".")
        and not {"logs", "benchmarks"} & set(p.relative_to(run_dir).parts)
    )


def _provenance_of(run_dir: Path, files: list[Path]) -> Mapping:
    """The provenance of the run's claims table, else of its newest readable table."""
    claims = run_dir / OUTPUTS["claims_table"]
    candidates = [claims] if claims.is_file() else []
    candidates += sorted((p for p in files if p.suffix == ".parquet"), key=lambda p: p.stat().st_mtime, reverse=True)
    for path in candidates:
        try:
            return read_table(path)[1]
        except (OSError, ValueError, pa.ArrowException):
            continue  # a damaged table is not the run's index; the next one may be readable
    return {}


def _verdicts(run_dir: Path) -> dict[str, str]:
    path = run_dir / OUTPUTS["claims_table"]
    if not path.is_file():
        return {}
    try:
        table, _ = read_table(path)
    except (OSError, ValueError, pa.ArrowException):
        return {}
    if not {"claim", "verdict"} <= set(table.columns):  # not a claims table: no verdicts to list
        return {}
    return dict(zip(table.claim, table.verdict, strict=True))


def run_index(results: str | os.PathLike = RESULTS, base_config: Mapping | None = None) -> pd.DataFrame:
    """One row per run folder under ``results``, sorted by name.

    Parameters
    ----------
    results : path-like
        The results folder.
    base_config : mapping, optional
        The config the runs are compared with (``differs_from_base``); usually ``config.yaml``.

    Returns
    -------
    DataFrame
        :data:`RUN_COLUMNS`, then one column per claim with its verdict (empty where the run
        has no claims table). ``when`` is the UTC time of the run's newest output (its
        tables carry no time: they are byte-reproducible); ``complete`` is True when the
        run's ``report.md``, the DAG's last product, exists and no output is newer than it.
        ``differs_from_base`` lists the dotted config keys in which the run's config (from
        its claims table's provenance, else from its newest table's) differs from
        ``base_config`` (None: no readable provenance). A folder that cannot be listed is
        no row: ``attrs["unreadable"]`` names each, ``(path, reason)``.
    """
    rows, claims, unreadable = [], set(), []
    root = Path(results)
    for run_dir in sorted(p for p in root.iterdir() if p.is_dir()) if root.is_dir() else []:
        if run_dir.name in _NOT_RUNS or run_dir.name.startswith("."):
            continue
        reason = _unreadable(run_dir)
        if reason is not None:
            unreadable.append((run_dir.as_posix(), reason))
            continue
        files = _outputs(run_dir)
        if not files:
            continue
        prov = _provenance_of(run_dir, files)
        newest = max(p.stat().st_mtime for p in files)
        report = run_dir / OUTPUTS["report"]
        cfg = prov.get("bbstudy.config")
        if not isinstance(cfg, Mapping):  # no config, or not one bbstudy wrote
            cfg = None
        differs = []
        if cfg is not None and base_config is not None:  # the run's name is not a difference of its config
            differs = [k for k in config_differences(cfg, base_config) if k != "run"]
        verdicts = _verdicts(run_dir)
        claims |= set(verdicts)
        rows.append(
            {
                "run": run_dir.name,
                "config_hash": str(prov.get("bbstudy.config_hash", ""))[:12],
                "commit": str(prov.get("bbstudy.git_commit", ""))[:12],
                "when": dt.datetime.fromtimestamp(newest, dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC"),
                "complete": bool(report.is_file() and report.stat().st_mtime >= newest),
                "differs_from_base": differs if cfg is not None else None,
                "tables": sum(p.suffix == ".parquet" for p in files),
                **verdicts,
            }
        )
    columns = [*RUN_COLUMNS, *sorted(claims, key=lambda c: (len(c), c))]
    index = pd.DataFrame(rows, columns=columns).fillna(dict.fromkeys(claims, ""))
    index.attrs["unreadable"] = unreadable
    return index


def _unreadable(run_dir: Path) -> str | None:
    """Why the folder ``run_dir`` cannot be listed (its OS error), or None."""
    try:
        with os.scandir(run_dir) as entries:
            next(entries, None)
    except OSError as exc:
        return exc.strerror or type(exc).__name__
    return None
