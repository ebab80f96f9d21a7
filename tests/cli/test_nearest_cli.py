"""``bbstudy nearest``: its JSON answer (checked against the pipeline's own eigen sweep),
its bad input (one line, exit 2, nothing written) and a search killed mid-run that a
rerun finishes with the trials of an uninterrupted one."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from bbstudy.claims.rules import VERDICTS
from bbstudy.config import load_config, merge_config, validate_config
from bbstudy.studies.nearest import search
from bbstudy.studies.sweeps import eigen_sweep_table

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import watched  # tests/watched.py: subprocesses under a hang guard

pytestmark = pytest.mark.cli

ROOT = Path(__file__).resolve().parents[2]
POINT_KEYS = {"ball.mass", "control.gain", "control.target_height", "rho_low", "rho_high"}


def nearest(*args, cwd):
    cmd = [sys.executable, "-m", "bbstudy", "nearest", "-q", *args]
    return watched.run(cmd, cwd=cwd, capture_output=True, text=True, check=False)


def _nested(overrides):
    out = {}
    for key, value in overrides.items():
        node = out
        *parents, last = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[last] = value
    return out


def test_the_json_answer(tmp_path, symbolic_map):
    done = nearest(
        "--claims", "C6", "--trials", "12", "--json", "--out-dir", str(tmp_path / "n"), "--cache",
        str(symbolic_map.path.parent), cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    answer = json.loads(done.stdout)
    assert {"overrides", "distance", "verdicts", "points", "reproduced", "margins", "target"} <= set(answer)
    assert answer["target"] == "C6" and answer["claims"] == ["C6"]
    assert isinstance(answer["overrides"], dict) and answer["distance"] >= 0
    assert set(answer["verdicts"]) == {"C2", "C3", "C5", "C6", "C7"}
    assert set(answer["verdicts"].values()) <= set(VERDICTS)
    assert (answer["verdicts"]["C6"] == "reproduced") == answer["reproduced"] == (answer["margins"]["C6"] > 0)
    assert answer["trials"]["total"] == 12
    cfg = validate_config(merge_config(load_config(ROOT / "config.yaml"), _nested(answer["overrides"])))
    es = cfg["eigen_sweep"]
    points = answer["points"]
    assert len(points) == es["ball_mass"]["num"] * len(es["gains"]) * len(es["target_heights"])
    assert all(set(p) == POINT_KEYS for p in points)
    # the points, checked by the pipeline's own eigen sweep under the overrides
    sweep = eigen_sweep_table(cfg, jacobian=symbolic_map.jacobian).set_index(
        ["ball_mass", "gain", "target_height", "stiffness_level"]
    )
    for p in points[:: max(1, len(points) // 25)]:
        for level in ("low", "high"):
            row = sweep.loc[(p["ball.mass"], p["control.gain"], p["control.target_height"], level)]
            want = float(row.spectral_radius) if row.converged else None
            got = p[f"rho_{level}"]
            assert (got is None) == (want is None)
            if want is not None:
                assert got == pytest.approx(want, rel=1e-9)


@pytest.mark.parametrize(
    ("args", "key", "value"),
    [
        (["--claims", "C4"], "--claims", "'C4'"),
        (["--claims", "C5", "--trials", "0"], "--trials", "0"),
        (["--claims", "C5", "--set", "nearest.dimensions.0.low=2.0"], "nearest.dimensions.0", "[2.0, 3.0]"),
        (["--claims", "C5", "--set", "nearest.weights.stated=-1"], "nearest.weights.stated", "-1"),
        (["--claims", "C5", "--set", "nearest.dimensions.10.values=[fixed, wobbly]"], "nearest.dimensions.10.values",
         "'wobbly'"),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, args, key, value):
    done = nearest(*args, "--out-dir", str(tmp_path / "n"), cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("bbstudy: error: "), done.stderr
    assert f"{key} = {value}" in lines[0], lines[0]
    assert done.stdout == "" and not (tmp_path / "n").exists()


def _complete(journal: Path) -> int:
    if not journal.exists():
        return 0
    return sum('"op_code":6' in line and '"state":1' in line for line in journal.read_text().splitlines())


@pytest.mark.slow
def test_a_search_killed_mid_run_resumes_to_the_same_trials(tmp_path, symbolic_map):
    args = ["--claims", "C5", "--trials", "24", "--json", "--cache", str(symbolic_map.path.parent)]
    whole = nearest(*args, "--out-dir", str(tmp_path / "whole"), cwd=tmp_path)
    assert whole.returncode == 0, whole.stderr
    cut = tmp_path / "cut"
    cmd = [sys.executable, "-m", "bbstudy", "nearest", "-q", *args, "--out-dir", str(cut)]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 300
        while _complete(cut / "journal.log") < 8 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)  # inside a trial, or between two
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    again = nearest(*args, "--out-dir", str(cut), cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    cfg = load_config(ROOT / "config.yaml")
    a = search.trials_table(cfg, {"C5": search.load_trials(cfg, tmp_path / "whole/journal.log", "C5")})
    b = search.trials_table(cfg, {"C5": search.load_trials(cfg, cut / "journal.log", "C5")})
    assert len(a) == len(b) == 24
    columns = [c for c in a.columns if c not in ("number", "state", "failure_reason")]
    for column in columns:
        x, y = a[column].to_numpy(), b[column].to_numpy()
        assert (x == y).all() or np.allclose(x.astype(float), y.astype(float), rtol=0, atol=0), column
    first, second = json.loads(whole.stdout), json.loads(again.stdout)
    assert first["overrides"] == second["overrides"] and first["distance"] == second["distance"]
