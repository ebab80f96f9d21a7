"""The certified early stop of Matsuoka runs (bbstudy.analysis.early_stop) and the fast
engine's resume from a recorded apex it rests on."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bbstudy.analysis import early_stop as es
from bbstudy.analysis.success import judge
from bbstudy.config import load_config

ARRAYS = ("apex", "status", "tonic", "tau", "t", "t_apex", "apex_state")


def _orbit(J, residual=None):
    n = J.shape[0]
    f = np.zeros((1, n)) if residual is None else residual[None]
    return es.Orbits(z=np.zeros((1, n)), residual=f, jacobian=J[None], scale=np.ones((1, n)), found=np.ones(1, bool))


def test_without_a_remainder_the_bound_is_the_linear_prediction():
    """A run that follows e' = J e exactly (no remainder measured): the bound on each later
    apex is |(J^m e_k)_0|, to round-off, and the distance the largest |J^m e_k|."""
    J = np.array([[0.5, 0.4], [-0.3, 0.6]])
    e_prev = np.array([1e-3, -2e-3])
    e = J @ e_prev
    apex, distance = es.horizon_bound(_orbit(J), np.array([0]), e_prev[None], e[None], 10)
    p = [np.linalg.matrix_power(J, m) @ e for m in range(11)]
    np.testing.assert_allclose(apex[0], [abs(q[0]) for q in p], rtol=1e-12, atol=1e-18)
    assert distance[0] == pytest.approx(max(np.abs(q).max() for q in p), rel=1e-12)


def test_the_measured_remainder_widens_the_bound_beyond_the_true_apexes():
    """A nonlinear map e' = J e + c e^2 (componentwise): the bound holds every later
    apex of the true sequence, and is wider than the linear prediction."""
    J = np.array([[0.6, 0.3], [-0.2, 0.5]])

    def step(x):
        return J @ x + 0.5 * x * x

    e_prev = np.array([2e-2, -1e-2])
    e = step(e_prev)
    true = [e]
    for _ in range(15):
        true.append(step(true[-1]))
    apex, _ = es.horizon_bound(_orbit(J), np.array([0]), e_prev[None], e[None], 15)
    assert (np.abs([x[0] for x in true]) <= apex[0] + 1e-18).all()
    linear, _ = es.horizon_bound(_orbit(J), np.array([0]), e_prev[None], (J @ e_prev)[None], 15)
    assert (apex[0, 1:] > linear[0, 1:]).all()


def test_an_orbit_unstable_over_the_horizon_gives_a_bound_past_any_band():
    """J with a multiplier 1.2: a distance of 1e-3 grows ~1.2^40 over 40 apexes."""
    J = np.diag([1.2, 0.5])
    e_prev = np.array([1e-3 / 1.2, 0.0])
    apex, distance = es.horizon_bound(_orbit(J), np.array([0]), e_prev[None], (J @ e_prev)[None], 40)
    assert apex[0, -1] == pytest.approx(1e-3 * 1.2**40, rel=1e-9)
    assert distance[0] > es.MAX_DEVIATION


def _cases(cfg, points, count=10):
    from bbstudy.model.matsuoka import matsuoka_parameters
    from bbstudy.model.parameters import impact_parameters
    from bbstudy.studies.grids import random_releases

    base = matsuoka_parameters(cfg)
    cases = []
    for m, k_r, heights in points:
        x0, v0 = random_releases(cfg, "matsuoka_starts", m, count, 0)
        impact = impact_parameters(cfg, arm_stiffness=k_r, ball_mass=m)
        cases += [(replace(base, target_height=h), impact, x0, v0) for h in heights]
    return cases


@pytest.mark.numba
def test_a_run_resumed_from_a_recorded_apex_is_the_same_run():
    """From the apex state, apex time and flight deadline of bounce k, the rest of a run
    comes out bit for bit as the uninterrupted run's: apexes, states, times and statuses,
    including runs that fail after the apex (0.3 kg at K_high, 1.8 m: c drops below 0
    at an apex; the failure belongs to the next end of contact, as in the full run)."""
    from bbstudy.engines.fast import NY, simulate_fast
    from bbstudy.engines.fast.loop_law import MAX_FLIGHT
    from bbstudy.studies.calibration import batch_inputs

    cfg = load_config()
    cases = _cases(cfg, [(0.1, 25.0, [1.0]), (0.3, 1025.0, [1.8]), (0.05, 25.0, [0.1])])
    Y0, C0, T0, P, W0, _ = batch_inputs(cfg, cases)
    full = simulate_fast(Y0, C0, T0, P, 60, t0=W0)
    assert (full.status[:, -1] != 0).any() and (full.status[:, -1] == 0).any()
    for k in (3, 30, 58):
        ok = np.isfinite(full.apex[:, k])
        a = full.apex_state[ok, k]
        more = simulate_fast(
            a[:, :NY].copy(),
            a[:, NY],
            a[:, NY + 1],
            P[ok],
            60 - k,
            start_at_apex=True,
            t0=full.t_apex[ok, k],
            deadline=full.t[ok, k] + MAX_FLIGHT,
        )
        np.testing.assert_array_equal(more.status, full.status[ok, k:])
        for name in ("apex", "apex_state", "t_apex", "t", "tonic", "tau"):
            np.testing.assert_array_equal(getattr(more, name)[:, 1:], getattr(full, name)[ok, k + 1 :], err_msg=name)


@pytest.mark.numba
def test_certified_runs_are_the_full_runs_with_their_verdicts():
    """Fig. 7 points across masses, stiffnesses and heights: every verdict the full runs';
    a run not stopped is the full run in every array (its stops refused, it went on
    from them bit for bit); a stopped run is the full run up to its stop, and its
    reported bound holds every judged apex of the full run after it."""
    from bbstudy.studies.calibration import batch_runs

    cfg = load_config()
    cases = _cases(cfg, [(m, k, (0.3, 0.5, 1.0, 1.8)) for m in (0.05, 0.2) for k in (25.0, 1025.0)])
    full, idx = batch_runs(cfg, cases)
    early, _ = batch_runs(cfg, cases, settle=True)
    h = np.array([c[0].target_height for c in cases])[idx]
    succ = cfg["success"]
    o_full, _ = judge(full.apex, full.status, h, succ["judged"], succ["tolerance"])
    o_early, worst = judge(early.apex, early.status, h, succ["judged"], succ["tolerance"], early.settled)
    assert list(o_early) == list(o_full)
    stopped = np.flatnonzero(early.stopped >= 0)
    assert stopped.size >= 5, stopped.size
    go = np.flatnonzero(early.stopped < 0)
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(early, name)[go], getattr(full, name)[go], err_msg=name)
    n, judged = succ["bounces"], succ["judged"]
    for i in stopped:
        k = early.stopped[i]
        np.testing.assert_array_equal(early.apex[i, : k + 1], full.apex[i, : k + 1])
        assert np.isnan(early.apex[i, k + 1 :]).all()
        assert np.abs(full.apex[i, max(k + 1, n - judged) :] - h[i]).max(initial=0.0) <= early.settled[i]
    assert (o_full[stopped] == "success").all() and (worst[stopped] <= succ["tolerance"]).all()


@pytest.mark.numba
def test_the_certificate_refuses_the_runs_the_history_rule_misjudges():
    """0.12 kg at K_low, 0.15 m, releases 3 and 5: they contract for a while, then drift
    off a slowly unstable orbit (off target in the full runs). The history rule alone
    judges them successful; the certified stop refuses every proposal and they run to
    the end, off target."""
    from bbstudy.engines.fast import simulate_fast
    from bbstudy.studies.calibration import batch_inputs
    from bbstudy.studies.grids import linear_grid

    cfg = load_config()
    succ = cfg["success"]
    section = cfg["matsuoka"]["stability_region"]
    # the grid's own values (0.11999999999999998 kg, not 0.12): runs this
    # sensitive change their verdict with the last bit of a parameter
    mass = float(linear_grid(section["ball_mass"])[11])
    height = float(linear_grid(section["target_height"])[1])
    Y0, C0, T0, P, W0, case = batch_inputs(cfg, _cases(cfg, [(mass, 25.0, [height])]))
    full = simulate_fast(Y0, C0, T0, P, 60, t0=W0)
    history = simulate_fast(Y0, C0, T0, P, 60, t0=W0, settle=(succ["tolerance"], succ["judged"]))
    certified, info = es.certified_runs(
        Y0, C0, T0, P, 60, rtol=1e-12, atol=1e-12, t0=W0, tolerance=succ["tolerance"], judged=succ["judged"], case=case
    )
    args = (height, succ["judged"], succ["tolerance"])
    o_full = judge(full.apex, full.status, *args)[0]
    o_history = judge(history.apex, history.status, *args, history.settled)[0]
    o_certified = judge(certified.apex, certified.status, *args, certified.settled)[0]
    drift = [3, 5]
    assert list(o_full[drift]) == ["off_target", "off_target"]
    assert list(o_history[drift]) == ["success", "success"]  # the input this check exists for
    assert list(o_certified) == list(o_full)
    assert (certified.stopped[drift] < 0).all() and info["proposed"] >= 2
