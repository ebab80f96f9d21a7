"""The exact engine of the Matsuoka loop (bbstudy.engines.fast.exact): its pieces against
the model's right-hand sides and scipy's matrix exponential, its event search on crossings
made to be close, and its runs against the compiled DOP853 at a tight tolerance."""

from __future__ import annotations

import itertools
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from bbstudy.config import load_config
from bbstudy.engines.fast import dop853 as kn
from bbstudy.engines.fast import exact as ex
from bbstudy.engines.fast import loop

sys.path.insert(0, str(Path(__file__).resolve().parent))
from loop_cases import K_HIGH, K_LOW  # tests/engines/loop_cases.py: the loop's runs and their checks
from loop_cases import apart as _apart
from loop_cases import release as _release
from loop_cases import sensitive as _sensitive
from loop_cases import setup as _setup

pytestmark = pytest.mark.numba


#: the arm's options (MODEL 9 items 2 and 3): each law with the fixed damping, each damping
#: rule with the impedance law
ARM_OPTIONS = {
    "impedance": (),
    "anchored": ("arm.law=anchored",),
    "printed": ("arm.law=printed",),
    "damping_ratio": ("arm.damping_rule=damping_ratio",),
    "proportional": ("arm.damping_rule=proportional",),
}
#: a filter stiffness other than K_low and the schedule ``always``: under a damping rule the
#: filter's, the flight's and the contact's dampers then all differ from arm.damping
EVERY_DAMPER = ("matsuoka.arm.filter_stiffness=50.0", "matsuoka.arm.stiffness_schedule=always")


def _built(P, tau):
    pieces = ex.new_pieces(1)[0]  # a record per piece
    for piece in range(ex.N_PIECES):
        ex.build_piece(P, tau, piece, pieces)
    return tuple(pieces[name] for name in ("At", "Phi", "R", "Beta", "h", "E"))


def _piece_states(seed, c, per_piece=5):
    """``(piece, phase, z)``: random augmented states whose neurons have each piece's
    signs, ``c`` the tonic input."""
    rng = np.random.default_rng(seed)
    for piece in range(ex.N_PIECES):
        s1, s2 = (piece >> 1) & 1, piece & 1
        for _ in range(per_piece):
            z = rng.normal(size=12)
            z[ex.U1] = abs(z[ex.U1]) * (1 if s1 else -1)
            z[ex.U2] = abs(z[ex.U2]) * (1 if s2 else -1)
            z[ex.CC], z[ex.ONE] = c, 1.0
            yield piece, piece // 4, z


@pytest.mark.parametrize("schedule", ["contact", "always"])
@pytest.mark.parametrize("arm_stiffness", [K_LOW, K_HIGH])
def test_each_piece_is_the_model_s_right_hand_side(schedule, arm_stiffness):
    """A piece's matrix times the augmented state is the reference's derivative (the
    compiled DOP853's right-hand sides, which tests/engines/test_fast.py holds to scipy's)
    at random states whose neurons have the piece's signs: flight, contact, warm-up."""
    _mp, _impact, P = _setup(
        [f"matsuoka.arm.stiffness_schedule={schedule}", "matsuoka.coupling.gain=0.3"], arm_stiffness
    )
    tau, c = 0.07, 0.65
    At = _built(P, tau)[0]
    out = np.empty(12)
    for piece, phase, z in _piece_states(3, c):
        dz = At[piece].T @ z  # stored transposed
        if phase == ex.FLIGHT_PHASE:
            kn._rhs(z[:10].copy(), kn.FLIGHT_PHASE, c, tau, P, out)
            np.testing.assert_allclose(dz[:10], out[:10], rtol=1e-13, atol=1e-12)
        elif phase == ex.WARMUP_PHASE:
            y = z[2:10].copy()
            kn._rhs(y, kn.WARMUP_PHASE, c, tau, P, out)
            np.testing.assert_allclose(dz[2:10], out[:8], rtol=1e-13, atol=1e-12)
            assert dz[0] == dz[1] == 0.0
        else:
            # the compiled DOP853's contact layout: x_b, x_r, v_b, v_r, then u1..e'
            y = np.concatenate([[z[ex.XB], z[ex.P8], z[ex.VB], z[ex.Q9]], z[2:8], [0.0, 0.0]])
            kn._rhs(y, kn.CONTACT_PHASE, c, tau, P, out)
            mine = np.concatenate([[dz[ex.XB], dz[ex.P8], dz[ex.VB], dz[ex.Q9]], dz[2:8]])
            np.testing.assert_allclose(mine, out[:10], rtol=1e-13, atol=1e-10)
        assert dz[ex.CC] == dz[ex.ONE] == 0.0


