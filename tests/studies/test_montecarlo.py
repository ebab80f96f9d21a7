"""Perturbations and Monte Carlo stability regions (MODEL.md 7)."""

import numpy as np
import pytest

from bbstudy.analysis.fixed_point import solve_fixed_points
from bbstudy.analysis.success import OUTCOMES, judge
from bbstudy.config import merge_config, validate_config
from bbstudy.engines.map import simulate_map, start_state
from bbstudy.model import status as st
from bbstudy.model.parameters import control_parameters, impact_parameters
from bbstudy.studies.grids import linear_grid
from bbstudy.studies.montecarlo import stability_region, theory_against_simulation, theory_grid
from bbstudy.studies.perturbation import limit_cases, perturbation_schedule


@pytest.fixture(scope="module")
def small_config(default_config):
    return validate_config(
        merge_config(
            default_config,
            {
                "starts": {"count": 6},
                "uncertainty": {"replicates": 2},
                "stability_region": {
                    "ball_mass": {"start": 0.01, "stop": 0.2, "num": 8},
                    "target_height": {"start": 0.2, "stop": 1.0, "num": 5},
                },
                "perturbation": {
                    "gains": [0.1, 0.2],
                    "target_heights": [0.5],
                    "ball_mass": {"start": 0.02, "stop": 0.2, "num": 4},
                },
            },
        )
    )


def test_zero_perturbation_leaves_trajectories_identical(default_config):
    c = control_parameters(default_config)
    A, xb, vb, xr = start_state(np.full(5, 0.05), np.linspace(0.0, 0.4, 5), np.full(5, 3.0), 0.02)
    plain = simulate_map(A, xb, vb, xr, 60, impact_parameters(default_config), c)
    sched = perturbation_schedule(default_config, 25.0, 0.05, 1.0, 25)
    zero = simulate_map(A, xb, vb, xr, 60, sched(0), c, schedule=sched)
    for name in ("amplitude", "apex", "x_b", "v_b", "x_r", "status"):
        assert np.array_equal(getattr(plain, name), getattr(zero, name), equal_nan=True), name


def test_perturbation_changes_only_the_bounces_after_it(default_config):
    c = control_parameters(default_config)
    A, xb, vb, xr = start_state([0.05], [0.2], [3.0], 0.02)
    plain = simulate_map(A, xb, vb, xr, 40, impact_parameters(default_config), c)
    sched = perturbation_schedule(default_config, 25.0, 0.05, 1.25, 25)
    pert = simulate_map(A, xb, vb, xr, 40, sched(0), c, schedule=sched)
    # rows 0..24 are the end of contacts 0..24: identical; contact 25 is the first heavy one
    assert np.array_equal(plain.apex[0, :25], pert.apex[0, :25])
    assert np.abs(plain.apex[0, 25:] - pert.apex[0, 25:]).min() > 0
    # k_b and c_b follow the mass (MODEL.md 2)
    heavy = sched(30)
    assert heavy.ball_mass == pytest.approx(0.0625)
    ref = impact_parameters(default_config, ball_mass=0.0625)
    assert heavy.ball_stiffness == ref.ball_stiffness and heavy.ball_damping == ref.ball_damping


def test_judge_reports_reasons(default_config):
    apex = np.array([[0.5] * 20, [0.5] * 19 + [0.53], [np.nan] * 20])
    status = np.array([[0] * 20, [0] * 20, [0] * 5 + [st.PHASE] * 15])
    outcome, worst = judge(apex, status, 0.5, 10, 0.02)
    assert list(outcome) == ["success", "off_target", "phase"]
    assert worst[1] == pytest.approx(0.03)


def test_judge_takes_a_settled_run_as_a_success():
    """A run stopped early (its later apexes NaN, their status OK) with a bound within the
    tolerance succeeds, its worst error the larger of the bound and the judged errors
    before the stop; without the bound the same row is off target (NaN apexes)."""
    apex = np.array([[0.5] * 15 + [np.nan] * 5, [0.5] * 20])
    apex[0, 12:15] = 0.51  # judged bounces 10..19: 10-14 simulated, 15-19 not
    status = np.zeros((2, 20), dtype=int)
    settled = np.array([0.015, np.nan])
    outcome, worst = judge(apex, status, 0.5, 10, 0.02, settled)
    assert list(outcome) == ["success", "success"]
    assert worst[0] == pytest.approx(0.015) and worst[1] == 0.0
    settled[0] = 0.005
    assert judge(apex, status, 0.5, 10, 0.02, settled)[1][0] == pytest.approx(0.01)  # a judged error before
    assert judge(apex, status, 0.5, 10, 0.02)[0][0] == "off_target"


