"""Where a Matsuoka bounce's time goes (issue 15): DOP853 steps per bounce, and their cost.

Run by hand (``.venv/bin/python benchmarks/matsuoka_kernel_profile.py``), one thread.
On the scipy reference, which the compiled engine follows step for step (so the counts
are the compiled engine's too): per simulated bounce, the attempted and the accepted
DOP853 steps and the right-hand-side evaluations of flight and contact. Then the
compiled engine's time per bounce (``simulate_fast``: ``--fast-runs`` releases drawn
the same way, 60 bounces) and what it gives per attempted step and per evaluation,
everything included (stage sums, error norm, step control, events): the two samples
differ, so the per-step cost is an estimate. Timing a kernel alone, outside the
engine, is not reported: compiled in another context it inlines differently, and on
this machine it measured 2-3 times the step's cost inside the engine.
"""

import argparse
import os
import sys
import time
from collections import Counter

parser = argparse.ArgumentParser()
parser.add_argument("--reference-runs", type=int, default=3)
parser.add_argument("--bounces", type=int, default=20)
parser.add_argument("--fast-runs", type=int, default=200)
args = parser.parse_args()
os.environ["NUMBA_NUM_THREADS"] = "1"

# numba reads NUMBA_NUM_THREADS when it is first imported: these imports must follow the setting above
import numpy as np  # noqa: E402  # after NUMBA_NUM_THREADS is set
import scipy.integrate._ivp.rk as scipy_rk  # noqa: E402  # after NUMBA_NUM_THREADS is set

from bbstudy.config import load_config  # noqa: E402  # after NUMBA_NUM_THREADS is set
from bbstudy.engines import ode  # noqa: E402  # after NUMBA_NUM_THREADS is set
from bbstudy.engines.fast import param_row, release_states, simulate_fast  # noqa: E402  # after NUMBA_NUM_THREADS is set
from bbstudy.model import status as st  # noqa: E402  # after NUMBA_NUM_THREADS is set
from bbstudy.model.matsuoka import params_from_config  # noqa: E402  # after NUMBA_NUM_THREADS is set


def reference_counts(mp, impact, x0, v0, n_bounces):
    """Attempted steps, accepted steps and evaluations per phase (10 states: flight, 12:
    contact) of the reference's runs, and the bounces they simulated. The phase is the
    state's size, so the generator's warm-up before each release (8 states, integrated
    outside ``ode.integrate``) counts apart."""
    counts = Counter()
    real_step, real_integrate = scipy_rk.rk_step, ode.integrate

    def counted_step(fun, t, y, f, h, A, B, C, K):
        counts[y.size, "attempted"] += 1
        return real_step(fun, t, y, f, h, A, B, C, K)

    def counted_integrate(fun, t_span, y0, **options):
        sol = real_integrate(fun, t_span, y0, **options)
        counts[len(y0), "accepted"] += sol.t.size - 1
        counts[len(y0), "evaluations"] += sol.nfev
        return sol

    scipy_rk.rk_step, ode.integrate = counted_step, counted_integrate
    try:
        bounces = 0
        for a, b in zip(x0, v0, strict=True):
            run, _ = ode.simulate_matsuoka(mp, impact, a, b, n_bounces)
            bounces += sum(row["status"] == st.OK for row in run.bounces)
    finally:
        scipy_rk.rk_step, ode.integrate = real_step, real_integrate
    return counts, bounces


def main():
    cfg = load_config()
    mp, impact = params_from_config(cfg)
    s = cfg["matsuoka"]["start"]
    rng = np.random.default_rng(1)
    x0 = s["ball_height"] + rng.uniform(-s["height_spread"], s["height_spread"], args.reference_runs)
    v0 = s["ball_velocity"] + rng.uniform(-s["velocity_spread"], s["velocity_spread"], args.reference_runs)

    counts, bounces = reference_counts(mp, impact, x0, v0, args.bounces)
    print(f"reference: {args.reference_runs} runs, {bounces} simulated bounces; per bounce:")
    print(f"{'phase':<10}{'attempted steps':>17}{'accepted':>10}{'rejected share':>16}{'evaluations':>13}")
    per_bounce_evals = 0.0
    for n, name in ((10, "flight"), (12, "contact")):
        att, acc, ev = counts[n, "attempted"], counts[n, "accepted"], counts[n, "evaluations"]
        per_bounce_evals += ev / bounces
        print(f"{name:<10}{att / bounces:>17.1f}{acc / bounces:>10.1f}{1 - acc / att:>16.2f}{ev / bounces:>13.0f}")
    # scipy's DOP853 evaluates 12 times per attempted step, plus 2 per integration (the
    # initial step) and 3 per dense output (an event found): a check on the counts
    print(
        f"evaluations per attempted step: flight {counts[10, 'evaluations'] / counts[10, 'attempted']:.2f}, "
        f"contact {counts[12, 'evaluations'] / counts[12, 'attempted']:.2f} (12 and a little more)"
    )

    rng = np.random.default_rng(2)
    xs = s["ball_height"] + rng.uniform(-s["height_spread"], s["height_spread"], args.fast_runs)
    vs = s["ball_velocity"] + rng.uniform(-s["velocity_spread"], s["velocity_spread"], args.fast_runs)
    Y0, c0, tau0 = release_states(mp, impact, xs, vs)
    P = param_row(mp, impact)
    n = cfg["success"]["bounces"]
    simulate_fast(Y0[:1], c0, tau0, P, 2, t0=mp.warmup)  # compile (cached on disk after the first run)
    best = np.inf
    for _ in range(3):
        t = time.perf_counter()
        runs = simulate_fast(Y0, c0, tau0, P, n, t0=mp.warmup)
        best = min(best, time.perf_counter() - t)
    per_bounce = best / int((runs.status == st.OK).sum())
    attempted = sum(counts[k, "attempted"] for k in (10, 12)) / bounces
    print(
        f"\ncompiled engine, {args.fast_runs} runs of {n} bounces, 1 thread (best of 3): {per_bounce:.2e} s per bounce,"
    )
    print(
        f"  {per_bounce / attempted * 1e9:.0f} ns per attempted step, "
        f"{per_bounce / per_bounce_evals * 1e9:.0f} ns per evaluation"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
