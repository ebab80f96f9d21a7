"""The racket in flight (MODEL 9 item 1, ``racket.flight: reset | persist``, the flight
stiffness ``k_f`` of ``racket.flight_stiffness: arm | low``) in every engine of the
simplified model: the relaxation's closed form against DOP853, the contact start against a
scan, the map against the fixed-contact simulator for every flight and arm law, persist
tending to reset as ``k_f`` grows, the 6-state symbolic map and Jacobian against the numpy
map and central differences, fixed points and their eigenvalues, the compiled map."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bbstudy.analysis.eigen import PERSIST_STATE_NAMES, analyse, reduced_jacobian_fd
from bbstudy.analysis.fixed_point import solve_fixed_points
from bbstudy.claims.specs import _zero_eigenvalue
from bbstudy.config import ConfigError, load_config
from bbstudy.config.calibration import calibration_fingerprint
from bbstudy.config.readings import apply_reading
from bbstudy.config.stages import recomputed_tables, stage_slice
from bbstudy.engines.fast import simulate_map_compiled
from bbstudy.engines.map import PERSIST_ONLY, contact_cycle, reduced_map, simulate_map, start_state
from bbstudy.engines.ode import simulate_continuous
from bbstudy.model import status as st
from bbstudy.model.contact import ARM_LAWS
from bbstudy.model.control import flight_time
from bbstudy.model.flight import RACKET_FLIGHTS, contact_start_time, relaxed_deviation
from bbstudy.model.matsuoka import matsuoka_impact
from bbstudy.model.parameters import control_parameters, impact_parameters, swept_impact_parameters
from bbstudy.model.racket import PersistentSinusoidRacket, SinusoidRacket, sinusoid_racket
from bbstudy.studies.actuator import resolve_actuator
from bbstudy.studies.experiments import map_bounce_table, ode_bounce_table
from bbstudy.studies.sweeps import eigen_attribution_table, eigen_sweep_table

K_LOW, K_HIGH = 25.0, 1025.0


def persist(p, flight_stiffness):
    return dataclasses.replace(p, racket_flight="persist", flight_stiffness=flight_stiffness)


# ------------------------------------------------------------- the flight's pieces


@pytest.mark.parametrize(
    ("k", "c"),
    [(25.0, 5.0), (1025.0, 5.0), (25.0, 10.0), (25.0, 40.0), (1.0e4, 200.0)],
    ids=["under_low", "under_high", "critical", "over", "critical_stiff"],
)
def test_the_relaxation_s_closed_form_is_the_ode_s_solution(k, c):
    """Under-, critically and over-damped (``c = 2 sqrt(k m)`` is critical at m = 1 kg)."""
    m, e0, r0 = 1.0, 0.012, -0.3
    t = np.linspace(0.0, 0.8, 41)
    sol = solve_ivp(
        lambda _, y: [y[1], (-k * y[0] - c * y[1]) / m], (0, 0.8), [e0, r0], "DOP853", t_eval=t, rtol=1e-12, atol=1e-14
    )
    e, rate = relaxed_deviation(e0, r0, t, k, c, m)
    np.testing.assert_allclose(e, sol.y[0], rtol=0, atol=1e-11)
    np.testing.assert_allclose(rate, sol.y[1], rtol=0, atol=1e-10)


def test_the_contact_start_is_the_first_crossing_a_scan_finds():
    rng = np.random.default_rng(3)
    n = 200
    A, phi, v = rng.uniform(0.02, 0.1, n), rng.uniform(0.1, 0.6, n), rng.uniform(2.5, 4.0, n)
    e0, r0 = rng.uniform(-0.012, 0.012, n), rng.uniform(-0.2, 0.2, n)
    height, g = A * np.sin(phi) + e0, 9.81
    dt = (v + np.sqrt(v * v + 2 * g * height)) / g
    omega = (2 * np.pi - phi) / dt
    k = rng.uniform(25.0, 1025.0, n)
    t = contact_start_time(height, v, A, phi, omega, e0, r0, g, k, 5.0, 1.0, guess=dt)
    assert np.isfinite(t).all()
    grid = np.linspace(1e-4, 2.0, 200001)[:, None]
    e, _ = relaxed_deviation(e0, r0, grid, k, 5.0, 1.0)
    gap = height + v * grid - g * grid**2 / 2 - A * np.sin(phi + omega * grid) - e
    first = np.argmax((gap[:-1] > 0) & (gap[1:] <= 0), axis=0)  # the first downward crossing
    assert np.all(np.abs(t - grid[first, 0]) <= 2e-5)
    # a ball that never comes down meets no racket: NaN (reason flight)
    assert np.isnan(contact_start_time(0.0, 3.0, 0.05, 0.3, 8.0, 0.0, 0.0, -9.81, 25.0, 5.0, 1.0, guess=0.6))


# --------------------------------------------------- the map against the simulator


@pytest.mark.parametrize("flight", RACKET_FLIGHTS)
@pytest.mark.parametrize("law", ARM_LAWS)
@pytest.mark.parametrize(
    ("k_r", "k_f"), [(K_LOW, K_LOW), (K_HIGH, K_HIGH), (K_HIGH, K_LOW)], ids=["low", "arm_high", "low_high"]
)
def test_map_and_fixed_contact_simulator_agree_for_every_flight_and_law(flight, law, k_r, k_f):
    """MODEL 9's check: 50 bounces, every row, to 1e-7; the simulator integrates the flight
    (the deviation's ODE, the contact found by its event), the map uses the closed forms."""
    cfg = load_config(overrides=[f"arm.law={law}"])
    p = impact_parameters(cfg, arm_stiffness=k_r)
    if flight == "persist":
        p = persist(p, k_f)
    c = control_parameters(cfg)
    A, xb, vb, xr = start_state([0.05], [0.3], [3.0], p.ball_radius)
    run = simulate_map(A, xb, vb, xr, 50, p, c)
    racket = sinusoid_racket(float(A[0]), c, p)
    assert isinstance(racket, PersistentSinusoidRacket if flight == "persist" else SinusoidRacket)
    cont = simulate_continuous(p, racket, (xb[0], vb[0]), (xr[0], np.nan), 50, contact_end="fixed")
    assert np.all(run.status == st.OK) and all(b["status"] == st.OK for b in cont.bounces)
    names = ("amplitude", "phase", "apex", "v_b") + (("deviation", "deviation_rate") if flight == "persist" else ())
    for name in names:
        ode = np.array([b[name] for b in cont.bounces])
        mapped = getattr(run, name)[0]
        scale = max(1.0, np.abs(mapped).max())
        assert np.abs(ode - mapped).max() / scale < 1e-7, name
    if flight == "persist":
        assert np.abs(run.deviation[0, 1:]).max() > 1e-3  # a deviation to carry, millimetres
    else:
        assert run.deviation is None


def test_persist_moves_the_ball_differently_from_reset():
    cfg = load_config()
    p = impact_parameters(cfg, arm_stiffness=K_HIGH)
    c = control_parameters(cfg)
    start = start_state([0.05], [0.3], [3.0], p.ball_radius)
    reset, kept = simulate_map(*start, 30, p, c), simulate_map(*start, 30, persist(p, K_LOW), c)
    assert np.abs(reset.apex - kept.apex).max() > 1e-3
    # the flight stiffness matters too
    arm = simulate_map(*start, 30, persist(p, K_HIGH), c)
    assert np.abs(arm.apex - kept.apex).max() > 1e-3


@pytest.mark.numba
@pytest.mark.parametrize("law", ARM_LAWS)
@pytest.mark.parametrize("limit", ["none", "velocity"])
def test_the_compiled_persist_map_is_the_numpy_map(law, limit):
    """The persist kernel against the numpy map: every status, every field to round-off,
    on parameters per row (both flight stiffnesses), starts that fail on the way
    (a phase, a ball that never rises) and a row without a defined contact."""
    cfg = load_config(overrides=[f"arm.law={law}"])
    rng = np.random.default_rng(9)
    n = 300
    p = impact_parameters(cfg, arm_stiffness=rng.uniform(K_LOW, K_HIGH, n), ball_mass=rng.uniform(0.01, 0.3, n))
    p = persist(p, np.where(rng.random(n) < 0.5, K_LOW, p.arm_stiffness))
    caps = {"none": {}, "velocity": {"velocity_cap": 0.9}}[limit]
    c = dataclasses.replace(control_parameters(cfg, gain=rng.uniform(0.0, 0.2, n)), **caps)
    A, xb, vb, xr = start_state(
        rng.uniform(0.03, 0.08, n), rng.uniform(0.1, 0.5, n), rng.uniform(2.8, 3.4, n), p.ball_radius
    )
    A[0], vb[1] = 1e-4, -1.0  # a phase failure, a ball that does not rise
    p = dataclasses.replace(p, ball_stiffness=np.where(np.arange(n) == 2, np.inf, p.ball_stiffness))  # no contact
    ref, fast = simulate_map(A, xb, vb, xr, 40, p, c), simulate_map_compiled(A, xb, vb, xr, 40, p, c)
    assert ref.status[0, 0] == st.PHASE and ref.status[1, 0] == st.NOT_RISING and ref.status[2, 0] == st.DIVERGED
    assert (ref.status[:, -1] == st.OK).sum() >= 100
    # Some rows never settle (the apex wanders between 0.3 and 0.75 m for 40 bounces) and
    # amplify round-off up to a millionfold, so two implementations part there by far more
    # than 1e-11 (3e-3 seen with numpy's AVX2 loops off), and now and then a status there
    # is round-off's. Each row's amplification is measured: the numpy map again with the
    # start amplitude nudged by +-1e-13 (some 500 ulps, far more than the engines'
    # rounding differences), its largest change so far along the row.
    nudged = [simulate_map(A * (1 + s), xb, vb, xr, 40, p, c) for s in (1e-13, -1e-13)]
    decided = np.all([(m.status == ref.status).all(axis=1) for m in nudged], axis=0)
    assert decided.mean() > 0.98, f"{(~decided).sum()} rows' statuses are round-off's"
    np.testing.assert_array_equal(fast.status[decided], ref.status[decided])
    for row in np.flatnonzero(~decided):  # a status round-off decides: one the nudged runs reach
        assert any((fast.status[row] == m.status[row]).all() for m in (ref, *nudged)), row
    names = ("amplitude", "phase", "flight", "omega", "apex", "x_b", "x_r", "v_b", "v_r", *PERSIST_ONLY)
    for name in names:
        a, b = getattr(fast, name)[decided], getattr(ref, name)[decided]
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b), err_msg=name)
        spread = np.max([np.nan_to_num(np.abs(getattr(m, name)[decided] - b)) for m in nudged], axis=0)
        bound = 1e-11 * np.nan_to_num(np.abs(b)) + 1e-13 + np.maximum.accumulate(spread, axis=1)
        off = np.nan_to_num(np.abs(a - b)) > bound
        assert not off.any(), f"{name}: {off.sum()} values part by more than 1e-11 and their row's spread"
    # and most values (the rows that settle) agree to 1e-11 without any allowance
    a, b = fast.amplitude[decided], ref.amplitude[decided]
    finite = np.isfinite(b)
    assert (np.abs(a - b)[finite] <= 1e-11 * np.abs(b[finite])).mean() > 0.9


