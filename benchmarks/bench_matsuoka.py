"""Matsuoka loop: seconds per simulated bounce of its three engines, in one run: scipy's
DOP853 (the reference), the compiled DOP853 and the exact engine.

Run by hand (``.venv/bin/python benchmarks/bench_matsuoka.py [--threads N]``). The same
releases around nominal (60 bounces each, the default ball at K_low, calibrated
parameters) are run by all three (scipy on the first few), one row per engine with its
ratio to scipy's time per bounce last, and the apexes of the runs that succeed are
compared.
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
parser.add_argument("--exact-runs", type=int, default=2000)
args = parser.parse_args()
os.environ["NUMBA_NUM_THREADS"] = str(args.threads)
os.environ.setdefault("OMP_NUM_THREADS", "1")

# numba reads NUMBA_NUM_THREADS when it is first imported: these imports must follow the setting above
import numpy as np  # noqa: E402  # after NUMBA_NUM_THREADS is set

from bbstudy.analysis.success import judge  # noqa: E402  # after NUMBA_NUM_THREADS is set
from bbstudy.config import load_config  # noqa: E402  # after NUMBA_NUM_THREADS is set
from bbstudy.engines.fast import param_row, release_states, simulate_fast  # noqa: E402  # after NUMBA_NUM_THREADS is set
from bbstudy.engines.fast.exact import simulate_exact  # noqa: E402  # after NUMBA_NUM_THREADS is set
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
    M = max(args.fast_runs, args.reference_runs, args.exact_runs)
    x0 = s["ball_height"] + rng.uniform(-s["height_spread"], s["height_spread"], M)
    v0 = s["ball_velocity"] + rng.uniform(-s["velocity_spread"], s["velocity_spread"], M)

    Y0, c0, tau0 = release_states(mp, impact, x0, v0)
    P = param_row(mp, impact)
    simulate_fast(Y0[:2], c0, tau0, P, 2)  # compile (cached on disk after the first run)
    t = time.perf_counter()
    F = args.fast_runs
    fast = simulate_fast(Y0[:F], c0, tau0, P, n, t0=mp.warmup)
    t_fast = time.perf_counter() - t
    b_fast = bounces_done(fast.status).sum()

    simulate_exact(Y0[:2], c0, tau0, P, 2)  # compile
    t = time.perf_counter()
    exact = simulate_exact(Y0[: args.exact_runs], c0, tau0, P, n, t0=mp.warmup)
    t_exact = time.perf_counter() - t
    b_exact = bounces_done(exact.status).sum()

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
    o_exact, _ = judge(exact.apex[:k], exact.status[:k], h, succ["judged"], succ["tolerance"])
    ok = o_ref == "success"
    rows = [
        ("scipy DOP853 (reference)", k, b_ref, t_ref),
        (f"compiled DOP853, {args.threads} thr", F, b_fast, t_fast),
        (f"exact, {args.threads} thr", args.exact_runs, b_exact, t_exact),
    ]
    per_ref = t_ref / b_ref
    print(f"{'engine':<28}{'runs':>6}{'bounces':>9}{'seconds':>10}{'s/bounce':>12}{'x scipy':>10}")
    for name, runs, bounces, seconds in rows:
        per = seconds / bounces
        print(f"{name:<28}{runs:>6}{bounces:>9}{seconds:>10.2f}{per:>12.3e}{per_ref / per:>10.0f}")
    print(f"exact against compiled DOP853 per simulated bounce: {(t_fast / b_fast) / (t_exact / b_exact):.1f}x")
    for name, got, outcome in (("compiled DOP853", fast, o_fast), ("exact", exact, o_exact)):
        diff = np.nanmax(np.abs(apex[ok] - got.apex[:k][ok])) if ok.any() else np.nan
        print(
            f"{name}: same verdict as scipy on the {k} compared starts: {bool(np.all(o_ref == outcome))}; "
            f"max |apex difference| on {int(ok.sum())} succeeding: {diff:.2e} m"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
