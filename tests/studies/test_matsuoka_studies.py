"""Studies of the Matsuoka closed loop (MODEL.md 8): its stability region, Floquet
multipliers, MCAP log and calibration."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from bbstudy.analysis.success import judge
from bbstudy.config import load_config
from bbstudy.model.matsuoka import params_from_config


def _cfg():
    return load_config()


# ------------------------------------------------------------- stability region


@pytest.mark.numba
def test_matsuoka_stability_region_does_not_depend_on_the_shards():
    from bbstudy.studies.montecarlo import matsuoka_stability_region as stability_region

    cfg = _cfg()
    cfg["matsuoka"]["stability_region"]["target_height"] = {"start": 0.3, "stop": 0.9, "num": 3}
    cfg["matsuoka"]["start"]["count"] = 3
    cfg["uncertainty"]["replicates"] = 2
    masses = [0.02, 0.05, 0.1]
    whole, high = stability_region(cfg, masses)
    parts = [stability_region(cfg, [m])[0] for m in masses]
    split = pd.concat(parts, ignore_index=True)
    pd.testing.assert_frame_equal(whole.reset_index(drop=True), split)  # same bytes in any split, twice
    # masses x levels x definitions x replicates
    assert set(high.stiffness_level) == {"low", "high"} and len(high) == 3 * 2 * 2 * 2
    assert (whole.starts == 3).all() and sorted(whole.replicate.unique()) == [0, 1]
    # replicate 0 is the one-replicate run (its seed is the one before replicates existed)
    cfg1 = {**cfg, "uncertainty": {**cfg["uncertainty"], "replicates": 1}}
    one, _ = stability_region(cfg1, [0.05])
    mine = whole[(whole.ball_mass == 0.05) & (whole.replicate == 0)].reset_index(drop=True)
    pd.testing.assert_frame_equal(mine, one.reset_index(drop=True))


@pytest.mark.numba
def test_first_success_per_cell_gives_the_full_sweeps_highest_heights(first_success_matches):
    """``first_success`` (the readings' search, bbstudy.stages.readings): each cell's
    starts run until one succeeds; the full sweep's highest heights (both definitions, in
    the grid and above it), for fewer runs (tests/studies/conftest.py)."""
    from bbstudy.studies.montecarlo import matsuoka_stability_region as stability_region

    cfg = _cfg()
    section = cfg["matsuoka"]["stability_region"]
    section["target_height"] = {"start": 0.3, "stop": 1.5, "num": 5}
    section["extension"] = {"ceiling": 3.0, "step": 0.5}
    cfg["matsuoka"]["start"]["count"] = 5
    cfg["uncertainty"]["replicates"] = 2
    masses = [0.05, 0.2]
    both = first_success_matches(*stability_region(cfg, masses), *stability_region(cfg, masses, first_success=True))
    assert (both.target_height > 1.5).any()  # heights above the grid


@pytest.mark.numba
def test_matsuoka_region_is_the_same_with_and_without_the_early_stop():
    """matsuoka.stability_region.stop_settled (the certified stop) changes no row of the
    tables (nor, benchmarks/early_stop.py, any verdict of the whole default grid)."""
    from bbstudy.studies.montecarlo import matsuoka_stability_region as stability_region

    cfg = _cfg()
    section = cfg["matsuoka"]["stability_region"]
    section["target_height"] = {"start": 0.3, "stop": 1.5, "num": 3}
    section["extension"] = {"ceiling": 2.5, "step": 0.5}
    cfg["matsuoka"]["start"]["count"] = 4
    cfg["uncertainty"]["replicates"] = 1
    assert not section["stop_settled"]
    full = stability_region(cfg, [0.05, 0.2])
    section["stop_settled"] = True
    early = stability_region(cfg, [0.05, 0.2])
    assert early[0].successes.sum() > 0
    for a, b in zip(early, full, strict=True):
        pd.testing.assert_frame_equal(a, b)


def test_matsuoka_replicates_draw_their_own_releases():
    from bbstudy.config import derived_seed
    from bbstudy.studies.grids import random_releases

    cfg = _cfg()
    r0, r1 = (random_releases(cfg, "matsuoka_starts", 0.05, 10, r) for r in (0, 1))
    assert not np.array_equal(r0[0], r1[0]) and not np.array_equal(r0[1], r1[1])
    s = cfg["matsuoka"]["start"]
    rng = np.random.default_rng(derived_seed(cfg, "matsuoka_starts", 0.05))
    np.testing.assert_array_equal(r0[0], s["ball_height"] + rng.uniform(-s["height_spread"], s["height_spread"], 10))


# ---------------------------------------------------------------------- Floquet


@pytest.mark.numba
def test_floquet_multipliers_inside_unit_circle_where_the_simulation_succeeds():
    from bbstudy.analysis.floquet import floquet_analysis
    from bbstudy.engines.fast import run_starts

    cfg = _cfg()
    fq, start = cfg["matsuoka"]["floquet"], cfg["matsuoka"]["start"]
    mp, impact = params_from_config(cfg)
    runs = run_starts(mp, impact, [start["ball_height"]], [start["ball_velocity"]], cfg["success"]["bounces"])
    succ = cfg["success"]
    outcome, _ = judge(runs.apex, runs.status, cfg["control"]["target_height"], succ["judged"], succ["tolerance"])
    assert outcome[0] == "success"
    r = floquet_analysis(
        mp, impact, start["ball_height"], start["ball_velocity"], fq["fd_step"], fq["newton_tol"], fq["warmup_bounces"]
    )
    assert r["found"], r["reason"]
    assert r["residual"] <= 1e-9
    assert np.all(np.abs(r["multipliers"]) < 1.0)
    # the periodic orbit's apex is the target (the amplitude law's fixed point)
    assert abs(r["z"][0] - cfg["control"]["target_height"]) < 1e-9
    # the FD step is resolved: halving it moves the multipliers by far less than their
    # distance to the unit circle, so the verdict does not depend on the step
    assert r["step_difference"] < 0.1 * (1.0 - r["spectral_radius"])


def test_floquet_against_monte_carlo_takes_the_nearest_grid_point():
    from bbstudy.studies.region_summaries import floquet_against_monte_carlo

    summary = pd.DataFrame(
        {
            "stiffness_level": ["low", "low", "high"],
            "stiffness": [25.0, 25.0, 1025.0],
            "ball_mass": [0.05] * 3,
            "target_height": [0.5, 2.0, 0.5],
            "found": [True, True, False],
            "stable": [True, True, False],
            "spectral_radius": [0.9, 0.95, np.nan],
        }
    )
    region = pd.DataFrame(
        {
            "ball_mass": [0.04, 0.04, 0.07, 0.04, 0.04],
            "stiffness_level": ["low", "low", "low", "high", "high"],
            "target_height": [0.5, 2.1, 0.5, 0.5, 2.1],
            "successes": [3, 0, 0, 2, 0],
            "starts": [3, 3, 3, 3, 3],
        }
    )
    out = floquet_against_monte_carlo(summary, region)
    assert list(out.mc_ball_mass) == [0.04] * 3
    assert list(out.mc_target_height) == [0.5, 2.1, 0.5]
    # stable orbit and success; stable orbit but no start succeeds; no orbit but success
    assert list(out.mc_success) == [True, False, True]
    assert list(out.agree) == [True, False, False]


def test_floquet_against_monte_carlo_pools_the_replicates():
    from bbstudy.studies.region_summaries import floquet_against_monte_carlo

    summary = pd.DataFrame(
        {
            "stiffness_level": ["low"],
            "stiffness": [25.0],
            "ball_mass": [0.05],
            "target_height": [0.5],
            "found": [True],
            "stable": [True],
            "spectral_radius": [0.9],
        }
    )
    # replicate 0 fails, replicate 1 succeeds once: the point succeeds, over 6 starts
    region = pd.DataFrame(
        {
            "ball_mass": [0.05, 0.05],
            "stiffness_level": ["low", "low"],
            "replicate": [0, 1],
            "target_height": [0.5, 0.5],
            "successes": [0, 1],
            "starts": [3, 3],
        }
    )
    out = floquet_against_monte_carlo(summary, region).iloc[0]
    assert (out.mc_successes, out.mc_starts, bool(out.mc_success), bool(out.agree)) == (1, 6, True, True)


# -------------------------------------------------------------------------- MCAP


def test_mcap_log_has_cpg_channel(tmp_path):
    from bbstudy.io.mcap_log import read_mcap_summary, write_trajectories_mcap
    from bbstudy.studies.experiments import matsuoka_runs

    cfg = _cfg()
    table, traj = matsuoka_runs(cfg, bounces=3, levels={"low": cfg["study"]["stiffness_low"]}, log=True)
    assert len(traj) == 1 and len(table) == 3
    cpg = traj[0]["cpg"]
    for key in ("u1", "u2", "v1", "v2", "zeta", "tonic", "tau", "period"):
        assert np.isfinite(cpg[key]).all(), key
    np.testing.assert_allclose(cpg["zeta"], np.maximum(cpg["u1"], 0) - np.maximum(cpg["u2"], 0))
    path = tmp_path / "m.mcap"
    write_trajectories_mcap(path, traj, cfg)
    topics = read_mcap_summary(path)["message_counts"]
    assert topics[f"/{traj[0]['run_id']}/cpg"] == len(traj[0]["t"])


# ------------------------------------------------------------------ calibration


def _small_calibration_cfg(**space):
    cfg = _cfg()
    cal = cfg["matsuoka"]["calibration"]
    cal.update(trials=3, startup_trials=2, target_heights=[0.5], starts=2)
    if space:
        cal["search_space"] = space
    return cfg


@pytest.mark.numba
def test_calibration_is_seeded_and_reports_before_and_after():
    from bbstudy.studies.calibration import calibrate

    space = {"law_gain": {"low": 0.1, "high": 0.4}, "tonic_input": {"low": 0.5, "high": 0.9}}
    cfg = _small_calibration_cfg(**space)
    best, report, trials = calibrate(cfg)
    best2, report2, trials2 = calibrate(cfg)
    assert best == best2  # same config and seed, same search
    drop = ["datetime_start", "datetime_complete", "duration"]
    pd.testing.assert_frame_equal(
        trials.drop(columns=drop, errors="ignore"), trials2.drop(columns=drop, errors="ignore")
    )
    pd.testing.assert_frame_equal(report, report2)
    assert len(trials) == 3 and set(best) == set(space)
    for k, b in space.items():
        assert b["low"] <= best[k] <= b["high"]
    # the first trial is the uncalibrated start (the report's "before")
    first = trials.iloc[0]
    assert first["params_law_gain"] == cfg["matsuoka"]["calibration"]["initial"]["law_gain"]
    assert list(report.target_height) == [0.5] and (report.starts == 2).all()
    for col in ("success_rate_before", "success_rate_after"):
        assert report[col].between(0, 1).all()
    # another seed, another search
    cfg["seed"] += 1
    assert calibrate(cfg)[0] != best


@pytest.mark.numba
def test_a_cpg_that_cannot_oscillate_fails_its_trial_not_the_study():
    from bbstudy.studies.calibration import calibrate

    # a search range that reaches outside the oscillation condition (w = 2.5 needs
    # tau'/tau > 2/3): the start, clipped to 0.7, oscillates; searched values below fail
    # (bbstudy.model.matsuoka refuses them: tests/model/test_matsuoka.py)
    cfg = _small_calibration_cfg(tau_ratio={"low": 0.2, "high": 0.7})
    best, _, trials = calibrate(cfg)
    failed = trials[trials.state == "FAIL"]
    assert len(failed) >= 1 and (trials.state == "COMPLETE").sum() >= 1
    assert failed.user_attrs_failure_reason.str.contains("does not oscillate").all()
    assert best["tau_ratio"] > 2 / 3


@pytest.mark.numba
def test_the_check_measures_the_adopted_values_as_the_search_did():
    from bbstudy.config import merge_config
    from bbstudy.studies.calibration import calibrate, calibrated_fragment, check_calibration

    cfg = _small_calibration_cfg(law_gain={"low": 0.1, "high": 0.4}, tonic_input={"low": 0.5, "high": 0.9})
    cfg["matsuoka"]["calibration"]["starts"] = 4
    stale = check_calibration(cfg)  # the small config's heights are not the calibrated ones
    assert not stale.physics_current.any() and (stale.calibrated_for == "a80be164cf16").all()
    best, report, _ = calibrate(cfg)
    adopted = merge_config(cfg, calibrated_fragment(best, cfg))
    check = check_calibration(adopted)
    assert check.physics_current.all() and (check.fingerprint == check.calibrated_for).all()
    # one pass over the same starts gives the search's numbers for the values it chose
    # and for the prototype it started from
    for mine, search in (
        ("success_rate_configured", "success_rate_after"),
        ("validation_success_rate_configured", "validation_success_rate_after"),
        ("success_rate_prototype", "success_rate_before"),
        ("validation_success_rate_prototype", "validation_success_rate_before"),
    ):
        np.testing.assert_array_equal(check[mine], report[search], err_msg=mine)
    # the prototype columns do not depend on the values in force
    np.testing.assert_array_equal(check.success_rate_prototype, stale.success_rate_prototype)


@pytest.mark.numba
@pytest.mark.slow
def test_the_default_search_keeps_the_configured_values():
    """The default search (80 trials, ~20 s) on the config's engine, against config.yaml's
    values: they succeed at 0.975 (validation 0.900) where the search's best succeeds at
    0.950 (0.825), inside their Wilson intervals, so the decision is to keep them, and
    their fingerprint is this physics'. A change of the engine or model that moves either
    fails here: rerun `make calibrate` and decide (config.yaml records the decision)."""
    from bbstudy.config.calibration import calibration_current
    from bbstudy.studies.calibration import calibrate

    cfg = _cfg()
    assert calibration_current(cfg)
    _, report, _ = calibrate(cfg)
    w = report.starts

    def rate(column):
        return (report[column] * w).sum() / w.sum()

    assert rate("success_rate_configured") == pytest.approx(0.975)
    assert rate("validation_success_rate_configured") == pytest.approx(0.9)
    assert rate("success_rate_after") == pytest.approx(0.95)
    assert rate("validation_success_rate_after") == pytest.approx(0.825)
    assert (report.decision == "keep").all()


def _decision_report(configured, after, validation_configured=None, validation_after=None, starts=40):
    """A one-height calibration report with these success counts out of ``starts``."""
    return pd.DataFrame(
        {
            "target_height": [0.5],
            "starts": [starts],
            "success_rate_configured": [configured / starts],
            "success_rate_after": [after / starts],
            "validation_success_rate_configured": [(validation_configured or configured) / starts],
            "validation_success_rate_after": [(validation_after or after) / starts],
        }
    )


@pytest.mark.parametrize(
    ("counts", "decision"),
    [
        ((30, 31), "keep"),  # one start more: chance
        ((30, 38), "adopt"),  # 0.95 above the interval of 30/40 ([0.60, 0.86])
        ((38, 30), "keep"),  # worse beyond chance: never adopted
        ((30, 38, 30, 20), "keep"),  # better on training, worse on validation
        ((30, 31, 30, 38), "adopt"),  # better beyond chance on validation, the same on training
    ],
)
def test_the_calibration_adopts_only_what_is_better_beyond_chance(counts, decision):
    from bbstudy.studies.calibration import calibration_decision

    assert calibration_decision(_decision_report(*counts)) == decision


@pytest.mark.numba
@pytest.mark.parametrize("engine", ["exact", "fast"])
def test_the_monte_carlo_runs_on_the_configured_engine(engine, monkeypatch):
    """``matsuoka.engine`` picks the engine of a batch and of its warm-up; both give the
    nominal releases the same statuses and apexes within 1e-6 m (these runs are not
    sensitive: the default ball at h_p = 0.5 m)."""
    from bbstudy.engines.fast import loop
    from bbstudy.studies.calibration import batch_runs

    cfg = load_config(overrides=[f"matsuoka.engine={engine}"])
    mp, impact = params_from_config(cfg)
    x0, v0 = np.array([0.5, 0.45, 0.55]), np.array([0.0, 0.2, -0.2])
    warmed = []
    warm = loop.warmup_states
    monkeypatch.setattr(loop, "warmup_states", lambda *a: warmed.append(a[-1]) or warm(*a))
    loop._warm.cache_clear()
    runs, _ = batch_runs(cfg, [(mp, impact, x0, v0)], n_bounces=20)
    assert warmed == [engine]
    assert hasattr(runs, "stats") == (engine == "exact")  # the exact engine's work counters
    other = load_config(overrides=[f"matsuoka.engine={'fast' if engine == 'exact' else 'exact'}"])
    loop._warm.cache_clear()
    ref, _ = batch_runs(other, [(mp, impact, x0, v0)], n_bounces=20)
    np.testing.assert_array_equal(runs.status, ref.status)
    np.testing.assert_allclose(runs.apex, ref.apex, rtol=0, atol=1e-6)