def test_persist_without_a_flight_stiffness_is_refused_by_name():
    p = dataclasses.replace(impact_parameters(load_config()), racket_flight="persist")  # k_f NaN
    c = control_parameters(load_config())
    start = start_state([0.05], [0.3], [3.0], p.ball_radius)
    for call in (
        lambda: simulate_map(*start, 5, p, c),
        lambda: simulate_map_compiled(*start, 5, p, c),
        lambda: reduced_map(np.ones((2, 6)), p, c),
        lambda: sinusoid_racket(0.05, c, p),
    ):
        with pytest.raises(ValueError, match=r"racket.flight 'persist' needs flight_stiffness"):
            call()


def test_the_fig3_tables_measure_persist_s_flight_as_the_simulator_does():
    """The map's bounce table takes its flight (and times) from the contact's start, not
    the period law's dt, as the simulator measures it."""
    cfg = apply_reading(load_config(overrides=["simulation.contact_end=fixed"]), "persist_low")
    starts = cfg["fig3"]["starts"]
    mapped, (ode, _) = map_bounce_table(cfg, starts, 20), ode_bounce_table(cfg, starts, 20)
    for name in ("flight", "t", "apex"):
        np.testing.assert_allclose(mapped[name], ode[name], rtol=0, atol=1e-7, err_msg=name)
    p, c = impact_parameters(cfg), control_parameters(cfg)
    run = simulate_map(*start_state([0.05], [0.3], [3.0], p.ball_radius), 20, p, c)
    assert np.abs(run.contact_start - run.flight)[0, :-1].max() > 1e-5  # the two differ under persist


