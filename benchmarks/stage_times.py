"""Wall time per stage of finished runs, as the README's Markdown table.

Run by hand after ``make paper`` and ``make smoke`` (``.venv/bin/python
benchmarks/stage_times.py default smoke``): reads Snakemake's ``benchmark:`` files
(``results/RUN/benchmarks/*.tsv``, wall seconds of each job; shards summed into their
rule, their count in brackets) and prints one column per run. The runs' total wall time
is the DAG's (jobs overlap on 2 cores), which these files do not hold: give it with
``--total RUN=SECONDS``.
"""

import argparse
import csv
import re
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def stage_seconds(run, root=ROOT, shared=False):
    """Wall seconds per rule of ``root/results/RUN`` (shards summed) and the job count;
    ``shared``: with the rules whose outputs every run shares (the numba warm-up, the
    symbolic Jacobian: ``results/cache``, ``results/symbolic``)."""
    times, jobs = defaultdict(float), defaultdict(int)
    folders = [root / "results" / run / "benchmarks"]
    if shared:
        folders += [root / "results" / "cache", root / "results" / "symbolic"]
    for tsv in sorted(t for folder in folders for t in folder.glob("*.tsv")):
        rule = re.sub(r"_\d+$", "", tsv.stem)
        with tsv.open() as fh:
            times[rule] += float(next(csv.DictReader(fh, delimiter="\t"))["s"])
        jobs[rule] += 1
    return times, jobs


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("runs", nargs="+")
    parser.add_argument("--total", action="append", default=[], metavar="RUN=SECONDS")
    args = parser.parse_args()
    totals = dict(t.split("=", 1) for t in args.total)
    data = {run: stage_seconds(run) for run in args.runs}
    rules = sorted(
        {r for times, _ in data.values() for r in times},
        key=lambda r: -max(data[run][0].get(r, 0.0) for run in args.runs),
    )
    print("| stage (rule) | " + " | ".join(f"`{run}` [s]" for run in args.runs) + " |")
    print("|---|" + "---:|" * len(args.runs))
    for rule in rules:
        cells = []
        for run in args.runs:
            times, jobs = data[run]
            if rule not in times:
                cells.append("")
            else:
                cells.append(f"{times[rule]:.1f}" + (f" ({jobs[rule]} jobs)" if jobs[rule] > 1 else ""))
        print(f"| `{rule}` | " + " | ".join(cells) + " |")
    print("| **DAG wall time, 2 cores** | " + " | ".join(totals.get(run, "") for run in args.runs) + " |")


if __name__ == "__main__":
    main()
