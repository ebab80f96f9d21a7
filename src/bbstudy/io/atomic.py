"""Atomic file output: a file appears at its path complete, or not at all."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

__all__ = ["atomic_output", "temp_path_for"]


def temp_path_for(path: str | os.PathLike, pid: int | None = None) -> Path:
    """The temporary path :func:`atomic_output` writes before renaming.

    Parameters
    ----------
    path : path-like
        Target file.
    pid : int, optional
        Process id; default this process.

    Returns
    -------
    temp : Path
        ``<dir>/.<name>.tmp-<pid>``: same directory (so the rename is atomic, on one
        file system), hidden, and unique to the writing process.
    """
    path = Path(path)
    return path.with_name(f".{path.name}.tmp-{os.getpid() if pid is None else pid}")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    except OSError:
        return False
    return True


def _remove_stale_temps(path: Path) -> None:
    # An interrupted run (SIGKILL, power loss) cannot clean up after itself; the next
    # writer of the same target removes temps whose process is gone. A live process's
    # temp is left alone: it may be writing the same target right now.
    prefix = f".{path.name}.tmp-"
    try:
        entries = list(path.parent.iterdir())
    except OSError:
        return
    for entry in entries:
        name = entry.name
        if not name.startswith(prefix):
            continue
        suffix = name[len(prefix) :]
        if not suffix.isdigit() or int(suffix) == os.getpid() or _pid_alive(int(suffix)):
            continue
        with contextlib.suppress(OSError):
            entry.unlink()


def _fsync_path(path: Path, directory: bool = False) -> None:
    flags = os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0)
    try:
        fd = os.open(path, flags)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems cannot fsync a directory; the rename still is atomic
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike) -> Iterator[Path]:
    """Write a file atomically.

    Parameters
    ----------
    path : path-like
        Target file. Its directory must exist.

    Yields
    ------
    temp : Path
        Where to write (:func:`temp_path_for`). Any previous temp of this process is
        removed first, as are temps left by processes that no longer exist.

    Notes
    -----
    On success the temp is flushed to disk and ``os.replace``-d onto ``path``, so a
    reader sees the old file or the complete new one, never a partial one. On any
    exception (``KeyboardInterrupt`` included) the temp is deleted and ``path`` is left
    as it was.

    Examples
    --------
    >>> with atomic_output("table.parquet") as tmp:  # doctest: +SKIP
    ...     write_something(tmp)
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise FileNotFoundError(f"directory {str(path.parent)!r} of {str(path)!r} does not exist")
    tmp = temp_path_for(path)
    _remove_stale_temps(path)
    with contextlib.suppress(FileNotFoundError):
        tmp.unlink()
    try:
        yield tmp
        if not tmp.exists():
            raise FileNotFoundError(f"nothing was written to the temporary file {str(tmp)!r}")
        _fsync_path(tmp)
        tmp.replace(path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    _fsync_path(path.parent, directory=True)
