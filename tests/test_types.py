"""The package's types hold: ``mypy`` finds no error in ``src/`` under ``[tool.mypy]`` of
``pyproject.toml`` (the untyped functions' bodies checked too, the public API,
:mod:`bbstudy.api`, fully annotated; third-party packages without types named one by one).

Two more tests show that the check can fail: in a copy of the package with one type error
added to :mod:`bbstudy.api` (a function returning a str where it says int; a call of a
public function with a number where it takes a config), ``mypy`` with the same
configuration reports exactly it, by file and line.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[0]))
import watched  # tests/watched.py: subprocesses under a hang guard

ROOT = Path(__file__).resolve().parents[1]
MYPY = Path(sys.executable).with_name("mypy")
CONFIG = ROOT / "pyproject.toml"
#: the clean check's cache (results/ is the repository's scratch folder)
CACHE = ROOT / "results" / ".mypy_cache"

# one worker under `make test` (-n 2 --dist loadgroup): the clean check runs first and the
# copy's check starts from its cache (a cold check of the package takes 30 to 60 s)
pytestmark = pytest.mark.xdist_group("mypy")


def mypy(cwd: Path, cache: Path) -> subprocess.CompletedProcess:
    """``mypy`` on ``src/`` under ``cwd`` (the config's ``files``), with the repository's config."""
    if not MYPY.exists():
        pytest.fail(f"{MYPY} not found: install the dev extra (mypy is pinned in requirements/dev.txt)")
    return watched.run(
        [str(MYPY), "--config-file", str(CONFIG), "--cache-dir", str(cache), "--no-color-output"],
        cwd=cwd,
        capture_output=True,
        text=True,
        check=False,
    )


@pytest.mark.slow  # 30 to 60 s cold (a fresh checkout), seconds warm
def test_the_package_type_checks():
    done = mypy(ROOT, CACHE)
    assert done.returncode == 0, f"mypy exited {done.returncode}:\n{done.stdout}\n{done.stderr}"


@pytest.fixture(scope="module")
def package_copy(tmp_path_factory):
    """A copy of ``src/bbstudy`` (``<tmp>/src/bbstudy``) and a mypy cache beside it, shared by the
    mutations (each restores ``api.py``). The cache starts as a copy of the clean check's, when
    there is one: mypy knows the copy's unchanged modules by their contents and checks again
    only the mutated module and what depends on it."""
    top = tmp_path_factory.mktemp("typed")
    shutil.copytree(ROOT / "src" / "bbstudy", top / "src" / "bbstudy", ignore=shutil.ignore_patterns("__pycache__"))
    if CACHE.is_dir():
        shutil.copytree(CACHE, top / "mypy_cache")
    return top


@pytest.mark.slow  # seconds from the clean check's cache; 30 to 60 s without it
@pytest.mark.parametrize(
    ("added", "message"),
    [
        (
            "def _mutant() -> int:\n    return 'not an int'",
            'Incompatible return value type (got "str", expected "int")  [return-value]',
        ),
        (
            "def _mutant() -> None:\n    fixed_point(1.5)",
            'Argument 1 to "fixed_point" has incompatible type "float"',
        ),
    ],
    ids=["wrong-return-type", "wrong-argument-type"],
)
def test_a_type_error_fails_the_check(package_copy, added, message):
    api = package_copy / "src" / "bbstudy" / "api.py"
    original = api.read_text(encoding="utf-8")
    lines = original.splitlines()
    try:
        api.write_text(original + f"\n\n{added}  # added by the test\n", encoding="utf-8")
        line = len(lines) + 4  # two blank lines, the def, then its body
        done = mypy(package_copy, package_copy / "mypy_cache")
    finally:
        api.write_text(original, encoding="utf-8")
    out = done.stdout + done.stderr
    assert done.returncode == 1, out
    # the copy's file (a path under cwd), not the repository's nor an installed one
    found = [ln for ln in out.splitlines() if ln.startswith("src/bbstudy/api.py:")]
    assert len(found) == 1, out
    assert found[0].startswith(f"src/bbstudy/api.py:{line}: error: {message}"), out
