"""The readings' model options (bbstudy.model.readings, MODEL 9) and the config's
``readings`` section (bbstudy.config.readings)."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest
import yaml

from bbstudy.config import DEFAULT_CONFIG_PATH, ConfigError, load_config, load_schema
from bbstudy.config.calibration import calibration_current, calibration_fingerprint
from bbstudy.config.readings import apply_reading, reading_names, reading_overrides
from bbstudy.engines.map import reduced_map
from bbstudy.model import readings
from bbstudy.model import status as st
from bbstudy.model.matsuoka import matsuoka_impact
from bbstudy.model.parameters import control_parameters, impact_parameters

RULES = tuple(readings.OPTIONS["arm.damping_rule"])


def test_the_schema_lists_the_registrys_values():
    """One registry of the options: the schema's enums are its values, default first."""
    schema, cfg = load_schema(), load_config()
    for key, values in readings.OPTIONS.items():
        node, value = schema, cfg
        for part in key.split("."):
            node, value = node["properties"][part], value[part]
        assert node["enum"] == list(values), key
        assert value is next(iter(values)) or value == next(iter(values)), f"{key}: the default is the first value"


def test_the_schema_file_leaves_the_options_values_to_the_registry():
    """A new option value is written in the registry alone: the schema file lists none."""
    import yaml

    from bbstudy.config import SCHEMA_PATH

    raw = yaml.safe_load(SCHEMA_PATH.read_text())
    for key in readings.OPTIONS:
        node = raw
        for part in key.split("."):
            node = node["properties"][part]
        assert "enum" not in node, key


def test_every_option_value_names_its_implementation_and_its_models():
    """The registry is the one place of an option: each value's function exists, each
    model an option leaves out is explained, and the derived lists are its values."""
    import importlib

    from bbstudy.model.ball import BALL_STIFFNESS_RULES
    from bbstudy.model.contact import ARM_LAWS
    from bbstudy.model.flight import RACKET_FLIGHTS
    from bbstudy.model.matsuoka import SCHEDULES

    for v in readings.OPTION_VALUES:
        module, _, name = v.implements.rpartition(".")
        assert callable(getattr(importlib.import_module(module), name)), v.implements
        assert set(v.models) <= set(readings.MODELS) and v.models, v
    for option, models in readings.SCOPE.items():
        left_out = set(readings.MODELS) - set(models)
        assert set(readings.UNREACHED.get(option, {})) == left_out, option
    assert set(readings.UNREACHED) <= set(readings.OPTIONS)
    assert tuple(readings.OPTIONS["arm.law"]) == ARM_LAWS
    assert tuple(readings.OPTIONS["racket.flight"]) == RACKET_FLIGHTS
    assert tuple(readings.OPTIONS["impact.ball_stiffness_rule"]) == BALL_STIFFNESS_RULES
    assert tuple(readings.OPTIONS["matsuoka.arm.stiffness_schedule"]) == SCHEDULES


def test_what_the_matsuoka_loop_leaves_out_comes_from_the_registry():
    """The options that do not reach the loop and the keys they own, not the physics
    every model reads (a mutation: a key read by every model, such as arm.stiffness,
    among them would keep the loop's stages from rerunning when it changes)."""
    from bbstudy.config.calibration import NOT_MATSUOKA
    from bbstudy.config.stages import stage_slice

    assert readings.NOT_MATSUOKA == ("racket.flight", "racket.flight_stiffness", "actuator.limit", "actuator.max")
    assert tuple(tuple(k.split(".")) for k in readings.NOT_MATSUOKA) == NOT_MATSUOKA
    assert readings.matsuoka_pins() == {"racket_flight": "reset"}
    sliced = stage_slice(load_config(), "matsuoka_stability_shard")
    assert "stiffness" in sliced["arm"] and "stiffness_low" in sliced["study"]


@pytest.mark.parametrize(
    ("rule", "k_r", "expected"),
    [
        ("fixed", 1025.0, 5.0),
        ("damping_ratio", 25.0, 5.0),  # 2 * 0.5 * sqrt(25 * 1): the default c_r at K_low
        ("damping_ratio", 1025.0, np.sqrt(1025.0)),
        ("proportional", 25.0, 5.0),
        ("proportional", 1025.0, 5.0 * 1025.0 / 25.0),
    ],
)
def test_arm_damping_by_rule(rule, k_r, expected):
    c_r = readings.arm_damping(rule, 5.0, k_r, damping_ratio=0.5, racket_mass=1.0, stiffness_low=25.0)
    assert c_r == pytest.approx(expected, rel=1e-15)


