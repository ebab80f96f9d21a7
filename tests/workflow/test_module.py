"""The workflow used as a Snakemake module from another folder, as snakedeploy writes it
(``module bbstudy: snakefile: ...; config: config`` and ``use rule * from bbstudy``, here
under a prefix): the smoke DAG runs through to the report in that folder, with that
folder's own config, and writes the same bytes (tables, MCAP logs, Markdown) as the same
config run in the repository: the determinism check of the DAG (two runs in two folders).
The module run's numba jobs find the kernels in its own results' cache, a copy of the
session run's (the same source files: numba's cache applies), instead of compiling them
again; the session's run compiled them from an empty cache.

Both runs use one copy of the repository's files (the session's ``smoke_checkout``, links
kept), so they ran the same code even while the checkout is being edited; the rules run
the copy's own package (``src/`` beside the workflow, put on the jobs' path by the
Snakefile), whatever the environment has installed.
"""

from __future__ import annotations

import hashlib
import shutil
import sys
from pathlib import Path

import pytest
import yaml

from bbstudy.config import merge_config
from bbstudy.io.tables import read_table

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from checkout import numba_warm_ups, run_snakemake  # tests/checkout.py, beside postgres.py

ROOT = Path(__file__).resolve().parents[2]

USER_SNAKEFILE = """\
configfile: "config.yaml"


module bbstudy:
    snakefile:
        "{snakefile}"
    config:
        config


use rule * from bbstudy as bbstudy_*
"""


def digests(folder: Path) -> dict[str, str]:
    """SHA-256 of every table, MCAP log and Markdown file under ``folder``."""
    return {
        p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.suffix in {".parquet", ".mcap", ".md"} and not p.name.startswith(".")
    }


def source_state(folder: Path) -> dict[str, int]:
    """mtime of every file under ``folder`` but Python's bytecode (which importing the
    package from its source writes beside it)."""
    return {
        p.relative_to(folder).as_posix(): p.stat().st_mtime_ns
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.suffix != ".pyc"
    }


def test_the_conda_environment_pins_exactly_the_lock():
    """workflow/envs/bbstudy.yaml lists the runtime lock's pins (and nothing relative to a
    checkout)."""
    env_file = yaml.safe_load((ROOT / "workflow" / "envs" / "bbstudy.yaml").read_text())
    pip = next(d["pip"] for d in env_file["dependencies"] if isinstance(d, dict))
    lock = (ROOT / "requirements" / "runtime.txt").read_text().splitlines()
    pins = [line.split()[0] for line in lock if "==" in line and not line.startswith((" ", "#"))]
    assert len(pins) > 50  # the whole runtime set, not a parse that found nothing
    assert pip == pins
    assert not any(line.startswith(("-r", "-e", ".", "/")) for line in pip)


@pytest.fixture(scope="module")
def runs(smoke_checkout, tmp_path_factory):
    """The smoke DAG twice on one copy of the repository: in the copy itself (the
    session's smoke_checkout) and as a module from another folder with its own config
    (the merged smoke config)."""
    source = smoke_checkout

    user = tmp_path_factory.mktemp("user")
    cfg = {}
    for name in ("config.yaml", "tests/smoke.yaml"):
        cfg = merge_config(cfg, yaml.safe_load((source / name).read_text()))
    (user / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    (user / "Snakefile").write_text(USER_SNAKEFILE.format(snakefile=source / "Snakefile"))

    shutil.copytree(source / "results" / "cache" / "numba", user / "results" / "cache" / "numba")
    before = source_state(source)
    module_run = run_snakemake(user, "--cores", "2")
    source_after_module = source_state(source)
    return {
        "source": source,
        "user": user,
        "run": cfg["run"],
        "module_log": module_run.stdout + module_run.stderr,
        "source_untouched": before == source_after_module,
    }


@pytest.mark.dag
def test_module_runs_the_smoke_dag_to_the_report(runs):
    out = runs["user"] / "results" / runs["run"]
    for rel in ("report.md", "claims/claims.parquet", "claims/claims.md", "figures/fig3.png", "figures/fig7.pdf"):
        assert (out / rel).is_file(), rel
    assert "bbstudy_report" in runs["module_log"]  # the rules ran under the module's prefix
    # every output went into the user's folder, nothing into the workflow's
    assert runs["source_untouched"]


@pytest.mark.dag
def test_module_writes_the_bytes_of_the_same_config_run_in_the_repository(runs):
    run = runs["run"]
    module_out, repo_out = runs["user"] / "results" / run, runs["source"] / "results" / run
    a, b = digests(module_out), digests(repo_out)
    assert any(name.endswith(".parquet") for name in a)
    assert a.keys() == b.keys()
    assert a == b, sorted(name for name in a if a[name] != b[name])
    claims, _ = read_table(module_out / "claims" / "claims.parquet")
    assert len(claims) >= 9 and claims.verdict.notna().all()


@pytest.mark.dag
def test_module_caches_numba_in_its_own_results(runs):
    """Every numba job of the module run found the kernels of the workflow's own package in
    the user's results/cache/numba (the copy the fixture put there: numba keys its cache
    on the source file's path) and took its lock there; nothing went beside the source."""
    warm_ups = numba_warm_ups(runs["user"] / "results" / runs["run"] / "logs")
    assert warm_ups and {kind for kind, _ in warm_ups.values()} == {"loaded"}, warm_ups
    cache = runs["user"] / "results" / "cache" / "numba"
    assert all(Path(lock).is_relative_to(cache) for _, lock in warm_ups.values())
    assert not list((runs["source"] / "src").rglob("*.nb[ic]"))
