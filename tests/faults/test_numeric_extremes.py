"""Numeric extremes that pass the config's validation become failed rows, never tracebacks (issue 13).

Each case is a schema-valid ``--set key=value`` (loaded through ``load_config``, so the
schema accepts it). Three families:

* the contact dynamics overflow (``k_b``, ``c_b`` or the contact matrix is not finite):
  every engine fails the run from its first row with reason ``diverged``, the fixed-point
  solver with ``invalid_parameters`` (it used to raise ``LinAlgError`` in ``np.linalg.eig``);
* the contact is defined but the computation overflows: the map fails rows with
  ``diverged``, the DOP853 reference with ``solver``, no floating-point warning escapes
  (pytest turns warnings into errors);
* a very stiff system (a 1e-12 kg racket) that explicit DOP853 cannot cross in
  :data:`bbstudy.model.integration.MAX_STEPS` steps: ``solver``, in seconds (it used
  to run for hours).

The map (closed form) and the reference simulator detect overflow differently: they
agree on the reason where the parameters are undefined (``diverged`` at row 0); in the
overflow family both fail, the map by ``diverged`` and the integrator by ``solver``. The
reference and the fast (numba) engine of the Matsuoka loop run the same algorithm and
agree exactly, reason and bounce.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from bbstudy.analysis import fixed_point as fixed_point_mod
from bbstudy.analysis.eigen import analyse, follow_branches, reduced_jacobian_fd
from bbstudy.analysis.fixed_point import solve_fixed_points
from bbstudy.config import load_config
from bbstudy.engines import ode as ode_mod
from bbstudy.engines.map import reduced_map, simulate_map, start_state
from bbstudy.engines.ode import apex_series, simulate_matsuoka
from bbstudy.model import contact as contact_mod
from bbstudy.model import integration
from bbstudy.model import status as st
from bbstudy.model.ball import modal_forbidden_window
from bbstudy.model.contact import contact_defined, contact_modes, contact_propagator, contact_propagator_expm
from bbstudy.model.matsuoka import MatsuokaRacket, params_from_config
from bbstudy.model.parameters import control_parameters, impact_parameters
from bbstudy.studies.experiments import map_bounce_table, ode_bounce_table
from bbstudy.studies.montecarlo import stability_region
from bbstudy.studies.perturbation import limit_cases
from bbstudy.studies.sweeps import eigen_sweep_table

#: the contact dynamics overflow: k_b, c_b or an entry of the contact matrix / forcing
UNDEFINED = [
    "ball.mass=1e308",  # k_b = inf / inf
    "impact.contact_time=1e-308",  # omega_c = pi / T_c overflows
    "racket.mass=1e308",
    "arm.stiffness=1e308",
    "ball.radius=1e308",  # k_b r / m_b overflows
]

#: defined contact, overflowing computation: (override, the fixed-point solver's reason)
OVERFLOW = [
    ("control.gain=1e308", "ok"),  # the fixed point does not depend on the gain
    ("control.target_height=1e308", "map_failed"),
    ("gravity=1e308", "map_failed"),
    ("gravity=1e-300", "map_failed"),
    ("arm.damping=1e308", "map_failed"),
    ("ball.quality_factor=1e-300", "map_failed"),
    ("impact.contact_time=1e6", "map_failed"),
]


def _cfg(*overrides):
    cfg = load_config(None, list(overrides))  # validated: every case is schema-valid
    cfg["fig3"]["starts"] = cfg["fig3"]["starts"][:1]
    return cfg


def _first_failure(table):
    """``(reason, row)`` of a one-run bounce table's first failed row."""
    failed = np.flatnonzero(table.status.to_numpy() != st.OK)
    assert failed.size, "the run did not fail"
    return table.reason.iloc[failed[0]], int(failed[0])


# ------------------------------------------------------------------ undefined contact


