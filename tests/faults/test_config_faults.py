"""Hostile config input: the bounded YAML loader, numeric extremes at validation, and the
Snakemake entry's full validation (one line naming source, key, value; exit 2)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from bbstudy.config import ConfigError, load_config
from bbstudy.config.yaml_input import MAX_BYTES, MAX_DEPTH, MAX_KEY_LENGTH, load_yaml_file, load_yaml_text

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import watched  # tests/watched.py: subprocesses under a hang guard
from checkout import copy_repo  # tests/checkout.py, beside postgres.py

ROOT = Path(__file__).resolve().parents[2]

# The 442-byte "billion laughs" of YAML: nine levels of nine aliases, 9**9 strings.
ALIAS_BOMB = "\n".join(
    ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    + [f"{chr(98 + i)}: &{chr(98 + i)} [" + ",".join([f"*{chr(97 + i)}"] * 9) + "]" for i in range(8)]
)


def config_error(text: str) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        load_yaml_text(text, "config", "x.yaml")
    return info.value


def test_an_alias_bomb_is_refused_before_expansion():
    assert len(ALIAS_BOMB.encode()) < 500
    error = config_error(ALIAS_BOMB)
    assert "alias" in str(error) and "line 2" in str(error)


def test_a_single_alias_is_refused_too():
    assert "alias" in str(config_error("ball: {mass: &m 0.1, radius: *m}"))


@pytest.mark.parametrize("text", ["[" * 20_000 + "]" * 20_000, "a:\n" + "".join(" " * i + "- \n" for i in range(200))])
def test_deep_nesting_is_one_error_not_a_recursion_error(text):
    error = config_error(text)
    assert f"deeper than {MAX_DEPTH}" in str(error) or "not valid YAML" in str(error)
    assert "\n" not in str(error)


def test_nesting_at_the_limit_still_loads():
    text = "[" * (MAX_DEPTH - 1) + "1" + "]" * (MAX_DEPTH - 1)
    data = load_yaml_text(text, "config", "x.yaml")
    for _ in range(MAX_DEPTH - 1):
        data = data[0]
    assert data == 1


def test_a_duplicate_key_is_an_error_naming_it_and_both_lines():
    error = config_error("ball:\n  mass: 0.1\n  radius: 0.02\n  mass: 0.2\n")
    assert "repeats the key 'mass' (first at line 2)" in str(error)
    assert "line 4" in str(error)


def test_the_same_key_in_two_mappings_is_not_a_duplicate():
    assert load_yaml_text("a: {x: 1}\nb: {x: 2}\n", "config", "x") == {"a": {"x": 1}, "b": {"x": 2}}


@pytest.mark.parametrize("length", [MAX_KEY_LENGTH + 1, 1000, 100_000])
def test_a_long_key_is_refused_and_not_echoed_whole(length):
    error = config_error(f"{'k' * length}: 1\n")
    # PyYAML itself refuses a simple key over 1024 characters as invalid YAML.
    assert f"at most {MAX_KEY_LENGTH}" in str(error) or (length > 1024 and "not valid YAML" in str(error))
    assert len(str(error)) < 400


def test_a_long_string_is_refused():
    assert "strings have at most" in str(config_error(f"run: {'r' * 5000}\n"))


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (b"\x7fELF\x02\x01\x01\x00\x00\x00", "binary file"),
        ("ball:\n  mass: 0.1 # caf\xe9\n".encode("latin-1"), "not UTF-8 text"),
        (b"a: 1\n" * (MAX_BYTES // 5 + 1), "larger than"),
        (b"ball: [1, 2\n", "not valid YAML at line"),
        (b"- 1\n- 2\n", "must be a YAML mapping"),
    ],
)
def test_unreadable_config_files_are_one_line_errors(tmp_path, content, expected):
    path = tmp_path / "bad.yaml"
    path.write_bytes(content)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert expected in str(info.value) and str(path) in str(info.value)
    assert "\n" not in str(info.value)


def test_a_missing_file_and_a_directory(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_yaml_file(tmp_path / "absent.yaml")
    with pytest.raises(ConfigError, match="is a directory"):
        load_yaml_file(tmp_path)


def test_an_unreadable_file(tmp_path, monkeypatch):
    path = tmp_path / "secret.yaml"
    path.write_text("a: 1\n")

    def refuse(self, *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "open", refuse)  # root reads a chmod 000 file anyway
    with pytest.raises(ConfigError, match="permission denied"):
        load_yaml_file(path)


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ("ball.mass=" + "9" * 400, "must be finite (within a double's range"),
        ("ball.mass=-" + "9" * 400, "must be finite (within a double's range"),
        ("ball.mass=.nan", "must be finite"),
        ("impact.contact_time=-.inf", "must be finite"),
        ("run=" + "r" * 300, "must be at most 64 characters"),
        ("ball={mass: 1, mass: 2}", "repeats the key 'mass'"),
        ("ball={mass: &m 1, radius: *m}", "alias"),
    ],
)
def test_overrides_with_extreme_values_fail_at_validation(override, expected):
    with pytest.raises(ConfigError) as info:
        load_config(None, [override])
    message = str(info.value)
    assert expected in message
    assert len(message) < 400  # a 400-digit value is cut, not echoed whole


def test_a_long_key_in_an_error_is_cut():
    error = ConfigError("k" * 100_000, 1, "unknown key")
    assert len(str(error)) < 200 and str(error).startswith("config error: kkk")


def test_the_error_names_its_source():
    assert str(ConfigError("ball.mass", -1.0, "must be > 0", source="my.yaml")).startswith(
        "config error in my.yaml: ball.mass = -1.0"
    )


# ------------------------------------------------------------------ Snakemake entry


@pytest.fixture(scope="module")
def workflow_copy(tmp_path_factory):
    """The workflow's files in a scratch folder (a dry run writes .snakemake/ there)."""
    copy = copy_repo(tmp_path_factory.mktemp("workflow"))
    shutil.rmtree(copy / "results")  # only its tracked README: a run would create the folder
    return copy


