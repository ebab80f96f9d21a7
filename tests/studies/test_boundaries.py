"""The simplified model's stability boundaries (issue 17) against the eigen sweep, the
fixed-point command either side of lambda_c, two independent Jacobians, and the
Lyapunov coefficient against iterating the map past the boundary."""

import copy

import numpy as np
import pytest

from bbstudy import stages
from bbstudy.analysis.boundaries import NEIMARK_SACKER, locate, lyapunov_coefficient
from bbstudy.studies.boundaries import (
    boundary_curves,
    configured_values,
    criticality_agrees,
    criticality_check,
    simplified_family,
)
from bbstudy.studies.sweeps import eigen_sweep_table


def _small(cfg):
    """The default physics; the mass curves on a 30-mass grid, short side curves."""
    cfg = copy.deepcopy(cfg)
    cfg["eigen_sweep"]["ball_mass"] = {"start": 0.005, "stop": 0.3, "num": 30}
    cfg["eigen_sweep"]["gains"] = [0.1, 0.15, 0.2, 0.25]
    for name, grid in (
        ("arm_stiffness", (25.0, 2000.0)),
        ("contact_time", (0.02, 0.03)),
        ("quality_factor", (2.0, 20.0)),
    ):
        cfg["boundaries"][name] = {"start": grid[0], "stop": grid[1], "num": 4}
    return cfg


@pytest.fixture(scope="module")
def curves(default_config, symbolic_map):
    cfg = _small(default_config)
    return cfg, boundary_curves(cfg, jacobian=symbolic_map.jacobian)


def test_every_curve_point_is_a_converged_neimark_sacker_point(curves):
    """At the default physics the first loss is a Neimark-Sacker point everywhere (|mu| =
    1, an angle strictly inside (0, pi)), each from the defining system to 1e-10."""
    _, table = curves
    assert (table.reason == "ok").all()
    assert (table.type == NEIMARK_SACKER).all()
    assert (table.residual <= 1e-10).all()
    np.testing.assert_allclose(table.modulus, 1.0, atol=1e-8)
    assert ((table.angle > 0) & (table.angle < np.pi)).all()
    assert (table.lyapunov_coefficient < 0).all() and (table.criticality == "supercritical").all()
    for _, g in table.groupby(["curve", "stiffness_level"]):
        assert list(g.step) == list(range(len(g)))


def test_the_mass_curves_pass_through_the_eigen_sweeps_crossings(curves, symbolic_map):
    """Where the eigen sweep's spectral radius crosses 1 along ball mass at a fixed gain
    (interpolated between grid masses), the boundary curve (interpolated at that mass)
    gives that gain, to the two interpolations' error (2.5e-7 measured on 60 masses)."""
    cfg, table = curves
    sweep = eigen_sweep_table(cfg, jacobian=symbolic_map.jacobian)
    checked = 0
    for (level, gain), grid in sweep.groupby(["stiffness_level", "gain"]):
        g = grid.sort_values("ball_mass")
        m, r = g.ball_mass.to_numpy(), g.spectral_radius.to_numpy() - 1.0
        curve = table[(table.curve == "ball_mass") & (table.stiffness_level == level)].sort_values("parameter_value")
        for i in np.flatnonzero(np.sign(r[:-1]) != np.sign(r[1:])):
            crossing = m[i] - r[i] * (m[i + 1] - m[i]) / (r[i + 1] - r[i])
            assert np.interp(crossing, curve.parameter_value, curve.gain_critical) == pytest.approx(gain, abs=1e-5)
            checked += 1
    assert checked == 8  # every gain crosses once per stiffness level on this mass range


@pytest.mark.parametrize("arm_stiffness", [25.0, 1025.0])
def test_the_fixed_point_command_is_stable_below_and_unstable_above(default_config, symbolic_map, arm_stiffness):
    cfg = copy.deepcopy(default_config)
    cfg["arm"]["stiffness"] = arm_stiffness
    lam = stages.boundary(cfg, cache=symbolic_map.path.parent)["gain_critical"]
    for offset, stable in ((-1e-6, True), (1e-6, False)):
        cfg["control"]["gain"] = lam + offset
        assert stages.fixed_point(cfg, cache=symbolic_map.path.parent)["stable"] is stable


def test_the_symbolic_and_finite_difference_jacobians_give_one_boundary(default_config, symbolic_map):
    """Two independent Jacobians of the map, one critical gain (to the differences' error)."""
    p = configured_values(default_config)
    g = default_config["boundaries"]["gain"]
    sym = locate(simplified_family(default_config, symbolic_map.jacobian), p, "gain", g["low"], g["high"], g["scan"])[1]
    fd = locate(simplified_family(default_config), p, "gain", g["low"], g["high"], g["scan"])[1]
    assert fd.value == pytest.approx(sym.value, abs=1e-7)
    assert abs(np.angle(fd.eigenvalue)) == pytest.approx(abs(np.angle(sym.eigenvalue)), abs=1e-6)