@pytest.mark.parametrize("override", UNDEFINED)
def test_undefined_contact_fails_every_engine_at_the_first_row(override):
    cfg = _cfg(override)
    p, c = impact_parameters(cfg), control_parameters(cfg)
    assert not contact_defined(p)
    modes = contact_modes(p)  # used to raise LinAlgError: Array must not contain infs or NaNs
    assert not modes.valid and np.isnan(modes.eigenvalues).all()

    m = map_bounce_table(cfg, cfg["fig3"]["starts"], 5)
    assert (m.reason == "diverged").all()  # every row kept, with its reason
    for end in ("fixed", "separation"):
        o, _ = ode_bounce_table(cfg, cfg["fig3"]["starts"], 5, contact_end=end)
        assert len(o) == 5 and (o.reason == "diverged").all()
        assert _first_failure(o) == _first_failure(m) == ("diverged", 0)  # the two engines agree

    fp = solve_fixed_points(p, c)
    assert list(fp.reason) == ["invalid_parameters"] and not fp.converged[0]
    nxt, code = reduced_map(np.array([[0.06, 0.17, 0.62, 3.0]]), p, c)
    assert code[0] == st.DIVERGED and np.isnan(nxt).all()


def test_undefined_contact_with_the_symbolic_map(symbolic_map):
    cfg = _cfg("ball.mass=1e308")
    p, c = impact_parameters(cfg), control_parameters(cfg)
    out, code = symbolic_map.map(np.array([[0.06, 0.17, 0.62, 3.0]]), p, c, return_status=True)
    assert code[0] == st.DIVERGED and np.isnan(out).all()
    assert np.isnan(symbolic_map.jacobian(np.array([[0.06, 0.17, 0.62, 3.0]]), p, c)).all()


def test_one_undefined_row_leaves_the_rest_of_its_batch_untouched():
    cfg = _cfg()
    masses = np.array([0.05, 1e308, 0.08])
    p = impact_parameters(cfg, ball_mass=masses)
    c = control_parameters(cfg)
    modes = contact_modes(p)
    assert list(modes.valid) == [True, False, True]
    A, xb, vb, xr = start_state(np.full(3, 0.05), np.full(3, 0.2), np.full(3, 3.0), 0.02)
    batch = simulate_map(A, xb, vb, xr, 10, p, c)
    assert list(batch.final_status) == [st.OK, st.DIVERGED, st.OK]
    fp = solve_fixed_points(p, c)
    assert list(fp.reason) == ["ok", "invalid_parameters", "ok"]
    for i in (0, 2):
        alone = impact_parameters(cfg, ball_mass=masses[i])
        one = simulate_map(A[i : i + 1], xb[i : i + 1], vb[i : i + 1], xr[i : i + 1], 10, alone, c)
        np.testing.assert_array_equal(batch.apex[i], one.apex[0])
        np.testing.assert_array_equal(fp.state[i], solve_fixed_points(alone, c).state[0])


def test_matrix_exponential_reference_propagator_masks_undefined_rows():
    cfg = _cfg()
    p = impact_parameters(cfg, ball_mass=np.array([0.05, 1e308]))
    z0 = np.array([[0.02, 0.0, -3.0, 0.0]] * 2)
    z = contact_propagator_expm(p, z0, 0.05, 10.0, p.contact_time)  # scipy's expm used to raise
    assert np.isfinite(z[0]).all() and np.isnan(z[1]).all()
    modal = contact_propagator(contact_modes(p), z0, 0.05, 10.0, p.contact_time)
    np.testing.assert_allclose(z[0], modal[0], rtol=1e-9, atol=1e-12)
    assert np.isnan(modal[1]).all()


def test_modal_window_of_a_tiny_contact_time_does_not_overflow_python_floats():
    low, high = modal_forbidden_window(0.05, 1.0, 1e-200)  # float ** 2 raised OverflowError
    assert low == high == np.inf


# ------------------------------------------------------------------ overflow


@pytest.mark.parametrize(("override", "fixed_point_reason"), OVERFLOW)
def test_overflow_fails_rows_with_a_reason_and_no_warning(override, fixed_point_reason):
    cfg = _cfg(override)
    p, c = impact_parameters(cfg), control_parameters(cfg)
    assert contact_defined(p)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # as pytest's filterwarnings = error, explicitly
        m = map_bounce_table(cfg, cfg["fig3"]["starts"], 6)
        o, _ = ode_bounce_table(cfg, cfg["fig3"]["starts"], 6, contact_end="fixed")
        fp = solve_fixed_points(p, c)
        a = analyse(reduced_jacobian_fd(np.where(fp.converged[:, None], fp.state, 0.1), p, c))
    assert _first_failure(m)[0] == "diverged" and (m.reason.iloc[-1] == "diverged")
    assert _first_failure(o)[0] == "solver" and len(o) == 6  # rows after the failure kept
    assert list(fp.reason) == [fixed_point_reason]
    assert not a["stable"][0] or fixed_point_reason == "ok"