def snakemake_dry_run(directory: Path, *args: str) -> subprocess.CompletedProcess:
    snakemake = Path(sys.executable).with_name("snakemake")
    command = [str(snakemake), "-n", "--cores", "1", "--configfile", "config.yaml", *args]
    env = {**os.environ, "BBSTUDY_CACHE_DIR": str(directory / "cache")}
    return watched.run(command, cwd=directory, capture_output=True, text=True, env=env, check=False)


def error_lines(stderr: str) -> list[str]:
    # Snakemake's own info line when --config is given is not ours to remove.
    return [line for line in stderr.splitlines() if line.strip() and not line.startswith("Config file ")]


SNAKEMAKE_CASES = [
    (["--config", "ball={mass: .nan}"], "config error in --config: ball.mass = nan: must be finite"),
    (["--config", "ball={mass: .inf}"], "config error in --config: ball.mass = inf: must be finite"),
    (["--config", "ball={mass: " + "9" * 400 + "}"], "config error in --config: ball.mass = 9999"),
    (["--config", "study={stiffness_low: 2000}"], "study.stiffness_low = 2000: must be < study.stiffness_high"),
    (
        ["--config", "impact={ball_stiffness_rule: modal}", "arm={stiffness: 16000}"],
        "where the modal rule has no positive ball stiffness",
    ),
    (["--config", "matsuoka={cpg: {w: 5}}"], "matsuoka.cpg.w = 5: must lie strictly between"),
    (["--config", "fig3={bounces: 8.0}"], "fig3.bounces = 8.0: must be an integer"),
    (["--config", "bogus=1"], "config error in --config: bogus = 1: unknown key"),
    (["--config", "run=" + "r" * 300], "must be at most 64 characters"),
    # every reading is checked at the DAG's start (workflow/rules/readings.smk), not when its job runs
    (
        ["--config", "readings={odd: {arm.damping_rule: stiff}}"],
        "readings.odd.arm.damping_rule = 'stiff': must be one of",
    ),
    (["--config", "readings={odd: {seed: 3}}"], "readings.odd.seed = 3: a reading may not change run, seed"),
    # a reading the stage does not include is checked too
    (
        ["--config", "readings={odd: {ball.mass: -1}}", "readings_stage={include: [default]}"],
        "readings.odd.ball.mass = -1: must be > 0",
    ),
    (
        ["--config", "readings_stage={include: [default, nope]}"],
        "readings_stage.include.1 = 'nope': must name a configured reading: default,",
    ),
    # the nearest model's generated readings own the names nearest_<target>
    (
        ["--config", "readings={nearest_c5: {ball.mass: 0.06}}"],
        "readings.nearest_c5 = {'ball.mass': 0.06}: a name starting nearest_ belongs to the nearest model's",
    ),
    (["--configfile", "bad.yaml"], "config error in bad.yaml: ball.mass = -1: must be > 0"),
    (["--configfile", "tests/smoke.yaml", "nan.yaml"], "config error in nan.yaml: ball.mass = nan: must be finite"),
    # a key twice, which Snakemake's YAML reader takes (the last wins): the Snakefile reads
    # its config files as the CLI does
    (["--configfile", "dup.yaml"], "dup.yaml': is not allowed: it repeats the key 'mass' (first at line 2)"),
]


