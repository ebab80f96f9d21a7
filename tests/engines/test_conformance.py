"""One conformance matrix: every engine against its reference under every value of every
model option it reaches, generated from the options registry
(:data:`bbstudy.model.readings.OPTION_VALUES`), so that a new option value is tested in
every engine by adding it there.

The simplified model: the numpy map against the continuous simulator with the map's
fixed contact (to round-off), the compiled map against the numpy map, and the symbolic
Jacobian against central differences of the numeric map, at states along the map's runs.
The Matsuoka loop: the exact engine against the compiled DOP853 at tight tolerances on
the runs that are not sensitive to a 1e-12 m nudge, and the compiled DOP853 against
scipy's reference.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from bbstudy.config import load_config
from bbstudy.engines.fast.map_loop import simulate_map_compiled
from bbstudy.engines.map import reduced_map, simulate_map, start_state
from bbstudy.engines.ode import simulate_continuous
from bbstudy.model import status as st
from bbstudy.model.parameters import control_parameters, impact_parameters
from bbstudy.model.racket import sinusoid_racket
from bbstudy.model.readings import OPTION_VALUES

sys.path.insert(0, str(Path(__file__).resolve().parent))
from loop_cases import K_HIGH, K_LOW, apart, release, sensitive, setup  # tests/engines/loop_cases.py

#: what else a value needs to act (its other keys keep the config's values): the flight
#: stiffness acts under persist only, and a cap needs a value that binds at these starts
ACTS_WITH: dict[tuple[str, object], tuple[str, ...]] = {
    ("racket.flight_stiffness", "arm"): ("racket.flight=persist",),
    ("racket.flight_stiffness", "low"): ("racket.flight=persist",),
    ("actuator.limit", "amplitude"): ("actuator.max=0.04",),
    ("actuator.limit", "velocity"): ("actuator.max=0.4",),
}
#: options that choose which values the equations run with, not the equations: no
#: engine to hold to them (the calibration's search and its checks test them)
NOT_EQUATIONS = {"matsuoka.calibration.per_stiffness": "which calibrated values the loop runs with"}


def _case(value):
    return f"{value.option}={value.value}"


def _overrides(value):
    return (f"{value.option}={value.value}", *ACTS_WITH.get((value.option, value.value), ()))


SIMPLIFIED = [v for v in OPTION_VALUES if "simplified" in v.models and v.option not in NOT_EQUATIONS]
MATSUOKA = [v for v in OPTION_VALUES if "matsuoka" in v.models and v.option not in NOT_EQUATIONS]


def _default_of(value):
    """The value its option takes by default (the registry lists it first)."""
    return next(v for v in OPTION_VALUES if v.option == value.option)


#: the loop's cases: each value other than its option's default, and the configured model
#: once (every option at its default: the loop's runs are seconds each)
MATSUOKA_CASES = [None, *(v for v in MATSUOKA if v != _default_of(v))]


def test_every_option_value_is_in_the_matrix_or_said_why_not():
    """A value of the registry is tested in the engines of each model it reaches, unless
    its option chooses values rather than equations (said in NOT_EQUATIONS)."""
    for value in OPTION_VALUES:
        if value.option in NOT_EQUATIONS:
            continue
        assert ("simplified" in value.models) == (value in SIMPLIFIED), _case(value)
        if "matsuoka" in value.models:  # its own case, or a default: the configured model's case
            assert value in MATSUOKA_CASES or (value == _default_of(value) and None in MATSUOKA_CASES), _case(value)
        else:
            assert value not in MATSUOKA_CASES, _case(value)
    assert set(NOT_EQUATIONS) <= {v.option for v in OPTION_VALUES}
    assert {k for k, _ in ACTS_WITH} <= {v.option for v in OPTION_VALUES}


# ------------------------------------------------------------------ the simplified model

#: end-of-contact starts (A_0, phi_0, v_b0) and the gain: stable runs that bounce near
#: the default target
STARTS = ([0.03, 0.05], [0.2, 0.1], [2.6, 3.0])
GAIN = 0.05
BOUNCES = 20


def _simplified(value, arm_stiffness):
    cfg = load_config(overrides=list(_overrides(value)))
    p = impact_parameters(cfg, arm_stiffness=arm_stiffness)
    c = control_parameters(cfg, gain=GAIN)
    return cfg, p, c


def _map_run(p, c, engine=simulate_map):
    A, xb, vb, xr = start_state(*(np.array(s) for s in STARTS), p.ball_radius)
    return engine(A, xb, vb, xr, BOUNCES, p, c)


@pytest.mark.parametrize("value", [v for v in SIMPLIFIED if v != _default_of(v)], ids=_case)
def test_each_value_changes_the_map(value):
    """Every value other than its option's default moves the map's runs (at K_high, where
    the damping rules differ from the fixed damping), so the engines above agree on
    different equations, not on one that ignores the option."""
    context = ACTS_WITH.get((value.option, value.value), ())
    base = load_config(overrides=[_case(_default_of(value)), *context])
    p0, c0 = impact_parameters(base, arm_stiffness=K_HIGH), control_parameters(base, gain=GAIN)
    _, p, c = _simplified(value, K_HIGH)
    moved = np.abs(_map_run(p, c).apex - _map_run(p0, c0).apex)
    assert np.nanmax(moved) > 1e-6, _case(value)


@pytest.mark.parametrize("arm_stiffness", [K_LOW, K_HIGH])
@pytest.mark.parametrize("value", SIMPLIFIED, ids=_case)
def test_the_map_is_the_continuous_simulator_with_its_fixed_contact(value, arm_stiffness):
    """The numpy map against the continuous DOP853 simulator with the map's fixed contact
    time, 20 bounces from two starts: every amplitude and apex within 1e-7 (relative to
    1 m), the same statuses."""
    _, p, c = _simplified(value, arm_stiffness)
    run = _map_run(p, c)
    assert (run.status == st.OK).all(), run.status
    for i in range(len(STARTS[0])):
        A, xb, vb, xr = start_state(*(np.array([s[i]]) for s in STARTS), p.ball_radius)
        gen = sinusoid_racket(float(A[0]), c, p)
        cont = simulate_continuous(p, gen, (xb[0], vb[0]), (xr[0], np.nan), BOUNCES, contact_end="fixed")
        assert [b["status"] for b in cont.bounces] == [st.OK] * BOUNCES
        for name in ("amplitude", "apex", "v_b"):
            ode = np.array([b[name] for b in cont.bounces])
            scale = max(1.0, np.abs(getattr(run, name)[i]).max())
            assert np.abs(ode - getattr(run, name)[i]).max() / scale < 1e-7, name


@pytest.mark.numba
@pytest.mark.parametrize("value", SIMPLIFIED, ids=_case)
def test_the_compiled_map_is_the_numpy_map(value):
    """The compiled map against the numpy map on the same starts: the same statuses,
    every state within 1e-12 (relative to 1)."""
    _, p, c = _simplified(value, K_HIGH)
    ref, got = _map_run(p, c), _map_run(p, c, simulate_map_compiled)
    np.testing.assert_array_equal(got.status, ref.status)
    for name in ("amplitude", "phase", "flight", "apex", "v_b"):
        a, b = getattr(got, name), getattr(ref, name)
        assert np.nanmax(np.abs(a - b) / np.maximum(np.abs(b), 1.0)) < 1e-12, name


def _reduced_states(run):
    """The reduced map's states (A, phi, dt, v_b[, e, e']) along a map run."""
    columns = [run.amplitude, run.phase, run.flight, run.v_b]
    if run.deviation is not None:
        columns += [run.deviation, run.deviation_rate]
    return np.stack([c[:, :-1].ravel() for c in columns], axis=1)


@pytest.mark.parametrize("arm_stiffness", [K_LOW, K_HIGH])
@pytest.mark.parametrize("value", SIMPLIFIED, ids=_case)
def test_the_symbolic_jacobian_is_the_numeric_map_s_derivative(value, arm_stiffness, symbolic_map):
    """The generated Jacobian against central differences of the numeric reduced map at
    the states of the map's runs: relative error (Frobenius) at most 1e-6."""
    _, p, c = _simplified(value, arm_stiffness)
    X = _reduced_states(_map_run(p, c))
    J = symbolic_map.jacobian(X, p, c)
    n = X.shape[1]
    fd = np.empty((X.shape[0], n, n))
    for j in range(n):
        h = 1e-6 * np.maximum(np.abs(X[:, j]), 1e-3)
        plus, minus = X.copy(), X.copy()
        plus[:, j] += h
        minus[:, j] -= h
        (fp, cp), (fm, cm) = reduced_map(plus, p, c), reduced_map(minus, p, c)
        assert (cp == st.OK).all() and (cm == st.OK).all(), _case(value)
        fd[:, :, j] = (fp - fm) / (2.0 * h[:, None])
    err = np.linalg.norm(J - fd, axis=(1, 2)) / np.linalg.norm(fd, axis=(1, 2))
    assert err.max() <= 1e-6, err.max()