def test_huge_gain_keeps_its_fixed_point_and_an_unstable_spectrum(symbolic_map):
    cfg = _cfg("control.gain=1e308")
    p, c = impact_parameters(cfg), control_parameters(cfg)
    fp = solve_fixed_points(p, c)
    a = analyse(symbolic_map.jacobian(fp.state, p, c))
    assert fp.converged[0] and a["spectral_radius"][0] > 1e200 and not a["stable"][0]


def test_eigen_analysis_of_non_finite_and_huge_jacobians():
    infinite = np.where(np.eye(4, dtype=bool), np.inf, 0.0)
    J = np.stack([np.diag([0.5, 0.2, 0.1, 0.0]), np.full((4, 4), np.nan), np.full((4, 4), 1e308), infinite])
    a = analyse(J)
    np.testing.assert_allclose(a["spectral_radius"][0], 0.5)
    assert np.isnan(a["eigenvalues"][1:]).all() and not a["stable"][1:].any()
    order = follow_branches(a["eigenvalues"], a["right"])  # NaN steps keep the previous order
    assert order.shape == (4, 4) and (order[1:] == order[0]).all()


def test_branch_following_survives_degenerate_eigenvectors_and_overflowing_distances():
    ev = np.array([[0.9, 0.5, 0.2, 0.0], [0.9, 0.5, 0.2, 0.0]], dtype=complex)
    R = np.stack([np.eye(4, dtype=complex)] * 2)
    R[1, :, 1] = 0.0  # a zero eigenvector: its normalisation is NaN
    order = follow_branches(ev, R)
    assert list(order[1]) == list(order[0])  # kept
    # the last two eigenvectors swap, which continuity would follow; but the eigenvalue
    # distance |1e308 - (-1e308)| of the tie-break overflows (linear_sum_assignment
    # raised ValueError on it): ordered by modulus instead
    ev = np.array([[1e308, -1e308, 0.2, 0.0], [-1e308, 1e308, 0.2, 0.0]], dtype=complex)
    R = np.stack([np.eye(4, dtype=complex), np.eye(4, dtype=complex)[:, [0, 1, 3, 2]]])
    order = follow_branches(ev, R)
    assert list(order[1]) == [0, 1, 2, 3]
    finite = np.array([[4.0, 3.0, 0.2, 0.0], [4.0, 3.0, 0.2, 0.0]], dtype=complex)
    assert list(follow_branches(finite, R)[1]) == [0, 1, 3, 2]  # finite distances: followed


def test_symbolic_newton_has_nothing_to_start_from_without_a_contact(symbolic_map):
    cfg = _cfg("ball.mass=1e308")
    p, c = impact_parameters(cfg), control_parameters(cfg)
    assert fixed_point_mod.symbolic_newton(symbolic_map, p, c, contact_modes(p)) is None


def test_cpg_measurement_that_hits_its_step_limit_gives_no_period(monkeypatch):
    from bbstudy.model import matsuoka

    assert np.isfinite(matsuoka.measure_cpg(1.0, 1.0, 2.5, 2.5, 2.5, periods=4, settle=2)).all()
    monkeypatch.setattr(matsuoka, "MAX_STEPS_CPG", 20)
    period, amplitude = matsuoka.measure_cpg(1.0, 1.0, 2.5, 2.5, 2.5, periods=4, settle=2)
    assert np.isnan(period) and np.isnan(amplitude)


# ------------------------------------------------------------------ LAPACK failures, one row at a time


def _raising_on(marker, real):
    """``real`` (eig or solve) that raises LinAlgError when any matrix holds ``marker``."""

    def fake(a, *args):
        if np.any(np.asarray(a) == marker):
            if np.ndim(a) == 2:
                raise np.linalg.LinAlgError("forced")
            raise np.linalg.LinAlgError("forced in a stack")
        return real(a, *args)

    return fake


