"""The package's layers hold: ``lint-imports`` keeps the contracts of ``pyproject.toml``.

``[tool.importlinter]``: api | cli | workflow (side by side) > stages > report > claims > studies > analysis > engines >
io > config > model, the command line through the stages (it imports only stages, config
and io), the claims reading tables (no simulation, solver or study of their own), the
physics (model) free of I/O, plotting and compilation, the numpy
map (engines.map, the compiled map's reference) free of numba, and
matplotlib only in the report. A second test shows that the contracts can fail: in a copy
of the package with one forbidden import added, ``lint-imports`` reports exactly it.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import grimp  # import-linter's graph builder (pinned with it)
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[0]))
import watched  # tests/watched.py: subprocesses under a hang guard

ROOT = Path(__file__).resolve().parents[1]
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")


def lint_imports(cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    if not LINT_IMPORTS.exists():
        pytest.fail(
            f"{LINT_IMPORTS} not found: install the dev extra (import-linter is pinned in requirements/dev.txt)"
        )
    env = {**(os.environ if env is None else env), "COLUMNS": "250"}  # one contract per line, unwrapped
    return watched.run(
        [str(LINT_IMPORTS), "--no-cache", "--no-logo", "pyproject.toml"],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )


def test_import_contracts_are_kept():
    done = lint_imports(ROOT)
    assert done.returncode == 0, f"lint-imports exited {done.returncode}:\n{done.stdout}\n{done.stderr}"


@pytest.mark.parametrize(
    ("module", "line", "contract", "report"),
    [
        ("model/ball.py", "import bbstudy.cli", "Layers", "bbstudy.model.ball -> bbstudy.cli"),
        ("model/ball.py", "from bbstudy.io import atomic", "Layers", "bbstudy.model.ball -> bbstudy.io"),
        ("io/paths.py", "from bbstudy.engines import map", "Layers", "bbstudy.io.paths -> bbstudy.engines"),
        ("model/contact.py", "import pandas", "physics (model)", "bbstudy.model.contact -> pandas"),
        ("analysis/success.py", "import matplotlib", "Only the report draws", "bbstudy.analysis.success -> matplotlib"),
        ("engines/map.py", "import numba", "The numpy map stays numpy", "bbstudy.engines.map -> numba"),
        (
            "cli/readings.py",
            "from bbstudy.studies import grids",
            "The command line calls",
            "bbstudy.cli.readings -> bbstudy.studies",
        ),
        (
            "cli/results.py",
            "import bbstudy.report.runs",
            "The command line calls",
            "bbstudy.cli.results -> bbstudy.report",
        ),
        (
            "claims/verdicts.py",
            "from bbstudy.studies import whatifs",
            "The claims read tables",
            "bbstudy.claims.verdicts -> bbstudy.studies.whatifs",
        ),
        ("io/paths.py", "import snakemake", "io holds file formats", "bbstudy.io.paths -> snakemake"),
    ],
    ids=[
        "model-imports-cli",
        "model-imports-io",
        "io-imports-engines",
        "model-imports-pandas",
        "analysis-plots",
        "map-imports-numba",
        "cli-imports-studies",
        "cli-imports-report",
        "claims-run-a-study",
        "io-imports-snakemake",
    ],
)
def test_a_forbidden_import_breaks_a_contract(tmp_path, module, line, contract, report):
    src = tmp_path / "src"
    shutil.copytree(ROOT / "src" / "bbstudy", src / "bbstudy", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    target = src / "bbstudy" / module
    target.write_text(target.read_text(encoding="utf-8") + f"\n{line}  # added by the test\n", encoding="utf-8")
    # the copy ahead of the editable install
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(src), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)}
    done = lint_imports(tmp_path, env)
    out = done.stdout + done.stderr
    assert done.returncode != 0, out
    broken = out.split("Broken contracts", 1)[-1]
    assert report in broken, out
    assert any(contract in ln and "BROKEN" in ln for ln in out.splitlines()), out


def _import_cycles(package: str) -> list[tuple[str, str]]:
    """Direct imports ``a -> b`` of the package for which ``b`` also leads back to ``a``."""
    graph = grimp.build_graph(package, cache_dir=None)
    return sorted(
        (a, b)
        for a in graph.modules
        for b in graph.find_modules_directly_imported_by(a)
        if b.startswith(package) and graph.chain_exists(importer=b, imported=a)
    )


def test_no_import_cycles():
    # also within one layer, which the layers contract does not look at
    assert _import_cycles("bbstudy") == []


def test_an_import_cycle_is_found(tmp_path, monkeypatch):
    pkg = tmp_path / "cyclepkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from cyclepkg import b\n")
    (pkg / "b.py").write_text("def f():\n    from cyclepkg import a  # inside a function: still a cycle\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert _import_cycles("cyclepkg") == [("cyclepkg.a", "cyclepkg.b"), ("cyclepkg.b", "cyclepkg.a")]