def test_arm_damping_refuses_an_unknown_rule_and_a_missing_value():
    with pytest.raises(ValueError, match=r"'viscous' is not one of \('fixed', 'damping_ratio', 'proportional'\)"):
        readings.arm_damping("viscous", 5.0, 25.0)
    with pytest.raises(ValueError, match=r"needs arm\.damping_ratio, racket\.mass"):
        readings.arm_damping("damping_ratio", 5.0, 25.0)


@pytest.mark.parametrize("rule", RULES)
def test_impact_parameters_follow_the_rule_and_so_does_the_matsuoka_loop(rule):
    cfg = load_config(overrides=[f"arm.damping_rule={rule}"])
    k = np.array([25.0, 200.0, 1025.0])
    p = impact_parameters(cfg, arm_stiffness=k)
    expected = readings.arm_damping(rule, 5.0, k, damping_ratio=0.5, racket_mass=1.0, stiffness_low=25.0)
    np.testing.assert_array_equal(np.broadcast_to(p.arm_damping, k.shape), np.broadcast_to(expected, k.shape))
    # the same arm in contact (MODEL 9 item 2): the loop's contact damping is the rule's at k_r
    assert matsuoka_impact(cfg, arm_stiffness=1025.0).arm_damping == np.broadcast_to(expected, k.shape)[-1]
    assert calibration_current(cfg) == (rule == "fixed"), "the rule is physics of the Matsuoka loop too"


def test_the_default_rule_is_the_configured_damping_itself():
    """``fixed`` hands ``arm.damping`` through untouched: the default reading's tables
    keep their bits."""
    cfg = load_config()
    for k in (25.0, 1025.0, np.array([25.0, 1025.0])):
        assert impact_parameters(cfg, arm_stiffness=k).arm_damping is cfg["arm"]["damping"]
    assert calibration_fingerprint(cfg) == cfg["matsuoka"]["calibration"]["calibrated_for"]


@pytest.mark.parametrize("rule", RULES)
def test_map_and_fixed_contact_simulator_agree_under_each_damping_rule(rule, map_matches_fixed_contact_simulator):
    """MODEL 9's check for every option, at K_high, where the rules differ most."""
    cfg = load_config(overrides=[f"arm.damping_rule={rule}"])
    p, c = impact_parameters(cfg, arm_stiffness=1025.0), control_parameters(cfg, gain=0.05)
    map_matches_fixed_contact_simulator(p, c, (0.06, 0.2, 3.0))


@pytest.mark.parametrize("rule", RULES)
def test_symbolic_jacobian_matches_central_differences_under_each_damping_rule(symbolic_map, rule, central_differences):
    cfg = load_config(overrides=[f"arm.damping_rule={rule}"])
    rng = np.random.default_rng(7)
    n = 200
    p = impact_parameters(cfg, arm_stiffness=rng.uniform(25.0, 1025.0, n), ball_mass=rng.uniform(0.01, 0.3, n))
    c = control_parameters(cfg, gain=rng.uniform(0.0, 0.2, n))
    A, phi, v = rng.uniform(0.03, 0.12, n), rng.uniform(0.05, 0.5, n), rng.uniform(2.5, 4.0, n)
    X, code = reduced_map(np.column_stack([A, phi, np.full(n, 0.6), v]), p, c)  # one step: near the map's range
    ok = code == st.OK
    X = X[ok]
    sub = impact_parameters(cfg, arm_stiffness=p.arm_stiffness[ok], ball_mass=p.ball_mass[ok])
    cs = control_parameters(cfg, gain=c.gain[ok])
    J = symbolic_map.jacobian(X, sub, cs)
    J_fd = central_differences(X, sub, cs)
    good = np.isfinite(J_fd).all(axis=(1, 2)) & np.isfinite(J).all(axis=(1, 2))
    assert good.sum() >= 100
    err = np.linalg.norm(J[good] - J_fd[good], axis=(1, 2)) / np.linalg.norm(J_fd[good], axis=(1, 2))
    assert err.max() <= 1e-6


# --------------------------------------------------------------- the readings section