def test_a_decomposition_lapack_fails_on_fails_its_row_only(monkeypatch):
    cfg = _cfg()
    masses = np.array([0.05, 0.0625, 0.08])
    p = impact_parameters(cfg, ball_mass=masses)
    expected = contact_modes(p)
    # the contact matrix of the middle row holds -k_b / m_b; LAPACK "fails" on it
    marker = contact_mod.contact_matrix(p)[1, 2, 0]
    monkeypatch.setattr(np.linalg, "eig", _raising_on(marker, np.linalg.eig))
    modes = contact_modes(p)
    assert list(modes.valid) == [True, False, True]
    np.testing.assert_array_equal(modes.eigenvalues[[0, 2]], expected.eigenvalues[[0, 2]])
    assert np.isnan(modes.eigenvalues[1]).all()
    # the eigen-analysis of Jacobians: the same per-row fallback
    J = np.stack([np.diag([0.5, 0.2, 0.1, 0.0]), np.diag([0.9, 0.3, marker, 0.0]), np.diag([0.4, 0.3, 0.2, 0.1])])
    a = analyse(J)
    assert np.isnan(a["eigenvalues"][1]).all()
    np.testing.assert_allclose(a["spectral_radius"][[0, 2]], [0.5, 0.4])


def test_a_singular_newton_system_fails_its_row_only(monkeypatch):
    J = np.array([[[2.0, 0.0], [0.0, 1.0]], [[7.0, 1.0], [1.0, 1.0]]])
    rhs = np.array([[2.0, 1.0], [8.0, 2.0]])
    monkeypatch.setattr(np.linalg, "solve", _raising_on(7.0, np.linalg.solve))
    x = fixed_point_mod._solve_rows(J, rhs)
    np.testing.assert_allclose(x[0], [1.0, 1.0])
    assert np.isnan(x[1]).all()


def test_floquet_newton_and_multipliers_fail_their_point_not_the_study():
    from bbstudy.analysis.floquet import multipliers, periodic_point

    def shift(Z):  # P(z) = z + 1: J - I is singular (LinAlgError in the Newton step)
        Z = np.atleast_2d(Z)
        return Z + 1.0, np.ones(len(Z), bool)

    z, res, _, converged = periodic_point(shift, np.zeros(3))
    assert not converged and res == 1.0 and np.isfinite(z).all()

    def centre_only(Z):  # the orbit exists, every perturbed one fails: a NaN Jacobian
        Z = np.atleast_2d(Z)
        return 0.5 * Z, np.all(Z == 0.0, axis=1)

    ev, J = multipliers(centre_only, np.zeros(3), 1e-5)
    assert np.isnan(ev).all() and np.isnan(J).all()


# ------------------------------------------------------------------ the step limit


def test_bounded_dop853_takes_scipys_steps_and_stops_at_the_limit():
    from scipy.integrate import solve_ivp

    def rhs(t, y):
        return [y[1], -y[0]]

    ours = integration.integrate(rhs, (0.0, 10.0), [1.0, 0.0], rtol=1e-10, atol=1e-10)
    scipy_ = solve_ivp(rhs, (0.0, 10.0), [1.0, 0.0], method="DOP853", rtol=1e-10, atol=1e-10)
    np.testing.assert_array_equal(ours.t, scipy_.t)  # step for step
    assert ours.status == 0 and not ours.step_limit
    stiff = integration.integrate(lambda t, y: -1e12 * y, (0.0, 1.0), [1.0])
    assert stiff.status == -1 and stiff.step_limit and stiff.t.size == integration.MAX_STEPS + 1
    short = integration.integrate(rhs, (0.0, 10.0), [1.0, 0.0], max_steps=5)
    assert short.step_limit and short.t.size == 6


def test_non_finite_states_fail_the_integration_instead_of_looping_or_raising():
    # a NaN initial step made scipy's DOP853 reject steps for ever; a NaN y0 raised ValueError
    for fun, y0 in ((lambda t, y: y * np.nan, [1.0]), (lambda t, y: -y, [np.nan]), (lambda t, y: [np.inf], [1.0])):
        sol = integration.integrate(fun, (0.0, 1.0), y0, events=lambda t, y: y[0])
        assert sol.status == -1 and not sol.step_limit


