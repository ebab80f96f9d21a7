"""Lint and format: ruff over the package, the tests and the benchmarks (config in pyproject.toml)."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUFF = Path(sys.executable).with_name("ruff")
TREES = ["src", "tests", "benchmarks", "workflow/scripts"]


def _ruff(*args, cwd=ROOT):
    return subprocess.run([str(RUFF), *args], cwd=cwd, capture_output=True, text=True, check=False)


def test_ruff_check_is_clean():
    result = _ruff("check", "--no-cache", *TREES)
    assert result.returncode == 0, result.stdout + result.stderr


def test_ruff_format_is_clean():
    result = _ruff("format", "--check", "--no-cache", *TREES)
    assert result.returncode == 0, result.stdout + result.stderr


def test_ruff_check_fails_on_a_finding(tmp_path):
    # the same configuration on a file with an unused import and a mutable default
    bad = tmp_path / "src" / "bad.py"
    bad.parent.mkdir()
    bad.write_text("import os\n\n\ndef f(x=[]):\n    return x\n")
    (tmp_path / "pyproject.toml").write_text((ROOT / "pyproject.toml").read_text())
    result = _ruff("check", "--no-cache", "src", cwd=tmp_path)
    assert result.returncode == 1
    assert "F401" in result.stdout and "B006" in result.stdout
