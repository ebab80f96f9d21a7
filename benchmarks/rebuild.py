"""Wall time of a full rebuild from an empty results folder, cold and warm (issue 15).

Run by hand (``make bench-rebuild``, or ``.venv/bin/python benchmarks/rebuild.py [--set
KEY=VALUE ...]``): copies the repository's files into a scratch folder (your ``results/``
is never touched) and runs the default DAG there twice on ``--cores`` cores,

1. *cold*: no results, no numba cache, no symbolic cache (a fresh clone);
2. *warm*: the run's results deleted again, the caches of step 1 kept (``results/cache``:
   the compiled kernels; ``results/symbolic``: the Jacobian),

3. *what-if* (with ``--what-if KEY=VALUE``, repeatable): the warm run again with those
   values changed too, so that only the stages that depend on them rerun (the README's
   what-if, ``--what-if impact.contact_time=0.02``),

(``--cold-only``: step 1 alone, and the what-if after it),

then prints the README's stage table: wall seconds per rule from Snakemake's
``benchmark:`` files (shards summed, their count in brackets) and each DAG's wall time.
``--set`` overrides go to Snakemake as ``--config`` (e.g. ``uncertainty='{replicates: 1}'``
is ``--set uncertainty.replicates=1``).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from checkout import copy_repo  # noqa: E402  # the tests' copy of the repository's files
from stage_times import markdown_table, stage_seconds  # noqa: E402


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
        str(ROOT / ".venv" / "bin" / "snakemake"),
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--run", default="default", help="the run name of the config (results/RUN/)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--what-if", action="append", default=[], metavar="KEY=VALUE", help="then a what-if run")
    parser.add_argument("--keep", action="store_true", help="keep the scratch folder (its path is printed)")
    parser.add_argument("--cold-only", action="store_true", help="the cold run alone (the full rebuild: ~30 min)")
    args = parser.parse_args()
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


if __name__ == "__main__":
    main()