@pytest.mark.parametrize("schedule", ["contact", "always"])
@pytest.mark.parametrize("option", list(ARM_OPTIONS))
def test_each_piece_is_contact_rhs_and_the_generator_s_under_each_arm_option(option, schedule):
    """A piece's matrix times the augmented state is the derivative that independent code
    gives: the model's generator (``generator_rhs``: the filter's damper, the flight's
    deviation) and in contact ``contact_rhs`` (the arm law, the contact's damper), for each
    arm law and damping rule (MODEL 9 items 2 and 3). At K_high with a filter stiffness of
    50 N/m, so that under a rule the filter's, the flight's and the contact's dampers differ."""
    from bbstudy.model.contact import contact_rhs
    from bbstudy.model.matsuoka import generator_rhs

    overrides = [*ARM_OPTIONS[option], EVERY_DAMPER[0], f"matsuoka.arm.stiffness_schedule={schedule}"]
    mp, impact, P = _setup([*overrides, "matsuoka.coupling.gain=0.3"], K_HIGH)
    row = P  # a record: its fields by name
    if option in ("damping_ratio", "proportional"):  # three dampers, the contact's its own
        assert row["c_r"] != row["c_r_contact"] and row["c_r"] != 5.0
        assert row["c_r_flight"] == (row["c_r"] if schedule == "contact" else row["c_r_contact"])
    tau, c = 0.07, 0.65
    At = _built(P, tau)[0]
    for piece, phase, z in _piece_states(4, c):
        dz = At[piece].T @ z  # stored transposed
        s = z[ex.U1 : ex.Q9 + 1]  # u1, u2, v1, v2, x_u, v_u and (e, e') or (x_r, v_r)
        v_b = 0.0 if phase == ex.WARMUP_PHASE else z[ex.VB]
        ds, x_u, v_u, a_u = generator_rhs(s, c, tau, v_b, mp, impact)
        if phase == ex.CONTACT_PHASE:
            X = np.array([z[ex.XB], z[ex.P8], z[ex.VB], z[ex.Q9]])
            want = np.concatenate([contact_rhs(impact, X, x_u, v_u, a_u), ds[:6]])
            got = np.concatenate([dz[[ex.XB, ex.P8, ex.VB, ex.Q9]], dz[ex.U1 : ex.VU + 1]])
            np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-10)
        else:
            np.testing.assert_allclose(dz[ex.U1 : ex.Q9 + 1], ds, rtol=1e-13, atol=1e-12)
            if phase == ex.FLIGHT_PHASE:
                assert dz[ex.XB] == z[ex.VB] and dz[ex.VB] == -impact.gravity
            else:
                assert dz[ex.XB] == dz[ex.VB] == 0.0
        assert dz[ex.CC] == dz[ex.ONE] == 0.0


