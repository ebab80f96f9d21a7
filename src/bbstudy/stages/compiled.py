"""The numba warm-up of a job that runs the fast engine's compiled kernels (a stage of
:data:`bbstudy.stages.COMPILED`): every kernel compiled into numba's cache, or loaded
from it, before the stage starts, under a file lock in that cache folder, so that jobs
starting together on an empty cache compile the kernels once. The first job to take the
lock compiles them (tens of seconds); the others wait for it, then load the machine code.

The lock is ``fcntl.flock`` (POSIX: Linux and macOS, where the DAG runs; the standard
library, no dependency). On a cluster the cache folder is on a file system the nodes
share, and flock must work there (NFS does; Lustre needs its ``flock`` mount option).
Where it does not, the job says so in its log and warms up without the lock: the results
are the same, only jobs starting together may compile side by side.
"""

from __future__ import annotations

import fcntl
import functools
import logging
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from bbstudy.io.numba_cache import discard_damaged_entries
from bbstudy.io.paths import numba_cache_dir

__all__ = ["WARMUP_LOCK", "warm_up_numba"]

#: the lock file's name, in the numba cache folder (bbstudy.io.paths.numba_cache_dir)
WARMUP_LOCK = ".warmup.lock"

_log = logging.getLogger("bbstudy.stages.compiled")


def warm_up_numba(
    warm_up: Callable[..., Mapping[str, Any]] | None = None, groups: Sequence[str] | None = None
) -> dict[str, Any]:
    """Compile kernels of :mod:`bbstudy.engines.fast` into numba's cache, or load them
    from it, each group under its own lock in that folder: ``groups`` (of
    :data:`bbstudy.engines.fast.warmup.KERNEL_GROUPS`, a stage's
    :func:`bbstudy.stages.kernel_groups`) one after the other, each under
    ``.warmup-<group>.lock``, so that two jobs needing different groups compile side by
    side; ``None``: every kernel, under :data:`WARMUP_LOCK`.

    Call it before the job imports the fast engine: the folder is
    :func:`bbstudy.io.paths.numba_cache_dir` as the engine reads it on import (the job's
    ``NUMBA_CACHE_DIR``). ``warm_up``: what compiles, default
    :func:`bbstudy.engines.fast.warmup.warm_up` (a test gives another; it takes the
    groups as its argument when ``groups`` is given).

    Returns
    -------
    info : dict
        What ``warm_up`` returned, with ``lock`` (the lock file's path, or None when the
        file system refused the lock) and ``waited`` [s], the time spent waiting for
        another job's warm-up; with ``groups``, ``groups``: that per group, ``loaded``
        (all loaded) and ``seconds``, ``waited`` summed.
    """
    folder = numba_cache_dir()  # before the engine's import, which reads the same setting
    folder.mkdir(parents=True, exist_ok=True)
    discard_damaged_entries(folder)  # a damaged entry would fail every job that loads it
    if warm_up is None:
        # numba's import (a second) outside the lock: jobs starting together import side by side
        from bbstudy.engines.fast.warmup import warm_up as compile_kernels

        warm_up = compile_kernels
    if groups is None:
        return _locked(folder / WARMUP_LOCK, warm_up, "numba kernels")
    infos = {
        g: _locked(folder / f".warmup-{g}.lock", functools.partial(warm_up, (g,)), f"numba kernels {g}") for g in groups
    }
    return {
        "groups": infos,
        "loaded": all(bool(i.get("loaded")) for i in infos.values()),
        "seconds": round(sum(float(i.get("seconds", 0.0)) for i in infos.values()), 3),
        "waited": round(sum(i["waited"] for i in infos.values()), 3),
    }


def _locked(path: Path, warm_up: Callable[[], Mapping[str, Any]], what: str) -> dict[str, Any]:
    """``warm_up()`` holding the flock on ``path``; its info, ``lock`` and ``waited``."""
    start = time.monotonic()
    lock_path: Path | None = path
    with path.open("a") as lock:  # closing the file releases the lock
        try:
            fcntl.flock(lock.fileno(), fcntl.LOCK_EX)
        except OSError as error:  # a file system without flock (ENOLCK, EOPNOTSUPP, ...)
            _log.warning("numba warm-up without a lock: %s refuses flock (%s)", path, error)
            lock_path = None
        waited = time.monotonic() - start
        info = {**warm_up(), "lock": None if lock_path is None else str(lock_path), "waited": round(waited, 3)}
    loaded = info.get("loaded")
    _log.info(
        "%s %s in %.1f s (%.1f s waiting for the lock %s)",
        what,
        "warmed up" if loaded is None else "loaded" if loaded else "compiled",
        float(info.get("seconds", float("nan"))),
        waited,
        lock_path,
    )
    return info