@pytest.mark.parametrize("cap", ["cap_amplitude_2m", "cap_velocity_2m"])
def test_a_computed_cap_under_persist_comes_from_persist_s_fixed_point(cap):
    cfg = apply_reading(load_config(overrides=["racket.flight=persist", "racket.flight_stiffness=low"]), cap)
    value = resolve_actuator(cfg)["actuator"]["max"]
    reset = resolve_actuator(apply_reading(load_config(), cap))["actuator"]["max"]
    assert value > 0 and abs(value - reset) > 1e-6


def test_an_unknown_racket_flight_is_refused_by_name():
    p = dataclasses.replace(impact_parameters(load_config()), racket_flight="glide")
    c = control_parameters(load_config())
    with pytest.raises(ValueError, match=r"racket.flight 'glide' is not one of \('reset', 'persist'\)"):
        simulate_map(*start_state([0.05], [0.3], [3.0], p.ball_radius), 5, p, c)
    with pytest.raises(ValueError, match="glide"):
        sinusoid_racket(0.05, c, p)
    with pytest.raises(ValueError, match="has 6 states, not 4"):
        reduced_map(np.ones((2, 4)), persist(p, K_LOW), c)


# --------------------------------------------------------- persist tends to reset


def test_persist_tends_to_reset_as_the_flight_stiffness_grows():
    """Critically damped (``c_r = 2 sqrt(k_f m_r)``): the deviation left at the next
    contact falls to nothing as ``k_f`` grows, and the cycle becomes reset's cycle from
    the same reference phase."""
    cfg = load_config()
    base = impact_parameters(cfg, arm_stiffness=K_HIGH)
    c = control_parameters(cfg)
    A, phi, v = 0.05, 0.3, 3.0
    x_u = A * np.sin(phi)
    e0, r0 = np.array([0.01]), np.array([-0.2])
    dt = flight_time(x_u + e0[0], v, base.gravity)  # the period law's, from the ball's height
    reset = contact_cycle(
        np.array([A]), np.array([phi]), np.array([dt]), np.array([x_u + base.ball_radius]), np.array([v]), base, c
    )
    left, gaps = [], []
    for k_f in (1e2, 1e3, 1e4, 1e5, 1e6):
        p = dataclasses.replace(persist(base, k_f), arm_damping=2 * np.sqrt(k_f * base.racket_mass))
        x_b = x_u + e0 + p.ball_radius  # the reduced state's ball, at the racket x_u + e
        cyc = contact_cycle(
            np.array([A]), np.array([phi]), np.array([dt]), x_b, np.array([v]), p, c, deviation=(e0, r0)
        )
        arm = (k_f, p.arm_damping, p.racket_mass)
        e_c, r_c = relaxed_deviation(e0, r0, cyc.contact_start, *arm)
        left.append(max(abs(e_c[0]), abs(r_c[0]) / np.sqrt(k_f)))
        # the contact itself runs with reset's damping, so compare with reset at that damping
        ref = contact_cycle(
            np.array([A]),
            np.array([phi]),
            np.array([dt]),
            np.array([x_u + base.ball_radius]) + e0,
            np.array([v]),
            dataclasses.replace(base, arm_damping=p.arm_damping),
            c,
        )
        gaps.append(abs(cyc.v_b[0] - ref.v_b[0]) + abs(cyc.x_r[0] - ref.x_r[0]))
    assert np.all(np.diff(left) < 0) and left[-1] < 1e-12
    assert gaps[-1] < 1e-9 < gaps[0]
    assert abs(cyc.v_b[0] - reset.v_b[0]) > 1e-3  # reset's own damping is another contact