@pytest.mark.parametrize("arm_stiffness", [K_LOW, K_HIGH])
@pytest.mark.parametrize("ball_mass", [0.01, 0.3])
def test_each_step_is_the_matrix_exponential(arm_stiffness, ball_mass):
    """``e^{A h}`` of every piece against scipy's expm (Pade, scaling and squaring), and the
    propagator bound above the norm of ``e^{A s}`` at sampled ``s`` of the step."""
    _mp, _impact, P = _setup((), arm_stiffness, ball_mass)
    At, Phi, _R, Beta, Hs, Es = _built(P, 0.07)
    for piece in range(ex.N_PIECES):
        ref = scipy.linalg.expm(At[piece].T * Hs[piece])
        np.testing.assert_allclose(Phi[piece].T, ref, rtol=0, atol=1e-14 * np.abs(ref).max())
        d = Beta[piece, ex.N_EV]
        for s in np.linspace(0, Hs[piece], 9):
            e = scipy.linalg.expm(At[piece].T * s)[:10, :10]
            assert np.abs(e * d[None, :] / d[:, None]).sum(axis=1).max() <= Es[piece]


def _poly(roots_shift, delta, sign=-1.0):
    """Coefficients of ``(x - shift)^2 + sign delta^2``, degree DEGREE."""
    c = np.zeros(ex.DEGREE + 1)
    c[0], c[1], c[2] = roots_shift**2 + sign * delta**2, -2.0 * roots_shift, 1.0
    return c


@pytest.mark.parametrize("delta", [1e-2, 1e-4, 1e-6])
def test_the_search_finds_the_first_of_two_close_crossings(delta):
    """``g = (x - 0.5)^2 - delta^2`` dips below zero for ``2 delta`` only: the first zero,
    ``0.5 - delta``, is found to round-off (the bound on g''' is exact: 0); without the
    dip (``+ delta^2``) there is none."""
    c = _poly(0.5, delta)
    root = ex._first_zero(c, 1.0, 0.0, 64 * ex._EPS * np.abs(c).sum(), 1.0, 1.0, ex.new_work())
    assert root == pytest.approx(0.5 - delta, rel=0, abs=4e-16 / delta)
    c = _poly(0.5, delta, sign=+1.0)
    assert np.isnan(ex._first_zero(c, 1.0, 0.0, 64 * ex._EPS * np.abs(c).sum(), 1.0, 1.0, ex.new_work()))


def test_the_bound_on_the_third_derivative_is_what_finds_a_hidden_crossing():
    """``g = 0.1 - 0.2 x^3``: its value, slope and curvature at 0 say nothing of the zero
    at ``x = 0.5^(1/3)``; with the true bound ``|g'''| <= 1.2`` the search finds it,
    and with the bound understated (0) it would skip it, the failure the bound exists for."""
    c = np.zeros(ex.DEGREE + 1)
    c[0], c[3] = 0.1, -0.2
    margin = 64 * ex._EPS * 0.3
    assert ex._first_zero(c, 1.0, 1.2, margin, 1.0, 1.0, ex.new_work()) == pytest.approx(0.5 ** (1 / 3), rel=1e-15)
    assert np.isnan(ex._first_zero(c, 1.0, 0.0, margin, 1.0, 1.0, ex.new_work()))


def test_random_polynomials_are_searched_without_skipping():
    """On random low-degree polynomials with their exact third-derivative bound, the first
    zero found is the first sign change a fine scan sees (or none when it sees none)."""
    rng = np.random.default_rng(5)
    xs = np.linspace(0.0, 1.0, 200_001)
    for _ in range(200):
        c = np.zeros(ex.DEGREE + 1)
        c[:5] = rng.normal(size=5) * np.array([0.3, 1, 1, 1, 1])
        c[0] = abs(c[0]) + 1e-3
        M = 6 * abs(c[3]) + 24 * abs(c[4])  # |g'''| on [0, 1]
        root = ex._first_zero(c, 1.0, M, 64 * ex._EPS * np.abs(c).sum(), 1.0, 1.0, ex.new_work())
        g = np.polyval(c[:5][::-1], xs)
        below = np.flatnonzero(g <= 0)
        if below.size == 0:
            assert np.isnan(root)
        else:
            assert xs[below[0] - 1] <= root <= xs[below[0]] + 1e-12


