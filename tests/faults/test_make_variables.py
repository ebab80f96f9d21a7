"""make's variables are data: a shell or make command in ``SET``, ``RUN``, ``CONFIG`` or
``CORES`` never runs (``make smoke``, ``make paper``, ``make calibrate``), and a value
that cannot be used is refused in one line, exit 2, before Snakemake starts."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from bbstudy.workflow.make_targets import snakemake_commands

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from checkout import clean_env  # tests/checkout.py

ROOT = Path(__file__).resolve().parents[2]

#: commands a value might smuggle in, ``{p}`` the file each would create
PAYLOADS = (
    "x; touch {p}",
    "`touch {p}`",
    "$(touch {p})",
    "a=1 | touch {p}",
    "a=1 > {p}",
    "a=1 && touch {p}",
    "a=1\ntouch {p}",
    "$(shell touch {p})",
    "${{shell touch {p}}}",
    "a=1' ; touch {p} ; echo '",
)


@pytest.fixture
def makefile_dir(tmp_path):
    """The Makefile and the config files it reads, on the tests' environment (``-o``)."""
    work = tmp_path / "work"
    (work / "tests").mkdir(parents=True)
    shutil.copy(ROOT / "Makefile", work)
    shutil.copy(ROOT / "config.yaml", work / "config.yaml")  # the link's target
    shutil.copy(ROOT / "tests" / "smoke.yaml", work / "tests")
    (work / ".venv").symlink_to(ROOT / ".venv")
    return work


def _make(work: Path, target: str, **variables: str) -> subprocess.CompletedProcess:
    # a make of its own, not a sub-make of `make test` (whose MAKEFLAGS and level it would take)
    outer = ("MAKEFLAGS", "MFLAGS", "MAKELEVEL", "MAKEOVERRIDES", "MAKE_TERMOUT", "MAKE_TERMERR")
    env = {k: v for k, v in clean_env().items() if k not in outer} | {"PYTHONPATH": str(ROOT / "src")}
    args = [f"{name}={value}" for name, value in variables.items()]
    return subprocess.run(
        ["make", "-s", "-o", ".venv/.installed", target, *args],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def _refused(done: subprocess.CompletedProcess, planted: Path) -> None:
    assert not planted.exists(), f"an injected command ran: {planted}"
    assert done.returncode == 2, (done.returncode, done.stdout, done.stderr)
    ours = [line for line in done.stderr.splitlines() if not re.match(r"make(\[\d+\])?: ", line)]
    assert len(ours) == 1, done.stderr
    assert "Traceback" not in done.stderr


@pytest.mark.cli
@pytest.mark.parametrize("payload", PAYLOADS)
@pytest.mark.parametrize("target", ["smoke", "paper"])
def test_set_runs_nothing(makefile_dir, tmp_path, target, payload):
    """A payload that is a valid item as a string (``a=1' ; touch ...'``: the value
    ``1 ; touch ...``) passes SET's check; CORES=0 stops the target before Snakemake."""
    planted = tmp_path / "PWNED"
    done = _make(makefile_dir, target, SET=payload.format(p=planted), CORES="0")
    _refused(done, planted)


@pytest.mark.cli
@pytest.mark.parametrize("variable", ["RUN", "CONFIG", "CORES"])
@pytest.mark.parametrize("payload", PAYLOADS)
def test_run_config_and_cores_run_nothing(makefile_dir, tmp_path, variable, payload):
    """A payload that is a valid value as a string (a run name, a path) reaches the
    target, which stops at CORES=0: make has expanded every variable by then."""
    planted = tmp_path / "PWNED"
    variables = {variable: payload.format(p=planted)}
    if variable != "CORES":
        variables["CORES"] = "0"
    done = _make(makefile_dir, "paper" if variable != "CORES" else "calibrate", **variables)
    _refused(done, planted)


@pytest.mark.cli
def test_a_refusal_names_the_variable_its_value_and_what_is_allowed(makefile_dir):
    done = _make(makefile_dir, "smoke", CORES="two")
    assert "CORES 'two' is not allowed: a whole number of cores, at least 1" in done.stderr
    done = _make(makefile_dir, "smoke", SET="arm.stiffness")
    assert "SET item 'arm.stiffness' is not allowed: config items are key=value" in done.stderr
    done = _make(makefile_dir, "paper", CONFIG="missing.yaml", CORES="1")
    assert "missing.yaml" in done.stderr and done.returncode == 2


def test_set_is_split_as_the_shell_splits_words():
    """The README's example keeps its quoted YAML as one item, quotes removed."""
    (command,) = snakemake_commands("smoke", "config.yaml", "default", ["impact={contact_time: 0.02}"], 2)
    assert command[command.index("--config") + 1] == "impact={contact_time: 0.02}"
    paper = snakemake_commands("paper", "my.yaml", "tc20", ["a=1", "b=2"], 3)
    assert [c[c.index("--config") :][:4] for c in paper] == [["--config", "run=tc20", "a=1", "b=2"]] * 2
    assert paper[0][-2:] == ["--cores", "3"] and paper[1][-2:] == ["--report", "results/tc20/report.html"]
