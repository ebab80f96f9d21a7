"""The Markdown report of a run: every figure with its caption, and what was computed.

Design notes: ``docs/design.md``, section ``bbstudy.report.markdown``.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from bbstudy.claims.findings import findings_markdown
from bbstudy.config import config_differences, config_hash
from bbstudy.io.atomic import atomic_output
from bbstudy.io.tables import read_table

__all__ = ["config_differences", "render_report", "summarize_table", "write_report"]

_log = logging.getLogger(__name__)

#: Number of hex digits of a config hash shown in the table of computed outputs.
SHORT_HASH = 12


def summarize_table(path: str | os.PathLike) -> dict[str, Any]:
    """Read a table and its provenance.

    Parameters
    ----------
    path : path-like
        A ``.parquet`` file written by :func:`bbstudy.io.tables.write_table`.

    Returns
    -------
    summary : dict
        ``path``, ``rows``, ``columns`` (names), ``stage``, ``seed``, ``config``,
        ``config_hash``, ``version``, ``git_commit``, ``git_dirty`` and ``versions``;
        ``"none"`` (or ``{}``) for an entry the file does not have.
    """
    df, prov = read_table(path)
    return {
        "path": str(path),
        "rows": len(df),
        "columns": [str(c) for c in df.columns],
        "stage": prov.get("bbstudy.stage", "none"),
        "seed": prov.get("bbstudy.seed", "none"),
        "config": prov.get("bbstudy.config", {}),
        "config_hash": prov.get("bbstudy.config_hash", "none"),
        "version": prov.get("bbstudy.version", "none"),
        "git_commit": prov.get("bbstudy.git_commit", "none"),
        "git_dirty": prov.get("bbstudy.git_dirty", "none"),
        "versions": prov.get("bbstudy.versions", {}),
    }


def _one_line(text: str) -> str:
    # a heading ends at a line break
    return " ".join(str(text).splitlines())


def _md_escape(text: str) -> str:
    # Inside a Markdown table cell: pipes and line breaks would end the cell.
    return str(text).replace("|", "\\|").replace("\n", " ")


def _relative(path: str | os.PathLike, start: str | os.PathLike) -> str:
    return Path(os.path.relpath(Path(path), Path(start))).as_posix()


def render_report(
    report_path: str | os.PathLike,
    figures: Sequence[Sequence[str]],
    tables: Sequence[str | os.PathLike],
    run: str,
    cfg: Mapping,
    claims_markdown: str | os.PathLike | None = None,
    readings_markdown: str | os.PathLike | None = None,
    nearest_markdown: str | os.PathLike | None = None,
) -> str:
    """The Markdown text of a run's report.

    Parameters
    ----------
    report_path : path-like
        Where the report goes; figure and table links are relative to its folder.
    figures : sequence of (png_path, caption)
        Every figure of the run (``FIGURES`` of the workflow); the PDF sits beside the
        PNG.
    tables : sequence of path-like
        Every final table of the run (``TABLES`` of the workflow).
    run : str
        Run name.
    cfg : mapping
        The run's resolved configuration; its :func:`bbstudy.config.config_hash` is
        the run's config hash, against which each table's own is compared.
    claims_markdown, readings_markdown, nearest_markdown : path-like, optional
        The claims section (``claims/claims.md``), the readings study's findings
        (``readings/findings.md``) and the nearest model's (``nearest/findings.md``),
        when the run has them.

    Returns
    -------
    text : str
        Markdown, ending in a newline.
    """
    base = Path(report_path).parent
    run_hash = config_hash(cfg)
    summaries = [summarize_table(t) for t in tables]
    lines = _header_lines(run, run_hash, summaries, len(figures))
    for title, path in (
        ("Claims of the paper", claims_markdown),
        ("Readings of the paper", readings_markdown),
        ("The nearest model that reproduces each claim", nearest_markdown),
    ):
        if path is not None:
            lines += _section(title, Path(path).read_text(encoding="utf-8"))
    lines += _section("Beyond the claims", findings_markdown(base))
    lines += _figure_lines(figures, base)
    lines += _computed_lines(summaries, base, run_hash, cfg)
    lines += ["## Configuration", "", "```yaml"]
    lines += yaml.safe_dump(dict(cfg), sort_keys=False, default_flow_style=None, width=100).rstrip("\n").split("\n")
    lines += ["```", ""]
    return "\n".join(lines)


def _header_lines(run: str, run_hash: str, summaries: Sequence[Mapping[str, Any]], n_figures: int) -> list[str]:
    """The report's title and what produced it: run, config hash, code, libraries."""
    lines = [f"# bbstudy report: run `{run}`", ""]
    lines += [
        f"- Run name: `{run}` (outputs in `results/{run}/`)",
        f"- Config hash: `{run_hash}` (SHA-256 of the canonical JSON of the resolved config)",
    ]
    if summaries:
        first = summaries[0]
        lines.append(
            f"- Code: bbstudy {first['version']}, git commit `{first['git_commit']}`"
            f" (uncommitted changes: {first['git_dirty']})"
        )
        versions = ", ".join(f"{k} {v}" for k, v in sorted(first["versions"].items()))
        if versions:
            lines.append(f"- Libraries: {versions}")
    lines.append(f"- {n_figures} figure(s), {len(summaries)} table(s)")
    lines.append("")
    return lines