@pytest.mark.dag
@pytest.mark.parametrize(("args", "expected"), SNAKEMAKE_CASES, ids=[c[1][:40] for c in SNAKEMAKE_CASES])
def test_a_dry_run_with_a_bad_value_fails_in_one_line(workflow_copy, args, expected):
    (workflow_copy / "bad.yaml").write_text("ball:\n  mass: -1\n")
    (workflow_copy / "nan.yaml").write_text("ball:\n  mass: .nan\n")
    (workflow_copy / "dup.yaml").write_text("ball:\n  mass: 0.1\n  mass: 0.2\n")
    done = snakemake_dry_run(workflow_copy, *args)
    assert done.returncode == 2, done.stderr[-2000:]
    lines = error_lines(done.stderr)
    assert len(lines) == 1, done.stderr[-2000:]
    assert expected in lines[0]
    assert len(lines[0]) < 600
    assert "Traceback" not in done.stderr and not error_lines(done.stdout)
    assert not (workflow_copy / "results").exists()


@pytest.mark.dag
def test_a_dry_run_of_a_good_config_plans(workflow_copy):
    done = snakemake_dry_run(workflow_copy, "--configfile", "tests/smoke.yaml")
    assert done.returncode == 0, done.stderr[-2000:]
    assert "rule all" in done.stdout or "all" in done.stdout