@pytest.mark.numba  # the Fig. 8 sweep runs on the compiled map
def test_region_is_the_same_in_one_shard_or_four(small_config):
    masses = linear_grid(small_config["stability_region"]["ball_mass"])
    whole, hi_whole = stability_region(small_config, masses)
    parts = [stability_region(small_config, masses[i::4])[0] for i in range(4)]
    import pandas as pd

    keys = ["ball_mass", "stiffness_level", "replicate", "target_height"]
    merged = pd.concat(parts).sort_values(keys).reset_index(drop=True)
    whole = whole.sort_values(keys).reset_index(drop=True)
    pd.testing.assert_frame_equal(whole, merged)
    assert set(hi_whole.stiffness_level) == {"low", "high", "restitution"}


@pytest.mark.numba  # the Fig. 8 sweep runs on the compiled map
def test_failed_starts_are_counted_with_their_reason_and_do_not_stop_the_sweep(small_config):
    cfg = merge_config(small_config, {"starts": {"phase_spread": 1.5, "count": 10}})
    region, _ = stability_region(cfg, [0.05])
    counts = region[[f"n_{o}" for o in OUTCOMES]]
    assert (counts.sum(axis=1) == region.starts).all()
    assert (region.starts == 10).all()
    failed = counts.drop(columns="n_success").to_numpy().sum()
    assert failed > 0  # wide phase spread: some starts fail ...
    assert region.success.any()  # ... and the sweep still goes on and finds successes


def test_start_at_a_stable_fixed_point_succeeds(default_config):
    p, c = impact_parameters(default_config), control_parameters(default_config)
    fp = solve_fixed_points(p, c)
    # the premise: a fixed point stable with a margin
    from bbstudy.analysis.eigen import analyse, reduced_jacobian_fd

    assert fp.converged[0]
    assert analyse(reduced_jacobian_fd(fp.state, p, c))["spectral_radius"][0] < 0.9
    A, phi, _dt, V = fp.state[0]
    A0, xb, vb, xr = start_state([A], [phi], [V], p.ball_radius)
    run = simulate_map(A0, xb, vb, xr, 60, p, c)
    outcome, worst = judge(run.apex, run.status, c.target_height, 10, 0.02)
    # The full map's ball leaves ~1.4 mm compressed (fixed T_c), not at its radius as the
    # reduced map assumes, so the first apexes dip; the amplitude law's integral action
    # brings the apex back onto the target.
    assert outcome[0] == "success" and worst[0] < 1e-6


@pytest.mark.numba  # the Fig. 8 sweep runs on the compiled map
def test_theory_against_simulation_on_the_same_grid(small_config, symbolic_map):
    masses = linear_grid(small_config["stability_region"]["ball_mass"])
    region, _ = stability_region(small_config, masses)
    theory = theory_grid(small_config, symbolic_map.jacobian)
    table = theory_against_simulation(small_config, region, theory)
    assert len(table) == 2 * len(masses) * small_config["stability_region"]["target_height"]["num"]
    assert table.agreement.notna().all()
    stable_ok = table[(table.spectral_radius < 0.9) & table.converged]
    assert len(stable_ok) > 0
    # the heights above the grid have no fixed point computed: left out, never an error
    assert region.target_height.max() > small_config["stability_region"]["target_height"]["stop"]
    # a grid point missing from the theory grid is an error, not a dropped row
    with pytest.raises(ValueError, match="no fixed point"):
        theory_against_simulation(small_config, region, theory.iloc[1:])


def test_limit_case_search_classifies_every_grid_point(small_config):
    cases = limit_cases(small_config)
    per = small_config["perturbation"]
    assert len(cases) == len(per["gains"]) * len(per["target_heights"]) * per["ball_mass"]["num"] * 2  # replicates
    assert set(cases.case) <= {"high_returns_low_diverges", "low_returns_high_diverges", "both_return", "both_fail"}
    assert cases.closeness.notna().all()


# ------------------------------------------------------------ replicates (issue 14)