CASES = {
    "default": ((), K_LOW),
    "k_high": ((), K_HIGH),
    "filtered": (("matsuoka.laws.period_law=filtered",), K_LOW),
    "naive": (("matsuoka.laws.period_law=naive",), K_LOW),
    "always": (("matsuoka.arm.stiffness_schedule=always",), K_HIGH),
    "contact_fixed": (("simulation.contact_end=fixed",), K_LOW),
    "coupled": (("matsuoka.coupling.gain=0.3",), K_LOW),
    # the arm's options; at K_low the damping rules give the default's row (see below). Not
    # the anchored law at K_high: over 60 bounces its runs that nearly drop the ball amplify
    # DOP853's error past its tolerances here (its tonic moves by 3e-4 from 1e-13 to 3e-14,
    # and is 4e-8 from the exact engine's at 2e-14); the three engines' test below has it
    "anchored": (ARM_OPTIONS["anchored"], K_LOW),
    "printed": (ARM_OPTIONS["printed"], K_LOW),
    "printed_k_high": (ARM_OPTIONS["printed"], K_HIGH),
    "damping_ratio_k_high": (ARM_OPTIONS["damping_ratio"], K_HIGH),
    "proportional_k_high": (ARM_OPTIONS["proportional"], K_HIGH),
    "proportional_every_damper": ((*ARM_OPTIONS["proportional"], *EVERY_DAMPER), K_HIGH),
}


@pytest.mark.parametrize("case", list(CASES))
def test_runs_agree_with_the_compiled_dop853_as_it_converges(case):
    """20 random releases, 60 bounces, every period law, schedule, contact end and a strong
    coupling. On the runs that are not sensitive (a 1e-12 m change of the release moves
    no verdict and no apex by 1e-6 m):

    * the exact engine with half its step gives the same apexes to 1e-10 m, or, on a run
      that amplifies round-off, to what a 1e-12 m change of its release does (another
      step sequence, the same solution);
    * every status is DOP853's at rtol = atol = 1e-13, 5e-14 and 3e-14;
    * every apex is within 1e-8 m of DOP853's at 1e-13 plus twice DOP853's own spread
      over those tolerances: where the loop amplifies DOP853's local errors (the ``always``
      schedule at K_high, the filtered law) DOP853 itself moves by more than 1e-8 m
      between 1e-13 and 3e-14, and the exact engine must lie where it is heading."""
    overrides, kr = CASES[case]
    mp, impact, P = _setup(overrides, kr)
    Y0, c0, tau0 = _release(mp, impact, 20, seed=11)
    got = ex.simulate_exact(Y0, c0, tau0, P, 60, t0=mp.warmup)
    halved = ex.simulate_exact(Y0, c0, tau0, P, 60, t0=mp.warmup, theta=ex.THETA / 2)
    refs = [loop.simulate_fast(Y0, c0, tau0, P, 60, rtol=tol, atol=tol, t0=mp.warmup) for tol in (1e-13, 5e-14, 3e-14)]
    sensitive, response = _sensitive(Y0, c0, tau0, P, 60, mp.warmup, got)
    calm = ~sensitive
    assert calm.sum() >= 10, calm.sum()
    np.testing.assert_array_equal(halved.status[calm], got.status[calm])
    steps = _apart(halved.apex[calm], got.apex[calm]).max(axis=1)
    assert (steps <= 1e-10 + response[calm]).all(), (steps, response[calm])
    for ref in refs:
        np.testing.assert_array_equal(got.status[calm], ref.status[calm])
    coarse = refs[0].apex[calm]
    spread = np.max([_apart(coarse, r.apex[calm]) for r in refs[1:]], axis=0)
    d = _apart(got.apex[calm], coarse)
    off = d > 1e-8 + 2.0 * spread
    assert not off.any(), (d[off], spread[off])
    for name in ("tonic", "tau", "t", "t_apex"):
        a, b = getattr(got, name)[calm], getattr(refs[-1], name)[calm]
        np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-9, err_msg=name)