@pytest.mark.dag
def test_a_reading_named_nearest_is_fine_without_the_generated_readings(workflow_copy):
    """The name is the generated readings' only when they join the matrix."""
    done = snakemake_dry_run(
        workflow_copy,
        "--configfile",
        "tests/smoke.yaml",
        "--config",
        "readings={nearest_c5: {ball.mass: 0.06}}",
        "readings_stage={include: [default, nearest_c5], nearest: false}",
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "reading_tables_nearest_c5" in done.stdout or "nearest_c5" in done.stdout


@pytest.mark.parametrize(
    ("content", "expected"),
    [(b"\x00\x01binary", "binary file"), (ALIAS_BOMB.encode(), "alias"), (b"ball: {mass: 1, mass: 2}\n", "repeats")],
)
def test_the_makefile_config_check_fails_in_one_line(tmp_path, content, expected):
    """`python -m bbstudy.config` (the Makefile's check before Snakemake reads the files)."""
    path = tmp_path / "c.yaml"
    path.write_bytes(content)
    done = watched.run(
        [sys.executable, "-m", "bbstudy.config", str(ROOT / "config.yaml"), str(path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and expected in done.stderr and str(path) in done.stderr


def test_the_makefile_config_check_passes_the_smoke_config():
    done = watched.run(
        [sys.executable, "-m", "bbstudy.config", str(ROOT / "config.yaml"), str(ROOT / "tests" / "smoke.yaml")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0 and done.stderr == ""


# ------------------------------------------------------------------ readings at load

#: a reading's overrides, each wrong as a config file may have it, and what the error says
BAD_READINGS = [
    ("{nosuch.key: 1}", "readings.bad.nosuch.key = 1: unknown key"),
    ("{arm.stiffness: high}", "readings.bad.arm.stiffness = 'high': must be a number"),
    ("{arm.stiffness: null}", "readings.bad.arm.stiffness = None: must be a number"),
    ("{arm.stiffness: .inf}", "readings.bad.arm.stiffness = inf: must be finite"),
    ("{run: other}", "readings.bad.run = 'other': a reading may not change run, seed, readings"),
    ("{seed: 3}", "readings.bad.seed = 3: a reading may not change"),
    ("{readings.default: {}}", "readings.bad.readings.default = {}: a reading may not change"),
    ("{arm: {law: admittance}}", "readings.bad.arm.law = 'admittance'"),
    ("null", "readings.bad = None: must be a mapping"),
]


def _config_with_reading(tmp_path: Path, reading: str) -> Path:
    text = (ROOT / "config.yaml").read_text()
    assert "  default: {}\n" in text
    path = tmp_path / "bad.yaml"
    path.write_text(text.replace("  default: {}\n", f"  default: {{}}\n  bad: {reading}\n", 1))
    return path


@pytest.mark.parametrize(("reading", "expected"), BAD_READINGS)
def test_a_bad_reading_is_refused_at_load(tmp_path, reading, expected):
    """Every command loads the config: a reading is checked there, not only where it is
    applied (--reading, the readings stage)."""
    with pytest.raises(ConfigError) as caught:
        load_config([_config_with_reading(tmp_path, reading)])
    assert expected in str(caught.value)


def test_a_good_reading_loads_and_its_cross_field_rules_wait_for_its_application(tmp_path):
    """A reading whose value is valid alone but breaks a rule between fields (the modal
    rule's stiffness window) is checked where it is applied, as before."""
    cfg = load_config([_config_with_reading(tmp_path, "{arm: {stiffness: 300}}")])
    assert cfg["readings"]["bad"] == {"arm": {"stiffness": 300}}


@pytest.mark.cli
def test_a_command_without_reading_refuses_a_bad_reading_in_one_line(tmp_path):
    path = _config_with_reading(tmp_path, "{arm.stiffness: high}")
    done = watched.run(
        [str(Path(sys.executable).with_name("bbstudy")), "fixed-point", "--config", str(path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and "readings.bad.arm.stiffness = 'high'" in done.stderr


@pytest.mark.parametrize("count", [101, 5000])
def test_too_many_readings_are_refused_in_one_short_line(tmp_path, count):
    """A reading reruns the claims' tables and the DAG plans each: the section holds at
    most 100, and the error's line stays short however many were given."""
    text = (ROOT / "config.yaml").read_text()
    extra = "".join(f"  r{i}: {{arm.stiffness: {100 + i}}}\n" for i in range(count))
    path = tmp_path / "many.yaml"
    path.write_text(text.replace("  default: {}\n", "  default: {}\n" + extra, 1))
    with pytest.raises(ConfigError) as caught:
        load_config([path])
    line = str(caught.value)
    configured = len(load_config()["readings"])
    assert f"must have at most 100 entries, not {count + configured}" in line
    assert "\n" not in line and len(line) < 1000


# ------------------------------------------------------------- a damaged stamp


@pytest.mark.parametrize("text", ["{not json", "[]", '{"path": 3}', "\x00\x01", ""])
def test_a_damaged_symbolic_pointer_is_stale(tmp_path, capsys, text):
    """The pointer of rule symbolic_jacobian (a JSON stamp) when damaged: removed, so
    Snakemake writes it again instead of taking it for done."""
    from bbstudy.workflow.entry import discard_damaged_pointer

    pointer = tmp_path / "current.json"
    pointer.write_text(text)
    assert discard_damaged_pointer(pointer) and not pointer.exists()
    assert (
        capsys.readouterr().err == f"bbstudy: {pointer} was damaged; removed, rule symbolic_jacobian writes it again\n"
    )


def test_a_whole_symbolic_pointer_stays(tmp_path):
    from bbstudy.workflow.entry import discard_damaged_pointer

    pointer = tmp_path / "current.json"
    pointer.write_text('{"path": "results/symbolic/abc", "structure_hash": "abc", "regenerated": false}')
    assert not discard_damaged_pointer(pointer) and pointer.exists()
    assert not discard_damaged_pointer(tmp_path / "missing.json")


@pytest.mark.dag
def test_a_dry_run_over_a_damaged_pointer_plans_its_rule_again(workflow_copy):
    pointer = workflow_copy / "results" / "symbolic" / "current.json"
    pointer.parent.mkdir(parents=True)
    pointer.write_text("{not json")
    try:
        done = snakemake_dry_run(workflow_copy, "--configfile", "tests/smoke.yaml")
        assert done.returncode == 0, done.stderr[-2000:]
        assert "results/symbolic/current.json was damaged; removed" in done.stderr
        assert "symbolic_jacobian" in done.stdout and not pointer.exists()
    finally:
        shutil.rmtree(workflow_copy / "results", ignore_errors=True)