def _section(title: str, text: str) -> list[str]:
    """A section of Markdown written by a stage (the claims, the findings)."""
    return [f"## {title}", "", *text.rstrip("\n").split("\n"), ""]


def _figure_lines(figures: Sequence[Sequence[str]], base: Path) -> list[str]:
    """Every figure with its caption and its files (PNG, PDF beside it)."""
    lines = ["## Figures", ""]
    for png, caption in figures:
        png_rel = _relative(png, base)
        pdf_rel = _relative(str(png)[: -len(".png")] + ".pdf", base) if str(png).endswith(".png") else None
        lines += [f"### {_one_line(caption)}", "", f"![{_md_escape(caption)}]({png_rel})", ""]
        lines.append(f"Files: [`{png_rel}`]({png_rel})" + (f", [`{pdf_rel}`]({pdf_rel})" if pdf_rel else ""))
        lines.append("")
    return lines


def _computed_lines(summaries: Sequence[Mapping[str, Any]], base: Path, run_hash: str, cfg: Mapping) -> list[str]:
    """Every table: its stage, size, seed and config hash, those computed with another
    config (and what differs), and each table's columns."""
    lines = ["## What was computed", ""]
    if not summaries:
        return [*lines, "No tables.", ""]
    lines += [
        "| table | stage | rows | columns | seed | config hash |",
        "|---|---|---:|---:|---|---|",
    ]
    for s in summaries:
        rel = _relative(s["path"], base)
        mark = "" if s["config_hash"] == run_hash else " (differs)"
        lines.append(
            f"| [`{rel}`]({rel}) | {_md_escape(s['stage'])} | {s['rows']} | {len(s['columns'])} "
            f"| {_md_escape(s['seed'])} | `{s['config_hash'][:SHORT_HASH]}`{mark} |"
        )
    lines.append("")
    stale = [s for s in summaries if s["config_hash"] != run_hash]
    if stale:
        lines += [
            "Tables marked *differs* were computed with a config other than the run's: their",
            "stage depends on none of the keys that changed since, so they were not recomputed.",
            "",
        ]
        for s in stale:
            keys = ", ".join(f"`{k}`" for k in config_differences(s["config"], cfg)) or "(none)"
            lines.append(f"- `{_relative(s['path'], base)}`: differs in {keys}")
        lines.append("")
    lines += ["Columns:", ""]
    for s in summaries:
        cols = ", ".join(f"`{c}`" for c in s["columns"])
        lines.append(f"- `{_relative(s['path'], base)}`: {cols}")
    lines.append("")
    return lines


def write_report(
    report_path: str | os.PathLike,
    figures: Sequence[Sequence[str]],
    tables: Sequence[str | os.PathLike],
    run: str,
    cfg: Mapping,
    claims_markdown: str | os.PathLike | None = None,
    readings_markdown: str | os.PathLike | None = None,
    nearest_markdown: str | os.PathLike | None = None,
) -> None:
    """Write :func:`render_report` to ``report_path`` atomically.

    Parameters are those of :func:`render_report`.
    """
    text = render_report(report_path, figures, tables, run, cfg, claims_markdown, readings_markdown, nearest_markdown)
    with atomic_output(report_path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    _log.info("wrote %s: %d figure(s), %d table(s)", report_path, len(figures), len(tables))
