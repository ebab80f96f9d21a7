"""Bounce evaluations per second: continuous DOP853 simulator against the batched map.

Run by hand (``make bench`` or ``.venv/bin/python benchmarks/bench_map.py``); the
README's speed table is this script's output. Pins numpy to one thread so the numbers
are per core.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import time
from pathlib import Path

import numpy as np
import yaml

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

    rows = [("continuous DOP853 (reference)", 1, best_rate(ode, K, repeats=2))]
    for N in (1, 10**3, 10**5):
        A, xb, vb, xr = start_state(
            rng.uniform(0.03, 0.07, N), rng.uniform(0.1, 0.3, N), rng.uniform(2.8, 3.3, N), p.ball_radius
        )
        # best_rate calls the lambda within this iteration; the defaults only pin the state for ruff (B023)
        rate = best_rate(lambda A=A, xb=xb, vb=vb, xr=xr: simulate_map(A, xb, vb, xr, K, p, c), N * K)
        rows.append((f"batched map, N = {N}", N, rate))
    ref = rows[0][2]
    print("| engine | runs per call | bounce evaluations / s | ratio to DOP853 |")
    print("|---|---:|---:|---:|")
    for name, n, rate in rows:
        print(f"| {name} | {n} | {rate:,.0f} | {rate / ref:,.0f} |")


if __name__ == "__main__":
    main()
