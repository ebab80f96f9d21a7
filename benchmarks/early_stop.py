"""The Matsuoka loop's early stop (issue 15): the same verdicts as the full-length runs?

Run by hand (``.venv/bin/python benchmarks/early_stop.py [--replicate 0] [--set KEY=VALUE
...]``): every run of the default Fig. 7 grid (one replicate, the grid only) twice on the
fast engine, to the end (``success.bounces``) and stopped once its success is decided
(``simulate_fast``'s ``settle``, ``bbstudy.engines.fast.loop.SETTLE_WINDOW`` and
``SETTLE_RATIO``); prints how many verdicts differ (the rule's claim: none), the bounces
simulated and the seconds of each.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from tolerance_study import grid_runs  # benchmarks/, beside this file

from bbstudy.config import load_config


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--replicate", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    cfg = load_config(overrides=args.set)
    tol = cfg["simulation"]["rtol"]
    rows = {}
    for settle in (False, True):
        t = time.perf_counter()
        _, out, simulated = grid_runs(cfg, tol, args.replicate, settle=settle)
        rows[settle] = (out, simulated, time.perf_counter() - t)
    (full, n_full, s_full), (early, n_early, s_early) = rows[False], rows[True]
    differ = full != early
    print(f"Fig. 7 grid, replicate {args.replicate}: {full.size} runs, {int((full == 'success').sum())} succeed")
    print()
    print("| runs | bounces simulated | seconds |")
    print("|---|---:|---:|")
    print(f"| to the end | {int(n_full.sum())} | {s_full:.1f} |")
    print(f"| stopped once decided | {int(n_early.sum())} | {s_early:.1f} |")
    print()
    print(f"verdicts that differ: {int(differ.sum())}")
    for a, b in sorted({(a, b) for a, b in zip(full[differ], early[differ], strict=True)}):
        print(f"  {a} -> {b}: {int(((full == a) & (early == b)).sum())}")
    stopped = n_early < n_full
    median = np.median(n_early[stopped]) if stopped.any() else 0
    print(f"runs stopped early: {int(stopped.sum())}, median at bounce {median:g}")


if __name__ == "__main__":
    main()
