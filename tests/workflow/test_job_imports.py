"""A job that draws a figure or merges other stages' tables (bbstudy.stages.LIGHT: every
``*_figure`` and ``*_merge`` rule of the workflow, the joins of tables, the claims and
the report) imports neither numba, sympy nor scipy's integrators, which the stages that
compute load: in a fresh interpreter, the imports of its job (Snakemake's preamble, the
stage script's, its stage's module: tests/job_imports.py) leave none of them in
``sys.modules``. A copy of the package with one such import added back fails the check.
The jobs that run the compiled kernels (bbstudy.stages.COMPILED) are rules too, and none
of them is light.

What a stage imports inside its function, when it runs, is not seen here (the DAG's own
runs are; the rebuild benchmark times the imports of every rule's job)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from bbstudy.stages import COMPILED, LIGHT, STAGES

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from job_imports import job_imports  # tests/job_imports.py

ROOT = Path(__file__).resolve().parents[2]

#: what a light job must not load (and scipy.integrate's own submodules with it)
HEAVY = ("numba", "sympy", "scipy.integrate")


def heavy(modules: list[str]) -> list[str]:
    return sorted({m for m in modules for h in HEAVY if m == h or m.startswith(h + ".")})


@pytest.fixture(scope="module")
def rules() -> set[str]:
    done = subprocess.run(
        [str(Path(sys.executable).with_name("snakemake")), "--list-rules"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    )
    return set(done.stdout.split()) - {"all"}


@pytest.mark.dag  # snakemake --list-rules
def test_every_figure_and_merge_rule_is_light(rules):
    figures_and_merges = {rule for rule in rules if rule.endswith(("_figure", "_merge"))}
    assert len(figures_and_merges) >= 16  # the workflow's rules, not a list that came back empty
    assert figures_and_merges - LIGHT == set(), "add them to bbstudy.stages.LIGHT"
    assert LIGHT - rules == set(), "no such rule"
    assert COMPILED - rules == set(), "no such rule"
    assert not COMPILED & LIGHT


@pytest.mark.slow  # a fresh interpreter per rule (about a second each)
@pytest.mark.parametrize("rule", sorted(LIGHT))
def test_a_light_job_imports_no_numba_sympy_or_integrators(rule):
    loaded = job_imports(rule, ROOT / "src")["modules"]
    assert f"bbstudy.stages.{STAGES[rule]}" in loaded  # the stage's module, which the job imports
    assert heavy(loaded) == []


@pytest.mark.slow
@pytest.mark.parametrize(
    ("module", "line", "rule"),
    [
        # the merges' old home: the Monte Carlo sweeps (numba, sympy, scipy's integrators)
        ("stages/merges.py", "from bbstudy.studies import montecarlo", "stability_region_merge"),
        # the sensitivity study's workers (the symbolic map: sympy), which its figures never need
        (
            "report/figures/sensitivity.py",
            "from bbstudy.studies.sensitivity import workers",
            "sensitivity_slices_figure",
        ),
    ],
    ids=["merge-imports-montecarlo", "figure-imports-the-workers"],
)
def test_a_heavy_import_added_back_is_seen(tmp_path, module, line, rule):
    src = tmp_path / "src"
    shutil.copytree(ROOT / "src" / "bbstudy", src / "bbstudy", ignore=shutil.ignore_patterns("__pycache__"))
    target = src / "bbstudy" / module
    target.write_text(target.read_text(encoding="utf-8") + f"\n{line}  # added by the test\n", encoding="utf-8")
    assert heavy(job_imports(rule, src)["modules"]) != []