def test_a_tolerance_below_dop853s_floor_is_raised_to_it_without_a_warning():
    def rhs(t, y):
        return [y[1], -y[0]]

    tiny = integration.integrate(rhs, (0.0, 1.0), [1.0, 0.0], rtol=1e-300, atol=1e-12)  # scipy warned
    floor = integration.integrate(rhs, (0.0, 1.0), [1.0, 0.0], rtol=integration.RTOL_FLOOR, atol=1e-12)
    np.testing.assert_array_equal(tiny.y, floor.y)


def test_stiff_racket_stops_at_the_step_limit_instead_of_integrating_for_hours(monkeypatch):
    cfg = _cfg("racket.mass=1e-12")
    limited = []  # each integration's step_limit, in order: the limit, not a hang or another failure, ends it

    def recording(*args, **kwargs):
        sol = integration.integrate(*args, **kwargs)
        limited.append(sol.step_limit)
        return sol

    monkeypatch.setattr(ode_mod, "integrate", recording)
    o, _ = ode_bounce_table(cfg, cfg["fig3"]["starts"], 5, contact_end="fixed")  # ~1 s: stops at MAX_STEPS
    assert _first_failure(o) == ("solver", 0) and (o.reason == "solver").all()
    assert limited and limited[-1] and sum(limited) == len(cfg["fig3"]["starts"])  # each start's first contact
    # the closed-form map is not limited: a massless racket on this soft ball
    # (k_b = 24 N/m) does not send it back up
    m = map_bounce_table(cfg, cfg["fig3"]["starts"], 5)
    assert _first_failure(m) == ("not_rising", 1)


def test_stiff_arm_fails_the_matsuoka_warm_up_with_reason_solver():
    mp, impact = params_from_config(load_config(None, ["racket.mass=1e-12"]))
    gen = MatsuokaRacket(mp, impact)  # the warm-up stops at MAX_STEPS (~3 s)
    s = gen.initial_states()
    assert np.isnan(s).all()  # not the state where it stopped
    _, code = gen.on_contact_end(mp.warmup, (0.5, 0.0), (s[4] + s[6], s[5] + s[7]), s)
    assert code == st.SOLVER


@pytest.mark.numba
def test_stiff_arm_fails_the_compiled_warm_up_too():
    from bbstudy.engines.fast import run_starts
    from bbstudy.engines.fast.loop import warmup_states

    mp, impact = params_from_config(load_config(None, ["racket.mass=1e-12"]))
    gen = MatsuokaRacket(mp, impact, states=np.zeros(8))
    assert np.isnan(warmup_states(mp, impact, gen.tonic, gen.tau)).all()  # the same step limit
    runs = run_starts(mp, impact, [0.5], [0.0], 3)
    assert (runs.status == st.SOLVER).all()


# ------------------------------------------------------------------ sweeps keep every row


def _sweep_cfg(*overrides):
    cfg = load_config(None, list(overrides))
    cfg["starts"]["count"] = 3
    cfg["uncertainty"]["replicates"] = 1  # the rows of one replicate (the failures are those of every replicate)
    cfg["stability_region"]["target_height"] = {"start": 0.3, "stop": 0.9, "num": 3}
    cfg["eigen_sweep"] = {"ball_mass": {"start": 0.02, "stop": 0.1, "num": 3}, "gains": [0.05], "target_heights": [0.5]}
    cfg["perturbation"].update(gains=[0.1], target_heights=[0.5], ball_mass={"start": 0.02, "stop": 0.1, "num": 2})
    return cfg


@pytest.mark.numba  # the Fig. 8 sweep runs on the compiled map
@pytest.mark.parametrize("override", ["racket.mass=1e308", "impact.contact_time=1e-308"])
def test_sweeps_record_undefined_parameters_as_failed_rows(override):
    cfg = _sweep_cfg(override)
    region, highest = stability_region(cfg, [0.05])
    compliant = region[region.stiffness_level != "restitution"]
    assert len(compliant) == 6 and (compliant.n_diverged == compliant.starts).all()
    assert highest[highest.stiffness_level != "restitution"].highest_height.isna().all()
    sweep = eigen_sweep_table(cfg)
    assert len(sweep) == 6 and (sweep.reason == "invalid_parameters").all() and not sweep.stable.any()
    cases = limit_cases(cfg)
    assert len(cases) == 2 and (cases.outcome_low == "diverged").all() and (cases.outcome_high == "diverged").all()


