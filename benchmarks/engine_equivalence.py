"""The exact engine against the compiled DOP853 on the whole Fig. 7 grid, every replicate.

Run by hand (``.venv/bin/python benchmarks/engine_equivalence.py [--threads 2] [--masses N]``):
the Matsuoka stability region (``bbstudy.studies.montecarlo.matsuoka_stability_region``,
the default config: every ball mass, both stiffness levels, every height, the extension,
every replicate) on ``matsuoka.engine`` ``exact`` and ``fast``, each run's outcome and
apexes recorded as the sweep makes it. Reported (printed, and written under
``results/engine_equivalence/``):

- per cell (mass, level, replicate, height): the success counts of both engines;
- per (mass, level, replicate): the highest height (the paper's definition) of both;
- per run made by both: whether its verdict differs, and the largest apex difference;
- every run whose verdict differs, tested for sensitivity on the exact engine: the
  release ``x_b0`` moved by +-1e-12 m; sensitive when the verdict changes or an apex
  moves by more than 1e-6 m (the same test on a sample of agreeing runs, for the base
  rate);
- the Fig. 7 claims' metrics from both regions (``bbstudy.claims``), their verdicts and
  interval ends.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

parser = argparse.ArgumentParser()
parser.add_argument("--threads", type=int, default=2)
parser.add_argument("--masses", type=int, default=0, help="the first N grid masses only (0: all)")
parser.add_argument("--sample", type=int, default=400, help="agreeing runs tested for sensitivity")
parser.add_argument("--out", default="results/engine_equivalence")
parser.add_argument("--explain", action="store_true", help="classify the saved differing runs the nudge misses")
args = parser.parse_args()
os.environ["NUMBA_NUM_THREADS"] = str(args.threads)

import numpy as np  # noqa: E402  # after NUMBA_NUM_THREADS is set
import pandas as pd  # noqa: E402

import bbstudy.studies.montecarlo as mc  # noqa: E402
from bbstudy.analysis.success import judge  # noqa: E402
from bbstudy.config import load_config  # noqa: E402
from bbstudy.studies.calibration import batch_runs  # noqa: E402
from bbstudy.studies.grids import linear_grid  # noqa: E402

#: a release nudge and the apex change that makes a run sensitive (the exact engine's test)
NUDGE, APEX_SHIFT = 1e-12, 1e-6


def recorded_region(cfg, masses):
    """The region on ``cfg``'s engine, and every run the sweep made: its case (mass,
    stiffness, height, release), outcome and apexes."""
    runs_made = []

    def recording(cfg_, cases, n_bounces=None, settle=False):
        runs, idx = batch_runs(cfg_, cases, n_bounces, settle)
        for i, (mp, impact, x0, v0) in enumerate(cases):
            rows = np.flatnonzero(idx == i)
            runs_made.append(
                {
                    "ball_mass": np.full(rows.size, float(impact.ball_mass)),
                    "stiffness": np.full(rows.size, float(impact.arm_stiffness)),
                    "target_height": np.full(rows.size, float(mp.target_height)),
                    "x_b0": np.asarray(x0, float),
                    "v_b0": np.asarray(v0, float),
                    "apex": runs.apex[rows],
                    "status": runs.status[rows],
                }
            )
        return runs, idx

    mc.batch_runs = recording
    try:
        t = time.perf_counter()
        region, highest = mc.matsuoka_stability_region(cfg, masses)
        seconds = time.perf_counter() - t
    finally:
        mc.batch_runs = batch_runs
    return region, highest, runs_made, seconds


def run_table(cfg, runs_made):
    """One row per run: case, outcome, apexes (as an (N, K) array beside the table)."""
    succ = cfg["success"]
    cols = {
        k: np.concatenate([r[k] for r in runs_made])
        for k in ("ball_mass", "stiffness", "target_height", "x_b0", "v_b0")
    }
    apex = np.concatenate([r["apex"] for r in runs_made])
    status = np.concatenate([r["status"] for r in runs_made])
    outcome, worst = judge(apex, status, cols["target_height"], succ["judged"], succ["tolerance"])
    table = pd.DataFrame({**cols, "outcome": outcome, "worst_error": worst})
    # a run may be made twice (a cell of the grid and of the extension): keep the first
    key = ["ball_mass", "stiffness", "target_height", "x_b0", "v_b0"]
    first = ~table.duplicated(key)
    return table[first].reset_index(drop=True), apex[first.to_numpy()]


def case_of(cfg, ball_mass, stiffness, target_height):
    """The Matsuoka parameters and impact of a run of the sweep: the level's calibrated
    values at ``target_height``, the impact at ``stiffness`` and ``ball_mass``."""
    from dataclasses import replace

    from bbstudy.model.matsuoka import matsuoka_impact, matsuoka_parameters

    level = "low" if float(stiffness) == float(cfg["study"]["stiffness_low"]) else "high"
    mp = replace(matsuoka_parameters(cfg, level=level), target_height=float(target_height))
    return mp, matsuoka_impact(cfg, arm_stiffness=float(stiffness), ball_mass=float(ball_mass))


def sensitivity(cfg, rows, apex):
    """Per run of ``rows`` (exact engine): whether the verdict changes or an apex moves by
    more than :data:`APEX_SHIFT` when ``x_b0`` moves by +-:data:`NUDGE`."""
    succ = cfg["success"]
    out = np.zeros(len(rows), bool)
    shift = np.zeros(len(rows))
    for (m, k, h), group in rows.groupby(["ball_mass", "stiffness", "target_height"], sort=False):
        mp, impact = case_of(cfg, m, k, h)
        idx = group.index.to_numpy()
        x0, v0 = group.x_b0.to_numpy(), group.v_b0.to_numpy()
        cases = [(mp, impact, x0 + d, v0) for d in (NUDGE, -NUDGE)]
        runs, case = batch_runs(cfg, cases)
        outcome, _ = judge(runs.apex, runs.status, np.full(case.size, float(h)), succ["judged"], succ["tolerance"])
        for j, d in enumerate((NUDGE, -NUDGE)):  # noqa: B007
            sel = case == j
            moved = np.nanmax(
                np.abs(np.nan_to_num(runs.apex[sel], nan=1e3) - np.nan_to_num(apex[idx], nan=1e3)), axis=1
            )
            changed = outcome[sel] != rows.outcome.to_numpy()[idx]
            out[idx] |= changed | (moved > APEX_SHIFT)
            shift[idx] = np.maximum(shift[idx], moved)
    return out, shift


def explain(cfg, rows):
    """For differing runs the nudge does not show sensitive: the verdict of the exact engine
    with half its step, from the compiled DOP853's warm-up, and of the compiled DOP853 at
    1e-13 and 3e-14 (each a column, the run's outcome)."""
    from bbstudy.engines.fast import param_row, release_states, simulate_fast
    from bbstudy.engines.fast.exact import simulate_exact

    succ = cfg["success"]
    n = int(succ["bounces"])
    out = {
        k: np.empty(len(rows), object)
        for k in ("exact_half_step", "exact_from_fast_warmup", "fast_1e-13", "fast_3e-14")
    }
    for (m, k, h), group in rows.groupby(["ball_mass", "stiffness", "target_height"], sort=False):
        mp, impact = case_of(cfg, m, k, h)
        idx = group.index.to_numpy()
        x0, v0 = group.x_b0.to_numpy(), group.v_b0.to_numpy()
        P = param_row(mp, impact, cfg["simulation"]["contact_end"])
        Yx, cx, tx = release_states(mp, impact, x0, v0, "exact")
        Yf, cf, tf = release_states(mp, impact, x0, v0, "fast")
        runs = {
            "exact_half_step": simulate_exact(Yx, cx, tx, P, n, t0=mp.warmup, theta=0.5),
            "exact_from_fast_warmup": simulate_exact(Yf, cf, tf, P, n, t0=mp.warmup),
            "fast_1e-13": simulate_fast(Yf, cf, tf, P, n, rtol=1e-13, atol=1e-13, t0=mp.warmup),
            "fast_3e-14": simulate_fast(Yf, cf, tf, P, n, rtol=3e-14, atol=3e-14, t0=mp.warmup),
        }
        for name, r in runs.items():
            out[name][idx] = judge(r.apex, r.status, np.full(len(idx), float(h)), succ["judged"], succ["tolerance"])[0]
    return pd.DataFrame(out, index=rows.index)


#: [m] a gap open (in contact) or closed (in flight) by more than this is a missed crossing
GAP_MISS = 1e-6


def missed_crossing(cfg, row):
    """The largest gap on the wrong side of its phase [m] in the reference's trajectory
    (scipy's DOP853 at 1e-13 from the exact engine's warm-up, sampled at 20 kHz): the
    gap ``x_b - x_r - r`` open in contact or closed in flight (a crossing the step-end
    sign test missed)."""
    from bbstudy.engines.fast import release_states
    from bbstudy.engines.ode import simulate_matsuoka

    mp, impact = case_of(cfg, row.ball_mass, row.stiffness, row.target_height)
    Y, _, _ = release_states(mp, impact, [row.x_b0], [row.v_b0], "exact")
    run, _ = simulate_matsuoka(
        mp,
        impact,
        row.x_b0,
        row.v_b0,
        int(cfg["success"]["bounces"]),
        rtol=1e-13,
        atol=1e-13,
        states=Y[0, 2:],
        sample_rate=20000,
    )
    tr = run.trajectory
    gap = np.asarray(tr["x_b"]) - np.asarray(tr["x_r"]) - impact.ball_radius
    contact = np.asarray(tr["in_contact"], bool)
    return float(max(np.max(gap[contact], initial=0.0), np.max(-gap[~contact], initial=0.0)))


def explain_saved(folder):
    """Classify the saved differing runs the nudge does not show sensitive (``--explain``)."""
    cfg = load_config(overrides=["matsuoka.engine=exact"])
    runs = pd.read_parquet(folder / "runs.parquet")
    rows = runs[runs.verdict_differs & (runs.sensitive != True)].reset_index(drop=True)  # noqa: E712
    verdicts = explain(cfg, rows)
    table = pd.concat([rows, verdicts], axis=1)
    same_half = table.exact_half_step == table.outcome_exact
    by_warmup = same_half & (table.exact_from_fast_warmup == table.outcome_fast)
    by_tolerance = (
        same_half
        & ~by_warmup
        & ((table["fast_1e-13"] == table.outcome_exact) | (table["fast_3e-14"] == table.outcome_exact))
    )
    table["explained_by"] = np.select(
        [~same_half, by_warmup, by_tolerance], ["exact_step", "warmup_state", "dop853_tolerance"], "unexplained"
    )
    # the rest: does scipy's DOP853 (the reference, from the exact engine's warm-up) miss a
    # crossing of the contact's gap within one step (a ball in contact while the gap is
    # open, or in flight while it is closed)?
    rest = table.index[table.explained_by == "unexplained"]
    table.loc[rest, "reference_missed_gap"] = [missed_crossing(cfg, table.loc[i]) for i in rest]
    table.loc[rest[table.loc[rest, "reference_missed_gap"] > GAP_MISS].tolist(), "explained_by"] = (
        "dop853_missed_crossing"
    )
    print(f"{len(table)} differing runs not shown sensitive by the nudge:")
    print(table.explained_by.value_counts().to_string())
    table.to_parquet(folder / "explained.parquet")
    return table


def main():
    if args.explain:
        explain_saved(Path(args.out))
        return
    base = load_config()
    masses = linear_grid(base["matsuoka"]["stability_region"]["ball_mass"])
    if args.masses:
        masses = masses[: args.masses]
    results = {}
    for engine in ("exact", "fast"):
        cfg = load_config(overrides=[f"matsuoka.engine={engine}"])
        region, highest, made, seconds = recorded_region(cfg, masses)
        runs, apex = run_table(cfg, made)
        results[engine] = (cfg, region, highest, runs, apex)
        print(f"{engine}: {len(runs)} runs in {seconds:.0f} s", flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cfg_x, region_x, highest_x, runs_x, apex_x = results["exact"]
    _, region_f, highest_f, runs_f, apex_f = results["fast"]

    # cells
    cell = ["ball_mass", "stiffness_level", "replicate", "target_height"]
    cells = region_x[[*cell, "starts", "successes"]].merge(
        region_f[[*cell, "starts", "successes"]], on=cell, how="outer", suffixes=("_exact", "_fast"), indicator=True
    )
    both = cells[cells._merge == "both"]
    differ = both[both.successes_exact != both.successes_fast]
    print(
        f"cells: {len(cells)} ({(cells._merge != 'both').sum()} made by one engine only); "
        f"success counts differ in {len(differ)} of {len(both)}"
    )
    # highest heights
    key = ["ball_mass", "stiffness_level", "replicate"]
    hx = highest_x[highest_x.definition == "paper"].set_index(key).highest_height
    hf = highest_f[highest_f.definition == "paper"].set_index(key).highest_height
    hd = (hx - hf).dropna()
    print(
        f"highest height (paper), per (mass, level, replicate): {int((hd != 0).sum())} of {hd.size} differ; "
        f"largest |difference| {np.abs(hd).max():.3f} m; mean exact {hx.mean():.4f} m, fast {hf.mean():.4f} m"
    )
    # runs
    rk = ["ball_mass", "stiffness", "target_height", "x_b0", "v_b0"]
    runs_x["row_exact"] = np.arange(len(runs_x))
    runs_f["row_fast"] = np.arange(len(runs_f))
    joined = runs_x.merge(runs_f, on=rk, suffixes=("_exact", "_fast"))
    ax, af = apex_x[joined.row_exact.to_numpy()], apex_f[joined.row_fast.to_numpy()]
    finite = np.isfinite(ax) & np.isfinite(af)
    joined["apex_difference"] = np.where(finite, np.abs(ax - af), 0.0).max(axis=1)
    joined["verdict_differs"] = joined.outcome_exact != joined.outcome_fast
    n_diff = int(joined.verdict_differs.sum())
    print(f"runs made by both engines: {len(joined)}; verdicts differ in {n_diff}")
    q = np.quantile(joined.apex_difference[~joined.verdict_differs], [0.5, 0.9, 0.99, 1.0])
    print(
        f"largest apex difference per agreeing run: median {q[0]:.2e}, 90% {q[1]:.2e}, 99% {q[2]:.2e}, max {q[3]:.2e} m"
    )
    won = ~joined.verdict_differs & (joined.outcome_exact == "success")
    q = np.quantile(joined.apex_difference[won], [0.5, 0.9, 0.99, 1.0])
    print(
        f"the same over the {int(won.sum())} runs both engines see succeed: median {q[0]:.2e}, "
        f"90% {q[1]:.2e}, 99% {q[2]:.2e}, max {q[3]:.2e} m"
    )
    # sensitivity of the differing runs, and of a sample of agreeing ones (the base rate)
    rng = np.random.default_rng(0)
    agree = np.flatnonzero(~joined.verdict_differs.to_numpy())
    sample = rng.choice(agree, size=min(args.sample, agree.size), replace=False)
    test = np.concatenate([np.flatnonzero(joined.verdict_differs.to_numpy()), sample])
    rows = runs_x.iloc[joined.row_exact.to_numpy()[test]].reset_index(drop=True)
    sens, shift = sensitivity(cfg_x, rows, apex_x[joined.row_exact.to_numpy()[test]])
    joined["sensitive"] = pd.NA
    joined.loc[joined.index[test], "sensitive"] = sens
    joined.loc[joined.index[test], "nudge_apex_shift"] = shift
    print(
        f"differing runs sensitive (x_b0 +-{NUDGE:g} m moves the verdict or an apex > {APEX_SHIFT:g} m): "
        f"{int(sens[:n_diff].sum())} of {n_diff}; of {sample.size} sampled agreeing runs: {int(sens[n_diff:].sum())}"
    )
    # the claims that read Fig. 7's table (C8, C9), against the same simplified region
    from bbstudy.claims.evaluate import evaluate_claims

    simplified = mc.stability_region(cfg_x, masses)[1]  # Fig. 8's grid of masses is Fig. 7's
    claims = []
    for engine, highest in (("exact", highest_x), ("fast", highest_f)):
        rows = evaluate_claims({"matsuoka_highest": highest, "stability_highest": simplified}, cfg_x)
        claims.append(rows[rows.claim.isin(["C8", "C9"])].assign(engine=engine))
    claims = pd.concat(claims, ignore_index=True)
    print(claims[["engine", "claim", "metric", "value", "interval_low", "interval_high", "verdict"]].to_string())
    claims.astype(str).to_parquet(out / "claims.parquet")
    cells.drop(columns="_merge").to_parquet(out / "cells.parquet")
    pd.DataFrame({"exact": hx, "fast": hf}).reset_index().to_parquet(out / "highest.parquet")
    joined.drop(columns=["row_exact", "row_fast"]).to_parquet(out / "runs.parquet")
    region_x.to_parquet(out / "region_exact.parquet")
    region_f.to_parquet(out / "region_fast.parquet")
    highest_x.to_parquet(out / "highest_exact.parquet")
    highest_f.to_parquet(out / "highest_fast.parquet")
    print(f"written to {out}/", file=sys.stderr)


if __name__ == "__main__":
    main()
