"""The Matsuoka loop's fast integrator (bbstudy.engines.fast, numba) against the DOP853
reference (bbstudy.engines.ode)."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from bbstudy.analysis.success import judge
from bbstudy.config import load_config
from bbstudy.engines.ode import apex_series, simulate_matsuoka
from bbstudy.model.matsuoka import params_from_config

pytestmark = pytest.mark.numba


def _cfg():
    return load_config()


def _reference_apex(args):
    cfg, x0, v0, tol, states = args
    mp, impact = params_from_config(cfg)
    run, _ = simulate_matsuoka(mp, impact, x0, v0, cfg["success"]["bounces"], rtol=tol, atol=tol, states=states)
    return apex_series(run, cfg["success"]["bounces"])


def _both_engines(cfg, x0, v0, tol, same_release=False):
    """Apexes and outcomes of both engines; ``same_release``: the reference starts from the
    fast engine's warm-up states (else from its own scipy warm-up)."""
    from bbstudy.engines.fast import release_states, run_starts

    mp, impact = params_from_config(cfg)
    fast = run_starts(mp, impact, x0, v0, cfg["success"]["bounces"], rtol=tol, atol=tol)
    states = release_states(mp, impact, x0[:1], v0[:1])[0][0, 2:] if same_release else None
    with ProcessPoolExecutor(2) as pool:
        args = [(cfg, a, b, tol, states) for a, b in zip(x0, v0, strict=True)]
        ref = list(pool.map(_reference_apex, args))
    apex = np.array([r[0] for r in ref])
    status = np.array([r[1] for r in ref])
    succ, h = cfg["success"], cfg["control"]["target_height"]
    o_ref, _ = judge(apex, status, h, succ["judged"], succ["tolerance"])
    o_fast, _ = judge(fast.apex, fast.status, h, succ["judged"], succ["tolerance"])
    return apex, fast.apex, o_ref, o_fast


@pytest.mark.parametrize(("arm_stiffness", "target_height"), [(25.0, 0.3), (25.0, 1.0), (1025.0, 2.5)])
def test_compiled_warm_up_is_near_an_independent_solution(arm_stiffness, target_height):
    """The warm-up of CPG and arm (5 s, from the same start) on the compiled DOP853 against
    an independent method, Radau at rtol 1e-13: within 1e-8, the scale the reference's
    own warm-up (scipy's DOP853, rtol = atol = 1e-12) moves on when its start moves by
    1e-15 (2.2e-8 at h_p = 1 m); the reference itself is checked the same way."""
    from scipy.integrate import solve_ivp

    from bbstudy.engines.fast.loop import warmup_states
    from bbstudy.model.matsuoka import N_STATES, MatsuokaRacket, generator_rhs, matsuoka_parameters
    from bbstudy.model.parameters import impact_parameters

    cfg = _cfg()
    mp = matsuoka_parameters(cfg, target_height=target_height)
    impact = impact_parameters(cfg, arm_stiffness=arm_stiffness)
    ref = MatsuokaRacket(mp, impact)
    s0 = np.zeros(N_STATES)
    s0[:4] = np.asarray(mp.initial_cpg) * ref.tonic

    def rhs(t, s):
        return generator_rhs(s, ref.tonic, ref.tau, 0.0, mp, impact)[0]

    exact = solve_ivp(rhs, (0.0, mp.warmup), s0, method="Radau", rtol=1e-13, atol=1e-14).y[:, -1]
    compiled = warmup_states(mp, impact, ref.tonic, ref.tau)
    assert np.abs(compiled - exact).max() < 1e-8
    assert np.abs(ref.initial_states() - exact).max() < 1e-8
    assert np.abs(compiled - ref.initial_states()).max() > 0  # a second integrator, not a copy


