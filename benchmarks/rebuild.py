"""Wall time of a full rebuild from an empty results folder, cold and warm, and the
import time of every rule's job.

Run by hand (``make bench-rebuild``, or ``.venv/bin/python benchmarks/rebuild.py [--set
KEY=VALUE ...]``): copies the repository's files into a scratch folder (your ``results/``
is never touched) and runs the default DAG there twice on ``--cores`` cores,

1. *cold*: no results, no numba cache, no symbolic cache (a fresh clone);
2. *warm*: the run's results deleted again, the caches of step 1 kept (``results/cache``:
   the compiled kernels; ``results/symbolic``: the Jacobian),

3. *what-if* (with ``--what-if KEY=VALUE``, repeatable): the warm run again with those
   values changed too, so that only the stages that depend on them rerun (docs/usage.md's
   what-if, ``--what-if impact.contact_time=0.02``),

(``--cold-only``: step 1 alone, and the what-if after it),

then prints docs/speed.md's stage table: wall seconds per rule from Snakemake's
``benchmark:`` files (shards summed, their count in brackets) and each DAG's wall time.
``--set`` overrides go to Snakemake as ``--config`` (e.g. ``uncertainty='{replicates: 1}'``
is ``--set uncertainty.replicates=2``; the claims refuse one replicate).

Then the import table: per rule, what its job imports before the stage runs
(Snakemake's script preamble, then workflow/scripts/stage.py's imports and the stage's
module: tests/job_imports.py), in a fresh interpreter, the fastest of ``--import-repeats``
(round robin over the rules, after one pass that writes the bytecode), whether that
loads numba, sympy or scipy.integrate, and the median per kind of job (light: a figure,
merge, join or the report, bbstudy.stages.LIGHT; compiled: runs the numba kernels,
bbstudy.stages.COMPILED; the other stages). ``--imports-only`` times the imports alone,
of the repository's copy or of other trees (``--tree DIR``, repeatable, a column each,
measured in turn: e.g. ``git worktree add /tmp/before <commit>`` and ``--tree /tmp/before
--tree .``), without a rebuild.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from checkout import copy_repo  # noqa: E402  # the tests' copy of the repository's files
from job_imports import job_imports  # noqa: E402  # what a rule's job imports (tests/job_imports.py)
from stage_times import markdown_table, stage_seconds  # noqa: E402

from bbstudy.stages import COMPILED, LIGHT  # noqa: E402

BIN = Path(sys.executable).parent  # the environment of this script: .venv/bin under make
#: what a light job must not load (tests/workflow/test_job_imports.py)
HEAVY = ("numba", "sympy", "scipy.integrate")


def _config_args(overrides: list[str]) -> list[str]:
    """``KEY.SUB=VALUE`` -> Snakemake's ``--config KEY='{SUB: VALUE}'``."""
    out = []
    for item in overrides:
        key, _, value = item.partition("=")
        if not value:
            raise SystemExit(f"--set {item!r}: expected KEY=VALUE")
        head, *rest = key.split(".")
        for part in reversed(rest):
            value = f"{{{part}: {value}}}"
        out.append(f"{head}={value}")
    return ["--config", *out] if out else []


def rebuild(work: Path, cores: int, overrides: list[str]) -> float:
    """One ``snakemake`` run of the default target in ``work``; its wall seconds."""
    env = {**os.environ, "PYTHONPATH": str(work / "src")}
    env.pop("BBSTUDY_CACHE_DIR", None)
    env.pop("NUMBA_CACHE_DIR", None)
    cmd = [
        str(BIN / "snakemake"),
        "--workflow-profile",
        "workflow/profiles/default",
        "--cores",
        str(cores),
        "--quiet",
        "all",
        *_config_args(overrides),
    ]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True, check=False)
    seconds = time.perf_counter() - t0
    if done.returncode:
        raise SystemExit(f"snakemake failed in {work}:\n{done.stderr[-3000:]}")
    return seconds


def _kind(rule: str) -> str:
    return "light" if rule in LIGHT else "compiled" if rule in COMPILED else "other"


def _environment(tree: Path) -> dict[str, str]:
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # the bytecode cached, as in a user's runs
    return env


def import_times(trees: list[Path], repeats: int) -> list[dict[str, dict]]:
    """Per tree, per rule of the workflow in that tree (its ``src/`` ahead of any installed
    package): ``seconds`` of its job's imports after Snakemake's preamble, ``preamble``
    [s], the fastest of ``repeats`` each, and the ``heavy`` modules they load. Measured
    round robin over the trees and the rules, so that a busy moment of the machine falls
    on all of them alike."""
    jobs = []
    for tree in trees:
        listed = subprocess.run(
            [str(BIN / "snakemake"), "--list-rules"],
            cwd=tree,
            env=_environment(tree),
            capture_output=True,
            text=True,
            check=True,
        )
        jobs += [(tree, rule) for rule in sorted(set(listed.stdout.split()) - {"all"})]
    for tree, rule in jobs:  # one untimed pass: the bytecode of every module is written
        job_imports(rule, tree / "src", BIN / "python", _environment(tree))
    runs: dict[tuple[Path, str], list[dict]] = {job: [] for job in jobs}
    for _ in range(repeats):
        for tree, rule in jobs:
            runs[tree, rule].append(job_imports(rule, tree / "src", BIN / "python", _environment(tree)))
    return [
        {
            rule: {
                "seconds": min(r["stage"] for r in done),
                "preamble": min(r["preamble"] for r in done),
                "heavy": [h for h in HEAVY if any(m == h or m.startswith(h + ".") for m in done[0]["modules"])],
            }
            for (where, rule), done in runs.items()
            if where == tree
        }
        for tree in trees
    ]