def test_the_lyapunov_coefficient_does_not_depend_on_the_difference_step(default_config, symbolic_map):
    family = simplified_family(default_config, symbolic_map.jacobian)
    p = configured_values(default_config)
    point = locate(family, p, "gain", 0.001, 2.0, 400)[1]
    q = {**p, "gain": np.array([point.value])}
    d1, d2 = (lyapunov_coefficient(family, point.state, q, h=h) for h in (1e-4, 3e-4))
    assert d1 < 0 and d2 == pytest.approx(d1, rel=1e-5)


@pytest.fixture(scope="module")
def check(curves, symbolic_map):
    cfg, table = curves
    return criticality_check(cfg, table, jacobian=symbolic_map.jacobian)


def test_past_the_boundary_the_map_settles_on_the_predicted_circle(check):
    """At two points (K_low and K_high at the configured ball): just past lambda_c the
    orbit stays bounded, its apex error the size the Lyapunov coefficient predicts
    (within 5 %), growing like the square root of the distance (a supercritical loss)."""
    assert set(check.stiffness_level) == {"low", "high"}
    assert (check.simulated == "bounded").all() and check.agrees.all()
    np.testing.assert_allclose(check.apex_amplitude, check.predicted_apex_amplitude, rtol=0.05)
    for _, g in check.groupby("stiffness_level"):
        ratio = g.apex_amplitude.iloc[1] / g.apex_amplitude.iloc[0]
        assert ratio == pytest.approx(np.sqrt(g.distance.iloc[1] / g.distance.iloc[0]), rel=0.05)


def test_the_check_flags_a_verdict_the_orbit_contradicts(check):
    """The check can fail: a subcritical verdict against a bounded orbit, a supercritical
    one against an escaped orbit or a circle of another size."""
    row = check.iloc[0]
    assert criticality_agrees("supercritical", row.apex_amplitude, row.predicted_apex_amplitude)
    assert not criticality_agrees("subcritical", row.apex_amplitude, row.predicted_apex_amplitude)
    assert not criticality_agrees("supercritical", np.inf, row.predicted_apex_amplitude)
    assert not criticality_agrees("supercritical", 1.5 * row.predicted_apex_amplitude, row.predicted_apex_amplitude)
    assert criticality_agrees("subcritical", np.inf, np.nan)


def test_the_findings_say_what_the_orbit_past_the_boundary_means(curves, check):
    from bbstudy.claims.findings import boundaries_section

    _, table = curves
    text = "\n".join(boundaries_section(table, check, 0.02))
    assert "acts as a hard one" in text and "DISAGREES" not in text
    assert "limit case of C7 cannot exist" in text
    assert "may reach past the linear boundary" in "\n".join(boundaries_section(table, check, 1.0))
    lying = check.assign(agrees=False)
    assert "DISAGREES" in "\n".join(boundaries_section(table, lying, 0.02))


@pytest.mark.cli
def test_the_boundary_command_prints_the_configured_point_and_writes_curves(tmp_path, symbolic_map):
    import json
    import subprocess
    import sys

    cache = str(symbolic_map.path.parent)
    cmd = [sys.executable, "-m", "bbstudy", "boundary", "--cache", cache]
    done = subprocess.run([*cmd, "--json", "--set", "ball.mass=0.1"], capture_output=True, text=True, check=True)
    result = json.loads(done.stdout)
    assert result["found"] and result["type"] == NEIMARK_SACKER and result["criticality"] == "supercritical"
    assert 0.1 < result["gain_critical"] < 0.3 and result["ball_mass"] == 0.1
    small = ["--set", "eigen_sweep.ball_mass.num=3"] + [
        a for n in ("arm_stiffness", "contact_time", "quality_factor") for a in ("--set", f"boundaries.{n}.num=2")
    ]
    out = tmp_path / "curves.parquet"
    subprocess.run([*cmd, "--out", str(out), *small], capture_output=True, text=True, check=True)
    import pandas as pd

    table = pd.read_parquet(out)
    assert len(table) == 2 * 3 + 2 + 2 * 2 + 2 * 2 and (table.reason == "ok").all()


@pytest.mark.parametrize("rule", ["paper", "modal"])
def test_every_ball_stiffness_reading_has_its_boundary(default_config, symbolic_map, rule):
    """The boundary takes the map of whichever reading the config selects (MODEL 2's two
    ball stiffness rules): each has a Neimark-Sacker point, and the readings differ."""
    cfg = copy.deepcopy(default_config)
    cfg["impact"]["ball_stiffness_rule"] = rule
    result = stages.boundary(cfg, cache=symbolic_map.path.parent)
    assert result["found"] and result["type"] == NEIMARK_SACKER and result["residual"] <= 1e-10
    cfg["impact"]["ball_stiffness_rule"] = "paper" if rule == "modal" else "modal"
    assert stages.boundary(cfg, cache=symbolic_map.path.parent)["gain_critical"] != pytest.approx(
        result["gain_critical"], abs=1e-6
    )
