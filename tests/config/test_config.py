"""Configuration: loading, overrides, validation messages, hashing, derived seeds."""

from __future__ import annotations

import copy
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from bbstudy import config as config_module
from bbstudy.config import (
    DEFAULT_CONFIG_PATH,
    MISSING,
    SCHEMA_PATH,
    ConfigError,
    apply_overrides,
    config_hash,
    derived_seed,
    load_config,
    merge_config,
    validate_config,
)
from bbstudy.model.ball import modal_forbidden_window

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def error_for(*overrides):
    with pytest.raises(ConfigError) as info:
        load_config(overrides=list(overrides))
    return info.value


# ------------------------------------------------------------------------ paths


def test_default_paths_are_the_packaged_files_the_repo_links_to():
    package = REPO / "src" / "bbstudy" / "config"
    assert package / "schema.yaml" == SCHEMA_PATH
    assert package / "default.yaml" == DEFAULT_CONFIG_PATH
    assert SCHEMA_PATH.is_file() and DEFAULT_CONFIG_PATH.is_file()
    # one copy each: the repository's config.yaml and the workflow's schema are (relative) links
    for link, target in (
        (REPO / "config.yaml", DEFAULT_CONFIG_PATH),
        (REPO / "workflow" / "schemas" / "config.schema.yaml", SCHEMA_PATH),
    ):
        assert link.is_symlink() and not link.readlink().is_absolute()
        assert link.resolve() == target.resolve()


def test_env_vars_override_the_paths(tmp_path):
    env = {**os.environ, "BBSTUDY_SCHEMA": str(tmp_path / "s.yaml"), "BBSTUDY_CONFIG": str(tmp_path / "c.yaml")}
    code = "import bbstudy.config as c; print(c.SCHEMA_PATH); print(c.DEFAULT_CONFIG_PATH)"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
    assert out.splitlines() == [str(tmp_path / "s.yaml"), str(tmp_path / "c.yaml")]


# ---------------------------------------------------------------------- loading


def test_default_config_loads_and_is_valid(cfg):
    with DEFAULT_CONFIG_PATH.open() as fh:
        assert cfg == yaml.safe_load(fh)
    assert validate_config(cfg) is cfg


def test_override_sets_value_and_does_not_touch_the_file_config(cfg):
    out = load_config(overrides=["ball.mass=0.1", "fig3.starts.1.phase=0.3", "run=heavy"])
    assert out["ball"]["mass"] == 0.1
    assert out["fig3"]["starts"][1]["phase"] == 0.3
    assert out["run"] == "heavy"
    assert cfg["ball"]["mass"] == 0.05  # the fixture is not modified


def test_override_number_without_dot_is_a_number():
    # PyYAML reads 1e-10 as a string; where the key holds a number it must be one.
    assert load_config(overrides=["simulation.rtol=1e-10"])["simulation"]["rtol"] == 1e-10


def test_override_mapping_is_merged():
    out = load_config(overrides=["ball={mass: 0.1}"])
    assert out["ball"] == {"mass": 0.1, "radius": 0.02, "quality_factor": 5.48}


def test_override_later_wins():
    assert load_config(overrides=["ball.mass=0.1", "ball.mass=0.2"])["ball"]["mass"] == 0.2


def test_override_unknown_key_lists_allowed_keys():
    err = error_for("ball.colour=1")
    assert (err.key, err.value) == ("ball.colour", 1)
    assert str(err) == "config error: ball.colour = 1: unknown key; allowed keys at ball: mass, quality_factor, radius"


def test_override_unknown_top_level_key():
    err = error_for("colour=red")
    assert err.key == "colour"
    assert "allowed keys at top level: actuator, arm, ball," in err.allowed


def test_override_unknown_list_index():
    err = error_for("fig3.starts.5.phase=0.1")
    assert err.key == "fig3.starts.5.phase"
    assert "list of 2 item(s)" in err.allowed


def test_override_below_a_value():
    err = error_for("ball.mass.x=1")
    assert err.key == "ball.mass.x"
    assert "ball.mass is a value" in err.allowed


@pytest.mark.parametrize("bad", ["ballmass", "=3", "ball..mass=1", ".mass=1"])
def test_malformed_override(bad):
    err = error_for(bad)
    assert err.key == "--set"
    assert err.value == bad
    assert "KEY=VALUE" in err.allowed


def test_override_invalid_yaml():
    err = error_for("run=[1,")
    assert err.key == "run"
    assert "YAML" in err.allowed


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError) as info:
        load_config(tmp_path / "nope.yaml")
    assert info.value.allowed == "no such file"


