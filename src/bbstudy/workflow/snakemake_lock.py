"""Recover from a killed Snakemake run: find its stale lock, and unlock, saying so.

Snakemake locks a working directory (``.snakemake/locks/``) while it runs and removes
the lock when it ends; a run killed with SIGKILL (or a lost terminal, or power) leaves
the lock, and the next run stops with a ``LockException`` until someone runs
``snakemake --unlock``. ``make paper`` and ``make smoke`` call
``python -m bbstudy.workflow.snakemake_lock -- <snakemake command>`` first: if a lock is
present and no Snakemake process on this machine works in the directory, the lock is
stale and that command with ``--unlock`` removes it.

Linux only (processes are read from ``/proc``); elsewhere it says it cannot tell and
leaves the lock alone. A run of the same directory from another machine (a shared file
system) is invisible here: run ``make`` for one directory from one machine at a time.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path

__all__ = ["live_snakemake_processes", "lock_files", "main", "stale_lock"]

_PROC = Path("/proc")


def lock_files(directory: str | os.PathLike = ".") -> list[Path]:
    """Snakemake's lock files of a working directory (empty when it is not locked)."""
    locks = Path(directory) / ".snakemake" / "locks"
    try:
        return sorted(p for p in locks.iterdir() if p.is_file())
    except OSError:
        return []


def _is_snakemake(argv: Sequence[str]) -> bool:
    # `snakemake ...`, `.venv/bin/snakemake ...`, `python -m snakemake ...`
    for i, arg in enumerate(argv[:3]):
        if Path(arg).name == "snakemake":
            return True
        if arg == "-m" and i + 1 < len(argv) and argv[i + 1] == "snakemake":
            return True
    return False


def live_snakemake_processes(directory: str | os.PathLike = ".", proc: Path = _PROC) -> Iterator[int]:
    """Process ids of Snakemake processes (other than this one) working in ``directory``."""
    target = os.path.realpath(directory)
    for entry in proc.iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
            cwd = (entry / "cwd").readlink()
        except OSError:  # gone, or another user's: then it cannot hold our lock either
            continue
        args = [a.decode("utf-8", "replace") for a in argv if a]
        if _is_snakemake(args) and os.path.realpath(cwd) == target:
            yield int(entry.name)


def stale_lock(directory: str | os.PathLike = ".", proc: Path = _PROC) -> bool | None:
    """Whether ``directory`` holds a lock whose Snakemake run is gone.

    Returns
    -------
    stale : bool or None
        ``True``: locked, and no Snakemake process works there; ``False``: not locked,
        or a run is alive; ``None``: locked, and this system cannot tell (no ``/proc``).
    """
    if not lock_files(directory):
        return False
    if not proc.is_dir():
        return None
    return next(live_snakemake_processes(directory, proc), None) is None


def _say(line: str) -> None:
    sys.stderr.write(line + "\n")


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m bbstudy.workflow.snakemake_lock [--] SNAKEMAKE_COMMAND...``: unlock if stale.

    The command is the run's own Snakemake command line (same Snakefile, directory and
    config), run with ``--unlock`` added. Returns 0 unless that unlock fails.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["--"]:
        argv = argv[1:]
    if not argv:
        _say("usage: python -m bbstudy.workflow.snakemake_lock [--] snakemake [options]")
        return 2
    state = stale_lock(".")
    if state is None:
        _say(
            "bbstudy: .snakemake/locks/ holds a lock and this system cannot tell whether its run is alive; "
            "if no Snakemake runs here, run `snakemake --unlock`"
        )
        return 0
    if not state:
        return 0
    _say("bbstudy: a killed Snakemake run left its lock in .snakemake/locks/; unlocking")
    done = subprocess.run([*argv, "--unlock"], stdout=subprocess.DEVNULL, check=False)
    if done.returncode != 0:
        _say(f"bbstudy: `{' '.join(argv)} --unlock` failed (exit {done.returncode})")
    return done.returncode


if __name__ == "__main__":
    sys.exit(main())