# ---------------------------------------------------------------------- the Matsuoka loop


@pytest.mark.numba
@pytest.mark.parametrize("arm_stiffness", [K_LOW, K_HIGH])
@pytest.mark.parametrize("value", MATSUOKA_CASES, ids=lambda v: "default" if v is None else _case(v))
def test_the_loop_s_three_engines_agree(value, arm_stiffness):
    """20 bounces from the same releases: on the runs that are not sensitive, the exact
    engine against the compiled DOP853 (the same statuses at rtol = atol = 1e-13, 5e-14,
    3e-14; apexes within 1e-8 m plus twice DOP853's own spread), and three runs on scipy's
    reference at 1e-13 against the compiled DOP853 (the same statuses, apexes within
    1e-6 m)."""
    from bbstudy.engines.fast import exact as ex
    from bbstudy.engines.fast import loop
    from bbstudy.engines.ode import apex_series, simulate_matsuoka

    n = 20
    mp, impact, P = setup(() if value is None else _overrides(value), arm_stiffness)
    Y0, c0, tau0 = release(mp, impact, 8, seed=11)
    got = ex.simulate_exact(Y0, c0, tau0, P, n, t0=mp.warmup)
    refs = [loop.simulate_fast(Y0, c0, tau0, P, n, rtol=tol, atol=tol, t0=mp.warmup) for tol in (1e-13, 5e-14, 3e-14)]
    calm = np.flatnonzero(~sensitive(Y0, c0, tau0, P, n, mp.warmup, got)[0])
    assert calm.size >= 4, calm
    for ref in refs:
        np.testing.assert_array_equal(got.status[calm], ref.status[calm])
    coarse = refs[0].apex[calm]
    spread = np.max([apart(coarse, r.apex[calm]) for r in refs[1:]], axis=0)
    d = apart(got.apex[calm], coarse)
    assert not (d > 1e-8 + 2.0 * spread).any(), (d, spread)
    for i in calm[:3]:
        run, _ = simulate_matsuoka(mp, impact, Y0[i, 0], Y0[i, 1], n, rtol=1e-13, atol=1e-13, states=Y0[i, 2:])
        apex, status = apex_series(run, n)
        np.testing.assert_array_equal(status, refs[0].status[i])
        assert apart(apex, refs[0].apex[i]).max() < 1e-6, (i, apart(apex, refs[0].apex[i]))
