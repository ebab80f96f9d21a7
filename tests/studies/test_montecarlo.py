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


def test_region_is_the_same_in_one_shard_or_four(small_config):
    masses = linear_grid(small_config["stability_region"]["ball_mass"])
    whole, hi_whole = stability_region(small_config, masses)
    parts = [stability_region(small_config, masses[i::4])[0] for i in range(4)]
    import pandas as pd

    merged = pd.concat(parts).sort_values(["ball_mass", "stiffness_level", "target_height"]).reset_index(drop=True)
    whole = whole.sort_values(["ball_mass", "stiffness_level", "target_height"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(whole, merged)
    assert set(hi_whole.stiffness_level) == {"low", "high", "restitution"}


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


def test_theory_against_simulation_on_the_same_grid(small_config, symbolic_map):
    masses = linear_grid(small_config["stability_region"]["ball_mass"])
    region, _ = stability_region(small_config, masses)
    theory = theory_grid(small_config, symbolic_map.jacobian)
    table = theory_against_simulation(small_config, region, theory)
    assert len(table) == 2 * len(masses) * small_config["stability_region"]["target_height"]["num"]
    assert table.agreement.notna().all()
    stable_ok = table[(table.spectral_radius < 0.9) & table.converged]
    assert len(stable_ok) > 0


def test_limit_case_search_classifies_every_grid_point(small_config):
    cases = limit_cases(small_config)
    per = small_config["perturbation"]
    assert len(cases) == len(per["gains"]) * len(per["target_heights"]) * per["ball_mass"]["num"]
    assert set(cases.case) <= {"high_returns_low_diverges", "low_returns_high_diverges", "both_return", "both_fail"}
    assert cases.closeness.notna().all()
