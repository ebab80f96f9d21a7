"""The boundary machinery (bbstudy.analysis.boundaries) on maps whose boundaries and
normal forms are known in closed form: the Neimark-Sacker normal form, a flip normal
form, a family whose first loss switches type, and the restitution map of MODEL 6."""

import numpy as np
import pytest

from bbstudy.analysis import boundaries as bd
from bbstudy.model.restitution import period_one_orbit, period_one_stability_bounds
from bbstudy.studies.boundaries import restitution_family

THETA = 1.0


def _rotation_family(c, theta=THETA):
    """z -> (1 + beta) e^{i theta} z + c z^2 conj(z) in (Re z, Im z): a Neimark-Sacker
    point at beta = 0 with d = 2 Re(e^{-i theta} c) (|q| = 1: z = sqrt(2) w)."""

    def step(x, p):
        z = x[:, 0] + 1j * x[:, 1]
        z = (1.0 + p["beta"]) * np.exp(1j * theta) * z + c * z * np.abs(z) ** 2
        return np.stack([z.real, z.imag], axis=-1)

    def jacobian(x, p):  # dz -> a dz + b conj(dz), in real coordinates
        z = x[:, 0] + 1j * x[:, 1]
        a = (1.0 + p["beta"]) * np.exp(1j * theta) + 2.0 * c * np.abs(z) ** 2
        b = c * z * z
        J = np.empty((len(x), 2, 2))
        J[:, 0, 0], J[:, 1, 0] = (a + b).real, (a + b).imag
        J[:, 0, 1], J[:, 1, 1] = -(a - b).imag, (a - b).real
        return J

    return bd.MapFamily(
        step=step,
        jacobian=jacobian,
        fixed_point=lambda p, guess: np.zeros((len(p["beta"]), 2)),
        parameters=("beta",),
        state_names=("x1", "x2"),
        scales={"beta": 1.0},
    )


def _flip_family(c):
    """x1 -> -(1 + beta) x1 + c x1^3 beside a contracting x2 driven by x1^2: a flip at
    beta = 0 with coefficient c."""

    def step(x, p):
        return np.stack([-(1.0 + p["beta"]) * x[:, 0] + c * x[:, 0] ** 3, 0.5 * x[:, 1] + x[:, 0] ** 2], axis=-1)

    def jacobian(x, p):
        J = np.zeros((len(x), 2, 2))
        J[:, 0, 0] = -(1.0 + p["beta"]) + 3.0 * c * x[:, 0] ** 2
        J[:, 1, 0] = 2.0 * x[:, 0]
        J[:, 1, 1] = 0.5
        return J

    return bd.MapFamily(
        step, jacobian, lambda p, g: np.zeros((len(p["beta"]), 2)), ("beta",), ("x1", "x2"), {"beta": 1.0}
    )


@pytest.mark.parametrize("c", [-0.5 + 0.3j, 0.5 + 0.3j, -0.2 - 0.7j, 0.8j + 0.1])
def test_the_lyapunov_coefficient_is_the_normal_forms(c):
    family = _rotation_family(c)
    b, point = bd.locate(family, {"beta": np.array([0.0])}, "beta", -0.5, 0.5, 101)
    assert b.kind == point.kind == bd.NEIMARK_SACKER
    assert abs(point.value) < 1e-9
    assert abs(abs(np.angle(point.eigenvalue)) - THETA) < 1e-9
    d = bd.lyapunov_coefficient(family, point.state, {"beta": np.array([point.value])})
    assert d == pytest.approx(2.0 * (np.exp(-1j * THETA) * c).real, rel=1e-6)


@pytest.mark.parametrize("c", [1.0, -1.0, 0.3])
def test_the_flip_coefficient_is_the_normal_forms(c):
    family = _flip_family(c)
    b, point = bd.locate(family, {"beta": np.array([0.0])}, "beta", -0.5, 0.5, 101)
    assert b.kind == bd.FLIP and abs(point.value) < 1e-9
    assert bd.flip_coefficient(family, point.state, {"beta": np.array([0.0])}) == pytest.approx(c, rel=1e-6)


@pytest.mark.parametrize(("sign", "escapes"), [(-1.0, False), (1.0, True)])
def test_iterating_past_the_boundary_tells_super_from_subcritical(sign, escapes):
    """z -> e^{i theta} z (1 + beta + sign |z|^2 / 2): supercritical (sign -1) settles on
    |z| = sqrt(2 beta), the square root law; subcritical escapes."""
    family = _rotation_family(sign * 0.5 * np.exp(1j * THETA))
    p = {"beta": np.array([0.0])}
    beta = np.array([1e-3, 4e-3])
    size = bd.orbit_amplitudes(
        family,
        np.zeros(2),
        p,
        "beta",
        beta,
        kick=0.1,
        window=500,
        escape=50.0,
        observable=lambda z: np.hypot(z[:, 0], z[:, 1]),
    )
    if escapes:
        assert np.all(size == np.inf)
    else:
        np.testing.assert_allclose(size, np.sqrt(2.0 * beta), rtol=0.02)
        radius, _ = bd.invariant_circle_radius(family, np.zeros(2), p, "beta", 0.0 + 1e-300, beta / 1e-300)
        assert np.all(np.isfinite(radius))