@pytest.mark.parametrize("tau_ratio", [1.5, 2.0, 2.187646591532477, 2.5, 3.0])
def test_compiled_cpg_constants_are_the_references(tau_ratio):
    """The CPG's period and amplitude ratios (the calibration's trials measure them for
    each tau'/tau) by the compiled DOP853 with event-located crossings against the
    reference (scipy's DOP853, brentq on its dense output): two integrations and two
    root searches, one method of measurement (CPG_MEASUREMENT), within 1e-9."""
    from bbstudy.engines.fast import cpg_constants_fast
    from bbstudy.model.matsuoka import measure_cpg

    fast = cpg_constants_fast(tau_ratio, 2.5, 2.5)
    ref = measure_cpg(1.0, 1.0, tau_ratio, 2.5, 2.5)
    np.testing.assert_allclose(fast, ref, rtol=1e-9, atol=0)
    assert fast != ref  # a second integrator, not a copy


def test_compiled_cpg_constants_without_a_rhythm_are_nan():
    """w = 2.5 outside (1 + tau/tau', 1 + beta) = (3, 3.5): no oscillation, no period (the
    reference says so too): the neurons settle where zeta is zero up to round-off, whose
    sign changes are no crossings."""
    from bbstudy.engines.fast import cpg_constants_fast
    from bbstudy.model.matsuoka import measure_cpg

    fast = cpg_constants_fast(0.5, 2.5, 2.5)
    assert np.isnan(fast[0]) and fast[1] == 0.0
    np.testing.assert_equal(fast, measure_cpg(1.0, 1.0, 0.5, 2.5, 2.5))


def test_fast_integrator_matches_dop853_reference_on_20_random_starts():
    cfg = _cfg()
    st = cfg["matsuoka"]["start"]
    rng = np.random.default_rng(12345)
    x0 = st["ball_height"] + rng.uniform(-st["height_spread"], st["height_spread"], 20)
    v0 = st["ball_velocity"] + rng.uniform(-st["velocity_spread"], st["velocity_spread"], 20)
    # At the sweeps' tolerance (simulation.rtol, atol), each engine with its own warm-up
    # (scipy's, the compiled one): the same verdict for every start.
    sim = cfg["simulation"]
    _, _, o_ref, o_fast = _both_engines(cfg, x0, v0, sim["rtol"])
    assert sim["rtol"] == sim["atol"]
    assert list(o_ref) == list(o_fast)
    # The apex heights to 1e-6 m over every bounce of every succeeding start, both at
    # 1e-13 and from the same release: at 1e-12 one start's transient amplifies round-off
    # ~5x per bounce before the orbit contracts, and there the reference itself moves by
    # more than 1e-6 m when its own tolerance is tightened, so it is not a 1e-6 m
    # reference. That start amplifies a change of the release state as well: the two
    # warm-ups, each within ~1e-9 of the exact state (next test), put its apexes 2e-5 m
    # apart, so the apexes are compared from one warm-up, the verdicts from both.
    apex, fast, o_ref, o_fast = _both_engines(cfg, x0, v0, 1e-13, same_release=True)
    assert list(o_ref) == list(o_fast)
    ok = o_ref == "success"
    assert ok.sum() >= 10  # the calibrated loop succeeds from most starts
    # a flight without an apex (a release moving down; a ball hit again while still
    # rising) has NaN: the same flights in both
    assert np.array_equal(np.isnan(apex[ok]), np.isnan(fast[ok]))
    assert np.isfinite(apex[ok][:, -cfg["success"]["judged"] :]).all()
    diff = np.nanmax(np.abs(apex[ok] - fast[ok]), axis=1)
    assert diff.max() < 1e-6, diff


# ------------------------------------------------------------------ early stop


def _bound(apex, states, k, n, target=0.5, tol=0.02, judged=10, window=4, ratio=0.9):
    from bbstudy.engines.fast.loop_law import _settled_bound

    return _settled_bound(apex, states, k, n, target, tol, judged, window, ratio)


def _geometric(q, n=30, amplitude=0.1, target=0.5):
    """Apex states z_k = z* + amplitude q^k (12 coordinates, the apex first)."""
    k = np.arange(n, dtype=float)
    states = np.tile(np.linspace(0.1, 1.2, 12), (n, 1)) + amplitude * (q**k)[:, None]
    states[:, 0] = target + amplitude * q**k
    return states[:, 0].copy(), states


