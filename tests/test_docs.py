"""The documentation site builds as ``make docs`` builds it: Sphinx with warnings as
errors (no broken reference, no missing page), the gallery's examples run, and the API
page documents every public name of the package (``bbstudy.__all__``)."""

from __future__ import annotations

import html
import re
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[0]))
import watched  # tests/watched.py: subprocesses under a hang guard

import bbstudy

ROOT = Path(__file__).resolve().parents[1]

# numba too: the gallery runs the compiled engines, after conftest's one warm-up of them
pytestmark = [pytest.mark.docs, pytest.mark.numba]


def makefile_build_command() -> list[str]:
    """The sphinx-build options of the Makefile's ``docs`` target (DOCS_BUILD)."""
    line = next(x for x in (ROOT / "Makefile").read_text().splitlines() if x.startswith("DOCS_BUILD :="))
    return line.split(":=", 1)[1].split()


def test_the_docs_build_with_warnings_as_errors(tmp_path):
    command = makefile_build_command()
    assert command[0] == "$(BIN)/sphinx-build" and {"-W", "--keep-going"} <= set(command)
    options = command[1 : command.index("docs")]
    options[options.index("-d") + 1] = str(tmp_path / "doctrees")
    out = tmp_path / "html"
    # every example runs, even one whose source has not changed since the last build
    rerun = ["-D", "sphinx_gallery_conf.run_stale_examples=1"]
    done = watched.run(
        [sys.executable, "-m", "sphinx", *options, *rerun, str(ROOT / "docs"), str(out)],
        watch=[tmp_path, ROOT / "docs" / "auto_examples"],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert done.returncode == 0, f"sphinx-build exited {done.returncode}:\n{done.stdout}\n{done.stderr}"
    assert "WARNING" not in done.stderr, done.stderr
    api = (out / "api.html").read_text(encoding="utf-8")
    documented = set(re.findall(r'<dt class="sig sig-object py" id="bbstudy\.([a-z_]+)">', api))
    assert documented == set(bbstudy.__all__)
    for page in ("index", "model", "results", "usage", "speed", "changelog", "guide/index", "auto_examples/index"):
        assert (out / f"{page}.html").is_file(), page
    model = html.unescape((out / "model.html").read_text(encoding="utf-8"))
    for section in range(1, 10):
        assert f'<section id="model-{section}">' in model, f"MODEL {section}"
    examples = sorted(p.stem for p in (ROOT / "docs" / "examples").glob("plot_*.py"))
    assert len(examples) >= 4
    for name in examples:
        assert (out / "auto_examples" / f"{name}.html").is_file(), name
