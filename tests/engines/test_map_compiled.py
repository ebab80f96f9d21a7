"""The compiled map (bbstudy.engines.fast.simulate_map_compiled, numba) against the numpy
reference (bbstudy.engines.map.simulate_map): statuses row for row, values to round-off."""

from __future__ import annotations

from dataclasses import fields, replace

import numba
import numpy as np
import pytest

from bbstudy.config import load_config
from bbstudy.engines.fast import simulate_map_compiled
from bbstudy.engines.map import PERSIST_ONLY, MapRun, simulate_map, start_state
from bbstudy.model import status as st
from bbstudy.model.contact import contact_defined
from bbstudy.model.parameters import ControlParameters, control_parameters, impact_parameters

pytestmark = pytest.mark.numba

# the reset cycle's fields (persist's own are tested in tests/model/test_racket_flight.py)
FIELDS = [f.name for f in fields(MapRun) if f.name != "status" and f.name not in PERSIST_ONLY]


def _assert_agree(ref, new, rtol=1e-12):
    """Statuses identical, NaN where the reference is NaN, values within ``rtol`` of each
    value and of the field's scale (its largest magnitude).

    The scale term is for fields that pass through zero: a phase of 4e-5 rad is the
    difference of terms of order one, so it carries their absolute round-off (2e-16 seen
    with numpy's AVX2 loops off), which is 5e-12 of the value itself.
    """
    np.testing.assert_array_equal(new.status, ref.status)
    assert new.status.dtype == ref.status.dtype
    for name in FIELDS:
        r, n = getattr(ref, name), getattr(new, name)
        assert r.shape == n.shape, name
        np.testing.assert_array_equal(np.isnan(n), np.isnan(r), err_msg=name)
        scale = float(np.abs(r[np.isfinite(r)]).max(initial=0.0))
        np.testing.assert_allclose(n, r, rtol=rtol, atol=rtol * scale, err_msg=name)


def _random_starts(rng, n, radius):
    return start_state(rng.uniform(0.02, 0.08, n), rng.uniform(-0.4, 0.5, n), rng.uniform(2.0, 4.0, n), radius)


def _both(A, xb, vb, xr, K, p, c):
    return simulate_map(A, xb, vb, xr, K, p, c), simulate_map_compiled(A, xb, vb, xr, K, p, c)


def test_random_batch_with_scalar_parameters(default_config):
    p, c = impact_parameters(default_config), control_parameters(default_config)
    rng = np.random.default_rng(1)
    ref, new = _both(*_random_starts(rng, 3000, p.ball_radius), 60, p, c)
    _assert_agree(ref, new)
    assert (ref.final_status == st.OK).any()


def test_random_batch_with_parameters_per_row(default_config):
    """Mixed masses and stiffnesses (repeated sets, so several rows share their modes),
    gains and heights per row: some runs settle, others fail in every way."""
    rng = np.random.default_rng(2)
    n = 4000
    masses = rng.choice([0.01, 0.03, 0.05, 0.1, 0.2, 0.3], n)
    stiffness = rng.uniform(25.0, 2000.0, n)
    p = impact_parameters(default_config, ball_mass=masses, arm_stiffness=stiffness)
    c = ControlParameters(gain=rng.uniform(0.01, 1.5, n), target_height=rng.uniform(0.1, 3.0, n))
    ref, new = _both(*_random_starts(rng, n, p.ball_radius), 60, p, c)
    _assert_agree(ref, new)
    codes = set(np.unique(ref.final_status))
    assert {st.OK, st.PHASE, st.DIVERGED} <= codes, codes


def test_every_failure_path_at_the_first_row(default_config):
    """phase, flight, not_rising and diverged (bad amplitude, speed, NaN or inf starts,
    undefined contact), and first failure wins when several apply."""
    cfg = default_config
    r = cfg["ball"]["radius"]
    masses = np.full(14, cfg["ball"]["mass"])
    masses[[8, 9]] = 1e308  # k_b and the contact matrix overflow: no contact (diverged)
    p = impact_parameters(cfg, ball_mass=masses)
    assert list(contact_defined(p)).count(False) == 2
    c = control_parameters(cfg)
    A, xb, vb, xr = (np.array(a, float) for a in start_state(np.full(14, 0.05), np.full(14, 0.2), np.full(14, 3.0), r))
    A[1] = -0.05  # diverged: A <= 0
    vb[2] = 2e3  # diverged: |v_b| above the bound
    A[3] = np.nan  # diverged: NaN start
    vb[4] = np.inf  # diverged
    xr[5] = 2 * A[5]  # phase: |x_r| > A
    vb[6] = -1.0  # not_rising
    xb[7], vb[7] = r - 1.0, 0.1  # flight: no positive root
    xr[9] = 2 * A[9]  # undefined contact, but phase fails first
    xr[10] = np.nan  # phase (NaN x_r)
    xb[11] = np.nan  # flight (NaN x_b)
    xb[12] = -np.inf  # flight
    xb[13] = np.inf  # an infinite flight passes eq. (8); the amplitude law then diverges
    ref, new = _both(A, xb, vb, xr, 5, p, c)
    _assert_agree(ref, new)
    expected = [st.OK, st.DIVERGED, st.DIVERGED, st.DIVERGED, st.DIVERGED, st.PHASE, st.NOT_RISING, st.FLIGHT]
    expected += [st.DIVERGED, st.PHASE, st.PHASE, st.FLIGHT, st.FLIGHT]
    np.testing.assert_array_equal(new.status[:13, 0], expected)
    assert new.status[13, 0] == st.OK and new.status[13, -1] != st.OK


