"""How loose can the Matsuoka loop's integrator be? Fig. 7's grid at several tolerances (issue 15).

Run by hand (``.venv/bin/python benchmarks/tolerance_study.py [--tolerances 1e-12 1e-10 1e-9]
[--replicate 0] [--set KEY=VALUE ...]``): every run of the default Fig. 7 grid (ball masses
x target heights x both stiffness levels x ``matsuoka.start.count`` releases of one
replicate, 60 bounces, the grid only, not the heights above it) on the fast engine at
rtol = atol = each tolerance, then against the first (the reference): how many verdicts
(outcomes, :func:`bbstudy.analysis.success.judge`) change, and how far the apex heights
of runs that succeed in both move, over every bounce. Prints a Markdown table (the
docs/speed.md's) and the seconds each tolerance took.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from bbstudy.analysis.success import judge
from bbstudy.config import load_config
from bbstudy.model.matsuoka import matsuoka_parameters
from bbstudy.model.parameters import impact_parameters
from bbstudy.studies.calibration import batch_runs
from bbstudy.studies.grids import linear_grid, random_releases, stiffness_levels


def grid_runs(cfg, tol, replicate, settle=False):
    """Apexes [m] ``(N, bounces)``, outcomes ``(N,)`` and the bounces simulated ``(N,)`` of
    every run of the grid at ``tol`` (``settle``: stopped once decided, ``batch_runs``)."""
    cfg = {**cfg, "simulation": {**cfg["simulation"], "rtol": tol, "atol": tol}}
    section = cfg["matsuoka"]["stability_region"]
    succ = cfg["success"]
    base = matsuoka_parameters(cfg)
    heights = linear_grid(section["target_height"])
    count = int(cfg["matsuoka"]["start"]["count"])
    apexes, outcomes, simulated = [], [], []
    for m in linear_grid(section["ball_mass"]):
        x0, v0 = random_releases(cfg, "matsuoka_starts", m, count, replicate)
        for k in stiffness_levels(cfg).values():
            impact = impact_parameters(cfg, arm_stiffness=k, ball_mass=float(m))
            cases = [(replace(base, target_height=float(h)), impact, x0, v0) for h in heights]
            runs, idx = batch_runs(cfg, cases, settle=settle)
            apexes.append(runs.apex)
            hh = heights[idx]
            outcomes.append(judge(runs.apex, runs.status, hh, succ["judged"], succ["tolerance"], runs.settled)[0])
            simulated.append(bounces_simulated(runs))
    return np.vstack(apexes), np.concatenate(outcomes), np.concatenate(simulated)


def bounces_simulated(runs):
    """Bounces each run simulated: to its first failing bounce, its early stop, or the end."""
    bad = runs.status != 0
    n = runs.status.shape[1]
    done = np.where(bad.any(axis=1), bad.argmax(axis=1) + 1, n)
    return np.where(runs.stopped >= 0, runs.stopped + 1, done)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tolerances", type=float, nargs="+", default=[1e-12, 1e-10, 1e-9])
    parser.add_argument("--replicate", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    cfg = load_config(overrides=args.set)
    results = {}
    for tol in args.tolerances:
        t = time.perf_counter()
        apex, out, _ = grid_runs(cfg, tol, args.replicate)
        results[tol] = (apex, out, time.perf_counter() - t)
    ref_tol = args.tolerances[0]
    ref_apex, ref_out, _ = results[ref_tol]
    print(f"Fig. 7 grid, replicate {args.replicate}: {ref_out.size} runs; against rtol = atol = {ref_tol:g}")
    print()
    print(
        "| rtol = atol | seconds | verdicts changed | runs succeeding in both | of them, every apex within "
        "1e-6 m | largest apex change, judged bounces [m] | largest apex change, any bounce [m] |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    judged = cfg["success"]["judged"]
    for tol, (apex, out, seconds) in results.items():
        changed = int((out != ref_out).sum())
        both = (out == "success") & (ref_out == "success")
        diff = np.abs(apex[both] - ref_apex[both])
        close = int((np.nan_to_num(diff, nan=0.0).max(axis=1) <= 1e-6).sum())
        largest = float(np.nanmax(diff)) if both.any() else float("nan")
        in_window = float(np.nanmax(diff[:, -judged:])) if both.any() else float("nan")
        print(
            f"| {tol:g} | {seconds:.1f} | {changed} | {int(both.sum())} | {close} | {in_window:.2g} | {largest:.2g} |"
        )
    for tol, (_, out, _) in results.items():
        moved = out != ref_out
        if moved.any():
            pairs = sorted({(a, b) for a, b in zip(ref_out[moved], out[moved], strict=True)})
            print(
                f"\n{tol:g}: " + "; ".join(f"{a} -> {b} ({int(((ref_out == a) & (out == b)).sum())})" for a, b in pairs)
            )


if __name__ == "__main__":
    main()
