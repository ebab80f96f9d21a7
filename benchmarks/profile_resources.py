"""Per-rule threads, memory and runtime for the Snakemake profiles, from a run's benchmarks.

Run by hand after a full rebuild (``.venv/bin/python benchmarks/profile_resources.py
[RUN] [--cluster]``): reads ``results/RUN/benchmarks/*.tsv`` (Snakemake's ``benchmark:``
files: wall seconds ``s`` and ``max_rss`` [MB]) and prints the ``set-threads`` and
``set-resources`` blocks of ``workflow/profiles/default/config.yaml`` (``--cluster``:
of ``workflow/profiles/slurm/config.yaml``, with more headroom: another machine, a
shared node). Sharded rules take the largest shard.
"""

import argparse
import csv
import math
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def measured(run):
    rules = {}
    for tsv in sorted((ROOT / "results" / run / "benchmarks").glob("*.tsv")):
        rule = re.sub(r"_\d+$", "", tsv.stem)  # shards: one rule
        with tsv.open() as fh:
            row = next(csv.DictReader(fh, delimiter="\t"))
        s, rss = float(row["s"]), float(row["max_rss"]) if row["max_rss"] != "NA" else 0.0
        old = rules.get(rule, (0.0, 0.0))
        rules[rule] = (max(old[0], s), max(old[1], rss))
    return rules


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("run", nargs="?", default="default")
    parser.add_argument("--cluster", action="store_true")
    args = parser.parse_args()
    mem_factor, time_factor, floor_mem, floor_min = (3.0, 5.0, 1000, 10) if args.cluster else (2.0, 3.0, 500, 5)
    rules = measured(args.run)
    print(f"# measured on run {args.run!r}: wall s and max RSS per rule; headroom x{mem_factor:g} memory,")
    print(f"# x{time_factor:g} runtime (benchmarks/profile_resources.py{' --cluster' if args.cluster else ''})")
    print("set-threads:")
    for rule in rules:
        print(f"  {rule}: 1")
    print("set-resources:")
    for rule, (s, rss) in rules.items():
        mem = max(floor_mem, math.ceil(mem_factor * rss / 100.0) * 100)
        minutes = max(floor_min, math.ceil(time_factor * s / 60.0))
        print(f"  {rule}:  # {s:.0f} s, {rss:.0f} MB")
        print(f"    mem_mb: {mem}")
        print(f"    runtime: {minutes}")


if __name__ == "__main__":
    main()
