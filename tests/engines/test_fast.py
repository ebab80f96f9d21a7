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
    cfg, x0, v0, tol = args
    mp, impact = params_from_config(cfg)
    run, _ = simulate_matsuoka(mp, impact, x0, v0, cfg["success"]["bounces"], rtol=tol, atol=tol)
    return apex_series(run, cfg["success"]["bounces"])


def _both_engines(cfg, x0, v0, tol):
    from bbstudy.engines.fast import run_starts

    mp, impact = params_from_config(cfg)
    fast = run_starts(mp, impact, x0, v0, cfg["success"]["bounces"], rtol=tol, atol=tol)
    with ProcessPoolExecutor(2) as pool:
        ref = list(pool.map(_reference_apex, [(cfg, a, b, tol) for a, b in zip(x0, v0, strict=True)]))
    apex = np.array([r[0] for r in ref])
    status = np.array([r[1] for r in ref])
    succ, h = cfg["success"], cfg["control"]["target_height"]
    o_ref, _ = judge(apex, status, h, succ["judged"], succ["tolerance"])
    o_fast, _ = judge(fast.apex, fast.status, h, succ["judged"], succ["tolerance"])
    return apex, fast.apex, o_ref, o_fast


def test_fast_integrator_matches_dop853_reference_on_20_random_starts():
    cfg = _cfg()
    st = cfg["matsuoka"]["start"]
    rng = np.random.default_rng(12345)
    x0 = st["ball_height"] + rng.uniform(-st["height_spread"], st["height_spread"], 20)
    v0 = st["ball_velocity"] + rng.uniform(-st["velocity_spread"], st["velocity_spread"], 20)
    # At the sweeps' tolerance (simulation.rtol, atol): the same verdict for every start.
    sim = cfg["simulation"]
    _, _, o_ref, o_fast = _both_engines(cfg, x0, v0, sim["rtol"])
    assert sim["rtol"] == sim["atol"]
    assert list(o_ref) == list(o_fast)
    # The apex heights to 1e-6 m over every bounce of every succeeding start, both at
    # 1e-13: at 1e-12 one start's transient amplifies round-off ~5x per bounce before
    # the orbit contracts, and there the reference itself moves by more than 1e-6 m
    # when its own tolerance is tightened, so it is not a 1e-6 m reference.
    apex, fast, o_ref, o_fast = _both_engines(cfg, x0, v0, 1e-13)
    assert list(o_ref) == list(o_fast)
    ok = o_ref == "success"
    assert ok.sum() >= 10  # the calibrated loop succeeds from most starts
    # a flight without an apex (a release moving down; a ball hit again while still
    # rising) has NaN: the same flights in both
    assert np.array_equal(np.isnan(apex[ok]), np.isnan(fast[ok]))
    assert np.isfinite(apex[ok][:, -cfg["success"]["judged"] :]).all()
    diff = np.nanmax(np.abs(apex[ok] - fast[ok]), axis=1)
    assert diff.max() < 1e-6, diff
