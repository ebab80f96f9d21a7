"""The command line: every bad input is one line on stderr, exit code 2, no output file.

The error cases run the real console script in a subprocess; the success path runs
``bbstudy.cli.main`` in-process with a stand-in for ``bbstudy.studies.experiments.simulate``
(which the ``simulate`` stage calls), so these tests do not depend on the physics.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bbstudy import cli
from bbstudy.config import config_hash, load_config
from bbstudy.io.mcap_log import read_mcap_summary
from bbstudy.io.tables import read_table
from bbstudy.model.ball import modal_forbidden_window
from bbstudy.studies import experiments

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import watched  # tests/watched.py: subprocesses under a hang guard

BBSTUDY = Path(sys.executable).with_name("bbstudy")


def run(args, cwd, module=False):
    cmd = [sys.executable, "-m", "bbstudy"] if module else [str(BBSTUDY)]
    return watched.run(cmd + list(args), cwd=cwd, capture_output=True, text=True, check=False)


def assert_one_line_error(proc, key, value, allowed=""):
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].strip(), proc.stderr
    line = lines[0]
    assert line.startswith("bbstudy: error: ")
    assert f"{key} = {value}" in line, line
    assert allowed in line, line
    assert proc.stdout == ""
    return line


def simulate_args(tmp_path, *extra, out="out.parquet", mcap="out.mcap"):
    args = ["simulate", "--model", "sinus", "--engine", "map", "--bounces", "3", "--out", str(tmp_path / out)]
    if mcap:
        args += ["--mcap", str(tmp_path / mcap)]
    return args + list(extra)


def test_console_script_is_installed():
    assert BBSTUDY.is_file(), "run `pip install -e .` (make) to get the bbstudy console script"


K_INSIDE = 16000.0

CASES = [
    # (id, extra args, key, value as printed, part of what is allowed)
    ("mass-zero", ["--set", "ball.mass=0"], "ball.mass", "0", "must be > 0 (ball mass m_b [kg])"),
    ("mass-negative", ["--set", "ball.mass=-1"], "ball.mass", "-1", "must be > 0"),
    ("contact-time-zero", ["--set", "impact.contact_time=0"], "impact.contact_time", "0", "must be > 0"),
    ("gain-negative", ["--set", "control.gain=-0.1"], "control.gain", "-0.1", "must be >= 0"),
    ("mass-nan", ["--set", "ball.mass=.nan"], "ball.mass", "nan", "must be finite"),
    ("mass-inf", ["--set", "ball.mass=.inf"], "ball.mass", "inf", "must be finite"),
    ("mass-text", ["--set", "ball.mass=abc"], "ball.mass", "'abc'", "must be a number"),
    (
        "unknown-key",
        ["--set", "ball.colour=1"],
        "ball.colour",
        "1",
        "allowed keys at ball: mass, quality_factor, radius",
    ),
    (
        "modal-window",
        ["--set", "impact.ball_stiffness_rule=modal", "--set", f"arm.stiffness={K_INSIDE}"],
        "arm.stiffness",
        repr(K_INSIDE),
        "must lie outside",
    ),
    (
        "contact-end-config",
        ["--set", "simulation.contact_end=sideways"],
        "simulation.contact_end",
        "'sideways'",
        "must be one of 'separation', 'fixed'",
    ),
    ("bounces-config-float", ["--set", "fig3.bounces=2.5"], "fig3.bounces", "2.5", "must be an integer"),
    ("set-without-equals", ["--set", "ballmass"], "--set", "'ballmass'", "KEY=VALUE"),
    ("starts-two-fields", ["--starts", "0.03,0.2"], "--starts[0]", "'0.03,0.2'", "three comma-separated numbers"),
    (
        "starts-negative-amplitude",
        ["--starts", "0.03,0.2,2.6;-0.03,0.2,2.6"],
        "--starts[1].amplitude",
        "-0.03",
        "must be > 0",
    ),
    ("starts-phase", ["--starts", "0.03,2.0,2.6"], "--starts[0].phase", "2.0", "must be <= 1.5707963267948966"),
    ("starts-velocity", ["--starts", "0.03,0.2,0"], "--starts[0].ball_velocity", "0.0", "must be > 0"),
    ("starts-nan", ["--starts", "0.03,nan,2.6"], "--starts[0].phase", "nan", "must be finite"),
    ("starts-text", ["--starts", "0.03,abc,2.6"], "--starts[0].phase", "'abc'", "must be a number"),
    ("starts-empty-entry", ["--starts", "0.03,0.2,2.6;"], "--starts[1]", "''", "three comma-separated numbers"),
    (
        "contact-end-option",
        ["--contact-end", "sideways"],
        "--contact-end",
        "'sideways'",
        "must be one of 'separation', 'fixed'",
    ),
    ("unknown-option", ["--colour", "red"], "--colour", "'--colour red'", "unrecognized"),
    (
        "reading-twice",
        ["--reading", "default", "--reading", "persist_arm"],
        "--reading",
        "'persist_arm'",
        "is given twice (first 'default'): give one",
    ),
    (
        "missing-config",
        ["--config", "/nonexistent/bbstudy.yaml"],
        "--config",
        "'/nonexistent/bbstudy.yaml'",
        "no such file",
    ),
]


@pytest.mark.cli
@pytest.mark.parametrize(("extra", "key", "value", "allowed"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_and_creates_nothing(tmp_path, extra, key, value, allowed):
    proc = run(simulate_args(tmp_path, *extra), cwd=tmp_path)
    assert_one_line_error(proc, key, value, allowed)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.cli
def test_modal_window_message_names_the_interval(tmp_path):
    cfg = load_config()
    low, high = modal_forbidden_window(cfg["ball"]["mass"], cfg["racket"]["mass"], cfg["impact"]["contact_time"])
    assert low < K_INSIDE < high
    proc = run(
        simulate_args(tmp_path, "--set", "impact.ball_stiffness_rule=modal", "--set", f"arm.stiffness={K_INSIDE}"),
        cwd=tmp_path,
    )
    line = assert_one_line_error(proc, "arm.stiffness", repr(K_INSIDE))
    assert f"[{low:.10g}, {high:.10g}]" in line


OPTION_CASES = [
    ("out-suffix", {"out": "out.csv"}, "--out", "out.csv'", "must be a file name ending in .parquet"),
    ("mcap-suffix", {"mcap": "out.json"}, "--mcap", "out.json'", "must be a file name ending in .mcap"),
    ("out-no-dir", {"out": "missing/out.parquet"}, "--out", "missing/out.parquet'", "does not exist"),
]


@pytest.mark.cli
@pytest.mark.parametrize(
    ("paths", "key", "value", "allowed"), [c[1:] for c in OPTION_CASES], ids=[c[0] for c in OPTION_CASES]
)
def test_bad_output_paths(tmp_path, paths, key, value, allowed):
    proc = run(simulate_args(tmp_path, **paths), cwd=tmp_path)
    line = assert_one_line_error(proc, key, "'" + str(tmp_path), allowed)
    assert value in line
    assert list(tmp_path.iterdir()) == []


def replace_option(args, option, value):
    args = list(args)
    args[args.index(option) + 1] = value
    return args


@pytest.mark.cli
@pytest.mark.parametrize(
    ("option", "value", "printed", "allowed"),
    [
        ("--model", "cpg", "'cpg'", "must be one of"),
        ("--model", "spline", "'spline'", "must be one of 'sinus'"),
        ("--engine", "rk4", "'rk4'", "must be one of 'map', 'ode'"),
        ("--bounces", "0", "0", "must be an integer >= 1"),
        ("--bounces", "2.5", "'2.5'", "must be an integer >= 1"),
        ("--bounces", "many", "'many'", "must be an integer >= 1"),
    ],
)
def test_bad_option_values(tmp_path, option, value, printed, allowed):
    proc = run(replace_option(simulate_args(tmp_path), option, value), cwd=tmp_path)
    assert_one_line_error(proc, option, printed, allowed)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.cli
def test_missing_required_option(tmp_path):
    proc = run(["simulate", "--model", "sinus", "--engine", "map", "--bounces", "3"], cwd=tmp_path)
    assert_one_line_error(proc, "--out", "<missing>", "required")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.cli
def test_option_without_its_value(tmp_path):
    proc = run([*simulate_args(tmp_path, mcap=None), "--mcap"], cwd=tmp_path)
    assert_one_line_error(proc, "--mcap", "<missing>", "expected one argument")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.cli
def test_unknown_subcommand(tmp_path):
    proc = run(["simulat"], cwd=tmp_path)
    from bbstudy.cli import COMMANDS

    allowed = "must be one of " + ", ".join(repr(c.name) for c in COMMANDS)
    assert_one_line_error(proc, "COMMAND", "'simulat'", allowed)


@pytest.mark.cli
def test_no_subcommand(tmp_path):
    assert_one_line_error(run([], cwd=tmp_path), "COMMAND", "<missing>", "required")


@pytest.mark.cli
def test_python_dash_m_bbstudy(tmp_path):
    proc = run(simulate_args(tmp_path, "--set", "ball.mass=0"), cwd=tmp_path, module=True)
    assert_one_line_error(proc, "ball.mass", "0", "must be > 0")
    assert list(tmp_path.iterdir()) == []
    assert run(["--version"], cwd=tmp_path, module=True).stdout.strip() == f"bbstudy {cli.__version__}"


@pytest.mark.cli
def test_help_is_not_an_error(tmp_path):
    proc = run(["simulate", "--help"], cwd=tmp_path)
    assert proc.returncode == 0 and "--bounces" in proc.stdout and proc.stderr == ""


@pytest.mark.cli
@pytest.mark.parametrize(
    ("name", "content"),
    [("missing.parquet", None), ("notes.txt", b"x"), ("broken.parquet", b"PAR1"), ("broken.mcap", b"\x89MCAP0\r\n")],
)
def test_inspect_bad_file(tmp_path, name, content):
    if content is not None:
        (tmp_path / name).write_bytes(content)
    proc = run(["inspect", str(tmp_path / name)], cwd=tmp_path)
    assert_one_line_error(proc, "FILE", repr(str(tmp_path / name)))


# ----------------------------------------------------------- success, in-process


class FakeResult:
    def __init__(self, table, trajectories):
        self.table = table
        self.trajectories = trajectories


@pytest.fixture
def fake_simulate(monkeypatch):
    """Stand-in for bbstudy.studies.experiments.simulate; records its calls."""
    calls = []

    def simulate(cfg, model, engine, bounces, starts, contact_end, log):
        calls.append(
            {
                "cfg": cfg,
                "model": model,
                "engine": engine,
                "bounces": bounces,
                "starts": starts,
                "contact_end": contact_end,
                "log": log,
            }
        )
        rows = [
            {"run_id": f"{engine}_start{i}", "k": k, "amplitude": s["amplitude"] + 1e-3 * k}
            for i, s in enumerate(starts)
            for k in range(bounces)
        ]
        trajectories = []
        if log:
            for i, s in enumerate(starts):
                t = np.linspace(0.0, 0.5, 26)
                trajectories.append(
                    {
                        "run_id": f"{engine}_start{i}",
                        "t": t,
                        "x_b": s["amplitude"] + t,
                        "v_b": -t,
                        "x_r": 0 * t,
                        "v_r": 0 * t,
                        "x_u": 0 * t,
                        "v_u": 0 * t,
                        "in_contact": t < 0.025,
                        "events": [
                            {"t": 0.0, "kind": "contact_end", "bounce": 0},
                            {"t": 0.3, "kind": "apex", "bounce": 0, "height": 0.5},
                        ],
                    }
                )
        return FakeResult(pd.DataFrame(rows), trajectories)

    monkeypatch.setattr(experiments, "simulate", simulate)
    return calls


@pytest.mark.cli
def test_simulate_success_writes_table_and_mcap(tmp_path, fake_simulate, capsys):
    out, mcap = tmp_path / "out.parquet", tmp_path / "out.mcap"
    argv = [
        "simulate",
        "--model",
        "sinus",
        "--engine",
        "ode",
        "--bounces",
        "4",
        "--starts",
        "0.03,0.2,2.6;0.05,-0.1,3",
        "--contact-end",
        "fixed",
        "--set",
        "control.gain=0.1",
        "--out",
        str(out),
        "--mcap",
        str(mcap),
    ]
    assert cli.main(argv) == 0
    (call,) = fake_simulate
    assert call["model"] == "sinus" and call["engine"] == "ode" and call["bounces"] == 4
    assert call["starts"] == [
        {"amplitude": 0.03, "phase": 0.2, "ball_velocity": 2.6},
        {"amplitude": 0.05, "phase": -0.1, "ball_velocity": 3.0},
    ]
    assert call["contact_end"] == "fixed" and call["log"] is True
    assert call["cfg"]["control"]["gain"] == 0.1 and call["cfg"]["simulation"]["contact_end"] == "fixed"

    df, prov = read_table(out)
    assert len(df) == 8
    assert prov["bbstudy.config"] == call["cfg"]
    assert prov["bbstudy.config_hash"] == config_hash(call["cfg"])
    assert prov["bbstudy.command"] == "simulate" and prov["bbstudy.engine"] == "ode"
    summary = read_mcap_summary(mcap)
    assert summary["message_counts"]["/ode_start1/ball"] == 26
    assert summary["provenance"]["bbstudy.config"] == call["cfg"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.mcap", "out.parquet"]

    first = (out.read_bytes(), mcap.read_bytes())
    assert cli.main(argv) == 0
    assert (out.read_bytes(), mcap.read_bytes()) == first  # deterministic outputs
    capsys.readouterr()

    # inspect, through the real console script
    for path, size_line in ((out, "rows: 8"), (mcap, "  /ode_start0/events: 2")):
        proc = run(["inspect", str(path)], cwd=tmp_path)
        assert proc.returncode == 0 and proc.stderr == ""
        lines = proc.stdout.splitlines()
        assert size_line in lines
        assert f"config_hash: {config_hash(call['cfg'])}" in lines
        assert "command: simulate" in lines and "config:" in lines
        assert "    gain: 0.1" in lines
        assert proc.stdout == run(["inspect", str(path)], cwd=tmp_path).stdout


def test_simulate_defaults_to_the_config_starts_and_no_log(tmp_path, fake_simulate):
    out = tmp_path / "out.parquet"
    assert cli.main(["simulate", "--model", "sinus", "--engine", "map", "--bounces", "2", "--out", str(out)]) == 0
    (call,) = fake_simulate
    assert call["starts"] == load_config()["fig3"]["starts"]
    assert call["contact_end"] == load_config()["simulation"]["contact_end"]
    assert call["log"] is False
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.parquet"]


def test_bad_input_in_process_is_checked_before_simulating(tmp_path, fake_simulate, capsys):
    code = cli.main(
        [
            "simulate",
            "--model",
            "sinus",
            "--engine",
            "map",
            "--bounces",
            "2",
            "--set",
            "ball.mass=-1",
            "--out",
            str(tmp_path / "out.parquet"),
        ]
    )
    assert code == 2 and fake_simulate == []
    err = capsys.readouterr().err
    assert err == "bbstudy: error: ball.mass = -1: must be > 0 (ball mass m_b [kg])\n"
    assert list(tmp_path.iterdir()) == []


def test_internal_errors_are_not_swallowed(tmp_path, monkeypatch, capsys):
    def simulate(*args, **kwargs):
        raise FloatingPointError("overflow in the contact propagator")

    monkeypatch.setattr(experiments, "simulate", simulate)
    argv = ["simulate", "--model", "sinus", "--engine", "map", "--bounces", "2", "--out", str(tmp_path / "o.parquet")]
    monkeypatch.delenv("BBSTUDY_DEBUG", raising=False)
    assert cli.main(argv) == 1  # one line, with what and where (tests/faults/test_cli_faults.py)
    assert "internal error: FloatingPointError: overflow in the contact propagator" in capsys.readouterr().err
    monkeypatch.setenv("BBSTUDY_DEBUG", "1")  # the developer's traceback
    with pytest.raises(FloatingPointError):
        cli.main(
            [
                "simulate",
                "--model",
                "sinus",
                "--engine",
                "map",
                "--bounces",
                "2",
                "--out",
                str(tmp_path / "out.parquet"),
                "--mcap",
                str(tmp_path / "out.mcap"),
            ]
        )
    assert list(tmp_path.iterdir()) == []


@pytest.mark.cli
@pytest.mark.parametrize(
    ("argv", "key", "value"),
    [
        (["fixed-point", "--json", "--set", "ball.mass=0"], "ball.mass", "0"),
        (["fixed-point", "--json", "--set", "control.gain=-0.1"], "control.gain", "-0.1"),
        (["eigen-sweep", "--out", "OUT/sweep.csv"], "--out", "'OUT/sweep.csv'"),
        (
            ["eigen-sweep", "--out", "OUT/sweep.parquet", "--set", "eigen_sweep.ball_mass.num=0"],
            "eigen_sweep.ball_mass.num",
            "0",
        ),
        (["perturb", "--out", "OUT/p.parquet", "--set", "perturbation.impact=100"], "perturbation.impact", "100"),
        (["boundary", "--json", "--set", "boundaries.gain.low=3"], "boundaries.gain.low", "3"),
        (["boundary", "--json", "--set", "boundaries.gain.scan=2"], "boundaries.gain.scan", "2"),
        (["boundary", "--out", "OUT/curves.csv"], "--out", "'OUT/curves.csv'"),
        (
            ["boundary", "--out", "OUT/c.parquet", "--set", "boundaries.check.distances=[0.001]"],
            "boundaries.check.distances",
            "[0.001]",
        ),
        (["stability-region", "--ball-mass", "-3", "--out", "OUT/r.parquet"], "--ball-mass", "'-3'"),
        (["stability-region", "--ball-mass", "nan", "--out", "OUT/r.parquet"], "--ball-mass", "'nan'"),
        (["stability-region", "--ball-mass", "0.05", "--model", "cpg", "--out", "OUT/r.parquet"], "--model", "'cpg'"),
        (
            ["stability-region", "--ball-mass", "0.05", "--out", "OUT/r.parquet", "--set", "success.judged=0"],
            "success.judged",
            "0",
        ),
    ],
)
def test_bad_input_of_the_study_commands(tmp_path, argv, key, value):
    argv = [a.replace("OUT", str(tmp_path)) for a in argv]
    proc = run(argv, cwd=tmp_path)
    assert_one_line_error(proc, key, value.replace("OUT", str(tmp_path)), "")
    assert list(tmp_path.iterdir()) == []


# The Matsuoka loop's commands (MODEL 8): the same standard. A CPG that cannot oscillate
# is refused up front (it used to spin: no period, no rhythm to follow).
@pytest.mark.cli
@pytest.mark.parametrize(
    ("argv", "key", "value", "allowed"),
    [
        (
            [
                "simulate",
                "--model",
                "matsuoka",
                "--engine",
                "fast",
                "--bounces",
                "3",
                "--out",
                "OUT/m.parquet",
                "--set",
                "matsuoka.cpg.w=0.5",
            ],
            "matsuoka.cpg.w",
            "0.5",
            "oscillation condition",
        ),
        (
            ["floquet", "--out", "OUT/f.parquet", "--set", "matsuoka.cpg.beta=0.1"],
            "matsuoka.cpg.w",
            "2.5",
            "1 + beta = 1.1",
        ),
        (
            ["simulate", "--model", "matsuoka", "--engine", "map", "--bounces", "3", "--out", "OUT/m.parquet"],
            "--engine",
            "'map'",
            "must be one of 'ode', 'fast', 'exact'",
        ),
        (
            ["simulate", "--model", "matsuoka", "--engine", "fast", "--bounces", "0", "--out", "OUT/m.parquet"],
            "--bounces",
            "0",
            "integer >= 1",
        ),
        (
            [
                "simulate",
                "--model",
                "matsuoka",
                "--engine",
                "fast",
                "--bounces",
                "3",
                "--starts",
                "0.5",
                "--out",
                "OUT/m.parquet",
            ],
            "--starts[0]",
            "'0.5'",
            "x_b0,v_b0",
        ),
        (
            [
                "simulate",
                "--model",
                "matsuoka",
                "--engine",
                "fast",
                "--bounces",
                "3",
                "--out",
                "OUT/m.parquet",
                "--mcap",
                "OUT/m.mcap",
            ],
            "--mcap",
            "",
            "--engine ode",
        ),
        (
            ["calibrate", "--out", "OUT/c.parquet", "--set", "matsuoka.calibration.search_space.arm_gain.low=5"],
            "matsuoka.calibration.search_space.arm_gain.low",
            "5",
            "must be < matsuoka.calibration.search_space.arm_gain.high",
        ),
        (
            ["calibrate", "--out", "OUT/c.parquet", "--set", "matsuoka.calibration.startup_trials=500"],
            "matsuoka.calibration.startup_trials",
            "500",
            "<= matsuoka.calibration.trials",
        ),
        (
            ["calibrate", "--out", "OUT/c.parquet", "--trials", "OUT/c.parquet"],
            "--trials",
            "",
            "must differ from --out",
        ),
        (["floquet", "--out", "OUT/f.parquet", "--eigen", "OUT/f.parquet"], "--eigen", "", "must differ from --out"),
        (["floquet", "--set", "matsuoka.laws.gain=-1"], "matsuoka.laws.gain", "-1", ""),
        (
            [
                "stability-region",
                "--model",
                "matsuoka",
                "--ball-mass",
                "0.05",
                "--out",
                "OUT/r.parquet",
                "--set",
                "matsuoka.stability_region.target_height.start=5",
            ],
            "matsuoka.stability_region.target_height.start",
            "5",
            "<= matsuoka.stability_region.target_height.stop",
        ),
    ],
)
def test_bad_input_of_the_matsuoka_commands(tmp_path, argv, key, value, allowed):
    argv = [a.replace("OUT", str(tmp_path)) for a in argv]
    proc = run(argv, cwd=tmp_path)
    if value == "":  # a path: printed quoted
        value = proc.stderr.split(" = ", 1)[1].split(":", 1)[0] if " = " in proc.stderr else "?"
    assert_one_line_error(proc, key, value, allowed)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.cli
@pytest.mark.parametrize(
    ("argv", "value", "allowed"),
    [
        (["compare", "default"], "'default'", "at least two run names"),
        (["compare", "a", "../b"], "'../b'", "must be a run name"),
        (["compare", "a", "b"], "'a'", "is not a run under"),
    ],
)
def test_bad_input_of_compare(tmp_path, argv, value, allowed):
    proc = run([*argv, "--results", str(tmp_path)], cwd=tmp_path)
    assert_one_line_error(proc, "RUN", value, allowed)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.cli
def test_claims_on_one_replicate_are_refused(tmp_path):
    """A Monte Carlo check needs an interval over replicates: `bbstudy claims` refuses a
    config of one replicate in one line, exit 2, and writes nothing."""
    run_dir = tmp_path / "results" / "one" / "fig3"
    run_dir.mkdir(parents=True)
    pd.DataFrame(
        {"contact_end": ["fixed"], "max_amplitude_difference": [0.0], "max_apex_difference": [0.0]}
    ).to_parquet(run_dir / "differences.parquet")
    args = ["claims", "--run", "one", "--results", str(tmp_path / "results"), "--set", "uncertainty.replicates=1"]
    proc = run(args, tmp_path)
    assert_one_line_error(proc, "uncertainty.replicates", "1", "must be at least 2 for the claims")
    assert not (tmp_path / "results" / "one" / "claims").exists()