@pytest.mark.numba  # the Fig. 8 sweep runs on the compiled map
@pytest.mark.parametrize("override", ["starts.velocity_factor=1e308", "starts.amplitude=1e308"])
def test_overflowing_starts_are_failed_rows_of_the_region(override):
    region, _ = stability_region(_sweep_cfg(override), [0.05])
    compliant = region[region.stiffness_level != "restitution"]
    assert (compliant.n_diverged == compliant.starts).all() and compliant.starts.sum() == 18


# ------------------------------------------------------------------ the fast engine agrees with the reference


def _both_matsuoka(cfg, n=6, level_stiffness=None):
    from bbstudy.engines.fast import run_starts

    mp, impact = params_from_config(cfg, arm_stiffness=level_stiffness)
    run, _ = simulate_matsuoka(mp, impact, 0.5, 0.0, n)
    _, ref = apex_series(run, n)
    fast = run_starts(mp, impact, [0.5], [0.0], n).status[0]
    return ref, fast


@pytest.mark.numba
@pytest.mark.parametrize(
    ("override", "reason"),
    [
        ("ball.mass=1e308", st.DIVERGED),  # undefined contact: row 0, nothing integrated
        ("gravity=1e308", st.SOLVER),  # the fast engine raised ZeroDivisionError (SystemError)
        ("matsuoka.laws.tonic_input=1e308", st.SOLVER),  # the same
        ("arm.damping=1e308", st.SOLVER),  # a stiff warm-up: the step limit (~3 s per engine)
    ],
)
def test_fast_engine_and_reference_fail_the_same_runs(override, reason):
    cfg = load_config(None, [override])
    ref, fast = _both_matsuoka(cfg)
    np.testing.assert_array_equal(ref, fast)
    assert ref[0] == reason


@pytest.mark.numba
def test_both_engines_stop_at_the_same_bounce_under_a_lowered_step_limit(monkeypatch):
    """Both engines honour the reference's step limit per segment (MAX_STEPS).

    No warm-up (so nothing cached is integrated under the lowered limit); flights need up
    to ~70 steps, so limits from 36 to 80 stop the run at different bounces. The fast
    engine repeats scipy's step control, but not bit for bit on every machine: scipy's
    stage sums go through BLAS, whose summation order depends on the CPU's kernel, so a
    segment can take up to two steps more in one engine than in the other (measured on an
    AMD EPYC, OpenBLAS's Haswell kernel: 6 of 45 limits, in pairs; on the machine this
    test was written on, none at 50). So: each engine stops where the other does at a
    limit at most 2 steps away, at the same bounce at most limits, with a step-limit
    failure; an engine that ignored the limit would fail every one of these.
    """
    cfg = load_config(None, ["matsuoka.cpg.warmup=0"])
    limits = range(36, 81)
    stops = {}
    for limit in limits:
        monkeypatch.setattr(integration, "MAX_STEPS", limit)
        ref, fast = _both_matsuoka(cfg, n=8)
        stops[limit] = [int(np.flatnonzero(s != st.OK)[0]) if (s != st.OK).any() else len(s) for s in (ref, fast)]
        for s, stop in zip((ref, fast), stops[limit], strict=True):
            assert stop == len(s) or s[stop] == st.SOLVER, (limit, s)
    assert min(min(v) for v in stops.values()) < 8  # the limits do stop runs
    for limit in limits:
        near = [stops[k] for k in range(limit - 2, limit + 3) if k in stops]
        assert stops[limit][1] in {r for r, _ in near} and stops[limit][0] in {f for _, f in near}, (limit, stops)
    assert sum(r == f for r, f in stops.values()) >= 0.8 * len(limits)
    monkeypatch.setattr(integration, "MAX_STEPS", 10_000)
    ref, fast = _both_matsuoka(cfg, n=8)
    assert (ref == st.OK).all() and (fast == st.OK).all()
