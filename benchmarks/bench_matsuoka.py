"""Matsuoka loop: seconds per simulated bounce, DOP853 reference against the fast integrator.

Run by hand (``.venv/bin/python benchmarks/bench_matsuoka.py [--threads N]``). The same
releases around nominal (60 bounces each, the default ball at K_low, calibrated
parameters) are run by both, and the apexes of the runs that succeed are compared.
Counts simulated bounces (rows until the run ends), so failing runs count for what they
did. Numba runs on NUMBA_NUM_THREADS threads (default 1, per core, like the other
benchmarks); pass --threads 2 to use both cores.
"""

import argparse
import os
import sys
import time
from pathlib import Path

parser = argparse.ArgumentParser()
parser.add_argument("--threads", type=int, default=1)
parser.add_argument("--reference-runs", type=int, default=4)
parser.add_argument("--fast-runs", type=int, default=400)
args = parser.parse_args()
os.environ["NUMBA_NUM_THREADS"] = str(args.threads)
os.environ.setdefault("OMP_NUM_THREADS", "1")

# numba reads NUMBA_NUM_THREADS when it is first imported: these imports must follow the setting above
import numpy as np  # noqa: E402  # after NUMBA_NUM_THREADS is set

from bbstudy.analysis.success import judge  # noqa: E402  # after NUMBA_NUM_THREADS is set
from bbstudy.config import load_config  # noqa: E402  # after NUMBA_NUM_THREADS is set
from bbstudy.engines.fast import param_row, release_states, simulate_fast  # noqa: E402  # after NUMBA_NUM_THREADS is set
from bbstudy.engines.ode import apex_series, simulate_matsuoka  # noqa: E402  # after NUMBA_NUM_THREADS is set
from bbstudy.model import status as st  # noqa: E402  # after NUMBA_NUM_THREADS is set
from bbstudy.model.matsuoka import params_from_config  # noqa: E402  # after NUMBA_NUM_THREADS is set

ROOT = Path(__file__).resolve().parents[1]


def bounces_done(status):
    """Rows simulated per run: up to and including the first failing row."""
    bad = status != st.OK
    return np.where(bad.any(axis=1), bad.argmax(axis=1) + 1, status.shape[1])


def main():
    cfg = load_config()
    n = cfg["success"]["bounces"]
    mp, impact = params_from_config(cfg)
    s = cfg["matsuoka"]["start"]
    rng = np.random.default_rng(1)
    M = max(args.fast_runs, args.reference_runs)
    x0 = s["ball_height"] + rng.uniform(-s["height_spread"], s["height_spread"], M)
    v0 = s["ball_velocity"] + rng.uniform(-s["velocity_spread"], s["velocity_spread"], M)

    Y0, c0, tau0 = release_states(mp, impact, x0, v0)
    P = param_row(mp, impact)
    simulate_fast(Y0[:2], c0, tau0, P, 2)  # compile (cached on disk after the first run)
    t = time.perf_counter()
    fast = simulate_fast(Y0, c0, tau0, P, n, t0=mp.warmup)
    t_fast = time.perf_counter() - t
    b_fast = bounces_done(fast.status).sum()

    t = time.perf_counter()
    ref = [
        apex_series(simulate_matsuoka(mp, impact, a, b, n)[0], n)
        for a, b in zip(x0[: args.reference_runs], v0[: args.reference_runs], strict=True)
    ]
    t_ref = time.perf_counter() - t
    apex = np.array([r[0] for r in ref])
    status = np.array([r[1] for r in ref])
    b_ref = bounces_done(status).sum()

    h, succ = cfg["control"]["target_height"], cfg["success"]
    k = args.reference_runs
    o_ref, _ = judge(apex, status, h, succ["judged"], succ["tolerance"])
    o_fast, _ = judge(fast.apex[:k], fast.status[:k], h, succ["judged"], succ["tolerance"])
    ok = o_ref == "success"
    diff = np.nanmax(np.abs(apex[ok] - fast.apex[:k][ok])) if ok.any() else np.nan
    per_ref, per_fast = t_ref / b_ref, t_fast / b_fast
    print(f"{'engine':<28}{'runs':>6}{'bounces':>9}{'seconds':>10}{'s/bounce':>12}")
    print(f"{'DOP853 reference (scipy)':<28}{k:>6}{b_ref:>9}{t_ref:>10.2f}{per_ref:>12.3e}")
    print(
        f"{'fast (numba DOP853, ' + str(args.threads) + ' thr)':<28}{M:>6}{b_fast:>9}{t_fast:>10.2f}{per_fast:>12.3e}"
    )
    print(f"speedup per simulated bounce: {per_ref / per_fast:.0f}x")
    print(
        f"same verdict on the {k} compared starts: {bool(np.all(o_ref == o_fast))}; "
        f"max |apex difference| on {int(ok.sum())} succeeding: {diff:.2e} m"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