def test_replicates_draw_different_starts_and_replicate_0_keeps_the_old_seed(small_config):
    from bbstudy.config import derived_seed
    from bbstudy.studies.grids import random_phases, replicate_seed

    phases = [random_phases(small_config, 0.05, r) for r in range(3)]
    assert not np.array_equal(phases[0], phases[1]) and not np.array_equal(phases[1], phases[2])
    # replicate 0: the seed of the pipeline before replicates, so its rows are unchanged
    assert replicate_seed(small_config, "starts", 0.05, 0) == derived_seed(small_config, "starts", 0.05)
    s = small_config["starts"]
    rng = np.random.default_rng(derived_seed(small_config, "starts", 0.05))
    np.testing.assert_array_equal(
        phases[0], s["phase"] + rng.uniform(-s["phase_spread"], s["phase_spread"], s["count"])
    )


@pytest.mark.numba  # the Fig. 8 sweep runs on the compiled map
def test_replicate_0_of_a_batch_equals_a_one_replicate_run(small_config):
    import pandas as pd

    one = merge_config(small_config, {"uncertainty": {"replicates": 1}})
    region1, _ = stability_region(one, [0.05, 0.1])
    region2, highest2 = stability_region(small_config, [0.05, 0.1])
    assert sorted(region2.replicate.unique()) == [0, 1]
    first = region2[region2.replicate == 0].reset_index(drop=True)
    pd.testing.assert_frame_equal(first, region1.reset_index(drop=True))
    # the batch runs each replicate's own starts
    from bbstudy.studies.montecarlo import _replicate_phases

    phi, rep = _replicate_phases(small_config, 0.05)
    assert not np.array_equal(phi[rep == 0], phi[rep == 1])
    assert set(highest2.definition) == {"paper", "robust"}
    assert len(highest2) == 2 * 3 * 2 * 2  # masses x levels x definitions x replicates


@pytest.mark.numba  # the Fig. 8 sweep runs on the compiled map
def test_region_tables_are_the_same_bytes_twice(small_config, tmp_path):
    from bbstudy.io.tables import write_table

    paths = []
    for i in range(2):
        region, highest = stability_region(small_config, [0.05])
        for name, table in (("region", region), ("highest", highest)):
            path = tmp_path / f"{name}{i}.parquet"
            write_table(table, path, small_config, seed=small_config["seed"])
            paths.append(path)
    assert paths[0].read_bytes() == paths[2].read_bytes()
    assert paths[1].read_bytes() == paths[3].read_bytes()


def _hand_region(success_by_height, heights=(0.2, 0.4, 0.6, 0.8)):
    """One mass, one level, one replicate per row of ``success_by_height``."""
    import pandas as pd

    rows = []
    for r, oks in enumerate(success_by_height):
        for h, ok in zip(heights, oks, strict=True):
            rows.append(
                {
                    "ball_mass": 0.05,
                    "stiffness_level": "low",
                    "stiffness": 25.0,
                    "replicate": r,
                    "target_height": h,
                    "starts": 4,
                    "successes": 2 * ok,
                    "success": bool(ok),
                }
            )
    return pd.DataFrame(rows)


def test_robust_and_paper_highest_heights_and_censoring_on_a_hand_made_region():
    from bbstudy.studies.region_summaries import highest_heights

    region = _hand_region(
        [
            [1, 1, 0, 1],  # isolated success at the top: paper 0.8 (censored), robust 0.4
            [1, 1, 1, 1],  # whole grid: both censored at 0.8
            [0, 1, 1, 0],  # lowest height fails: the band starts at the first success
            [0, 0, 0, 0],  # nothing
            [0, 1, 0, 1],  # band of one height, isolated success at the top
        ]
    )
    h = highest_heights(region).set_index(["definition", "replicate"])
    expect = {
        ("paper", 0): (0.8, True, 3),
        ("robust", 0): (0.4, False, 2),
        ("paper", 1): (0.8, True, 4),
        ("robust", 1): (0.8, True, 4),
        ("paper", 2): (0.6, False, 2),
        ("robust", 2): (0.6, False, 2),
        ("paper", 3): (np.nan, False, 0),
        ("robust", 3): (np.nan, False, 0),
        ("paper", 4): (0.8, True, 2),
        ("robust", 4): (0.4, False, 1),
    }
    for key, (height, censored, n) in expect.items():
        row = h.loc[key]
        assert (np.isnan(height) and np.isnan(row.highest_height)) or row.highest_height == height, key
        assert row.censored == censored and row.heights_succeeded == n, key
    assert (h.heights_tried == 4).all()


