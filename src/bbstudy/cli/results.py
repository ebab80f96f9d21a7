"""Commands on runs' outputs: ``claims`` (and docs/results.md), ``runs``, ``compare``, ``inspect``."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from bbstudy import stages
from bbstudy.cli.options import (
    Command,
    UsageError,
    add_config_options,
    existing_file,
    path_name,
    printable,
    resolve_config,
    run_name,
)
from bbstudy.config.stages import check_claims_replicates
from bbstudy.io import paths
from bbstudy.io.paths import RESULTS

__all__ = ["COMMANDS"]


def _add_results_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--results", metavar="DIR", type=path_name, default=RESULTS, help=f"results folder (default {RESULTS})"
    )


# ------------------------------------------------------------------------- claims


def _add_claims(p: argparse.ArgumentParser) -> None:
    add_config_options(p)  # the thresholds (section claims) and what-if base config
    p.add_argument(
        "--run", required=True, metavar="NAME", type=run_name, help="run whose tables are read (results/NAME/)"
    )
    _add_results_option(p)
    p.add_argument(
        "--readme",
        metavar="FILE.md",
        action="append",
        default=None,
        type=existing_file(),
        help="also regenerate the claims, findings and readings sections of FILE.md (between their markers; "
        "the repository's: docs/results.md and README.md); repeat for several files",
    )


def _run_claims(args: argparse.Namespace) -> int:
    # slow import (pandas, numpy: ~0.4 s), which --help and a usage error of another command do not need
    from bbstudy.stages.results import README_END, README_START, TABLE_PATHS

    run_dir = paths.run_dir(args.run, args.results)
    if not run_dir.is_dir():
        raise UsageError("--run", args.run, f"no run folder {run_dir}")
    for readme in args.readme or ():
        text = readme.read_text()
        if README_START not in text or README_END not in text:
            raise UsageError("--readme", str(readme), "has no claims markers")
    tables = {name: run_dir / rel for name, rel in TABLE_PATHS.items() if (run_dir / rel).is_file()}
    if not tables:
        raise UsageError("--run", args.run, f"no tables under {run_dir}")
    cfg = {**resolve_config(args), "run": args.run}
    check_claims_replicates(cfg)
    table, markdown = (paths.output(name, args.run, args.results) for name in ("claims_table", "claims_markdown"))
    made = not table.parent.exists()
    table.parent.mkdir(exist_ok=True)
    try:
        _, text = stages.claims(None, cfg, table, markdown, command="claims", **tables)
    except BaseException:
        if made:  # no output on a failure: not even the empty folder
            with contextlib.suppress(OSError):
                table.parent.rmdir()
        raise
    print(text)
    for readme in args.readme or ():
        stages.claims_readme(markdown, run_dir, readme)
    return 0


def _add_compare(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "runs",
        nargs="+",
        metavar="RUN",
        type=run_name,
        help="run names (results/RUN/), at least two; the first is the base",
    )
    _add_results_option(p)


def _run_compare(args: argparse.Namespace) -> int:
    if len(args.runs) < 2:
        raise UsageError("RUN", " ".join(args.runs), "give at least two run names to compare")
    index = _run_index(None, args.results)  # the same index as `bbstudy runs`
    known = set(index.run)
    for name in args.runs:
        if name not in known:
            listed = ", ".join(sorted(known)) or "none"
            raise UsageError("RUN", name, f"is not a run under {args.results} (runs: {listed}; see 'bbstudy runs')")
        if not paths.output("claims_table", name, args.results).is_file():
            raise UsageError("RUN", name, "has no claims table (run its DAG first; 'bbstudy runs' shows its state)")
    print(stages.compare({name: paths.run_dir(name, args.results) for name in args.runs}), end="")
    return 0


# --------------------------------------------------------------------------- runs


def _add_runs(p: argparse.ArgumentParser) -> None:
    add_config_options(p)  # the base config the runs are compared with (default config.yaml)
    _add_results_option(p)
    p.add_argument("--json", action="store_true", help="one JSON object per run, in a list, for scripts")


def _differences_summary(keys: list[str] | None) -> str:
    """The config sections a run changed, and how many keys (the whole list: --json)."""
    if keys is None:
        return "(no provenance)"
    if not keys:
        return "-"
    sections = sorted({k.split(".")[0] for k in keys})
    text = ", ".join(sections) if len(sections) <= 4 else ", ".join(sections[:4]) + ", ..."
    return (
        f"{text} ({len(keys)} key{'s' if len(keys) > 1 else ''})" if len(keys) > 1 or keys[0] != sections[0] else text
    )


def _results_folder(results: str) -> None:
    """Refuse a ``--results`` that is not a folder (it would list no runs, as if empty)."""
    path = Path(results)
    if not path.is_dir():
        allowed = "is a file, not a folder" if path.exists() else "no such folder"
        raise UsageError(
            "--results", str(results), f"{allowed}: give the folder the runs write into (default {RESULTS})"
        )


def _run_index(config, results: str):
    """The runs under ``results``, each unreadable run folder named on stderr."""
    _results_folder(results)
    index = stages.runs(config, results)
    for path, reason in index.attrs.get("unreadable", []):
        print(f"bbstudy: {path}: left out, it cannot be read ({reason})", file=sys.stderr)
    return index


def _run_runs(args: argparse.Namespace) -> int:
    from bbstudy.stages.results import RUN_COLUMNS, VERDICT_MARKS

    index = _run_index(resolve_config(args), args.results)
    if args.json:
        print(json.dumps(index.to_dict(orient="records"), sort_keys=True))
        return 0
    if index.empty:
        print(f"no runs under {args.results}")
        return 0
    shown = index.copy()
    shown["complete"] = shown.complete.map({True: "yes", False: "no"})
    claims = [c for c in shown.columns if c not in RUN_COLUMNS]
    for c in claims:
        shown[c] = shown[c].map(lambda v: VERDICT_MARKS.get(v, v or "-"))
    shown["differs_from_base"] = shown.differs_from_base.map(_differences_summary)
    print(shown.to_string(index=False))
    return 0


# ------------------------------------------------------------------------ inspect


def _add_inspect(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "file", metavar="FILE", type=existing_file(), help="a .parquet table or .mcap log written by bbstudy"
    )


def _say(text: str) -> None:
    """Print one line read from a file: control characters (terminal escape codes, newlines)
    escaped, never raw (:func:`bbstudy.cli.options.printable`)."""
    print(printable(text))


def _print_provenance(prov: Mapping[str, Any]) -> None:
    if not prov:
        _say("provenance: none")
        return
    standard = ("config_hash", "version", "git_commit", "git_dirty", "seed")
    for key in standard:
        _say(f"{key}: {prov.get('bbstudy.' + key, 'none')}")
    versions = prov.get("bbstudy.versions") or {}
    _say("versions: " + " ".join(f"{k}={v}" for k, v in sorted(versions.items())))
    for key in sorted(prov):
        name = key[len("bbstudy.") :]
        if name not in (*standard, "config", "versions"):
            _say(f"{name}: {prov[key]}")
    config = prov.get("bbstudy.config")
    if config is not None:
        _say("config:")
        text = yaml.safe_dump(config, sort_keys=True, default_flow_style=False, allow_unicode=False)
        for line in text.splitlines():
            _say("  " + line)


def _run_inspect(args: argparse.Namespace) -> int:
    try:
        info = stages.inspect(args.file)
    except stages.UnreadableFile as exc:
        raise UsageError("FILE", str(args.file), str(exc)) from None
    _say(f"file: {info['path']}")
    _say(f"format: {info['format']}")
    if info["format"] == "parquet":
        _say(f"rows: {info['rows']}")
        _say(f"columns: {', '.join(info['columns'])}")
    else:
        _say(f"messages: {info['messages']}")
        _say("topics:")
        for topic, count in info["topics"].items():
            _say(f"  {topic}: {count}")
    _print_provenance(info["provenance"])
    return 0


COMMANDS: tuple[Command, ...] = (
    Command(
        "claims",
        "check every claim of the paper on a run's tables (and update docs/results.md)",
        _add_claims,
        _run_claims,
    ),
    Command(
        "compare", "what-if runs side by side: each claim's metric and verdict per run", _add_compare, _run_compare
    ),
    Command("inspect", "print the provenance and size of a .parquet or .mcap output", _add_inspect, _run_inspect),
    Command(
        "runs",
        "every run under results/: config hash, commit, when, complete, what differs, verdicts",
        _add_runs,
        _run_runs,
    ),
)
