"""Per-stiffness calibration of the Matsuoka loop (MODEL 9 item 6,
``matsuoka.calibration.per_stiffness``): K_high runs on the values calibrated for it, in
every stage of the loop (Fig. 7's region, Floquet, trajectories, the calibration check),
the search at K_high finds the configured values, the reading reaches only the Matsuoka
loop; config errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from bbstudy.claims.readings import out_of_scope
from bbstudy.config import ConfigError, load_config, merge_config, validate_config
from bbstudy.config.readings import apply_reading
from bbstudy.config.stages import recomputed_tables
from bbstudy.model.matsuoka import matsuoka_parameters

ON = ["matsuoka.calibration.per_stiffness=true"]


def _fields(mp):
    return dataclasses.asdict(mp)


def test_without_it_every_level_runs_on_the_one_calibration():
    cfg = load_config()
    assert cfg["matsuoka"]["calibration"]["per_stiffness"] is False
    assert _fields(matsuoka_parameters(cfg, level="high")) == _fields(matsuoka_parameters(cfg))
    with pytest.raises(ValueError, match=r"level 'medium' is not one of \('low', 'high'\)"):
        matsuoka_parameters(cfg, level="medium")


def test_with_it_k_high_runs_on_its_own_values():
    cfg = load_config(overrides=ON)
    low, high = matsuoka_parameters(cfg), matsuoka_parameters(cfg, level="high")
    assert _fields(low) == _fields(matsuoka_parameters(load_config()))  # K_low as ever
    for name, value in cfg["matsuoka"]["calibration"]["high_stiffness"].items():
        assert getattr(high, name) == value, name
    # a new tau'/tau re-measures the CPG's period and amplitude ratios
    assert high.tau_ratio != low.tau_ratio and high.period_ratio != low.period_ratio
    # replacements still win
    assert matsuoka_parameters(cfg, level="high", law_gain=0.1).law_gain == 0.1


@pytest.mark.numba
def test_the_stages_of_the_loop_run_k_high_on_its_values():
    """Fig. 7's region, the Floquet analysis and the trajectories: K_low's rows the same
    bits either way, K_high's those of a run on the K_high values (the check can fail:
    they differ from the one calibration's)."""
    from bbstudy.studies.experiments import matsuoka_runs
    from bbstudy.studies.montecarlo import matsuoka_stability_region

    def small(cfg):
        cfg["matsuoka"]["stability_region"]["target_height"] = {"start": 0.5, "stop": 0.9, "num": 3}
        cfg["matsuoka"]["start"]["count"] = 4
        cfg["uncertainty"]["replicates"] = 1
        return cfg

    one, per = small(load_config()), small(load_config(overrides=ON))
    region_one, _ = matsuoka_stability_region(one, [0.05])
    region_per, _ = matsuoka_stability_region(per, [0.05])

    def low(table):  # K_low's rows (K_high's region may reach further: more rows)
        return table[table.stiffness_level == "low"].reset_index(drop=True)

    pd.testing.assert_frame_equal(low(region_one), low(region_per))
    high_one, high_per = (t[t.stiffness_level == "high"] for t in (region_one, region_per))
    assert not high_one.reset_index(drop=True).equals(high_per.reset_index(drop=True))
    runs_one = matsuoka_runs(one, bounces=4, engine="fast")[0]
    runs_per = matsuoka_runs(per, bounces=4, engine="fast")[0]
    high = (runs_one.stiffness_level == "high").to_numpy()
    pd.testing.assert_frame_equal(runs_one[~high], runs_per[~high])
    assert not np.allclose(runs_one[high].apex, runs_per[high].apex, equal_nan=True)


@pytest.mark.numba
def test_the_check_measures_k_high_s_values_at_k_high():
    from bbstudy.studies.calibration import check_calibration

    def small(cfg):
        cfg["matsuoka"]["calibration"].update(target_heights=[0.5, 0.6], starts=3)
        return cfg

    one, per = check_calibration(small(load_config())), check_calibration(small(load_config(overrides=ON)))
    assert "success_rate_configured_high" not in one  # the default check's columns, unchanged
    pd.testing.assert_frame_equal(per[one.columns], one)
    assert per[["success_rate_configured_high", "validation_success_rate_configured_high"]].notna().all().all()


@pytest.mark.numba
@pytest.mark.slow
def test_the_search_at_k_high_finds_the_configured_values():
    """config.yaml's high_stiffness is what the search finds at K_high (80 trials, ~30 s);
    floats to 4 ulp as in tests/studies/test_matsuoka_studies.py."""
    from bbstudy.studies.calibration import calibrate, calibrated_fragment

    cfg = load_config(overrides=ON)
    low = {k: getattr(matsuoka_parameters(cfg), k) for k in cfg["matsuoka"]["calibration"]["search_space"]}
    high, report, _ = calibrate(cfg, level="high")
    configured = cfg["matsuoka"]["calibration"]["high_stiffness"]
    assert high.keys() == configured.keys()
    for k, v in high.items():
        if isinstance(v, float):
            assert abs(v - configured[k]) <= 4 * np.spacing(abs(v)), k
        else:
            assert v == configured[k], k
    assert high != low  # another arm, other values
    w = report.starts
    assert (report.success_rate_after * w).sum() / w.sum() == pytest.approx(0.55)
    assert (report.validation_success_rate_after * w).sum() / w.sum() == pytest.approx(0.55)
    fragment = calibrated_fragment({}, cfg, high)["matsuoka"]["calibration"]["high_stiffness"]
    assert merge_config(cfg, {"matsuoka": {"calibration": {"high_stiffness": fragment}}}) == cfg


# ----------------------------------------------------- the reading, config errors


def test_the_reading_reaches_only_the_matsuoka_loop():
    main = load_config()
    reading = apply_reading(main, "matsuoka_per_stiffness")
    tables = recomputed_tables(main, reading)
    assert tables and all(t.startswith("matsuoka") for t in tables), tables
    barred = out_of_scope({"matsuoka.calibration.per_stiffness": True}, tables)
    assert "stability_highest" in barred and not any(t.startswith("matsuoka") for t in barred)


def test_per_stiffness_without_the_k_high_values_is_a_config_error():
    cfg = load_config(overrides=ON)
    del cfg["matsuoka"]["calibration"]["high_stiffness"]
    with pytest.raises(ConfigError) as info:
        validate_config(cfg)
    assert "matsuoka.calibration.high_stiffness" in str(info.value) and "K_high" in str(info.value)
    for bad in ("maybe", "1", "null"):
        with pytest.raises(ConfigError, match=r"matsuoka\.calibration\.per_stiffness"):
            load_config(overrides=[f"matsuoka.calibration.per_stiffness={bad}"])