def test_success_fraction_pools_the_replicates_with_a_wilson_interval():
    from bbstudy.analysis.uncertainty import wilson_interval
    from bbstudy.studies.region_summaries import success_fractions

    table = success_fractions(_hand_region([[1, 1, 0, 1], [1, 0, 0, 0]]))
    assert list(table.starts) == [8] * 4 and list(table.successes) == [4, 2, 0, 2]
    np.testing.assert_allclose(table.success_fraction, [0.5, 0.25, 0.0, 0.25])
    low, high = wilson_interval([4, 2, 0, 2], [8] * 4)
    np.testing.assert_allclose(table.success_fraction_low, low)
    np.testing.assert_allclose(table.success_fraction_high, high)
    assert (table.replicates == 2).all()


def test_limit_cases_per_replicate_reproducible_and_replicate_0_nominal(small_config):
    import pandas as pd

    a, b = limit_cases(small_config), limit_cases(small_config)
    pd.testing.assert_frame_equal(a, b)
    r0, r1 = a[a.replicate == 0], a[a.replicate == 1]
    assert (r0.start_phase == small_config["starts"]["phase"]).all()
    assert r1.start_phase.nunique() == len(r1)  # one random start per grid point
    one = limit_cases(merge_config(small_config, {"uncertainty": {"replicates": 1}}))
    pd.testing.assert_frame_equal(r0.reset_index(drop=True), one.reset_index(drop=True))
    # strict flags imply the lenient ones
    assert (~a.returned_high | a.returned_high_lenient).all()
    assert (a.limit_case_lenient == (a.case == "high_returns_low_diverges")).all()
    assert (~a.limit_case_strict | (a.settled_high & a.settled_low)).all()


def test_strict_and_lenient_limit_case_flags_on_hand_made_runs():
    from bbstudy.studies.perturbation import error_grows, settled

    h, tol, impact, judged = 0.5, 0.02, 10, 4
    n = 20
    ok = np.zeros(n, np.int16)
    settled_then_back = np.full(n, h)
    settled_then_back[impact : impact + 3] = h + 0.1  # disturbed, then back
    never_settled = np.full(n, h + 0.05)  # off target from the start: lenient "diverged"
    growing = np.full(n, h)
    growing[impact:] = h + 0.01 * np.arange(1, n - impact + 1)  # error grows after the perturbation
    decaying_miss = np.full(n, h)
    decaying_miss[impact:] = h + np.linspace(0.2, 0.03, n - impact)  # misses, but the error shrinks
    lost = np.full(n, h)
    lost[15:] = np.nan
    lost_status = ok.copy()
    lost_status[15:] = st.DIVERGED
    apex = np.vstack([settled_then_back, never_settled, growing, decaying_miss, lost])
    status = np.vstack([ok, ok, ok, ok, lost_status])
    assert list(settled(apex, status, h, impact, judged, tol)) == [True, False, True, True, True]
    assert list(error_grows(apex, status, h, impact, judged, tol)) == [False, False, True, False, True]
    outcome, _ = judge(apex, status, h, judged, tol)
    # lenient: every non-success diverges, the never-settled and the decaying miss included
    assert list(outcome != "success") == [False, True, True, True, True]


# --------------------------------------------------- heights above the grid (issue 14)


def _threshold_simulator(limits, replicates=2, starts=2, calls=None):
    """A stand-in sweep: every start succeeds up to ``limits[level]`` [m], fails above."""

    def simulate(m, level, k, heights, reps=None):
        reps = np.arange(replicates) if reps is None else np.asarray(reps)
        if calls is not None:
            calls.append(np.asarray(heights, float).copy())
        hh = np.repeat(np.asarray(heights, float), reps.size * starts)
        rr = np.tile(np.repeat(reps, starts), len(heights))
        limit = np.asarray(limits[level], float)[rr] if np.ndim(limits[level]) else limits[level]
        return hh, rr, np.where(hh <= limit + 1e-12, "success", "off_target")

    return simulate


@pytest.mark.parametrize("chunk", [1, 3, 16])
def test_extension_scans_coarse_then_refines_and_never_keeps_heights_above_a_failure(chunk):
    from bbstudy.studies.montecarlo import region_tables

    grid = np.round(np.linspace(0.2, 1.0, 5), 12)  # spacing 0.2
    levels = [("low", 25.0), ("high", 1025.0)]
    simulate = _threshold_simulator({"low": 4.6, "high": 0.6})
    region, highest = region_tables([0.05], simulate, levels, grid, {"ceiling": 20.0, "step": 1.0}, chunk=chunk)
    low = np.unique(region[region.stiffness_level == "low"].target_height)
    # grid, coarse 2..5 (5 is the first failure), then 4.2, 4.4, 4.6, 4.8 between 4 and 5
    np.testing.assert_allclose(low, [0.2, 0.4, 0.6, 0.8, 1.0, 2.0, 3.0, 4.0, 4.2, 4.4, 4.6, 4.8, 5.0])
    # the region failing at its grid top is not extended
    assert np.unique(region[region.stiffness_level == "high"].target_height).size == 5
    top = highest[(highest.definition == "paper")].set_index(["stiffness_level", "replicate"])
    assert (top.loc["low"].highest_height == 4.6).all() and not top.loc["low"].censored.any()
    assert (top.loc["high"].highest_height == 0.6).all()


