"""Atomic file output: a file appears at its path complete, or not at all."""

from __future__ import annotations

import contextlib
import errno
import os
import re
import threading
from collections.abc import Iterator
from pathlib import Path

__all__ = ["atomic_output", "temp_path_for"]

# The temps this process is writing now (absolute path -> target). A writer called on one
# of them (``write_table(df, tmp)`` inside ``atomic_outputs``) writes it directly: the
# outer atomic_output renames it, and no second, doubly wrapped temp is made.
_ACTIVE: dict[str, str] = {}
_ACTIVE_LOCK = threading.Lock()
# set on an OSError by the first atomic_output it passes through (the innermost)
_SEEN = "_bbstudy_atomic_seen"


def _key(path: Path) -> str:
    return str(path.absolute())


def _name_the_target(exc: BaseException, temps: tuple[str, ...], target: str, unambiguous: bool) -> None:
    """Make an ``OSError`` raised while writing name the target the user asked for: when it
    names one of ``temps``, or no file at all and this is the innermost atomic_output it
    passes through and the write is ``unambiguous`` (one file being written)."""
    if not isinstance(exc, OSError) or exc.errno is None:  # OSError("text"): a filename would hide the text
        return
    first = not getattr(exc, _SEEN, False)
    with contextlib.suppress(AttributeError, TypeError):
        setattr(exc, _SEEN, True)
    names_a_temp = exc.filename is not None and os.fspath(exc.filename) in temps
    if names_a_temp or (exc.filename is None and first and unambiguous):
        exc.filename = target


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


def _stale_pattern(path: Path) -> re.Pattern[str]:
    # ``.<name>.tmp-<pid>`` and any deeper wrapping ``..<name>.tmp-<pid>.tmp-<pid2>`` (a
    # writer that made its own temp inside a temp, as before the _ACTIVE check): one
    # leading dot per ``.tmp-<pid>`` suffix.
    return re.compile(r"(\.+)" + re.escape(path.name) + r"((?:\.tmp-\d+)+)")


def _remove_stale_temps(path: Path) -> None:
    # An interrupted run (SIGKILL, power loss) cannot clean up after itself; the next
    # writer of the same target removes temps whose processes are all gone. A temp of a
    # live process is left alone: it may be writing the same target right now. This
    # process's own are not live temps (it is not writing the target: it is about to).
    pattern = _stale_pattern(path)
    try:
        entries = list(path.parent.iterdir())
    except OSError:
        return
    me = os.getpid()
    for entry in entries:
        m = pattern.fullmatch(entry.name)
        if not m or _key(entry) in _ACTIVE:  # being written by this process
            continue
        pids = [int(p) for p in m[2].split(".tmp-")[1:]]
        if len(pids) != len(m[1]) or any(pid != me and _pid_alive(pid) for pid in pids):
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
    as it was; an ``OSError`` that names the temp is made to name ``path`` (one that names
    no file too, when it cannot have come from another file being written).

    Called on the temp of an enclosing ``atomic_output`` of this process (a writer such
    as :func:`bbstudy.io.tables.write_table` given the temp that
    :func:`bbstudy.stages.common.atomic_outputs` yields), it yields that path itself:
    the enclosing one renames it, so temps are never nested (``..x.tmp-1.tmp-1``).

    Examples
    --------
    >>> with atomic_output("table.parquet") as tmp:  # doctest: +SKIP
    ...     write_something(tmp)
    """
    path = Path(path)
    key = _key(path)
    with _ACTIVE_LOCK:
        outer_target = _ACTIVE.get(key)
    if outer_target is not None:  # already the temp of an enclosing atomic_output: it renames the file
        try:
            yield path
        except BaseException as exc:
            _name_the_target(exc, (str(path), key), outer_target, unambiguous=True)
            raise
        return
    if not path.parent.is_dir():
        raise FileNotFoundError(
            errno.ENOENT, "No such file or directory (the directory to write into)", str(path.parent)
        )
    tmp = temp_path_for(path)
    _remove_stale_temps(path)
    with contextlib.suppress(FileNotFoundError):
        tmp.unlink()
    tmp_key = _key(tmp)
    with _ACTIVE_LOCK:
        _ACTIVE[tmp_key] = str(path)
    try:
        yield tmp
        if not tmp.exists():
            raise FileNotFoundError(f"nothing was written to the temporary file {str(tmp)!r}")
        _fsync_path(tmp)
        tmp.replace(path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        with _ACTIVE_LOCK:
            alone = list(_ACTIVE) == [tmp_key]
        _name_the_target(exc, (str(tmp), tmp_key), str(path), unambiguous=alone)
        raise
    finally:
        with _ACTIVE_LOCK:
            _ACTIVE.pop(tmp_key, None)
    _fsync_path(path.parent, directory=True)