def test_second_compound_eigenvalues_are_the_pair_products():
    rng = np.random.default_rng(0)
    J = rng.standard_normal((4, 4))
    mu = np.linalg.eigvals(J)
    products = np.sort_complex(np.array([mu[i] * mu[j] for i in range(4) for j in range(i + 1, 4)]))
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(bd.second_compound(J))), products, atol=1e-10)


def test_an_unknown_boundary_type_is_refused():
    with pytest.raises(ValueError, match="boundary type 'hopf': expected one of neimark_sacker, flip, fold"):
        bd.defining_function(np.eye(2), "hopf")


def _switch_family():
    """A complex pair of modulus 0.5 + lam (Neimark-Sacker at lam = 0.5) and a real
    eigenvalue -(0.2 + 2 m lam) (flip at lam = 0.4 / m): the first loss switches from
    Neimark-Sacker to flip at m = 0.8."""

    def matrix(p):
        lam, m = p["lam"], p["m"]
        r = 0.5 + lam
        M = np.zeros((len(lam), 3, 3))
        M[:, 0, 0] = M[:, 1, 1] = r * np.cos(1.0)
        M[:, 0, 1] = -r * np.sin(1.0)
        M[:, 1, 0] = r * np.sin(1.0)
        M[:, 2, 2] = -(0.2 + 2.0 * m * lam)
        return M

    def step(x, p):
        return np.einsum("nij,nj->ni", matrix(p), x) + 0.1 * x**3

    return bd.MapFamily(
        step,
        lambda x, p: matrix(p) + np.einsum("ij,ni->nij", np.eye(3), 0.3 * x**2),
        lambda p, g: np.zeros((len(p["lam"]), 3)),
        ("lam", "m"),
        ("x1", "x2", "x3"),
        {"lam": 1.0, "m": 1.0},
    )


def test_the_continuation_follows_each_type_and_locates_the_switch():
    along = np.linspace(0.5, 1.0, 12)  # 0.8 itself, where both types coincide, is not on it
    curve = bd.continue_boundary(
        _switch_family(), {"lam": np.array([0.1]), "m": np.array([0.5])}, "lam", "m", along, 0.01, 2.0, 200
    )
    points = [c for c in curve if c.reason == "ok"]
    switch = [c for c in curve if c.reason == "switch"]
    assert len(points) == len(along) and len(switch) == 1
    assert switch[0].along == pytest.approx(0.8, abs=1e-6) and switch[0].switch_from == bd.NEIMARK_SACKER
    for c in points:
        expected = (bd.NEIMARK_SACKER, 0.5) if c.along < 0.8 else (bd.FLIP, 0.4 / c.along)
        assert (c.point.kind, c.point.value) == (expected[0], pytest.approx(expected[1], abs=1e-9))


def test_a_family_never_stable_or_without_a_fixed_point_says_so():
    family = _rotation_family(-0.5)
    b = bd.first_loss(family, {"beta": np.array([0.0])}, "beta", 0.1, 0.5, 11)
    assert b.kind == "never_stable"
    b = bd.first_loss(family, {"beta": np.array([0.0])}, "beta", -0.5, -0.1, 11)
    assert b.kind == "stable_throughout"
    nowhere = bd.MapFamily(
        family.step,
        family.jacobian,
        lambda p, g: np.full((len(p["beta"]), 2), np.nan),
        ("beta",),
        ("x1", "x2"),
        {"beta": 1.0},
    )
    assert bd.first_loss(nowhere, {"beta": np.array([0.0])}, "beta", -0.5, 0.5, 11).kind == "no_fixed_point"


@pytest.mark.parametrize("alpha", [0.5, 0.75, 0.9])
def test_the_restitution_maps_flip_is_the_closed_form(alpha):
    """MODEL 6: the open-loop map's period-1 orbit flips where the racket's acceleration
    at impact reaches a* = -2 g (1 + alpha^2)/(1 + alpha)^2; the machinery, given only
    the map (Jacobian by differences), finds it to 1e-8 m/s^2."""
    g, omega = 9.81, 2.0 * np.pi * 2.0
    family = restitution_family(alpha, omega, g)
    b, point = bd.locate(family, {"amplitude": np.array([0.01])}, "amplitude", 0.001, 0.2, 200)
    assert b.kind == point.kind == bd.FLIP and point.converged
    a_star = period_one_orbit(point.value, omega, alpha, g)["racket_acceleration"]
    assert abs(a_star - period_one_stability_bounds(alpha, g)[0]) < 1e-8
