"""The Matsuoka loop's early stop (issue 15): the same verdicts as the full-length runs?

Run by hand (``.venv/bin/python benchmarks/early_stop.py [--replicate 0] [--set KEY=VALUE
...]``): every run of the default Fig. 7 grid (one replicate, the grid only) three times
on the fast engine: to the end (``success.bounces``); stopped by the history rule alone
(``simulate_fast``'s ``settle``: ``bbstudy.engines.fast.batch.SETTLE_WINDOW`` and
``SETTLE_RATIO``, not exact); and stopped only where certified
(``bbstudy.analysis.early_stop.certified_runs``, what ``matsuoka.stability_region.
stop_settled`` runs). Prints how many verdicts differ from the full runs', the bounces
simulated to each stop and the seconds of each.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from bbstudy.analysis.early_stop import certified_runs
from bbstudy.analysis.success import judge
from bbstudy.config import load_config
from bbstudy.engines.fast import simulate_fast
from bbstudy.model.matsuoka import matsuoka_parameters
from bbstudy.model.parameters import impact_parameters
from bbstudy.studies.calibration import batch_inputs
from bbstudy.studies.grids import linear_grid, random_releases, stiffness_levels

MODES = ("to the end", "history rule (settle)", "certified (stop_settled)")


def simulated(runs, stopped):
    """Bounces each run simulated: to its first failing bounce, its stop, or the end."""
    bad = runs.status != 0
    done = np.where(bad.any(axis=1), bad.argmax(axis=1) + 1, runs.status.shape[1])
    return np.where(stopped >= 0, stopped + 1, done)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--replicate", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    cfg = load_config(overrides=args.set)
    section, succ, sim = cfg["matsuoka"]["stability_region"], cfg["success"], cfg["simulation"]
    tol, judged, n = succ["tolerance"], succ["judged"], succ["bounces"]
    base = matsuoka_parameters(cfg)
    heights = linear_grid(section["target_height"])
    count = int(cfg["matsuoka"]["start"]["count"])
    outcomes = {m: [] for m in MODES}
    bounces = {m: [] for m in MODES}
    seconds = dict.fromkeys(MODES, 0.0)
    info = {}
    for mass in linear_grid(section["ball_mass"]):
        x0, v0 = random_releases(cfg, "matsuoka_starts", mass, count, args.replicate)
        for k in stiffness_levels(cfg).values():
            impact = impact_parameters(cfg, arm_stiffness=k, ball_mass=float(mass))
            cases = [(replace(base, target_height=float(h)), impact, x0, v0) for h in heights]
            Y0, C0, T0, P0, W0, case = batch_inputs(cfg, cases)
            hh = heights[case]
            for mode in MODES:
                t = time.perf_counter()
                kw = {"rtol": sim["rtol"], "atol": sim["atol"], "t0": W0}
                if mode == MODES[2]:
                    runs, more = certified_runs(Y0, C0, T0, P0, n, **kw, tolerance=tol, judged=judged, case=case)
                    for key, value in more.items():
                        info[key] = info.get(key, 0) + value
                else:
                    settle = (tol, judged) if mode == MODES[1] else None
                    runs = simulate_fast(Y0, C0, T0, P0, n, **kw, settle=settle)
                seconds[mode] += time.perf_counter() - t
                outcomes[mode].append(judge(runs.apex, runs.status, hh, judged, tol, runs.settled)[0])
                bounces[mode].append(simulated(runs, runs.stopped))
    full = np.concatenate(outcomes[MODES[0]])
    print(f"Fig. 7 grid, replicate {args.replicate}: {full.size} runs, {int((full == 'success').sum())} succeed")
    print()
    print("| runs | bounces simulated | seconds | verdicts that differ from the full runs' |")
    print("|---|---:|---:|---:|")
    for mode in MODES:
        differ = int((np.concatenate(outcomes[mode]) != full).sum())
        print(f"| {mode} | {int(np.concatenate(bounces[mode]).sum())} | {seconds[mode]:.1f} | {differ} |")
    print()
    print(
        f"certified: {info['certified']} of the {info['proposed']} proposed stops; orbits found for "
        f"{info['orbits']} of {info['cases']} cases ({info['maps']} apex maps); {info['resumed']} segments resumed"
    )
    stopped = np.concatenate(bounces[MODES[2]]) < np.concatenate(bounces[MODES[0]])
    if stopped.any():
        print(f"certified runs stop at bounce {np.median(np.concatenate(bounces[MODES[2]])[stopped]):g} (median)")


if __name__ == "__main__":
    main()