def import_table(columns: dict[str, dict[str, dict]], repeats: int) -> str:
    """The import table (Markdown): per rule and per column (a tree's
    :func:`import_times`) the seconds and the heavy modules loaded, the first column's
    slowest first; then the median of each kind of job and Snakemake's preamble."""
    heads = list(columns)
    rules = sorted(
        {r for times in columns.values() for r in times}, key=lambda r: -columns[heads[0]].get(r, {}).get("seconds", 0)
    )
    lines = [
        "| rule | kind | " + " | ".join(f"{h}: imports [s], fastest of {repeats} | {h}: loads" for h in heads) + " |",
        "|---|---|" + "---:|---|" * len(heads),
    ]
    for rule in rules:
        cells = []
        for h in heads:
            t = columns[h].get(rule)
            cells += [f"{t['seconds']:.2f}", ", ".join(t["heavy"]) or "-"] if t else ["", ""]
        lines.append(f"| `{rule}` | {_kind(rule)} | " + " | ".join(cells) + " |")
    for kind in ("light", "compiled", "other"):
        cells = []
        for h in heads:
            seconds = [t["seconds"] for rule, t in columns[h].items() if _kind(rule) == kind]
            cells += [f"{statistics.median(seconds):.2f} ({len(seconds)} rules)" if seconds else "", ""]
        lines.append(f"| **median, {kind}** | | " + " | ".join(cells) + " |")
    cells = []
    for h in heads:
        cells += [f"{statistics.median(t['preamble'] for t in columns[h].values()):.2f}", ""]
    lines.append("| **Snakemake's script preamble (every job, before these)** | | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--run", default="default", help="the run name of the config (results/RUN/)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--what-if", action="append", default=[], metavar="KEY=VALUE", help="then a what-if run")
    parser.add_argument("--keep", action="store_true", help="keep the scratch folder (its path is printed)")
    parser.add_argument("--cold-only", action="store_true", help="the cold run alone (the full rebuild: ~30 min)")
    parser.add_argument("--import-repeats", type=int, default=5, metavar="N", help="timed imports per rule's job")
    parser.add_argument("--imports-only", action="store_true", help="the import table alone, no rebuild")
    parser.add_argument(
        "--tree",
        type=Path,
        action="append",
        default=[],
        help="with --imports-only: time this tree's workflow, not a copy (repeatable: a column each)",
    )
    args = parser.parse_args()
    if args.tree and not args.imports_only:
        parser.error("--tree needs --imports-only (a rebuild runs in a copy of this repository)")
    if args.imports_only:
        scratch = None if args.tree else Path(tempfile.mkdtemp(prefix="bbstudy-imports-"))
        try:
            trees = [t.resolve() for t in args.tree] or [copy_repo(scratch / "repo")]
            times = import_times(trees, args.import_repeats)
        finally:
            if scratch is not None:
                shutil.rmtree(scratch, ignore_errors=True)
        labels = [t.name for t in args.tree] or ["this repository"]
        print(f"imports of each rule's job ({', '.join(map(str, trees)) if args.tree else labels[0]}):\n")
        print(import_table(dict(zip(labels, times, strict=True)), args.import_repeats))
        return
    scratch = Path(tempfile.mkdtemp(prefix="bbstudy-rebuild-"))
    try:
        work = copy_repo(scratch / "repo")
        cold = rebuild(work, args.cores, args.set)
        times_cold = stage_seconds(args.run, work, shared=True)
        if not args.cold_only:
            shutil.rmtree(work / "results" / args.run)
            warm = rebuild(work, args.cores, args.set)
            times_warm = stage_seconds(args.run, work)
        if args.what_if:
            start = time.time()
            what_if = rebuild(work, args.cores, [*args.set, *args.what_if])
            times_what_if = stage_seconds(args.run, work, shared=True, since=start)
        (imports,) = import_times([work], args.import_repeats)
    finally:
        if args.keep:
            print(f"scratch folder: {scratch}", file=sys.stderr)
        else:
            shutil.rmtree(scratch, ignore_errors=True)
    what = " ".join(args.set) or "config.yaml"
    print(f"{args.cores} cores, {what}:\n")
    columns = {"cold caches": times_cold}
    totals = {"cold caches": f"{cold:.0f} s"}
    if not args.cold_only:
        columns["warm caches"], totals["warm caches"] = times_warm, f"{warm:.0f} s"
    if args.what_if:
        name = "what-if " + " ".join(args.what_if)
        columns[name], totals[name] = times_what_if, f"{what_if:.0f} s"
    print(markdown_table(columns, totals))
    print("\nimports of each rule's job:\n")
    print(import_table({"rebuilt tree": imports}, args.import_repeats))


if __name__ == "__main__":
    main()