def test_each_replicate_searches_its_own_limit():
    from bbstudy.studies.montecarlo import region_tables

    grid = np.linspace(0.5, 3.0, 6)
    # replicate 0 fails at the grid top, replicate 1 reaches 7 m
    simulate = _threshold_simulator({"low": [2.0, 7.0]})
    region, highest = region_tables([0.05], simulate, [("low", 25.0)], grid, {"ceiling": 20.0, "step": 2.0})
    assert region[region.replicate == 0].target_height.max() == 3.0
    assert region[region.replicate == 1].target_height.max() == 9.0
    top = highest[highest.definition == "paper"].set_index("replicate").highest_height
    assert list(top) == [2.0, 7.0]


def test_extension_rows_do_not_depend_on_the_chunk():
    from bbstudy.studies.montecarlo import region_tables

    grid = np.linspace(0.5, 3.0, 6)
    args = ([0.05, 0.1], _threshold_simulator({"low": 17.3}), [("low", 25.0)], grid, {"ceiling": 40.0, "step": 2.0})
    one = region_tables(*args, chunk=1)
    many = region_tables(*args, chunk=7)
    for a, b in zip(one, many, strict=True):
        assert a.equals(b)


def test_a_region_reaching_the_ceiling_stays_censored_and_no_extension_without_one():
    from bbstudy.studies.montecarlo import region_tables

    grid = np.linspace(0.5, 3.0, 6)
    simulate = _threshold_simulator({"low": 100.0})
    _, capped = region_tables([0.05], simulate, [("low", 25.0)], grid, {"ceiling": 9.0, "step": 2.0})
    paper = capped[capped.definition == "paper"]
    assert (paper.highest_height == 9.0).all() and paper.censored.all()  # 3, 5, 7, 9: censored at 9
    calls = []
    _, plain = region_tables([0.05], _threshold_simulator({"low": 100.0}, calls=calls), [("low", 25.0)], grid, None)
    assert len(calls) == 1 and plain[plain.definition == "paper"].censored.all()


@pytest.mark.numba  # the Fig. 8 sweep runs on the compiled map
def test_the_simplified_region_finds_its_limit_above_the_grid(small_config):
    # the heavy ball's simplified region ends between 6 and 8 m (K_low): above a 3 m grid
    # it is censored; with the extension its limit is found, at the grid's spacing
    cfg = merge_config(small_config, {"stability_region": {"target_height": {"start": 1.0, "stop": 3.0, "num": 5}}})
    capped = merge_config(cfg, {"stability_region": {"extension": {"ceiling": 3.0, "step": 1.0}}})
    _, before = stability_region(capped, [0.3], include_baseline=False)
    region, after = stability_region(cfg, [0.3], include_baseline=False)
    paper = after[(after.definition == "paper") & (after.stiffness_level == "low")]
    assert before[before.definition == "paper"].censored.all()
    assert not paper.censored.any() and (paper.highest_height > 3.0).all() and (paper.highest_height < 20.0).all()
    # the height above the limit was tried and failed for every replicate
    low = region[region.stiffness_level == "low"]
    above = low[low.target_height > paper.highest_height.max()]
    assert len(above) and not above.success.any()


@pytest.mark.numba  # the Fig. 8 sweep runs on the compiled map
def test_first_success_per_cell_gives_the_full_sweeps_highest_heights(small_config, first_success_matches):
    """``first_success``: each cell's starts run until one succeeds; the full sweep's
    highest heights (both definitions, the restitution baseline, the heights above the
    grid), for fewer runs (tests/studies/conftest.py)."""
    cfg = merge_config(
        small_config,
        {"starts": {"phase_spread": 1.0}, "stability_region": {"target_height": {"start": 0.5, "stop": 3.0, "num": 6}}},
    )
    masses = [0.02, 0.1, 0.3]
    both = first_success_matches(*stability_region(cfg, masses), *stability_region(cfg, masses, first_success=True))
    assert (both.target_height > 3.0).any()  # heights above the grid
    assert set(both.stiffness_level) == {"low", "high", "restitution"}