def test_file_that_is_not_a_mapping(tmp_path):
    p = tmp_path / "list.yaml"
    p.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="must be a YAML mapping"):
        load_config(p)


def test_file_with_bad_yaml(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("ball: {mass: [\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(p)


def test_partial_file_layered_over_default(tmp_path):
    smoke = tmp_path / "smoke.yaml"
    smoke.write_text("run: smoke\nfig3: {bounces: 3, gains: [0.05]}\n")
    out = load_config([DEFAULT_CONFIG_PATH, smoke])
    assert out["run"] == "smoke"
    assert out["fig3"]["bounces"] == 3 and out["fig3"]["gains"] == [0.05]
    assert out["fig3"]["starts"] == load_config()["fig3"]["starts"]  # merged, not replaced


def test_partial_file_alone_is_incomplete(tmp_path):
    smoke = tmp_path / "smoke.yaml"
    smoke.write_text("run: smoke\n")
    with pytest.raises(ConfigError) as info:
        load_config(smoke)
    assert info.value.value is MISSING
    assert "required key is missing" in info.value.allowed
    assert str(info.value).startswith("config error: actuator = <missing>: ")


def test_merge_config_is_deep_and_pure():
    base = {"a": {"b": 1, "c": [1, 2]}, "d": 1}
    update = {"a": {"c": [3]}, "e": {"f": 2}}
    merged = merge_config(base, update)
    assert merged == {"a": {"b": 1, "c": [3]}, "d": 1, "e": {"f": 2}}
    assert base == {"a": {"b": 1, "c": [1, 2]}, "d": 1}
    merged["e"]["f"] = 99
    assert update["e"]["f"] == 2


def test_apply_overrides_is_pure(cfg):
    before = copy.deepcopy(cfg)
    apply_overrides(cfg, ["ball.mass=3"])
    assert cfg == before


# ------------------------------------------------------------------- validation

BAD = [
    # override, key, value, what is allowed (exactly)
    ("ball.mass=0", "ball.mass", 0, "must be > 0 (ball mass m_b [kg])"),
    ("ball.mass=-1", "ball.mass", -1, "must be > 0 (ball mass m_b [kg])"),
    ("ball.mass=-1.0", "ball.mass", -1.0, "must be > 0 (ball mass m_b [kg])"),
    ("impact.contact_time=0", "impact.contact_time", 0, "must be > 0 (contact time T_c [s])"),
    ("control.gain=-0.1", "control.gain", -0.1, "must be >= 0 (amplitude-control gain lambda [-])"),
    ("ball.mass=abc", "ball.mass", "abc", "must be a number (ball mass m_b [kg])"),
    (
        "simulation.contact_end=sideways",
        "simulation.contact_end",
        "sideways",
        "must be one of 'separation', 'fixed' (end of contact in the continuous simulator)",
    ),
    (
        "matsuoka.engine=scipy",
        "matsuoka.engine",
        "scipy",
        "must be one of 'exact', 'fast' (engine of the loop's Monte Carlo stages: exact or the compiled DOP853)",
    ),
    ("fig3.bounces=2.5", "fig3.bounces", 2.5, "must be an integer (bounces per run [-])"),
    ("fig3.bounces=0", "fig3.bounces", 0, "must be >= 1 (bounces per run [-])"),
    # stricter than Draft 2020-12, where 3.0 is an integer: code expects an int
    ("fig3.bounces=3.0", "fig3.bounces", 3.0, "must be an integer (bounces per run [-])"),
    ("seed=true", "seed", True, "must be an integer (root seed [-])"),
    ("restitution.coefficient=1", "restitution.coefficient", 1, "must be < 1 (restitution alpha [-])"),
    ("simulation.rtol=0.1", "simulation.rtol", 0.1, "must be <= 0.001 (DOP853 rtol [-])"),
    ("seed=-3", "seed", -3, "must be >= 0 (root seed [-])"),
    (
        "run=a b",
        "run",
        "a b",
        "must match the pattern ^[A-Za-z0-9][A-Za-z0-9_.-]*$ (run name; outputs go to results/<run>/)",
    ),
    ("fig3.starts.0.phase=2", "fig3.starts.0.phase", 2, "must be <= 1.5707963267948966 (phi_0 [rad])"),
    ("fig3.starts=[]", "fig3.starts", [], "must be a list of at least 1 item(s)"),
    ("ball=3", "ball", 3, "must be a mapping"),
    ("fig3.gains.1=-1", "fig3.gains.1", -1, "must be >= 0 (lambda values [-])"),
]


@pytest.mark.parametrize(("override", "key", "value", "allowed"), BAD, ids=[b[0] for b in BAD])
def test_bad_value_message(override, key, value, allowed):
    err = error_for(override)
    assert (err.key, err.value, err.allowed) == (key, value, allowed)
    assert str(err) == f"config error: {key} = {value!r}: {allowed}"
    assert "\n" not in str(err)


def test_message_of_the_brief():
    assert str(error_for("ball.mass=-1.0")) == "config error: ball.mass = -1.0: must be > 0 (ball mass m_b [kg])"


@pytest.mark.parametrize("text", [".nan", ".inf", "-.inf"])
def test_non_finite_is_rejected(text):
    err = error_for(f"ball.mass={text}")
    assert err.key == "ball.mass"
    assert not np.isfinite(err.value)
    assert err.allowed == "must be finite (ball mass m_b [kg])"


def test_non_finite_in_a_list():
    err = error_for("fig3.gains=[0.1, .nan]")
    assert err.key == "fig3.gains.1"
    assert err.allowed.startswith("must be finite")


def test_unknown_key_in_a_mapping_passed_directly(cfg):
    bad = copy.deepcopy(cfg)
    bad["ball"]["colour"] = "red"
    with pytest.raises(ConfigError) as info:
        validate_config(bad)
    assert str(info.value) == (
        "config error: ball.colour = 'red': unknown key; allowed keys at ball: mass, quality_factor, radius"
    )


def test_missing_key_passed_directly(cfg):
    bad = copy.deepcopy(cfg)
    del bad["ball"]["radius"]
    with pytest.raises(ConfigError) as info:
        validate_config(bad)
    assert str(info.value) == "config error: ball.radius = <missing>: required key is missing (ball radius r [m])"


def test_first_error_is_deterministic():
    # Two errors: the shorter, then alphabetically first, dotted path is reported,
    # whatever the order of the overrides.
    a = error_for("control.gain=-1", "ball.mass=0")
    b = error_for("ball.mass=0", "control.gain=-1")
    assert a.key == b.key == "ball.mass"
    c = error_for("ball.mass=0", "gravity=0")
    assert c.key == "gravity"


def test_modal_rule_accepts_the_defaults():
    out = load_config(overrides=["impact.ball_stiffness_rule=modal"])
    assert out["impact"]["ball_stiffness_rule"] == "modal"


@pytest.mark.parametrize("key", ["arm.stiffness", "study.stiffness_low", "study.stiffness_high"])
def test_modal_rule_rejects_stiffness_inside_the_window(cfg, key):
    low, high = modal_forbidden_window(cfg["ball"]["mass"], cfg["racket"]["mass"], cfg["impact"]["contact_time"])
    k_r = 16000.0
    assert low < k_r < high
    overrides = ["impact.ball_stiffness_rule=modal", f"{key}={k_r}"]
    if key == "study.stiffness_low":
        overrides.append("study.stiffness_high=20000")
    err = error_for(*overrides)
    assert err.key == key and err.value == k_r
    assert f"[{low:.10g}, {high:.10g}]" in err.allowed
    assert "modal" in err.allowed


def test_modal_window_edges_are_invalid(cfg):
    low, _ = modal_forbidden_window(cfg["ball"]["mass"], cfg["racket"]["mass"], cfg["impact"]["contact_time"])
    err = error_for("impact.ball_stiffness_rule=modal", f"arm.stiffness={low!r}")
    assert err.key == "arm.stiffness"


def test_paper_rule_has_no_window():
    assert load_config(overrides=["arm.stiffness=16000"])["arm"]["stiffness"] == 16000


def test_a_reading_the_change_makes_invalid_is_named_where_it_is_applied():
    """The same stiffness under the configured reading ``modal``: the config is valid,
    that reading's is not, and applying it says which reading and why."""
    from bbstudy.config.readings import apply_reading

    cfg = load_config(overrides=["arm.stiffness=16000"])
    with pytest.raises(ConfigError) as info:
        apply_reading(cfg, "modal")
    assert info.value.key == "readings.modal.arm.stiffness"
    assert info.value.allowed.startswith("must lie outside [15791.36704, 16580.93539] N/m, where the modal rule")


def test_stiffness_low_must_be_below_high():
    err = error_for("study.stiffness_low=1025")
    assert err.key == "study.stiffness_low"
    assert err.allowed == "must be < study.stiffness_high = 1025.0 (K_low [N/m])"


# -------------------------------------------------------------- hash and seeds


def test_config_hash(cfg):
    text = json.dumps(cfg, sort_keys=True, separators=(",", ":"))
    assert config_hash(cfg) == hashlib.sha256(text.encode()).hexdigest()
    reordered = dict(reversed(list(copy.deepcopy(cfg).items())))
    assert config_hash(reordered) == config_hash(cfg)
    assert config_hash(load_config(overrides=["ball.mass=0.06"])) != config_hash(cfg)


def test_derived_seed(cfg):
    s = derived_seed(cfg, "stability-region", 0.05)
    assert s == derived_seed(copy.deepcopy(cfg), "stability-region", 0.05)
    assert 0 <= s < 2**32 and isinstance(s, int)
    assert s != derived_seed(cfg, "stability-region", 0.050000001)
    assert s == derived_seed(cfg, "stability-region", np.float64(0.05))
    assert s != derived_seed(cfg, "sensitivity", 0.05)
    assert s != derived_seed(cfg, "stability-region")
    assert derived_seed(cfg, 1) == derived_seed(cfg, 1.0)
    assert derived_seed(cfg, "1") != derived_seed(cfg, 1)
    assert derived_seed(cfg, "a", "b") != derived_seed(cfg, "ab")
    other = load_config(overrides=["seed=1"])
    assert derived_seed(other, "stability-region", 0.05) != s
    assert 0 <= derived_seed(cfg, "x", bits=63) < 2**63


def test_derived_seed_is_pinned(cfg):
    # A change of the derivation would silently change every result: pin one value.
    text = json.dumps([20240613, "s:stage", "n:0.05"], separators=(",", ":"))
    expected = int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "big") >> 32
    assert derived_seed(cfg, "stage", 0.05) == expected


def test_derived_seed_rejects_other_labels(cfg):
    with pytest.raises(TypeError):
        derived_seed(cfg, [1, 2])
    with pytest.raises(ValueError, match="is not finite"):
        derived_seed(cfg, float("nan"))


def test_schema_is_cached_but_not_shared():
    s = config_module.load_schema()
    s["properties"].clear()
    assert config_module.load_schema()["properties"]


# --------------------------------------------------- the calibration's physics (issue 15)


@pytest.mark.parametrize(
    "override",
    [
        "impact.contact_time=0.02",
        "ball.mass=0.06",
        "arm.stiffness=30",
        "success.tolerance=0.03",
        "simulation.contact_end=fixed",
        "matsuoka.cpg.beta=2.4",
        "matsuoka.arm.filter_stiffness=30",
        "matsuoka.start.height_spread=0.2",
        "matsuoka.calibration.target_heights=[0.4, 0.6]",
    ],
)
def test_a_physics_change_makes_the_calibration_stale(cfg, override):
    from bbstudy.config.calibration import calibration_current, calibration_fingerprint

    assert calibration_current(cfg)  # config.yaml's values were calibrated for its physics
    other = load_config(overrides=[override])
    assert calibration_fingerprint(other) != calibration_fingerprint(cfg)
    assert not calibration_current(other)


@pytest.mark.parametrize(
    "override",
    [
        "seed=1",
        "simulation.rtol=1e-10",
        "matsuoka.calibration.trials=40",
        "matsuoka.calibration.starts=3",
        "matsuoka.start.count=4",
        "matsuoka.stability_region.shards=3",
        "control.gain=0.2",
        # the calibrated values themselves: adopting a calibration keeps its fingerprint
        "matsuoka.arm.gain=1.1",
        "matsuoka.laws.tonic_input=0.7",
        "matsuoka.laws.period_law=filtered",
        "matsuoka.cpg.tau_ratio=2.5",
        "matsuoka.coupling.gain=0.1",
    ],
)
def test_other_changes_keep_the_calibration_current(cfg, override):
    from bbstudy.config.calibration import calibration_current

    assert calibration_current(load_config(overrides=[override]))


def test_a_config_without_a_calibration_fingerprint_is_stale(cfg):
    from bbstudy.config.calibration import calibration_current

    del cfg["matsuoka"]["calibration"]["calibrated_for"]
    validate_config(cfg)  # optional: a config never calibrated is valid
    assert not calibration_current(cfg)
    with pytest.raises(ConfigError, match="calibrated_for"):
        load_config(overrides=["matsuoka.calibration.calibrated_for=xyz"])
