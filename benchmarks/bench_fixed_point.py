"""Fixed points per second: batched Newton, and a continuation grid (eigen_sweep).

Run by hand; numpy on one thread.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import time

import numpy as np

from bbstudy.analysis.fixed_point import solve_along, solve_fixed_points
from bbstudy.config import load_config
from bbstudy.model.parameters import control_parameters, impact_parameters


def main():
    cfg = load_config()
    print("| fixed-point solve | points | fixed points / s |")
    print("|---|---:|---:|")
    for n in (100, 10_000):
        m = np.linspace(0.005, 0.3, n)
        p, c = impact_parameters(cfg, ball_mass=m), control_parameters(cfg)
        t0 = time.perf_counter()
        fp = solve_fixed_points(p, c)
        el = time.perf_counter() - t0
        assert fp.converged.all()
        print(f"| one batch, default guess | {n} | {n / el:,.0f} |")
    # continuation along 200 masses, 2 x 50 (stiffness, height) per step
    heights = np.tile(np.linspace(0.2, 3.0, 50), 2)
    ks = np.repeat([25.0, 1025.0], 50)
    masses = np.linspace(0.005, 0.3, 200)
    ps = [impact_parameters(cfg, ball_mass=np.full(ks.shape, m), arm_stiffness=ks) for m in masses]
    cs = [control_parameters(cfg, target_height=heights) for _ in masses]
    t0 = time.perf_counter()
    out = solve_along(ps, cs)
    el = time.perf_counter() - t0
    n = sum(fp.converged.size for fp in out)
    print(f"| continuation grid (200 masses x 2 stiffnesses x 50 heights) | {n} | {n / el:,.0f} |")


if __name__ == "__main__":
    main()