def test_the_settled_bound_holds_on_a_contracting_sequence():
    """On z_k = z* + a q^k: once it says settled, every later apex is within its bound,
    and the bound is within the tolerance."""
    apex, states = _geometric(0.8)
    n = apex.size
    found = [k for k in range(n) if _bound(apex, states, k, n) >= 0]
    assert found, "a geometric sequence inside the tolerance settles"
    k = found[0]
    bound = _bound(apex, states, k, n)
    assert 0 < bound <= 0.02
    assert np.abs(apex[k + 1 :] - 0.5).max() <= bound
    assert _bound(apex, states, k - 1, n) < 0  # the first apex that qualifies, not earlier


@pytest.mark.parametrize("case", ["too_early", "slow", "growing", "judged_miss", "nan", "far"])
def test_the_settled_bound_refuses(case):
    """Each condition of the rule, broken alone, keeps the run going (-1)."""
    apex, states = _geometric(0.8)
    n, k = apex.size, 25
    assert _bound(apex, states, k, n) >= 0  # the unbroken case settles at k
    if case == "too_early":
        k = 7  # fewer than 2 windows of apexes
    elif case == "slow":
        apex, states = _geometric(0.99)  # blocks contract by 0.96 > ratio 0.9
    elif case == "growing":
        apex, states = _geometric(1.05, amplitude=1e-4)
    elif case == "judged_miss":
        apex[22] = 0.53  # a judged bounce (20..29) already off target (its state unchanged)
    elif case == "nan":
        states[20, 3] = np.nan  # a flight without an apex
    elif case == "far":
        apex, states = _geometric(0.8, amplitude=3.0)  # contracting, but 4 cm away before the judged ones
        k = 19
    assert _bound(apex, states, k, n) < 0


@pytest.mark.parametrize("stage", range(1, 16))
def test_the_sparse_stage_sums_are_the_full_sums_bit_for_bit(stage):
    """The kernels sum only the tableau's nonzero terms (issue 15): for finite stages that
    is the full ascending sum over q < s of K[q] A[s, q], zeros included, to the bit."""
    from scipy.integrate._ivp import dop853_coefficients as dop

    from bbstudy.engines.fast import dop853

    rng = np.random.default_rng(stage)
    n = 12
    K = rng.standard_normal((dop.N_STAGES_EXTENDED, n)) * 10.0 ** rng.integers(-8, 8, (dop.N_STAGES_EXTENDED, n))
    full = np.zeros(n)
    for q in range(stage):  # scipy's order, every term
        full = full + K[q] * dop.A[stage, q]
    out = np.empty(n)
    dop853._stage_sum(K, stage, n, out)
    assert out.tobytes() == full.tobytes()


def test_the_sparse_error_norm_is_the_full_norm_bit_for_bit():
    """The error norm from the nonzero E5/E3 terms equals scipy's formula summed over
    every stage in order (the per-component sums, then the norm, as in the kernel)."""
    from scipy.integrate._ivp import dop853_coefficients as dop

    from bbstudy.engines.fast import dop853

    rng = np.random.default_rng(3)
    n, h, rtol, atol = 10, 1.3e-3, 1e-12, 1e-12
    K = rng.standard_normal((dop.N_STAGES_EXTENDED, n))
    y, ynew = rng.standard_normal(n), rng.standard_normal(n)
    a5 = np.zeros(n)
    a3 = np.zeros(n)
    for q in range(dop.N_STAGES + 1):
        a5 = a5 + K[q] * dop.E5[q]
        a3 = a3 + K[q] * dop.E3[q]
    e5 = e3 = 0.0
    for j in range(n):
        sc = atol + max(abs(y[j]), abs(ynew[j])) * rtol
        x5, x3 = a5[j] / sc, a3[j] / sc
        e5 += x5 * x5
        e3 += x3 * x3
    full = abs(h) * e5 / np.sqrt((e5 + 0.01 * e3) * n)
    got = dop853._err_norm(y, ynew, K, h, n, rtol, atol, np.empty(n), np.empty(n))
    assert got == full
