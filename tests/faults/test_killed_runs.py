"""Runs recover by themselves: a stale Snakemake lock is found and released, and `make
smoke` killed with SIGKILL at two moments finishes, on plain reruns, with the bytes of
an uninterrupted run."""

from __future__ import annotations

import hashlib
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from bbstudy.workflow import snakemake_lock

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import watched  # tests/watched.py: subprocesses under a hang guard
from checkout import copy_repo_on_session_package, numba_warm_ups, session_env  # tests/checkout.py

ROOT = Path(__file__).resolve().parents[2]


# ------------------------------------------------------------- stale-lock detection


def fake_process(proc: Path, pid: int, argv: list[str], cwd: Path) -> None:
    entry = proc / str(pid)
    entry.mkdir(parents=True)
    (entry / "cmdline").write_bytes(b"\0".join(a.encode() for a in argv) + b"\0")
    (entry / "cwd").symlink_to(cwd)


@pytest.fixture
def locked(tmp_path):
    workdir = tmp_path / "work"
    (workdir / ".snakemake" / "locks").mkdir(parents=True)
    (workdir / ".snakemake" / "locks" / "0.input.lock").write_text("results/x\n")
    return workdir


def test_a_lock_without_a_snakemake_process_is_stale(locked, tmp_path):
    proc = tmp_path / "proc"
    fake_process(proc, 101, ["/usr/bin/python3", "other.py"], locked)  # not Snakemake
    fake_process(proc, 102, ["/x/.venv/bin/python", "/x/.venv/bin/snakemake", "-n"], tmp_path)  # elsewhere
    assert snakemake_lock.stale_lock(locked, proc) is True


@pytest.mark.parametrize(
    "argv",
    [
        ["/x/.venv/bin/python", "/x/.venv/bin/snakemake", "--cores", "2"],
        ["snakemake", "--cores", "2"],
        ["python3", "-m", "snakemake", "--cores", "2"],
    ],
)
def test_a_lock_of_a_live_run_is_not_stale(locked, tmp_path, argv):
    proc = tmp_path / "proc"
    fake_process(proc, 103, argv, locked)
    assert snakemake_lock.stale_lock(locked, proc) is False


def test_no_lock_is_not_stale_and_no_proc_cannot_tell(locked, tmp_path):
    assert snakemake_lock.stale_lock(tmp_path, tmp_path / "proc") is False  # nothing locked
    assert snakemake_lock.stale_lock(locked, tmp_path / "no-proc") is None


def test_main_unlocks_a_stale_lock_with_the_runs_command(locked, monkeypatch, capsys):
    monkeypatch.chdir(locked)
    # The "snakemake" of this test removes the lock when given --unlock, as Snakemake does.
    script = "import shutil, sys; assert sys.argv[-1] == '--unlock'; shutil.rmtree('.snakemake/locks')"
    assert snakemake_lock.main(["--", sys.executable, "-c", script]) == 0
    assert not (locked / ".snakemake" / "locks").exists()
    assert "killed Snakemake run left its lock" in capsys.readouterr().err


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="processes are read from /proc (Linux)")
def test_a_real_snakemake_process_holds_its_lock(locked, tmp_path, monkeypatch, capsys):
    fake = tmp_path / "bin" / "snakemake"  # a process whose program is called snakemake
    fake.parent.mkdir()
    fake.write_text(f"#!{sys.executable}\nimport time\ntime.sleep(60)\n")
    fake.chmod(0o755)
    live = subprocess.Popen([str(fake)], cwd=locked)
    try:
        watched.wait_for(
            lambda: live.pid in set(snakemake_lock.live_snakemake_processes(locked)),
            watch=[],
            what="the live process to show in /proc",
            idle=60,  # found in milliseconds; a minute is a hang
        )
        monkeypatch.chdir(locked)
        assert snakemake_lock.stale_lock(locked) is False
        assert snakemake_lock.main(["--", sys.executable, "-c", "raise SystemExit(9)"]) == 0  # not run
    finally:
        live.kill()
        live.wait()
    assert (locked / ".snakemake" / "locks" / "0.input.lock").exists()
    assert capsys.readouterr().err == ""
    assert snakemake_lock.stale_lock(locked) is True  # and once it is gone, the lock is stale


def test_main_reports_a_failed_unlock(locked, monkeypatch, capsys):
    monkeypatch.chdir(locked)
    assert snakemake_lock.main(["--", sys.executable, "-c", "raise SystemExit(3)"]) == 3
    assert "--unlock` failed (exit 3)" in capsys.readouterr().err


