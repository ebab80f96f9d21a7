"""The repository's files copied into a scratch folder, for tests that run it elsewhere."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import watched  # beside this file: subprocesses under a hang guard

ROOT = Path(__file__).resolve().parents[1]


def repo_files() -> list[str]:
    """Tracked and untracked-but-not-ignored files: what a commit of the tree would hold."""
    out = subprocess.run(
        ["git", "-C", str(ROOT), "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        check=True,
        capture_output=True,
    ).stdout.decode()
    return sorted({f for f in out.split("\0") if f and ((ROOT / f).is_file() or (ROOT / f).is_symlink())})


def copy_repo(dest: Path) -> Path:
    """The repository's files in ``dest``, links kept as links (config.yaml and the schema are)."""
    for name in repo_files():
        target = dest / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, target, follow_symlinks=False)
    return dest


def copy_repo_on_session_package(dest: Path) -> Path:
    """The repository's files in ``dest`` without ``src/`` (its links into it become
    copies), for runs on the session checkout's package (:func:`session_env`): numba keys
    its cache on the source file's path, so they find, in a copy of the session's cache,
    the kernels that the session's run compiled."""
    copy_repo(dest)
    for link in [p for p in dest.rglob("*") if p.is_symlink()]:  # config.yaml, the schema
        target = link.resolve()
        if target.is_relative_to(dest / "src"):
            link.unlink()
            shutil.copy2(target, link)
    shutil.rmtree(dest / "src")
    return dest


def session_env(session: Path) -> dict[str, str]:
    """A user's environment (:func:`clean_env`) running the session checkout's package
    (PYTHONPATH)."""
    return clean_env() | {"PYTHONPATH": str(session / "src")}


#: The smoke DAG as `make smoke` runs it (the Makefile's SMOKE, the local profile).
SMOKE_ARGS = ["--configfile", "config.yaml", "tests/smoke.yaml", "--workflow-profile", "workflow/profiles/default"]


def clean_env() -> dict[str, str]:
    """The environment of a user's shell: no bbstudy cache or numba settings, no
    PYTHONPATH, no default Snakemake profile of the person running the tests."""
    drop = ("BBSTUDY_", "NUMBA_CACHE_DIR", "PYTHONPATH", "SNAKEMAKE_PROFILE")
    return {k: v for k, v in os.environ.items() if not k.startswith(drop)}


def run_snakemake(workdir: Path, *args: str) -> subprocess.CompletedProcess:
    """Snakemake in ``workdir`` in a user's environment (:func:`clean_env`); raises with the
    tail of its output if it fails."""
    snakemake = str(Path(sys.executable).parent / "snakemake")
    done = watched.run(
        [snakemake, *args],
        watch=watched.watched_folders(workdir),
        cwd=workdir,
        capture_output=True,
        text=True,
        env=clean_env(),
        check=False,
    )
    if done.returncode != 0:
        raise RuntimeError(
            f"snakemake {' '.join(args)} in {workdir} exited {done.returncode}\n"
            f"--- stdout (tail)\n{done.stdout[-4000:]}\n--- stderr (tail)\n{done.stderr[-6000:]}"
        )
    return done


def run_smoke(workdir: Path) -> subprocess.CompletedProcess:
    """The smoke DAG in ``workdir`` (a copy of the repository)."""
    return run_snakemake(workdir, *SMOKE_ARGS)


#: the line a job's numba warm-up writes to its log (bbstudy.stages.compiled.warm_up_numba)
WARM_UP_LINE = re.compile(
    r"^INFO bbstudy\.stages\.compiled: numba kernels (\w+) (compiled|loaded) in .* the lock (\S+)\)$", re.MULTILINE
)


def job_stage(log: Path, stages) -> str:
    """The stage of a job's log file ``<rule>.log`` or ``<rule>_<wildcard>.log``: the longest
    of ``stages`` it names."""
    return max((s for s in stages if log.stem == s or log.stem.startswith(s + "_")), key=len, default="")


def numba_warm_ups(logs: Path) -> dict[tuple[str, str], tuple[str, str]]:
    """What the numba warm-up of each job did whose log (under ``logs``, a run's ``logs/``)
    holds one, per kernel group: ``(log name, group) -> (compiled or loaded, the lock
    file it took)``."""
    found = {}
    for log in sorted(logs.glob("*.log")):
        for group, kind, lock in WARM_UP_LINE.findall(log.read_text()):
            assert (log.name, group) not in found, f"{log}: two warm-ups of {group}"
            found[log.name, group] = (kind, lock)
    return found
