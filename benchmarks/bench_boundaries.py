"""Seconds for one stability boundary curve: lambda_c(m_b) over the eigen sweep's 60
masses at K_low and at K_high, by continuation, with the normal form coefficient at
every point (issue 17 target: under 5 s per curve).

Run by hand (``.venv/bin/python benchmarks/bench_boundaries.py``): the symbolic Jacobian
(generated into a scratch cache first, not timed) and, for comparison, central
differences of the map. numpy pinned to one thread: the numbers are per core.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import tempfile
import time

import numpy as np

from bbstudy.analysis.symbolic import generate
from bbstudy.config import load_config
from bbstudy.studies.boundaries import _curve, configured_values, simplified_family
from bbstudy.studies.grids import linear_grid, stiffness_levels


def main():
    cfg = load_config()
    sym = generate(tempfile.mkdtemp(prefix="bbstudy-symbolic-"))
    masses = linear_grid(cfg["eigen_sweep"]["ball_mass"])
    print("| Jacobian | stiffness | masses | seconds | boundary points / s |")
    print("|---|---|---:|---:|---:|")
    for name, jac in (("symbolic", sym.jacobian), ("central differences", None)):
        family = simplified_family(cfg, jac)
        for level, k in stiffness_levels(cfg).items():
            base = {**configured_values(cfg), "arm_stiffness": np.array([k])}
            best = np.inf
            for _ in range(3 if jac is not None else 1):
                t0 = time.perf_counter()
                rows = _curve(cfg, family, base, "ball_mass", masses, "ball_mass", level, k)
                best = min(best, time.perf_counter() - t0)
            ok = sum(r["reason"] == "ok" for r in rows)
            print(f"| {name} | {level} ({k:g} N/m) | {len(masses)} | {best:.2f} | {ok / best:.0f} |")


if __name__ == "__main__":
    main()
