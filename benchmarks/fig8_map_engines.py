"""The Fig. 8 stability region on the numpy and the compiled map (issue 15): the same verdicts?

Run by hand (``.venv/bin/python benchmarks/fig8_map_engines.py [--shard 0 ...] [--set
KEY=VALUE ...]``): the shards of the default Fig. 8 grid
(:func:`bbstudy.studies.montecarlo.stability_region`, as rule ``stability_region_shard``
runs them) twice, with :func:`bbstudy.engines.fast.simulate_map_compiled` (what the stage
runs; on one numba thread, as one job of the DAG) and with the numpy reference
:func:`bbstudy.engines.map.simulate_map`; prints the seconds of each shard and how many
runs' statuses, apexes and verdicts differ.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import time

import numba
import numpy as np

from bbstudy.analysis.success import judge
from bbstudy.config import load_config
from bbstudy.engines.fast import simulate_map_compiled
from bbstudy.engines.map import simulate_map
from bbstudy.model.parameters import control_parameters, impact_parameters
from bbstudy.stages.regions import shard_masses
from bbstudy.studies import montecarlo


def shard_runs(cfg, masses, engine):
    """The shard's tables and every map run of it (``(status, apex, target)`` per call)."""
    calls = []

    def recording(A, xb, vb, xr, n_bounces, params, control):
        run = engine(A, xb, vb, xr, n_bounces, params, control)
        calls.append((run.status, run.apex, np.broadcast_to(control.target_height, A.shape)))
        return run

    montecarlo.simulate_map_compiled = recording
    try:
        t = time.perf_counter()
        region, highest = montecarlo.stability_region(cfg, masses)
        seconds = time.perf_counter() - t
    finally:
        montecarlo.simulate_map_compiled = simulate_map_compiled
    return region, highest, calls, seconds


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--shard", type=int, action="append", help="shards to run (default: all)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    cfg = load_config(overrides=args.set)
    shards = int(cfg["stability_region"]["shards"])
    succ = cfg["success"]
    numba.set_num_threads(1)
    simulate_map_compiled(*(np.zeros(1),) * 4, 1, impact_parameters(cfg), control_parameters(cfg))  # load the kernel
    print(f"Fig. 8 grid, {shards} shards, {montecarlo.replicates(cfg)} replicates; numba on 1 thread")
    print()
    print(
        "| shard | masses | map runs | numpy [s] | compiled [s] | statuses differ | apexes differ | verdicts differ |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    same_tables = True
    for shard in args.shard or range(shards):
        masses = shard_masses(cfg, shard, shards)
        ref = shard_runs(cfg, masses, simulate_map)
        new = shard_runs(cfg, masses, simulate_map_compiled)
        assert len(ref[2]) == len(new[2]), "the extension ran other batches"
        runs = status = apex = verdict = 0
        for (s0, a0, h0), (s1, a1, h1) in zip(ref[2], new[2], strict=True):
            runs += s0.shape[0]
            status += int((s0 != s1).any(axis=1).sum())
            apex += int((~((a0 == a1) | (np.isnan(a0) & np.isnan(a1)))).any(axis=1).sum())
            v0 = judge(a0, s0, h0, succ["judged"], succ["tolerance"])[0]
            v1 = judge(a1, s1, h1, succ["judged"], succ["tolerance"])[0]
            verdict += int((np.asarray(v0) != np.asarray(v1)).sum())
        same_tables &= ref[0].equals(new[0]) and ref[1].equals(new[1])
        print(f"| {shard} | {len(masses)} | {runs} | {ref[3]:.1f} | {new[3]:.1f} | {status} | {apex} | {verdict} |")
    print()
    print(f"region and highest-height tables of the shards identical: {same_tables}")


if __name__ == "__main__":
    main()
