"""Wall time per stage of finished runs, as docs/speed.md's Markdown table.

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


def stage_seconds(run, root=ROOT, shared=False, since=None):
    """Wall seconds per rule of ``root/results/RUN`` (shards summed) and the job count;
    ``shared``: with the rule whose outputs every run shares (the symbolic Jacobian,
    ``results/symbolic``; the numba kernels compile inside the first job that runs them);
    ``since``: only the jobs whose benchmark file was written after that time
    (``time.time()``: a rerun's jobs)."""
    times, jobs = defaultdict(float), defaultdict(int)
    folders = [root / "results" / run / "benchmarks"]
    if shared:
        folders += [root / "results" / "symbolic"]
    for tsv in sorted(t for folder in folders for t in folder.glob("*.tsv")):
        if since is not None and tsv.stat().st_mtime < since:
            continue
        rule = re.sub(r"_\d+$", "", tsv.stem)
        with tsv.open() as fh:
            times[rule] += float(next(csv.DictReader(fh, delimiter="\t"))["s"])
        jobs[rule] += 1
    return times, jobs


def markdown_table(columns, totals):
    """The stage table: ``columns`` heading -> :func:`stage_seconds` result, rules sorted
    by their longest time; ``totals`` heading -> the DAG's wall time (text)."""
    heads = list(columns)
    rules = sorted(
        {r for times, _ in columns.values() for r in times},
        key=lambda r: -max(columns[h][0].get(r, 0.0) for h in heads),
    )
    lines = ["| stage (rule) | " + " | ".join(f"{h} [s]" for h in heads) + " |", "|---|" + "---:|" * len(heads)]
    for rule in rules:
        cells = []
        for h in heads:
            times, jobs = columns[h]
            count = f" ({jobs[rule]} jobs)" if jobs.get(rule, 1) > 1 else ""
            cells.append(f"{times[rule]:.1f}{count}" if rule in times else "")
        lines.append(f"| `{rule}` | " + " | ".join(cells) + " |")
    lines.append("| **DAG wall time, 2 cores** | " + " | ".join(totals.get(h, "") for h in heads) + " |")
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("runs", nargs="+")
    parser.add_argument("--total", action="append", default=[], metavar="RUN=SECONDS")
    args = parser.parse_args()
    totals = {f"`{run}`": t for run, t in (t.split("=", 1) for t in args.total)}
    print(markdown_table({f"`{run}`": stage_seconds(run) for run in args.runs}, totals))


if __name__ == "__main__":
    main()
