"""Bounce evaluations per second: continuous DOP853 simulator against the batched map,
numpy (:func:`bbstudy.engines.map.simulate_map`) and compiled
(:func:`bbstudy.engines.fast.simulate_map_compiled`).

Run by hand (``make bench`` or ``.venv/bin/python benchmarks/bench_map.py``); the
The speed table of docs/speed.md is this script's output. Pins numpy and BLAS to one thread and the
compiled map to one numba thread, so the numbers are per core; the compiled map's last
row runs on two threads.
"""

import dataclasses
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import time
from pathlib import Path

import numba
import numpy as np
import yaml

from bbstudy.engines.fast import simulate_map_compiled
from bbstudy.engines.map import simulate_map, start_state
from bbstudy.engines.ode import simulate_continuous
from bbstudy.model.parameters import control_parameters, impact_parameters
from bbstudy.model.racket import SinusoidRacket

ROOT = Path(__file__).resolve().parents[1]


def best_rate(fn, bounces, repeats=3, min_time=0.5):
    """Best bounces/s over a few repeats, each at least ``min_time`` seconds."""
    best = 0.0
    for _ in range(repeats):
        n, t0 = 0, time.perf_counter()
        while True:
            fn()
            n += bounces
            el = time.perf_counter() - t0
            if el >= min_time:
                break
        best = max(best, n / el)
    return best


def main():
    with (ROOT / "config.yaml").open() as f:
        cfg = yaml.safe_load(f)
    p, c = impact_parameters(cfg), control_parameters(cfg)
    sim = cfg["simulation"]
    K = 50
    rng = np.random.default_rng(0)

    def ode():
        A, xb, vb, xr = start_state(0.05, 0.2, 3.0, p.ball_radius)
        gen = SinusoidRacket(float(A), c, p.gravity, p.ball_radius)
        simulate_continuous(
            p, gen, (float(xb), float(vb)), (float(xr), 0.0), K, contact_end="fixed", rtol=sim["rtol"], atol=sim["atol"]
        )

    rows = [("continuous DOP853 (reference)", 1, 1, best_rate(ode, K, repeats=2))]
    starts = {
        N: start_state(rng.uniform(0.03, 0.07, N), rng.uniform(0.1, 0.3, N), rng.uniform(2.8, 3.3, N), p.ball_radius)
        for N in (1, 10**3, 10**5)
    }
    simulate_map_compiled(*starts[1], K, p, c)  # load (or compile) the kernel before timing
    runs = [("batched map, numpy", simulate_map, 1, N) for N in starts]
    runs += [("batched map, compiled", simulate_map_compiled, 1, N) for N in starts]
    runs += [("batched map, compiled", simulate_map_compiled, 2, 10**5)]
    runs = [(*run, p) for run in runs]
    # racket.flight: persist (MODEL 9 item 1), k_f = K_low: the numpy map and its own kernel
    persist = dataclasses.replace(p, racket_flight="persist", flight_stiffness=cfg["study"]["stiffness_low"])
    simulate_map_compiled(*starts[1], K, persist, c)
    runs += [
        (f"persist map, {kind}", engine, 1, 10**5, persist)
        for kind, engine in (("numpy", simulate_map), ("compiled", simulate_map_compiled))
    ]
    for name, engine, threads, N, params in runs:
        numba.set_num_threads(threads)
        # best_rate calls the lambda within this iteration; the defaults only pin the state for ruff (B023)
        rate = best_rate(lambda engine=engine, s=starts[N], params=params: engine(*s, K, params, c), N * K)
        rows.append((f"{name}, N = {N}", N, threads, rate))
    numba.set_num_threads(1)
    ref = rows[0][3]
    print(f"K = {K} bounces per run; numba {numba.__version__}, numpy {np.__version__}")
    print("| engine | runs per call | threads | bounce evaluations / s | ratio to DOP853 |")
    print("|---|---:|---:|---:|---:|")
    for name, n, threads, rate in rows:
        print(f"| {name} | {n} | {threads} | {rate:,.0f} | {rate / ref:,.0f} |")


if __name__ == "__main__":
    main()
