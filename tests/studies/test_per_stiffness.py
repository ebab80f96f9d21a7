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

from bbstudy.claims.readings import inherited_tables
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
        if name != "calibrated_for":
            assert getattr(high, name) == value, name
    # a new tau'/tau re-measures the CPG's period and amplitude ratios
    assert high.tau_ratio != low.tau_ratio and high.period_ratio != low.period_ratio
    # replacements still win
    assert matsuoka_parameters(cfg, level="high", law_gain=0.1).law_gain == 0.1


def _as_main_values(cfg):
    """``cfg`` with K_high's values as the loop's one calibration (per_stiffness off)."""
    from bbstudy.studies.calibration import calibrated_fragment

    high = {k: v for k, v in cfg["matsuoka"]["calibration"]["high_stiffness"].items() if k != "calibrated_for"}
    out = merge_config(cfg, calibrated_fragment(high, cfg))
    out["matsuoka"]["calibration"]["per_stiffness"] = False
    return out


@pytest.mark.numba
def test_the_stages_of_the_loop_run_k_high_on_its_values():
    """Fig. 7's region and the trajectories: K_low's rows the same bits either way, K_high's
    those of the loop run on the K_high values as its one calibration (and not the one
    calibration's: the check can fail)."""
    from bbstudy.studies.experiments import matsuoka_runs
    from bbstudy.studies.montecarlo import matsuoka_stability_region

    def small(cfg):
        cfg["matsuoka"]["stability_region"]["target_height"] = {"start": 0.5, "stop": 0.9, "num": 3}
        cfg["matsuoka"]["start"]["count"] = 4
        cfg["uncertainty"]["replicates"] = 1
        return cfg

    one, per = small(load_config()), small(load_config(overrides=ON))
    as_high = _as_main_values(per)
    region_one, _ = matsuoka_stability_region(one, [0.05])
    region_per, _ = matsuoka_stability_region(per, [0.05])
    region_high, _ = matsuoka_stability_region(as_high, [0.05])

    def low(table):  # K_low's rows (K_high's region may reach further: more rows)
        return table[table.stiffness_level == "low"].reset_index(drop=True)

    pd.testing.assert_frame_equal(low(region_one), low(region_per))
    high_one, high_per, high_high = (
        t[t.stiffness_level == "high"].reset_index(drop=True) for t in (region_one, region_per, region_high)
    )
    pd.testing.assert_frame_equal(high_per, high_high)
    assert not high_one.equals(high_per)
    runs_one = matsuoka_runs(one, bounces=4, engine="fast")[0]
    runs_per = matsuoka_runs(per, bounces=4, engine="fast")[0]
    runs_high = matsuoka_runs(as_high, bounces=4, engine="fast")[0]
    high = (runs_one.stiffness_level == "high").to_numpy()
    pd.testing.assert_frame_equal(runs_one[~high], runs_per[~high])
    pd.testing.assert_frame_equal(runs_per[high], runs_high[high])
    assert not np.allclose(runs_one[high].apex, runs_per[high].apex, equal_nan=True)


@pytest.mark.numba
def test_the_check_measures_k_high_s_values_at_k_high(tmp_path):
    from bbstudy.io.tables import read_table, write_table
    from bbstudy.studies.calibration import check_calibration

    def small(cfg):
        cfg["matsuoka"]["calibration"].update(target_heights=[0.5, 0.6], starts=3)
        return cfg

    from bbstudy.studies.calibration import success_table

    cfg = small(load_config(overrides=ON))
    one, per = check_calibration(small(load_config())), check_calibration(cfg)
    assert "success_rate_configured_high" not in one  # the default check's columns, unchanged
    pd.testing.assert_frame_equal(per[one.columns], one)
    heights, count = cfg["matsuoka"]["calibration"]["target_heights"], cfg["matsuoka"]["calibration"]["starts"]
    for column, label in (
        ("success_rate_configured_high", "matsuoka_calibration"),
        ("validation_success_rate_configured_high", "matsuoka_validation"),
    ):
        expected = success_table(
            cfg,
            matsuoka_parameters(cfg, level="high"),
            heights,
            count,
            arm_stiffness=cfg["study"]["stiffness_high"],
            label=label,
        ).success_rate
        np.testing.assert_array_equal(per[column], expected, err_msg=column)
    write_table(per, tmp_path / "check.parquet", cfg)  # every column has its unit (warnings are errors)
    assert list(read_table(tmp_path / "check.parquet")[0].columns) == list(per.columns)