def test_the_default_readings_are_valid_configs():
    cfg = load_config()
    names = reading_names(cfg)
    assert names[0] == "default" and {"damping_ratio", "damping_proportional", "q_low", "q_high"} <= set(names)
    assert reading_overrides(cfg, "default") == []
    for name in names:
        assert apply_reading(cfg, name)["run"] == cfg["run"]
    assert apply_reading(cfg, "q_low")["ball"]["quality_factor"] == 2.0


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("readings.q_low={ball.quality_factor: -1}", "readings.q_low.ball.quality_factor = -1: must be > 0"),
        ("readings.q_low={ball.mas: 1}", "readings.q_low.ball.mas = 1: unknown key; allowed keys at ball"),
        ("readings.damping_ratio={arm.damping_rule: persist}", "readings.damping_ratio.arm.damping_rule = 'persist'"),
    ],
)
def test_a_bad_reading_is_named_with_its_key(override, message):
    """At the config's load, for every command (and so before any is applied)."""
    with pytest.raises(ConfigError, match=re.escape(message)):
        load_config(overrides=[override])


@pytest.mark.parametrize("key", ["seed", "run", "readings.default"])
def test_a_reading_may_not_change_the_run_the_seed_or_the_readings(tmp_path, key):
    mine = tmp_path / "mine.yaml"
    mine.write_text(yaml.safe_dump({"readings": {"mine": {key: 3}}}))
    with pytest.raises(
        ConfigError, match=re.escape(f"readings.mine.{key} = 3: a reading may not change run, seed, readings")
    ):
        load_config([DEFAULT_CONFIG_PATH, mine])


def test_an_unknown_reading_is_named_with_the_configured_ones():
    with pytest.raises(ConfigError, match="--reading = 'nope': must be one of the configured readings: default, "):
        reading_overrides(load_config(), "nope")


@pytest.mark.cli
def test_the_command_line_lists_and_applies_readings():
    run = [sys.executable, "-m", "bbstudy"]
    listed = subprocess.run([*run, "readings", "--list"], capture_output=True, text=True, check=True).stdout
    assert "q_low: ball.quality_factor=2.0" in listed.splitlines()
    bad = subprocess.run(
        [*run, "readings", "--list", "--set", "readings.q_low={ball.quality_factor: 0}"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert (bad.returncode, bad.stdout) == (2, "")
    assert (
        bad.stderr
        == "bbstudy: error: readings.q_low.ball.quality_factor = 0: must be > 0 (Q = sqrt(k_b m_b)/c_b [-])\n"
    )
    bad = subprocess.run([*run, "fixed-point", "--reading", "nope"], capture_output=True, text=True, check=False)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "--reading = 'nope'" in bad.stderr
    low = subprocess.run(
        [*run, "fixed-point", "--reading", "damping_proportional", "--set", "arm.stiffness=1025"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    base = subprocess.run(
        [*run, "fixed-point", "--set", "arm.stiffness=1025"], capture_output=True, text=True, check=True
    ).stdout
    assert low != base  # the reading reached the computation; --set layered over it


@pytest.mark.parametrize("rule", RULES)
def test_every_builder_of_parameters_from_a_config_applies_the_rule(rule):
    """The Optuna study's and the boundaries' parameters too (each builds its own from
    sampled values: c_r0 is the sampled ``arm_damping``, or ``arm.damping``)."""
    from bbstudy.studies.boundaries import _physics
    from bbstudy.studies.sensitivity.space import physical_parameters

    cfg = load_config(overrides=[f"arm.damping_rule={rule}"])
    want = impact_parameters(cfg, arm_stiffness=1025.0).arm_damping
    sampled = physical_parameters(cfg, {"arm_stiffness": 1025.0, "arm_damping": 5.0})[0].arm_damping
    swept = _physics(
        cfg,
        {
            **dict.fromkeys(("gain", "target_height"), 0.5),
            "ball_mass": 0.05,
            "quality_factor": 5.48,
            "arm_stiffness": 1025.0,
            "contact_time": 0.025,
        },
    )[0].arm_damping
    assert sampled == swept == want
    doubled = physical_parameters(cfg, {"arm_stiffness": 1025.0, "arm_damping": 10.0})[0].arm_damping
    # c_r0 sampled at 10 instead of 5: fixed and proportional follow it, the damping ratio rule does not
    assert doubled == pytest.approx(want if rule == "damping_ratio" else 2 * want, rel=1e-15)
