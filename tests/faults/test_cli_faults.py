"""Hostile input and faults of the environment (issue 13): no command shows a traceback.

Bad input is one line on stderr and exit 2; a fault of the environment (disk full,
permission denied) one line naming the path and the OS's reason, exit 1; Ctrl-C one line,
exit 130; an internal error one line pointing at ``BBSTUDY_DEBUG=1``, exit 1. None leaves
an output file behind. Most cases run ``bbstudy.cli.main`` in-process; Ctrl-C runs the
console script, since only a real signal shows what the interpreter prints.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from bbstudy import cli
from bbstudy.config import ConfigError, load_config
from bbstudy.io import tables
from bbstudy.io.tables import read_table, write_table
from bbstudy.stages import matsuoka as matsuoka_stages
from bbstudy.studies import experiments

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import watched  # tests/watched.py: subprocesses under a hang guard
from tmpfs import mounted_tmpfs  # tests/tmpfs.py

BBSTUDY = Path(sys.executable).with_name("bbstudy")
LONG = "x" * 100_000


def one_line(err: str) -> str:
    """The single line of ``err`` (asserting there is exactly one, and no traceback)."""
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err[:2000]
    return lines[0]


def files_under(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def simulate_argv(out: Path, *extra: str) -> list[str]:
    return ["simulate", "--model", "sinus", "--engine", "map", "--bounces", "3", "--quiet", "--out", str(out), *extra]


# ------------------------------------------------------------------------ --cache


@pytest.mark.parametrize(
    ("given", "allowed"), [("afile", "is not a directory"), ("afile/sub", "'"), ("afile/a/b", "'")]
)
def test_cache_that_is_a_regular_file_is_bad_input(tmp_path, capsys, given, allowed):
    (tmp_path / "afile").write_text("not a cache")
    code = cli.main(["fixed-point", "--json", "--cache", str(tmp_path / given)])
    captured = capsys.readouterr()
    line = one_line(captured.err)
    assert code == 2
    assert line.startswith(f"bbstudy: error: --cache = {str(tmp_path / given)!r}: ")
    if given != "afile":  # names the component that is a file
        assert line.endswith(f"{str(tmp_path / 'afile')!r} is not a directory")
    assert allowed in line and captured.out == ""
    assert files_under(tmp_path) == ["afile"] and (tmp_path / "afile").read_text() == "not a cache"


def test_read_only_cache_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch):
    """A path the user chose that cannot be written is bad input: what to do, exit 2."""
    cache = tmp_path / "ro"
    cache.mkdir()
    cache.chmod(0o555)
    if os.access(cache, os.W_OK):  # root ignores the mode: refuse writes the way the kernel would
        mkdir = os.mkdir

        def refuse(path, *args, **kwargs):
            if Path(path).is_relative_to(cache):
                raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), os.fspath(path))
            return mkdir(path, *args, **kwargs)

        monkeypatch.setattr(os, "mkdir", refuse)
    try:
        code = cli.main(["fixed-point", "--json", "--cache", str(cache)])
    finally:
        cache.chmod(0o755)
    captured = capsys.readouterr()
    line = one_line(captured.err)
    assert code == 2
    assert line.startswith(f"bbstudy: error: {cache}"), line
    assert line.endswith(": Permission denied (it cannot be written here: give a writable path, or make it writable)")
    assert captured.out == "" and list(cache.iterdir()) == []


@pytest.fixture
def read_only_folder(tmp_path):
    """A read-only file system (a tmpfs mounted ro: root too is refused there)."""
    with mounted_tmpfs(tmp_path / "ro", "ro,size=64k") as folder:
        yield folder


def test_a_cache_on_a_read_only_file_system_is_one_line_and_exit_2(read_only_folder, capsys):
    code = cli.main(["fixed-point", "--json", "--cache", str(read_only_folder)])
    line = one_line(capsys.readouterr().err)
    assert code == 2
    assert line.startswith(f"bbstudy: error: {read_only_folder}/") and "Read-only file system (it cannot be" in line


def test_a_folder_where_the_symbolic_module_goes_is_one_line_and_exit_2(tmp_path, capsys):
    from bbstudy.analysis.symbolic import MODULE_FILE, structure_hash

    blocked = tmp_path / "cache" / structure_hash() / MODULE_FILE
    blocked.mkdir(parents=True)
    code = cli.main(["fixed-point", "--json", "--cache", str(tmp_path / "cache")])
    line = one_line(capsys.readouterr().err)
    assert code == 2, line
    assert f"{blocked}: Is a directory (a folder stands where a file is written" in line, line
    assert blocked.is_dir()


@pytest.mark.cli
def test_a_folder_where_the_journal_goes_is_one_line_and_exit_2(tmp_path):
    (tmp_path / "out" / "journal.log").mkdir(parents=True)
    bbstudy = str(Path(sys.executable).with_name("bbstudy"))
    done = watched.run(
        [bbstudy, "sensitivity", "--trials", "2", "--out-dir", "out"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 2, done.stderr
    assert done.stderr == (
        "bbstudy: error: out/journal.log: Is a directory (a folder stands where a file is written: "
        "remove or rename it, or give another path)\n"
    )


# ------------------------------------------------------------------------ floquet


def no_orbit_tables(cfg, progress=None):
    """What floquet_table returns for ``ball.mass=5``: every row not found, no multiplier
    (so an eigen table without columns)."""
    rows = [
        {
            "stiffness_level": level,
            "stiffness": k,
            "ball_mass": 5.0,
            "target_height": h,
            "default_target": h == 0.5,
            "found": False,
            "reason": "warmup_failed:not_rising (all 11 releases)",
            "releases_tried": 11,
            "residual": np.nan,
            "newton_iterations": -1,
            "spectral_radius": np.nan,
            "stable": False,
            "fd_step": 1e-5,
            "step_halving_difference": np.nan,
            "simplified_spectral_radius": np.nan,
            "apex": np.nan,
            "tonic": np.nan,
        }
        for level, k in (("low", 25.0), ("high", 1025.0))
        for h in (0.5, 1.0)
    ]
    return pd.DataFrame(rows), pd.DataFrame([])


def check_no_orbit_is_a_finding(code, captured, out, eigen, n):
    assert code == 0, captured.err
    line = one_line(captured.err)
    assert line.startswith(f"floquet: no periodic orbit found at {n} of {n} ")
    assert "warmup_failed:not_rising" in line
    rows = json.loads(captured.out, parse_constant=lambda c: pytest.fail(f"{c} is not JSON"))
    assert len(rows) == n and not any(r["found"] for r in rows)
    assert all(r["reason"].startswith("warmup_failed") and r["multipliers"] == [] for r in rows)
    summary, _ = read_table(out)
    assert len(summary) == n and not summary.found.any() and summary.reason.str.len().gt(0).all()
    assert eigen.is_file()


def test_floquet_without_any_orbit_reports_the_finding(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(matsuoka_stages, "floquet_table", no_orbit_tables)
    out, eigen = tmp_path / "f.parquet", tmp_path / "e.parquet"
    code = cli.main(["floquet", "--quiet", "--set", "ball.mass=5", "--out", str(out), "--eigen", str(eigen)])
    check_no_orbit_is_a_finding(code, capsys.readouterr(), out, eigen, 4)


@pytest.mark.numba
def test_floquet_of_a_heavy_ball_for_real(tmp_path, capsys):
    out, eigen = tmp_path / "f.parquet", tmp_path / "e.parquet"
    code = cli.main(["floquet", "--quiet", "--set", "ball.mass=5", "--out", str(out), "--eigen", str(eigen)])
    check_no_orbit_is_a_finding(code, capsys.readouterr(), out, eigen, 12)


# ------------------------------------------------------- truncated input tables


def truncated(path: Path, df: pd.DataFrame, keep: int = 300) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_table(df, path, load_config())
    path.write_bytes(path.read_bytes()[:keep])
    return path


def echoed(key: str, path) -> str:
    """``key = 'path'`` as an error line echoes it (a long temporary path is cut, as any
    value is: pytest-xdist's worker folders make them longer)."""
    return ConfigError(key, str(path), "-").detail()[: -len(": -")]


def claims_frame() -> pd.DataFrame:
    return pd.DataFrame({"claim": ["C1"], "metric": ["m"], "value": ["1"], "verdict": ["reproduced"]})


def test_claims_on_a_truncated_table_names_the_file(tmp_path, capsys):
    results = tmp_path / "results"
    bad = truncated(results / "r1" / "eigen" / "sweep.parquet", pd.DataFrame({"run_id": ["a"]}))
    code = cli.main(["claims", "--quiet", "--run", "r1", "--results", str(results)])
    captured = capsys.readouterr()
    line = one_line(captured.err)
    assert code == 2
    assert line.startswith(f"bbstudy: error: {echoed('input table', bad)}: not a readable Parquet table (ArrowInvalid")
    assert captured.out == ""
    assert files_under(results / "r1") == ["eigen", "eigen/sweep.parquet"]  # no claims folder, no table


def test_compare_with_a_truncated_claims_table_names_the_file(tmp_path, capsys):
    results = tmp_path / "results"
    good = results / "r1" / "claims" / "claims.parquet"
    good.parent.mkdir(parents=True)
    write_table(claims_frame(), good, load_config())
    bad = truncated(results / "r2" / "claims" / "claims.parquet", claims_frame())
    code = cli.main(["compare", "r1", "r2", "--results", str(results)])
    captured = capsys.readouterr()
    line = one_line(captured.err)
    assert code == 2
    assert line.startswith(f"bbstudy: error: {echoed('input table', bad)}: not a readable Parquet table")
    assert captured.out == ""


def test_compare_with_a_table_that_is_not_a_claims_table(tmp_path, capsys):
    results = tmp_path / "results"
    for name, frame in (("r1", claims_frame()), ("r2", pd.DataFrame({"run_id": ["a"]}))):
        path = results / name / "claims" / "claims.parquet"
        path.parent.mkdir(parents=True)
        write_table(frame, path, load_config())
    code = cli.main(["compare", "r1", "r2", "--results", str(results)])
    line = one_line(capsys.readouterr().err)
    assert code == 2
    assert "not a claims table (no column claim, metric, value, verdict)" in line and "r2" in line


def test_read_table_error_is_still_an_arrow_invalid(tmp_path):
    bad = truncated(tmp_path / "t.parquet", claims_frame())
    with pytest.raises(pa.ArrowInvalid) as info:
        read_table(bad)
    assert isinstance(info.value, tables.UnreadableTable) and info.value.path == str(bad)


# --------------------------------------------------------- inspect: crafted metadata


def crafted(path: Path, metadata: dict, unit: str = "m") -> Path:
    field = pa.field("x_b", pa.float64(), metadata={"unit": unit, "description": "ball height"})
    table = pa.Table.from_arrays([pa.array([1.0, 2.0])], schema=pa.schema([field], metadata=metadata))
    pq.write_table(table, str(path))
    return path


def nested(depth: int) -> str:
    return '{"a":' * depth + "1" + "}" * depth


@pytest.mark.parametrize(
    ("metadata", "allowed"),
    [
        ({"bbstudy.config": json.dumps([1, 2, 3])}, "its bbstudy.config is a JSON list, not a mapping"),
        ({"bbstudy.versions": json.dumps(["numpy"])}, "its bbstudy.versions is a JSON list, not a mapping"),
        ({"bbstudy.config": json.dumps("text")}, "its bbstudy.config is a JSON str, not a mapping"),
        ({"bbstudy.config": nested(500)}, "nested deeper than 64 levels"),
        ({"bbstudy.config": "[" * 100_000 + "]" * 100_000}, "nested too deeply to decode"),
    ],
    ids=["config-list", "versions-list", "config-string", "nested-500", "nested-100000"],
)
def test_inspect_crafted_provenance_is_one_line(tmp_path, capsys, metadata, allowed):
    path = crafted(tmp_path / "crafted.parquet", metadata)
    code = cli.main(["inspect", str(path)])
    captured = capsys.readouterr()
    line = one_line(captured.err)
    assert code == 2
    assert line.startswith(f"bbstudy: error: FILE = {str(path)!r}: ") and line.endswith(allowed), line
    assert captured.out == ""


def test_inspect_escapes_control_characters_from_the_file(tmp_path, capsys):
    path = crafted(
        tmp_path / "escapes.parquet",
        {
            "bbstudy.git_commit": "abc\x1b[31mRED\x1b]0;title\x07\nfake: line\r",
            "bbstudy.ev\x1b[2Jil": "v\nw\u202e",
            "bbstudy.config": json.dumps({"a\x1b[1m": "x\ny\x1b[0m"}),
            "bbstudy.versions": json.dumps({"numpy\x1b": "1\n2"}),
        },
        unit="m\x1b[31m\nX",
    )
    code = cli.main(["inspect", str(path)])
    out = capsys.readouterr().out
    assert code == 0
    for raw in ("\x1b", "\x07", "\r", "\u202e"):
        assert raw not in out
    lines = out.splitlines()
    assert not any(line.startswith(("fake: line", "X]", "w", "2")) for line in lines), out
    assert r"git_commit: abc\x1b[31mRED\x1b]0;title\x07\nfake: line\r" in lines
    assert r"columns: x_b [m\x1b[31m\nX]" in lines
    assert r"ev\x1b[2Jil: v\nw\u202e" in lines
    assert r"versions: numpy\x1b=1\n2" in lines


# ------------------------------------------------------------------ --out, disk full


def test_out_on_a_full_disk_is_one_line_and_leaves_nothing(tmp_path, capsys, monkeypatch):
    def full(table, where, **kwargs):  # what pyarrow does on ENOSPC: part written, an OSError naming no file
        Path(where).write_bytes(b"PAR1" + bytes(100))
        raise OSError(errno.ENOSPC, "Error writing bytes to file. Detail: [errno 28] No space left on device")

    monkeypatch.setattr(pq, "write_table", full)
    out = tmp_path / "out.parquet"
    code = cli.main(simulate_argv(out, "--mcap", str(tmp_path / "out.mcap")))
    captured = capsys.readouterr()
    assert code == 1
    assert one_line(captured.err) == (
        f"bbstudy: error: {out}: No space left on device "
        "(the outputs written before are intact: free space there and rerun)"
    )
    assert captured.out == "" and files_under(tmp_path) == []


# ----------------------------------------------------------------------- Ctrl-C


#: runs its arguments with SIGINT's default disposition, which exec keeps
DEFAULT_SIGINT = (
    "import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); os.execv(sys.argv[1], sys.argv[1:])"
)


@pytest.mark.cli
def test_sigint_while_computing_is_one_line_exit_130_and_no_output(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    argv = ["simulate", "--model", "matsuoka", "--engine", "ode", "--bounces", "20000"]
    argv += ["--out", str(out / "m.parquet"), "--mcap", str(out / "m.mcap")]
    # SIGINT as a terminal delivers it: a shell that starts the tests in the background
    # (`make test &`) has them ignore it, and a child inherits that, so Python would
    # install no KeyboardInterrupt handler and the run would go on to its end
    with subprocess.Popen(
        [sys.executable, "-c", DEFAULT_SIGINT, str(BBSTUDY), *argv],
        cwd=tmp_path,
        stderr=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    ) as proc:
        try:
            first = proc.stderr.readline()  # printed just before the simulation starts
            assert first.startswith("simulate matsuoka:"), first
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(timeout=1.0)  # computing for a while
            assert proc.poll() is None, "finished before the interrupt"
            proc.send_signal(signal.SIGINT)
            # a hang guard, not a time limit: in a fresh clone the first run compiles
            # numba's kernels, and under load that defers the signal's handler by minutes
            [(stdout, stderr)] = watched.communicate(proc, watch=[out], idle=600)  # silent till it ends
        finally:
            if proc.poll() is None:
                proc.kill()
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and stdout == ""
    assert stderr.splitlines()[-1] == "bbstudy: interrupted"
    assert files_under(out) == []


def test_keyboard_interrupt_in_process_is_exit_130(tmp_path, capsys, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(experiments, "simulate", interrupted)
    try:
        code = cli.main(simulate_argv(tmp_path / "out.parquet"))
    except KeyboardInterrupt:  # would stop the test session
        pytest.fail("KeyboardInterrupt escaped bbstudy.cli.main")
    assert code == 130
    assert one_line(capsys.readouterr().err) == "bbstudy: interrupted"
    assert files_under(tmp_path) == []


# ---------------------------------------------- values that start with a dash, long values


@pytest.mark.parametrize(
    ("model", "engine", "key", "allowed"),
    [
        ("sinus", "map", "--starts[0] = '-1,0'", "must be three comma-separated numbers"),
        ("matsuoka", "fast", "--starts[0] = '-1,0'", "x_b0 must be finite and > 0"),
    ],
)
def test_starts_beginning_with_a_dash_shows_the_value(tmp_path, capsys, model, engine, key, allowed):
    argv = ["simulate", "--model", model, "--engine", engine, "--bounces", "3", "--starts", "-1,0"]
    code = cli.main([*argv, "--out", str(tmp_path / "out.parquet")])
    line = one_line(capsys.readouterr().err)
    assert code == 2
    assert "<missing>" not in line and line.startswith(f"bbstudy: error: {key}: ") and allowed in line, line
    assert files_under(tmp_path) == []


def test_an_option_followed_by_an_option_still_misses_its_value(tmp_path, capsys):
    code = cli.main(["simulate", "--model", "sinus", "--engine", "map", "--bounces", "3", "--out", "--quiet"])
    assert code == 2
    assert one_line(capsys.readouterr().err) == "bbstudy: error: --out = <missing>: expected one argument"


@pytest.mark.parametrize(
    "argv",
    [
        ["fixed-point", "--json", LONG],
        ["fixed-point", "--json", "--config", LONG],
        ["fixed-point", "--json", "--cache", LONG],
        ["fixed-point", "--json", "--set", f"{LONG}=1"],
        ["fixed-point", "--json", "--set", f"ball.mass={LONG}"],
        ["inspect", f"{LONG}.parquet"],
        ["claims", "--run", "default", "--results", LONG],
        ["simulate", "--model", "sinus", "--engine", "map", "--bounces", "3", "--out", f"{LONG}.parquet"],
        ["simulate", "--model", "sinus", "--engine", "map", "--bounces", "3", "--out", f"{'d' * 300}/a.parquet"],
        ["simulate", "--model", "sinus", "--engine", "map", "--bounces", "3", "--out", "a.parquet", "--starts", LONG],
        ["compare", LONG, "a"],
    ],
    ids=[
        "argument",
        "config",
        "cache",
        "set-key",
        "set-value",
        "inspect",
        "results",
        "out",
        "out-dir",
        "starts",
        "run",
    ],
)
def test_long_values_are_cut_in_the_error_line(tmp_path, capsys, monkeypatch, argv):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "results").mkdir()  # compare's folder of runs, which it refuses when missing
    code = cli.main(argv)
    line = one_line(capsys.readouterr().err)
    assert code == 2, line
    assert line.startswith("bbstudy: error: ") and len(line) <= 500, line
    assert "..." in line
    assert files_under(tmp_path) == ["results"]  # as it was


def test_control_characters_in_an_error_line_are_escaped(tmp_path, capsys):
    code = cli.main(["fixed-point", "--json", "--set", "ball.\x1b[2Jmass\n=1"])
    line = one_line(capsys.readouterr().err)
    assert code == 2 and "\x1b" not in line and r"ball.\x1b[2Jmass" in line


# -------------------------------------------------------------- the generic guard


def test_os_error_is_one_line_naming_the_path(tmp_path, capsys, monkeypatch):
    def denied(*args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied", "/data/runs/x.parquet")

    monkeypatch.setattr(experiments, "simulate", denied)
    assert cli.main(simulate_argv(tmp_path / "out.parquet")) == 2  # a path the user chose: bad input
    assert one_line(capsys.readouterr().err) == (
        "bbstudy: error: /data/runs/x.parquet: Permission denied "
        "(it cannot be written here: give a writable path, or make it writable)"
    )
    assert files_under(tmp_path) == []


def test_internal_error_is_one_line_with_the_debug_hint(tmp_path, capsys, monkeypatch):
    def broken(*args, **kwargs):
        raise FloatingPointError("overflow in the contact propagator")

    monkeypatch.setattr(experiments, "simulate", broken)
    monkeypatch.delenv("BBSTUDY_DEBUG", raising=False)
    assert cli.main(simulate_argv(tmp_path / "out.parquet")) == 1
    line = one_line(capsys.readouterr().err)
    assert line.startswith("bbstudy: internal error: FloatingPointError: overflow in the contact propagator (at ")
    assert "(at bbstudy/stages/" in line and line.endswith("; set BBSTUDY_DEBUG=1 for the traceback)")
    assert files_under(tmp_path) == []

    monkeypatch.setenv("BBSTUDY_DEBUG", "1")  # developers get the exception itself
    with pytest.raises(FloatingPointError, match="overflow"):
        cli.main(simulate_argv(tmp_path / "out.parquet"))
    assert files_under(tmp_path) == []


def test_ctrl_c_while_the_command_line_is_imported_is_one_line(monkeypatch, capsys):
    """The console script's launcher (bbstudy.__main__.launch) imports bbstudy.cli itself:
    a KeyboardInterrupt raised during that import is one line and exit 130."""
    import types

    import bbstudy.__main__ as launcher

    class Interrupted(types.ModuleType):
        def __getattr__(self, name):
            raise KeyboardInterrupt

    monkeypatch.setitem(sys.modules, "bbstudy.cli", Interrupted("bbstudy.cli"))
    assert launcher.launch() == 130
    assert capsys.readouterr().err == "bbstudy: interrupted\n"
