"""The public Python API (:mod:`bbstudy.api`, exported by ``bbstudy``): every name is
callable on the default or a small config and returns what its docstring says, the API
page of the docs lists exactly ``bbstudy.__all__``, and ``import bbstudy`` stays light."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import bbstudy
from bbstudy import api
from bbstudy.config import ConfigError
from bbstudy.io.tables import write_table

ROOT = Path(__file__).resolve().parents[1]
VERDICTS = {"reproduced", "partly", "not_reproduced", "inconclusive", "not_testable"}


@pytest.fixture(scope="module")
def cache(symbolic_map):
    """The session's symbolic cache (conftest.symbolic_map), not the user's."""
    return symbolic_map.path.parent


def api_page_names() -> list[str]:
    """The names of the autosummary table of docs/api.md."""
    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    block = text.split(".. autosummary::", 1)[1].split("```", 1)[0]
    return [line.strip() for line in block.splitlines() if re.fullmatch(r"\s+[a-z_]+\s*", line)]


def test_all_is_the_api_module_and_the_api_page():
    assert sorted(bbstudy.__all__) == sorted(api.__all__)
    assert sorted(api_page_names()) == sorted(bbstudy.__all__)
    for name in bbstudy.__all__:
        assert getattr(bbstudy, name) is getattr(api, name)
        assert callable(getattr(bbstudy, name))
        assert "Returns\n    -------" in getattr(api, name).__doc__, f"{name}: no numpydoc Returns section"


def test_an_unknown_attribute_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no_such_thing"):
        _ = bbstudy.no_such_thing


def test_import_bbstudy_is_light():
    code = (
        "import sys, bbstudy\n"
        "heavy = ('numpy', 'pandas', 'scipy', 'sympy', 'numba', 'optuna', 'bbstudy.api')\n"
        "print([m for m in heavy if m in sys.modules])\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60)
    assert done.stdout.strip() == "[]"


def test_load_config_with_overrides_and_a_reading():
    cfg = bbstudy.load_config(overrides=["ball.mass=0.1"])
    assert cfg["ball"]["mass"] == 0.1
    reading = bbstudy.load_config(reading="damping_ratio", overrides=["arm.stiffness=1025"])
    assert reading["arm"]["damping_rule"] == "damping_ratio"
    assert reading["arm"]["stiffness"] == 1025
    with pytest.raises(ConfigError, match=r"ball\.mass"):
        bbstudy.load_config(overrides=["ball.mass=-1"])


def test_readings():
    cfg = bbstudy.load_config()
    table = bbstudy.readings(cfg)
    assert list(table.columns) == ["reading", "overrides", "included"]
    assert list(table.reading) == list(cfg["readings"])
    default = table.set_index("reading").loc["default"]
    assert default.overrides == [] and bool(default.included)


def test_simulate_the_map():
    cfg = bbstudy.load_config()
    table = bbstudy.simulate(cfg, bounces=8)
    assert isinstance(table, pd.DataFrame)
    assert {"run_id", "k", "t", "amplitude", "apex", "status", "reason"} <= set(table.columns)
    assert table.run_id.nunique() == len(cfg["fig3"]["starts"])
    assert (table.engine == "map").all()
    start = {"amplitude": 0.06, "phase": 0.17, "ball_velocity": 3.0}
    one = bbstudy.simulate(cfg, engine="ode", bounces=3, starts=[start])
    assert set(one.run_id) == {one.run_id.iloc[0]} and (one.engine == "ode").all()
    with pytest.raises(ValueError, match="engine 'fast'"):
        bbstudy.simulate(cfg, engine="fast")


@pytest.mark.numba
def test_simulate_the_matsuoka_loop_exactly():
    cfg = bbstudy.load_config()
    table = bbstudy.simulate(cfg, model="matsuoka", engine="exact", bounces=6, starts=[(0.5, 0.0)])
    assert set(table.stiffness_level) == {"low", "high"}
    assert {"tonic", "tau", "apex", "arm_stiffness", "x_b0", "v_b0"} <= set(table.columns)
    assert (table.engine == "exact").all()


def test_fixed_point_and_its_eigenvalues(cache):
    low = bbstudy.fixed_point(bbstudy.load_config(), cache=cache)
    high = bbstudy.fixed_point(bbstudy.load_config(overrides=["arm.stiffness=1025"]), cache=cache)
    for fp in (low, high):
        assert fp["found"] and fp["reason"] == "ok"
        assert {"A", "phi", "dt", "v_b", "eigenvalues", "spectral_radius", "stable"} <= set(fp)
        assert len(fp["eigenvalues"]) == 4
        assert fp["spectral_radius"] == pytest.approx(max(e["abs"] for e in fp["eigenvalues"]))
    assert high["A"] < low["A"]  # claim C2 at the default point


def test_eigen_sweep_on_a_small_grid(cache):
    cfg = bbstudy.load_config(overrides=["eigen_sweep.ball_mass.num=3", "eigen_sweep.gains=[0.05]"])
    sweep = bbstudy.eigen_sweep(cfg, cache=cache)
    assert len(sweep) == 3 * 2  # ball masses x (K_low, K_high)
    assert {"ball_mass", "stiffness_level", "stiffness", "A", "V", "spectral_radius", "ev0_re"} <= set(sweep.columns)
    assert sweep.converged.all()


def test_boundary(cache):
    out = bbstudy.boundary(bbstudy.load_config(), cache=cache)
    assert out["found"] and out["type"] in {"neimark_sacker", "flip", "fold"}
    assert 0 < out["gain_critical"] < 1


@pytest.mark.numba  # the simplified model's Monte Carlo runs on the compiled map
def test_stability_region_of_one_ball_mass():
    cfg = bbstudy.load_config(overrides=["starts.count=4", "uncertainty.replicates=1"])
    region, highest = bbstudy.stability_region(cfg, 0.05)
    assert set(region.stiffness_level) == {"low", "high", "restitution"}
    assert {"target_height", "starts", "successes", "success"} <= set(region.columns)
    assert {"highest_height", "censored"} <= set(highest.columns)
    assert np.allclose(highest.ball_mass, 0.05)
    with pytest.raises(ValueError, match="model 'ode'"):
        bbstudy.stability_region(cfg, 0.05, model="ode")


def test_judge_claims_on_a_run_with_one_table(tmp_path, cache):
    cfg = bbstudy.load_config(overrides=["eigen_sweep.ball_mass.num=4"])
    sweep = bbstudy.eigen_sweep(cfg, cache=cache)
    (tmp_path / "eigen").mkdir()
    write_table(sweep, tmp_path / "eigen" / "sweep.parquet", cfg)
    claims = bbstudy.judge_claims(tmp_path)
    assert list(claims.claim) == [f"C{i}" for i in range(1, 10)]
    assert set(claims.verdict) <= VERDICTS
    by_claim = claims.set_index("claim").verdict
    assert by_claim["C1"] == "not_testable"  # its table (fig3/differences) is missing
    assert by_claim["C3"] != "not_testable"  # the eigen sweep is there
    table, provenance = bbstudy.read_table(tmp_path / "eigen" / "sweep.parquet")
    assert len(table) == len(sweep) and provenance["bbstudy.config"]["eigen_sweep"]["ball_mass"]["num"] == 4
    with pytest.raises(FileNotFoundError):
        bbstudy.judge_claims(tmp_path / "missing")


def test_units_of_a_table():
    table = bbstudy.simulate(bbstudy.load_config(), bounces=2)
    units = bbstudy.units(table).set_index("column")
    assert list(units.index) == list(table.columns)
    assert units.loc["apex", "unit"] == "m" and units.loc["omega", "unit"] == "rad/s"
    assert units.loc["run_id", "unit"] == ""
