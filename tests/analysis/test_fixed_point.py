"""Fixed points (eq. 14 corrected), their stability, and the eigen-analysis."""

import numpy as np
import pytest

from bbstudy.analysis.eigen import analyse, eigen_decomposition, follow_branches, participation_factors
from bbstudy.analysis.fixed_point import RESIDUAL_TOLERANCE, solve_along, solve_fixed_points
from bbstudy.engines.map import reduced_map
from bbstudy.model import status as st
from bbstudy.model.parameters import control_parameters, impact_parameters
from bbstudy.studies.sweeps import eigen_attribution_table, eigen_sweep_table


@pytest.mark.parametrize("k_r", [25.0, 1025.0])
@pytest.mark.parametrize("h_p", [0.3, 0.5, 1.2])
def test_fixed_point_is_a_fixed_point_of_the_map(default_config, k_r, h_p):
    p = impact_parameters(default_config, arm_stiffness=k_r)
    c = control_parameters(default_config, target_height=h_p)
    fp = solve_fixed_points(p, c)
    assert fp.converged.all(), fp.reason
    nxt, code = reduced_map(fp.state, p, c)
    assert code[0] == st.OK
    assert np.abs(nxt - fp.state).max() <= RESIDUAL_TOLERANCE
    # the apex of the fixed point is the target
    A, phi, _dt, V = fp.state[0]
    assert A * np.sin(phi) + p.ball_radius + V**2 / (2 * p.gravity) == pytest.approx(h_p, abs=1e-13)


def _iterate(state, p, c, n):
    for _ in range(n):
        state, code = reduced_map(state, p, c)
    return state, code


def test_map_converges_near_a_stable_and_leaves_an_unstable_fixed_point(default_config, symbolic_map):
    p = impact_parameters(default_config)
    for gain, stable in ((0.05, True), (0.3, False)):
        c = control_parameters(default_config, gain=gain)
        fp = solve_fixed_points(p, c)
        radius = analyse(symbolic_map.jacobian(fp.state, p, c))["spectral_radius"][0]
        assert (radius < 1) == stable
        start = fp.state * (1 + 1e-4 * np.array([1, -1, 1, 1]))
        end, code = _iterate(start, p, c, 200)
        dist = np.abs(end - fp.state).max()
        if stable:
            assert code[0] == st.OK and dist < 1e-10
        else:
            assert code[0] != st.OK or dist > 1e-2


def test_grid_solves_by_continuation_and_keeps_failed_points(default_config):
    masses = np.linspace(0.005, 0.4, 40)
    heights = np.array([0.3, 0.8, 0.0205])  # the last is just above the radius: no bouncing orbit
    ps = [impact_parameters(default_config, ball_mass=np.full(3, m)) for m in masses]
    cs = [control_parameters(default_config, target_height=heights) for _ in masses]
    out = solve_along(ps, cs)
    assert len(out) == len(masses)
    conv = np.array([fp.converged for fp in out])
    assert conv[:, :2].all()
    assert not conv[:, 2].any()
    assert all(fp.reason[2] != "ok" and fp.state.shape == (3, 4) for fp in out)


def test_zero_eigenvalue_on_the_default_grid(default_config, symbolic_map):
    table = eigen_sweep_table(default_config, jacobian=symbolic_map.jacobian)
    es = default_config["eigen_sweep"]
    assert len(table) == es["ball_mass"]["num"] * 2 * len(es["gains"]) * len(es["target_heights"])
    ok = table[table.converged]
    assert len(ok) == len(table)
    assert (ok.residual <= RESIDUAL_TOLERANCE).all()
    assert (ok.ev3_abs < 1e-12).all()  # the structurally zero eigenvalue (dt is redundant)
    assert (ok.ev3_label == "zero").all()
    # the remaining three: a complex-conjugate pair and a real one, or three reals
    n_complex = (ok[["ev0_label", "ev1_label", "ev2_label"]] == "complex").sum(axis=1)
    assert set(n_complex.unique()) <= {0, 2}
    attribution = eigen_attribution_table(table)
    sums = attribution.groupby(["stiffness_level", "label"]).mean_participation.sum()
    np.testing.assert_allclose(sums.to_numpy(), 1.0, rtol=1e-12)


def test_symbolic_and_finite_difference_jacobians_give_the_same_eigenvalues(default_config, symbolic_map):
    from bbstudy.analysis.eigen import reduced_jacobian_fd

    p = impact_parameters(default_config)
    c = control_parameters(default_config)
    fp = solve_fixed_points(p, c)
    ev_sym = analyse(symbolic_map.jacobian(fp.state, p, c))["eigenvalues"][0]
    ev_fd = analyse(reduced_jacobian_fd(fp.state, p, c))["eigenvalues"][0]
    np.testing.assert_allclose(ev_sym[:3], ev_fd[:3], rtol=1e-6)


def test_branches_follow_eigenvectors_through_a_crossing():
    # two real eigenvalues cross in modulus; sorting by modulus would swap them
    R = np.array([[1.0, 0.3, 0, 0], [0.2, 1.0, 0, 0], [0, 0, 1.0, 0.1], [0, 0, 0, 1.0]])
    s = np.linspace(0, 1, 21)
    ev_true = np.column_stack([0.9 - 0.6 * s, 0.3 + 0.5 * s, 0.1 + 0 * s, 1e-3 + 0 * s])
    J = np.array([R @ np.diag(e) @ np.linalg.inv(R) for e in ev_true])
    ev, right, _ = eigen_decomposition(J)
    order = follow_branches(ev, right)
    followed = np.take_along_axis(ev, order, axis=1).real
    np.testing.assert_allclose(followed, ev_true, atol=1e-12)
    by_modulus = -np.sort(-np.abs(ev), axis=1)
    assert np.abs(by_modulus - ev_true).max() > 0.1  # modulus order does swap them


def test_participation_factors_of_a_diagonal_map():
    # each eigenvalue of a diagonal map belongs entirely to its own state variable
    d = np.array([0.5, 0.2, 0.1, 0.05])
    ev, R, L = eigen_decomposition(np.diag(d)[None])
    P = participation_factors(R, L)
    np.testing.assert_allclose(ev[0].real, d)
    np.testing.assert_allclose(P[0], np.eye(4), atol=1e-15)