# --------------------------------------------------------- make smoke, killed twice


def copy_checkout(dest: Path, session: Path) -> Path:
    """The repository's files in ``dest`` on the session checkout's package
    (:func:`checkout.copy_repo_on_session_package`), the tests' environment and a copy of
    the session's numba cache."""
    copy_repo_on_session_package(dest)
    (dest / ".venv").symlink_to(ROOT / ".venv")  # the tests' environment, not a new one
    shutil.copytree(session / "results" / "cache" / "numba", dest.parent / "cache" / "numba")
    return dest


def make_smoke(workdir: Path, session: Path, log: Path) -> subprocess.Popen:
    """`make smoke`, the README's command. `-o .venv/.installed` only because the copy's
    .venv is the checkout's: the recipe (config check, stale-lock recovery, Snakemake)
    is the one a user runs."""
    env = session_env(session)
    env["BBSTUDY_CACHE_DIR"] = str(workdir.parent / "cache")  # one numba cache for every run
    with log.open("w") as output:  # a file, not a pipe: a full pipe would stall the run
        return subprocess.Popen(
            ["make", "-o", ".venv/.installed", "smoke"],
            cwd=workdir,
            env=env,
            start_new_session=True,
            stdout=output,
            stderr=subprocess.STDOUT,
        )


def tables(folder: Path) -> dict[str, str]:
    return {
        p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*.parquet"))
        if not p.name.startswith(".")
    }


def group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def kill_when(proc: subprocess.Popen, log: Path, workdir: Path, ready, what: str) -> None:
    """Kill the run's whole process group as soon as ``ready()``; it fails if the run ends
    first, or hangs (no line in its log, no file under its folder, for the idle limit)."""
    watched.wait_until(ready, proc, watch=[log, *watched.watched_folders(workdir)], what=what)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()  # SIGKILL: it ends at once
    watched.wait_for(lambda: not group_alive(proc.pid), watch=[], what="the killed run's processes to end", idle=60)


def finish(proc: subprocess.Popen, log: Path, workdir: Path) -> str:
    watched.wait(proc, watch=[log, *watched.watched_folders(workdir)], what="make smoke")
    output = log.read_text()
    assert proc.returncode == 0, output[-3000:]
    return output


@pytest.mark.dag
@pytest.mark.slow
def test_make_smoke_killed_twice_finishes_with_the_same_tables(smoke_checkout, tmp_path):
    """`make smoke` killed (SIGKILL) as its first job ran and again when half of its
    tables were written, and rerun each time by the same command, ends with the tables
    of an uninterrupted smoke run (the session's). The runs load the kernels the
    session's run compiled (:func:`copy_checkout`): a compile is no moment of interest,
    numba writes its cache files whole (a temporary file renamed)."""
    expected = tables(smoke_checkout / "results" / "smoke")
    assert len(expected) > 10

    workdir = copy_checkout(tmp_path / "killed", smoke_checkout)
    out = workdir / "results" / "smoke"
    moments = [
        ("the first job ran", lambda: (out / "logs").is_dir() and any((out / "logs").iterdir())),
        ("half of the tables were written", lambda: len(tables(out)) >= len(expected) / 2),
    ]
    logs = []
    for number, (what, ready) in enumerate(moments):
        logs.append(tmp_path / f"killed-{number}.log")
        kill_when(make_smoke(workdir, smoke_checkout, logs[-1]), logs[-1], workdir, ready, what)
        assert snakemake_lock.lock_files(workdir), f"kill {number + 1} left no lock"
    logs.append(tmp_path / "final.log")
    finish(make_smoke(workdir, smoke_checkout, logs[-1]), logs[-1], workdir)
    # every run after a kill released that kill's lock by itself, and said so
    said = [log.read_text().count("a killed Snakemake run left its lock") for log in logs]
    assert said == [0, 1, 1], said
    assert tables(out) == expected
    assert not list(out.rglob(".*tmp-*")), "stale temporary files were left"
    assert not snakemake_lock.lock_files(workdir)
    # every warm-up loaded the session's kernels from the one cache: no run compiled them again
    warm_ups = numba_warm_ups(out / "logs")
    assert warm_ups and {kind for kind, _ in warm_ups.values()} == {"loaded"}, warm_ups
    assert all(Path(lock).is_relative_to(workdir.parent / "cache" / "numba") for _, lock in warm_ups.values())
