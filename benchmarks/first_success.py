"""The readings' region search (issue 15): each cell's starts only until the first success.

Run by hand (``.venv/bin/python benchmarks/first_success.py [--model matsuoka|sinus]
[--every N] [--set KEY=VALUE ...]``): a racket model's stability region of the config
(every ``N``-th ball mass of its grid, every replicate, the heights above the grid too)
twice: the full sweep (what the shard rules run for Fig. 7 and Fig. 8) and the
first-success search (``first_success=True``, what a reading that changes the model's
physics runs for its claims, ``bbstudy.stages.regions.region_highest``). Prints the
seconds and the runs of each, and whether the highest-heights tables are the same (they
must be: the search is exact for them).
"""

from __future__ import annotations

import argparse
import time

import pandas as pd

from bbstudy.config import load_config
from bbstudy.engines.fast.warmup import warm_up
from bbstudy.studies.grids import linear_grid
from bbstudy.studies.montecarlo import matsuoka_stability_region, replicates, stability_region

SWEEPS = {
    "matsuoka": (matsuoka_stability_region, ("matsuoka", "stability_region")),
    "sinus": (stability_region, ("stability_region",)),
}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--model", choices=sorted(SWEEPS), default="matsuoka")
    parser.add_argument("--every", type=int, default=1, help="every N-th ball mass of the grid (default all)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    cfg = load_config(overrides=args.set)
    sweep, path = SWEEPS[args.model]
    section = cfg
    for key in path:
        section = section[key]
    masses = linear_grid(section["ball_mass"])[:: args.every]
    warm_up()
    starts = cfg["matsuoka"]["start"]["count"] if args.model == "matsuoka" else cfg["starts"]["count"]
    print(f"{args.model}: {len(masses)} ball masses x {replicates(cfg)} replicates, {starts} starts per cell")
    tables = {}
    for label, first in (("full sweep", False), ("first success", True)):
        t0 = time.perf_counter()
        region, highest = sweep(cfg, masses, first_success=first)
        seconds = time.perf_counter() - t0
        tables[label] = highest
        print(f"{label:>14}: {seconds:7.1f} s, {int(region.starts.sum()):7d} runs, {len(region)} cells")
    same = tables["full sweep"].equals(tables["first success"])
    print("highest heights the same:", same)
    if not same:
        pd.testing.assert_frame_equal(tables["first success"], tables["full sweep"])


if __name__ == "__main__":
    main()
