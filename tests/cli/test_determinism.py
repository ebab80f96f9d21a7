"""Same config and seed, same bytes (the real commands, end to end)."""

import subprocess
import sys
from pathlib import Path

import pytest

# each test runs a computing command twice in subprocesses (2 to 4 s)
pytestmark = [pytest.mark.cli, pytest.mark.slow]


def _bbstudy(*args, cwd):
    return subprocess.run([sys.executable, "-m", "bbstudy", *args], cwd=cwd, capture_output=True, text=True, check=True)


@pytest.mark.parametrize("engine", ["map", "ode"])
def test_simulate_writes_identical_bytes(tmp_path, engine):
    outs = []
    for i in range(2):
        d = tmp_path / str(i)
        d.mkdir()
        extra = ["--mcap", str(d / "log.mcap")] if engine == "ode" else []
        _bbstudy(
            "simulate",
            "--model",
            "sinus",
            "--engine",
            engine,
            "--bounces",
            "12",
            "--out",
            str(d / "t.parquet"),
            *extra,
            cwd=d,
        )
        outs.append(d)
    for name in ["t.parquet"] + (["log.mcap"] if engine == "ode" else []):
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name


@pytest.mark.numba  # the Fig. 8 sweep runs on the compiled map
def test_stability_region_writes_identical_bytes(tmp_path):
    paths = []
    for i in range(2):
        out = tmp_path / f"r{i}.parquet"
        _bbstudy(
            "stability-region",
            "--ball-mass",
            "0.05",
            "--out",
            str(out),
            "--set",
            "stability_region.target_height.num=4",
            "--set",
            "starts.count=5",
            cwd=tmp_path,
        )
        paths.append(out)
    assert Path(paths[0]).read_bytes() == Path(paths[1]).read_bytes()