def test_k_high_s_values_go_stale_with_k_high():
    """With per_stiffness the calibration is current only while K_high is the one its
    values were found at (and K_low's as ever); without it K_high does not matter."""
    from bbstudy.config.calibration import calibration_current

    assert calibration_current(load_config(overrides=ON))
    assert not calibration_current(load_config(overrides=[*ON, "study.stiffness_high=2000.0"]))
    assert calibration_current(load_config(overrides=["study.stiffness_high=2000.0"]))
    stale = load_config(overrides=[*ON, "matsuoka.calibration.high_stiffness.calibrated_for='000000000000'"])
    assert not calibration_current(stale)


@pytest.mark.numba
@pytest.mark.slow
def test_the_search_at_k_high_keeps_the_configured_values():
    """The search at K_high (80 trials, ~30 s) against config.yaml's high_stiffness: they
    succeed at 0.550 (validation 0.550), as the search's best does: kept; their
    fingerprint is this physics' at K_high."""
    from bbstudy.studies.calibration import calibrate, calibrated_fragment

    cfg = load_config(overrides=ON)
    low = {k: getattr(matsuoka_parameters(cfg), k) for k in cfg["matsuoka"]["calibration"]["search_space"]}
    high, report, _ = calibrate(cfg, level="high")
    configured = dict(cfg["matsuoka"]["calibration"]["high_stiffness"])
    assert high.keys() == configured.keys() - {"calibrated_for"}
    assert high != low  # another arm, other values
    w = report.starts
    assert (report.success_rate_configured * w).sum() / w.sum() == pytest.approx(0.55)
    assert (report.validation_success_rate_configured * w).sum() / w.sum() == pytest.approx(0.55)
    assert (report.success_rate_after * w).sum() / w.sum() == pytest.approx(0.55)
    assert (report.validation_success_rate_after * w).sum() / w.sum() == pytest.approx(0.55)
    assert (report.decision == "keep").all()
    fragment = calibrated_fragment({}, cfg, high)["matsuoka"]["calibration"]["high_stiffness"]
    assert fragment["calibrated_for"] == configured["calibrated_for"]  # the fingerprint it was found for


# ----------------------------------------------------- the reading, config errors


def test_the_reading_reaches_only_the_matsuoka_loop():
    main = load_config()
    reading = apply_reading(main, "matsuoka_per_stiffness")
    tables = recomputed_tables(main, reading)
    assert tables and all(t.startswith("matsuoka") for t in tables), tables
    inherited = inherited_tables({"matsuoka.calibration.per_stiffness": True}, tables)
    assert "stability_highest" in inherited and not any(t.startswith("matsuoka") for t in inherited)


def test_per_stiffness_without_the_k_high_values_is_a_config_error():
    cfg = load_config(overrides=ON)
    del cfg["matsuoka"]["calibration"]["high_stiffness"]
    with pytest.raises(ConfigError) as info:
        validate_config(cfg)
    assert "matsuoka.calibration.high_stiffness" in str(info.value) and "K_high" in str(info.value)
    for bad in ("maybe", "1", "null"):
        with pytest.raises(ConfigError, match=r"matsuoka\.calibration\.per_stiffness"):
            load_config(overrides=[f"matsuoka.calibration.per_stiffness={bad}"])


@pytest.mark.numba
def test_the_calibration_stage_searches_both_levels(tmp_path):
    """With per_stiffness the stage (rule matsuoka_calibration, `make calibrate`) runs the
    search at K_low and at K_high: the report and the trials hold both, the values file
    both value sets with their fingerprints, all of it written."""
    import yaml

    from bbstudy.config.calibration import calibration_current
    from bbstudy.io.tables import read_table
    from bbstudy.stages import matsuoka_calibration

    cfg = load_config(overrides=ON)
    cfg["matsuoka"]["calibration"].update(trials=2, startup_trials=1, target_heights=[0.5], starts=2)
    out = {name: tmp_path / f"{name}.parquet" for name in ("report", "trials")}
    _, report, text = matsuoka_calibration(None, cfg, out["report"], out["trials"], tmp_path / "values.yaml")
    assert list(report.stiffness_level) == ["low", "high"]
    trials, _ = read_table(out["trials"])
    assert sorted(set(trials.stiffness_level)) == ["high", "low"] and len(trials) == 4
    fragment = yaml.safe_load((tmp_path / "values.yaml").read_text())
    assert fragment == yaml.safe_load(text)
    adopted = merge_config(cfg, fragment)
    assert calibration_current(adopted) and not calibration_current(cfg)  # the small config's own physics
    assert set(fragment["matsuoka"]["calibration"]["high_stiffness"]) >= {"calibrated_for", "law_gain"}