# ----------------------------------------------- symbolic map, fixed points, eigen


@pytest.mark.parametrize("law", ARM_LAWS)
@pytest.mark.parametrize("limit", ["none", "amplitude", "velocity"])
def test_the_6_state_symbolic_map_and_jacobian(symbolic_map, law, limit):
    """The generated persist variant against the numpy map (values, status codes) and
    central differences of it (the 6x6 Jacobian through the implicit contact start)."""
    rng = np.random.default_rng(21)
    n = 120
    cfg = load_config(overrides=[f"arm.law={law}"])
    p = persist(impact_parameters(cfg, arm_stiffness=rng.uniform(K_LOW, K_HIGH, n)), rng.uniform(K_LOW, K_HIGH, n))
    caps = {"none": {}, "amplitude": {"amplitude_cap": 0.06}, "velocity": {"velocity_cap": 0.5}}[limit]
    c = dataclasses.replace(control_parameters(cfg), **caps)
    assert c.limit == limit
    X = np.column_stack(
        [
            rng.uniform(0.03, 0.08, n),
            rng.uniform(0.1, 0.5, n),
            rng.uniform(0.5, 0.7, n),
            rng.uniform(2.8, 3.4, n),
            rng.uniform(-0.01, 0.01, n),
            rng.uniform(-0.1, 0.1, n),
        ]
    )
    ref, code = reduced_map(X, p, c)
    sym, sym_code = symbolic_map.map(X, p, c, return_status=True)
    ok = code == st.OK
    assert ok.sum() >= 60
    np.testing.assert_array_equal(sym_code, code)
    np.testing.assert_allclose(sym[ok], ref[ok], rtol=1e-10, atol=1e-12)
    J = symbolic_map.jacobian(X, p, c)
    J_fd = reduced_jacobian_fd(X, p, c)
    if limit != "none":  # off the cap's kink, where the derivative is defined
        free = reduced_map(X, p, control_parameters(cfg))[0][:, 0]
        bound = 0.06 if limit == "amplitude" else 0.5 * X[:, 2] / (2 * np.pi - X[:, 1])
        ok &= np.abs(free - bound) > 1e-3 * bound
    good = ok & np.isfinite(J_fd).all(axis=(1, 2))
    assert good.sum() >= 40
    err = np.linalg.norm(J[good] - J_fd[good], axis=(1, 2)) / np.linalg.norm(J_fd[good], axis=(1, 2))
    assert err.max() <= 1e-6
    # entry by entry too (the deviation's columns are millimetres, which a norm would hide),
    # where the next phase's asin is far from its branch point and central differences are
    # accurate to that level
    fine = good & (np.abs(np.sin(ref[:, 1])) < 0.9)
    assert fine.sum() >= 40
    assert (np.abs(J[fine] - J_fd[fine]) <= 1e-6 * np.maximum(1.0, np.abs(J_fd[fine])) + 1e-7).all()
    _, J2, code2 = symbolic_map.map_and_jacobian(X, p, c)
    np.testing.assert_array_equal(code2, code)
    np.testing.assert_allclose(J2[ok], J[ok], rtol=1e-12, atol=1e-12)  # another CSE of the same expressions