def test_at_k_low_the_damping_rules_give_the_fixed_damping():
    """``damping_ratio`` (0.5) and ``proportional`` give 5 N s/m at K_low = the filter
    stiffness, as ``arm.damping`` is: their rows are the default's there (so the default's
    case above is theirs), and differ at K_high."""
    default = _setup((), K_LOW)[2]
    for rule in ("damping_ratio", "proportional"):
        assert _setup(ARM_OPTIONS[rule], K_LOW)[2].tobytes() == default.tobytes()
        assert _setup(ARM_OPTIONS[rule], K_HIGH)[2].tobytes() != _setup((), K_HIGH)[2].tobytes()


@pytest.mark.parametrize(
    ("option", "arm_stiffness"),
    [
        ("anchored", K_LOW),
        ("anchored", K_HIGH),
        ("printed", K_LOW),
        ("printed", K_HIGH),
        ("damping_ratio", K_HIGH),
        ("proportional", K_HIGH),
    ],
)
def test_each_arm_option_changes_the_loop(option, arm_stiffness):
    """The arm's law and damping rule reach the loop: from the same releases its apexes or
    statuses move (by more than 1 mm) from the default's (a test that fails if an engine
    ignored the option)."""
    runs = []
    for overrides in ((), ARM_OPTIONS[option]):
        mp, impact, P = _setup(overrides, arm_stiffness)
        Y0, c0, tau0 = _release(mp, impact, 6, seed=11)
        runs.append(ex.simulate_exact(Y0, c0, tau0, P, 20, t0=mp.warmup))
    base, other = runs
    moved = (other.status != base.status).any(axis=1) | (_apart(other.apex, base.apex) > 1e-3).any(axis=1)
    assert moved.sum() >= 3, moved


# the three engines under every option value: tests/engines/test_conformance.py


def test_the_first_bounces_converge_to_the_exact_engine():
    """DOP853's error against the exact engine on the first five apexes and their times
    (before the loop amplifies anything) shrinks with every decade of its tolerance from
    1e-8 to 1e-12, and at 1e-13 is below 1e-10: its global error at its floor (the
    convergence table of the docs, as a test)."""
    mp, impact, P = _setup()
    Y0, c0, tau0 = _release(mp, impact, 10, seed=4)
    got = ex.simulate_exact(Y0, c0, tau0, P, 5, t0=mp.warmup)
    errors = []
    for tol in (1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13):
        ref = loop.simulate_fast(Y0, c0, tau0, P, 5, rtol=tol, atol=tol, t0=mp.warmup)
        np.testing.assert_array_equal(ref.status, got.status)
        errors.append(max(_apart(ref.apex, got.apex).max(), _apart(ref.t_apex, got.t_apex).max()))
    assert all(b < a for a, b in itertools.pairwise(errors)), errors
    assert errors[-1] < 1e-10, errors


def test_a_run_s_bits_do_not_depend_on_its_batch():
    """The same run alone, twice, and among runs of other parameters: the same bits."""
    mp, impact, P = _setup()
    mp2, impact2, P2 = _setup((), K_HIGH, 0.2)
    Y0, c0, tau0 = _release(mp, impact, 4, seed=2)
    Y1, c1, tau1 = _release(mp2, impact2, 4, seed=3)
    alone = ex.simulate_exact(Y0[:1], c0, tau0, P, 30, t0=mp.warmup)
    again = ex.simulate_exact(Y0[:1], c0, tau0, P, 30, t0=mp.warmup)
    mixed = ex.simulate_exact(
        np.concatenate([Y1, Y0]),
        np.r_[[c1] * 4, [c0] * 4],
        np.r_[[tau1] * 4, [tau0] * 4],
        np.concatenate([np.tile(P2, 4), np.tile(P, 4)]),  # four records of each
        30,
        t0=mp.warmup,
    )
    for name in ("apex", "t_apex", "apex_state", "status"):
        np.testing.assert_array_equal(getattr(again, name), getattr(alone, name))
        np.testing.assert_array_equal(getattr(mixed, name)[4:5], getattr(alone, name))