#: schema-valid extremes (as tests/faults/test_numeric_extremes.py): the contact undefined
#: (k_b, c_b or the contact matrix overflow), or a defined contact whose laws overflow
EXTREMES = [
    "ball.mass=1e308",
    "impact.contact_time=1e-308",
    "racket.mass=1e308",
    "arm.stiffness=1e308",
    "ball.radius=1e308",
    "control.gain=1e308",
    "control.target_height=1e308",
    "gravity=1e308",
    "gravity=1e-300",
    "arm.damping=1e308",
    "ball.quality_factor=1e-300",
    "impact.contact_time=1e6",
]


@pytest.mark.parametrize("override", EXTREMES)
def test_schema_valid_extremes_fail_alike(override):
    cfg = load_config(None, [override])
    p, c = impact_parameters(cfg), control_parameters(cfg)
    rng = np.random.default_rng(3)
    ref, new = _both(*_random_starts(rng, 50, cfg["ball"]["radius"]), 10, p, c)
    _assert_agree(ref, new)
    assert (ref.final_status != st.OK).any()


def test_tiny_gravity_fails_alike(default_config):
    """An infinite flight (g = 1e-308) passes eq. (8); the amplitude law then diverges."""
    p = replace(impact_parameters(default_config), gravity=1e-308)
    starts = _random_starts(np.random.default_rng(4), 40, default_config["ball"]["radius"])
    _assert_agree(*_both(*starts, 10, p, control_parameters(default_config)))


def test_failures_later_in_the_runs(default_config):
    """Runs that fail after some bounces keep their first failure (sticky, NaN after)."""
    p = impact_parameters(default_config)
    rng = np.random.default_rng(5)
    n = 2000
    c = ControlParameters(gain=rng.uniform(0.5, 3.0, n), target_height=rng.uniform(0.1, 3.0, n))
    ref, new = _both(*_random_starts(rng, n, p.ball_radius), 40, p, c)
    _assert_agree(ref, new)
    first = np.argmax(new.status != st.OK, axis=1)
    failed = new.final_status != st.OK
    assert (first[failed] > 0).sum() > 100  # many fail later than at row 0
    for i in np.flatnonzero(failed)[:50]:
        assert (new.status[i, first[i] :] == new.status[i, first[i]]).all()
        assert np.isnan(new.apex[i, first[i] :]).all()


def test_one_bad_row_leaves_the_others_unchanged(default_config):
    cfg = default_config
    masses = np.array([0.05, 1e308, 0.08, 0.05])
    p = impact_parameters(cfg, ball_mass=masses)
    c = control_parameters(cfg)
    A, xb, vb, xr = (np.array(a) for a in start_state(np.full(4, 0.05), np.full(4, 0.2), np.full(4, 3.0), 0.02))
    A[3] = np.nan
    batch = simulate_map_compiled(A, xb, vb, xr, 20, p, c)
    assert list(batch.final_status) == [st.OK, st.DIVERGED, st.OK, st.DIVERGED]
    for i in (0, 2):
        alone = impact_parameters(cfg, ball_mass=masses[i])
        one = simulate_map_compiled(A[i : i + 1], xb[i : i + 1], vb[i : i + 1], xr[i : i + 1], 20, alone, c)
        for name in FIELDS:
            np.testing.assert_array_equal(getattr(batch, name)[i], getattr(one, name)[0], err_msg=name)


def test_same_bits_twice_and_on_one_or_two_threads(default_config):
    p, c = impact_parameters(default_config), control_parameters(default_config)
    starts = _random_starts(np.random.default_rng(6), 5000, p.ball_radius)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = simulate_map_compiled(*starts, 40, p, c)
        again = simulate_map_compiled(*starts, 40, p, c)
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        two = simulate_map_compiled(*starts, 40, p, c)
    finally:
        numba.set_num_threads(before)
    for other in (again, two):
        np.testing.assert_array_equal(other.status, one.status)
        for name in FIELDS:
            assert getattr(other, name).tobytes() == getattr(one, name).tobytes(), name


def test_shapes_and_what_it_refuses(default_config):
    p, c = impact_parameters(default_config), control_parameters(default_config)
    A, xb, vb, xr = start_state(0.05, 0.2, 3.0, p.ball_radius)  # one run, as scalars
    ref, new = _both(A, xb, vb, xr, 7, p, c)
    _assert_agree(ref, new)
    assert new.status.shape == (1, 7)
    empty = simulate_map_compiled(np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0), 3, p, c)
    assert empty.apex.shape == (0, 3) and empty.status.shape == (0, 3)
    with pytest.raises(NotImplementedError, match="simulate_map"):
        simulate_map_compiled(A, xb, vb, xr, 3, p, c, schedule=lambda k: p)


def test_parameter_sets_group_rows_by_their_bits():
    from bbstudy.engines.fast.map_loop import map_parameter_sets
    from bbstudy.model.parameters import ImpactParameters

    mass = np.array([0.1, 0.2, 0.1, np.nan, -0.0, 0.0, np.nan, 0.2])
    stiff = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 2.0])
    p = ImpactParameters(mass, 0.02, 3 * stiff, 1.0, 0.3, stiff, 1.0, 0.02, 9.81)
    sets, index = map_parameter_sets(p, mass.size)
    assert sets.ball_mass.shape == (6,) and index.dtype == np.int64
    for name in ("ball_mass", "arm_stiffness", "ball_radius"):
        got = getattr(sets, name)[index]
        want = np.broadcast_to(getattr(p, name), mass.shape)
        assert got.tobytes() == np.ascontiguousarray(want, float).tobytes(), name
    scalar, zeros = map_parameter_sets(ImpactParameters(*([1.0] * 9)), 4)
    assert scalar.ball_mass.shape == (1,) and list(zeros) == [0] * 4