@pytest.mark.parametrize("k_f", [K_LOW, K_HIGH])
def test_persist_fixed_points_are_fixed_points_of_the_6_state_map(symbolic_map, k_f):
    cfg = load_config()
    heights = np.array([0.3, 0.5, 1.0, 1.5])
    p = persist(impact_parameters(cfg, arm_stiffness=np.full(4, K_HIGH)), k_f)
    c = control_parameters(cfg, target_height=heights)
    fp = solve_fixed_points(p, c)
    assert fp.converged.all() and fp.state.shape == (4, 6)
    nxt, code = reduced_map(fp.state, p, c)
    assert np.all(code == st.OK) and np.abs(nxt - fp.state).max() <= 1e-11
    A, phi, _, V, e, _ = fp.state.T
    apex = A * np.sin(phi) + e + cfg["ball"]["radius"] + V * V / (2 * cfg["gravity"])
    np.testing.assert_allclose(apex, heights, rtol=1e-9)
    assert np.abs(e).min() > 1e-5  # a deviation is carried at the fixed point
    reset = solve_fixed_points(dataclasses.replace(p, racket_flight="reset"), c)
    assert np.abs(reset.state[:, 0] - A).max() > 1e-5  # another model, another orbit
    # the eigenvalues: dt stays redundant (a structural zero), symbolic and numeric agree
    J = symbolic_map.jacobian(fp.state, p, c)
    result = analyse(J)
    assert np.abs(result["eigenvalues"][:, -1]).max() < 1e-9
    fd = analyse(reduced_jacobian_fd(fp.state, p, c))
    np.testing.assert_allclose(result["spectral_radius"], fd["spectral_radius"], rtol=1e-6)
    assert set(result["dominant_state"].ravel()) <= set(PERSIST_STATE_NAMES)


# ------------------------------------------------- the config, the readings, stages


