"""``bbstudy nearest``: the nearest parameters within the declared plausible ranges that
reproduce the given cheap claims, found by an Optuna search (config section ``nearest``)
and judged by the claims' own rules."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from bbstudy import stages
from bbstudy.cli.options import (
    Command,
    add_cache_option,
    add_config_options,
    choice,
    integer,
    printable,
    resolve_config,
    schema_maximum,
    writable_out_dir,
)

__all__ = ["CHEAP_CLAIMS", "COMMANDS"]

#: the claims with a cheap margin (bbstudy.claims.margins.cheap_claims), and all of them
CHEAP_CLAIMS = ("C2", "C3", "C5", "C6", "C7", "all")


def _add_nearest(p: argparse.ArgumentParser) -> None:
    add_config_options(p)
    add_cache_option(p)
    p.add_argument(
        "--claims",
        action="append",
        metavar="ID",
        default=None,
        type=choice(CHEAP_CLAIMS),
        help="a claim with a cheap margin (C2, C3, C5, C6, C7; C7 by its boundary band), repeatable: the "
        "search reproduces all of them together (default, or all: every claim of nearest.claims)",
    )
    p.add_argument(
        "--trials",
        metavar="N",
        default=None,
        type=integer(1, schema_maximum("nearest", "trials")),
        help="the search's total number of trials (default nearest.trials); a search already holding N runs "
        "none, one holding fewer goes on from where it stopped",
    )
    p.add_argument(
        "--out-dir",
        metavar="DIR",
        default=None,
        type=Path,
        help="the journal (nearest.journal) goes here (default results/<run>/nearest)",
    )
    p.add_argument("--json", action="store_true", help="print the answer as one JSON object")


def _jsonable(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return value


def _run_nearest(args: argparse.Namespace) -> int:
    cfg = resolve_config(args)
    claims = list(dict.fromkeys(args.claims or ["all"]))
    if "all" in claims:
        claims = list(cfg["nearest"]["claims"])
    out_dir = writable_out_dir(args.out_dir) if args.out_dir is not None else None
    answer = stages.nearest_search(cfg, claims, cache=args.cache, trials=args.trials, out_dir=out_dir)
    if args.json:
        print(json.dumps(_jsonable(answer), allow_nan=False))
        return 0
    print(printable(f"target: {answer['target']} ({', '.join(answer['claims'])})"))
    t = answer["trials"]
    print(
        f"search: {t['study']}, {t['total']} trials ({t['complete']} complete, {t['failed']} failed; "
        f"{t['evaluated_now']} run now) in {t['journal']}"
    )
    if answer["reproduced"]:
        print(f"reproduced at distance {answer['distance']:.4g} by: {answer['changes'] or 'no change'}")
    else:
        lim = answer["limiting"] or {}
        print(
            f"not reproduced within the ranges; best margin {answer['margin']:.4g} at distance "
            f"{answer['distance']:.4g} ({answer['changes'] or 'the configured model'}); the margin moves most with "
            f"{lim.get('key') or '?'} ({lim.get('direction') or ''})"
        )
    print("overrides: " + (" ".join(f"--set {k}={json.dumps(v)}" for k, v in answer["overrides"].items()) or "none"))
    print("verdicts: " + ", ".join(f"{c} {v}" for c, v in answer["verdicts"].items()))
    print(f"time: {answer['seconds']:.1f} s, one margin evaluation {answer['evaluation_ms'] or float('nan'):.1f} ms")
    return 0


COMMANDS: tuple[Command, ...] = (
    Command(
        "nearest",
        "the nearest parameters within plausible ranges that reproduce the given cheap claims (Optuna)",
        _add_nearest,
        _run_nearest,
    ),
)
