"""Jacobian evaluations per second: the generated symbolic Jacobian, batched over 10^5 points.

Run by hand (``.venv/bin/python benchmarks/bench_jacobian.py [cache_dir]``). Pins numpy to
one thread so the numbers are per core, as ``bench_map.py`` does. The cache directory
defaults to a temporary one (the generation time is then measured too).
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from bbstudy.analysis import symbolic
from bbstudy.engines.map import reduced_map
from bbstudy.model.contact import contact_modes
from bbstudy.model.control import flight_time
from bbstudy.model.parameters import control_parameters, impact_parameters

ROOT = Path(__file__).resolve().parents[1]
N = 10**5


def best_rate(fn, points, repeats=3, min_time=0.5):
    """Best points/s over a few repeats, each at least ``min_time`` seconds."""
    best = 0.0
    for _ in range(repeats):
        n, t0 = 0, time.perf_counter()
        while True:
            fn()
            n += points
            el = time.perf_counter() - t0
            if el >= min_time:
                break
        best = max(best, n / el)
    return best


def central_differences(X, p, c, modes):
    """Reference: the Jacobian by central differences of the numeric map (8 map calls)."""
    J = np.empty((*X.shape, 4))
    for j in range(4):
        h = 1e-6 * np.abs(X[:, j])
        plus, minus = X.copy(), X.copy()
        plus[:, j] += h
        minus[:, j] -= h
        f_plus, f_minus = reduced_map(plus, p, c, modes)[0], reduced_map(minus, p, c, modes)[0]
        J[:, :, j] = (f_plus - f_minus) / (2 * h[:, None])
    return J


def main(cache_dir):
    t0 = time.perf_counter()
    sym = symbolic.generate(cache_dir)
    load = time.perf_counter() - t0
    with (ROOT / "config.yaml").open() as f:
        cfg = yaml.safe_load(f)
    rng = np.random.default_rng(0)
    p, c = impact_parameters(cfg), control_parameters(cfg)
    pN = impact_parameters(cfg, arm_stiffness=rng.uniform(25.0, 2000.0, N), ball_mass=rng.uniform(0.01, 0.2, N))
    A, phi, v = rng.uniform(0.02, 0.15, N), rng.uniform(0.05, 0.6, N), rng.uniform(2.0, 5.0, N)
    X = np.column_stack([A, phi, flight_time(A * np.sin(phi), v, p.gravity), v])
    modes, modesN = contact_modes(p), contact_modes(pN)
    args = symbolic.cache._arguments(X, p, c, modes)[1]

    rows = [
        ("symbolic `jacobian`, one parameter set, modes given", lambda: sym.jacobian(X, p, c, modes)),
        ("symbolic `jacobian`, one parameter set, modes computed", lambda: sym.jacobian(X, p, c)),
        ("symbolic `jacobian`, 10^5 parameter sets, modes given", lambda: sym.jacobian(X, pN, c, modesN)),
        ("symbolic `jacobian`, 10^5 parameter sets, modes computed", lambda: sym.jacobian(X, pN, c)),
        ("symbolic `map_and_jacobian`, one parameter set", lambda: sym.map_and_jacobian(X, p, c, modes)),
        ("generated module only (complex, no status)", lambda: sym.module.jacobian(*args)),
        ("central differences of `reduced_map` (reference)", lambda: central_differences(X, p, c, modes)),
    ]
    print(f"symbolic artifact: {sym.path}")
    origin = "this run" if sym.regenerated else "from the manifest"
    print(
        f"generation {sym.generation_seconds:.2f} s ({origin}); generate() call {load:.2f} s; points per call N = {N:,}"
    )
    print()
    print("| evaluation | Jacobians / s | s per call |")
    print("|---|---:|---:|")
    for name, fn in rows:
        rate = best_rate(fn, N, repeats=2 if "computed" in name or "reference" in name else 3)
        print(f"| {name} | {rate:,.0f} | {N / rate:.3f} |")


if __name__ == "__main__":
    if len(sys.argv) > 1:
        main(sys.argv[1])
    else:
        with tempfile.TemporaryDirectory() as tmp:
            main(tmp)