@pytest.mark.parametrize("reading", ["persist_arm", "persist_low"])
def test_the_readings_build_persist_parameters_for_the_simplified_model_only(reading):
    cfg = apply_reading(load_config(), reading)
    assert cfg["racket"]["flight"] == "persist"
    p = impact_parameters(cfg, arm_stiffness=K_HIGH)
    assert p.racket_flight == "persist"
    assert p.flight_stiffness == (K_HIGH if reading == "persist_arm" else cfg["study"]["stiffness_low"])
    swept = swept_impact_parameters(
        cfg, ball_mass=0.1, quality_factor=5.0, arm_stiffness=np.array([300.0]), contact_time=0.025
    )
    assert swept.racket_flight == "persist"
    np.testing.assert_array_equal(
        swept.flight_stiffness, [300.0] if reading == "persist_arm" else cfg["study"]["stiffness_low"]
    )
    # the Matsuoka loop's arm carries its own deviation (MODEL 8): reset, and racket.flight
    # out of its slices; persist_arm also sets the loop's counterpart, k_r in flight
    assert matsuoka_impact(cfg).racket_flight == "reset"
    counterpart = reading == "persist_arm"
    assert cfg["matsuoka"]["arm"]["stiffness_schedule"] == ("always" if counterpart else "contact")
    for rule in ("matsuoka_stability_shard", "matsuoka_calibration"):
        assert (stage_slice(cfg, rule) == stage_slice(load_config(), rule)) is not counterpart
    assert stage_slice(cfg, "eigen_sweep")["racket"]["flight"] == "persist"
    assert (calibration_fingerprint(cfg) == calibration_fingerprint(load_config())) is not counterpart
    assert ("matsuoka_highest" in recomputed_tables(load_config(), cfg)) is counterpart
    assert "eigen_sweep" in recomputed_tables(load_config(), cfg)


def test_the_default_is_reset_and_reads_no_flight_stiffness():
    cfg = load_config()
    assert (cfg["racket"]["flight"], cfg["racket"]["flight_stiffness"]) == ("reset", "arm")
    p = impact_parameters(cfg)
    assert p.racket_flight == "reset" and np.isnan(p.flight_stiffness)


@pytest.mark.parametrize(
    ("override", "allowed"),
    [("racket.flight=glide", "reset"), ("racket.flight=Persist", "persist"), ("racket.flight_stiffness=high", "low")],
)
def test_a_bad_racket_flight_is_a_config_error_naming_the_key(override, allowed):
    with pytest.raises(ConfigError) as info:
        load_config(overrides=[override])
    message = str(info.value)
    assert override.split("=")[0] in message and allowed in message and "\n" not in message


def test_the_eigen_sweep_under_persist_has_six_eigenvalues_and_a_structural_zero(symbolic_map):
    small = ["eigen_sweep.ball_mass={start: 0.05, stop: 0.15, num: 3}", "eigen_sweep.gains=[0.1]"]
    cfg = apply_reading(load_config(overrides=small), "persist_low")
    sweep = eigen_sweep_table(cfg, jacobian=symbolic_map.jacobian)
    assert sweep.converged.all() and {"e", "e_rate", "ev5_abs", "p5_e_rate", "branch5_re"} <= set(sweep.columns)
    assert (sweep.ev5_abs < 1e-9).all()
    assert _zero_eigenvalue({"eigen_sweep": sweep}, None, None).value < 1e-9
    reset = eigen_sweep_table(load_config(overrides=small), jacobian=symbolic_map.jacobian)
    assert "ev5_abs" not in reset and "e" not in reset
    assert np.abs(sweep.spectral_radius.to_numpy() - reset.spectral_radius.to_numpy()).max() > 1e-3
    attribution = eigen_attribution_table(sweep)
    assert set(attribution.state) == set(PERSIST_STATE_NAMES)


def test_the_fixed_point_command_and_the_boundary_under_persist(tmp_path):
    """``bbstudy fixed-point`` / ``boundary`` (their stages) report the six states, five
    nonzero eigenvalues and a boundary found by continuation on the 6-state map."""
    from bbstudy.stages import boundary, fixed_point

    cfg = apply_reading(load_config(), "persist_low")
    out = fixed_point(cfg, cache=tmp_path)
    assert out["found"] and {"e", "e_rate"} <= set(out) and len(out["eigenvalues"]) == 6
    assert abs(out["e"]) > 1e-4 and out["eigenvalues"][-1]["abs"] < 1e-9
    reset = fixed_point(load_config(), cache=tmp_path)
    assert "e" not in reset and len(reset["eigenvalues"]) == 4
    high = ["arm.stiffness=1025"]  # k_f = K_low: the deviation of a stiff contact relaxes slowly
    edge = boundary(apply_reading(load_config(overrides=high), "persist_low"), cache=tmp_path)
    assert edge["found"] and set(edge["fixed_point"]) == set(PERSIST_STATE_NAMES)
    assert abs(edge["modulus"] - 1.0) < 1e-9
    reset_edge = boundary(load_config(overrides=high), cache=tmp_path)
    assert abs(edge["gain_critical"] - reset_edge["gain_critical"]) > 1e-3