@pytest.mark.parametrize(("tau_ratio", "beta", "w"), [(2.187646591532477, 2.5, 2.5), (2.5, 2.5, 2.5), (3.5, 2.0, 2.6)])
def test_the_cpg_s_constants_are_measure_cpg_s(tau_ratio, beta, w):
    """The CPG alone on the exact engine (its crossings of zeta exact, its amplitude on
    the reference's sampling grid of the last period) against the reference measurement
    on scipy's DOP853 (bbstudy.model.matsuoka.measure_cpg): period and amplitude to 1e-10."""
    from bbstudy.model.matsuoka import cpg_constants

    period, amplitude = ex.cpg_constants_exact(tau_ratio, beta, w)
    ref_period, ref_amplitude = cpg_constants(tau_ratio, beta, w)
    assert period == pytest.approx(ref_period, rel=1e-10)
    assert amplitude == pytest.approx(ref_amplitude, rel=1e-10)


def test_a_cpg_that_cannot_oscillate_has_no_rhythm():
    """Outside ``1 + tau/tau' < w < 1 + beta`` (here w = 1.2 at tau'/tau = 2.5) the
    neurons settle: no rhythm, as the reference says."""
    from bbstudy.model.matsuoka import cpg_constants

    got = ex.cpg_constants_exact(2.5, 2.5, 1.2)
    ref = cpg_constants(2.5, 2.5, 1.2)
    assert np.isnan(got[0]) and np.isnan(ref[0])
    assert got[1] == ref[1] or (np.isnan(got[1]) and np.isnan(ref[1]))


def test_the_command_line_simulates_on_the_exact_engine(tmp_path):
    """``bbstudy simulate --model matsuoka --engine exact``: the exact engine's bounces, K_low
    and K_high, the same statuses as the compiled DOP853's and apexes within 1e-7 m."""
    import pandas as pd

    from bbstudy import cli

    tables = {}
    for engine in ("exact", "fast"):
        out = tmp_path / f"{engine}.parquet"
        argv = ["simulate", "--model", "matsuoka", "--engine", engine, "--bounces", "8", "--quiet", "--out", str(out)]
        assert cli.main(argv) == 0
        tables[engine] = pd.read_parquet(out)
    exact, fast = tables["exact"], tables["fast"]
    assert set(exact["engine"]) == {"exact"}
    assert set(exact["stiffness_level"]) == {"low", "high"}
    np.testing.assert_array_equal(exact["status"], fast["status"])
    np.testing.assert_allclose(exact["apex"], fast["apex"], rtol=0, atol=1e-7)


@pytest.mark.parametrize(("arm_stiffness", "target_height"), [(K_LOW, 0.3), (K_LOW, 1.0), (K_HIGH, 2.5)])
def test_the_exact_warm_up_is_an_independent_solution_s(arm_stiffness, target_height):
    """The 5 s warm-up of CPG and arm on the exact engine against Radau at rtol 1e-13
    (an implicit method, nothing shared): within 5e-12 (measured: 9e-13; the compiled
    DOP853 at WARMUP_TOL lands 3.5e-12 to 4.4e-11 from it)."""
    from scipy.integrate import solve_ivp

    from bbstudy.model.matsuoka import N_STATES, MatsuokaRacket, generator_rhs, matsuoka_parameters
    from bbstudy.model.parameters import impact_parameters

    cfg = load_config()
    mp = matsuoka_parameters(cfg, target_height=target_height)
    impact = impact_parameters(cfg, arm_stiffness=arm_stiffness)
    ref = MatsuokaRacket(mp, impact, states=np.zeros(N_STATES))
    s0 = np.zeros(N_STATES)
    s0[:4] = np.asarray(mp.initial_cpg) * ref.tonic

    def rhs(t, s):
        return generator_rhs(s, ref.tonic, ref.tau, 0.0, mp, impact)[0]

    radau = solve_ivp(rhs, (0.0, mp.warmup), s0, method="Radau", rtol=1e-13, atol=1e-14).y[:, -1]
    got = loop.warmup_states(mp, impact, ref.tonic, ref.tau, engine="exact")
    assert np.abs(got - radau).max() < 5e-12, np.abs(got - radau).max()
