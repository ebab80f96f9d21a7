"""What to do after an ``OSError`` on a path: the one list of the errors that a user's
choice of path causes, and the hint each gets (the CLI's and a job's one line)."""

from __future__ import annotations

import errno

__all__ = ["PATH_ERRORS", "os_error_hint"]

#: errors the path a user gave (or its folder) causes: bad input, not a fault of the machine
PATH_ERRORS = frozenset({errno.EISDIR, errno.ENOTDIR, errno.EROFS, errno.EACCES, errno.EPERM})

_HINTS = {
    errno.EISDIR: "a folder stands where a file is written: remove or rename it, or give another path",
    errno.ENOTDIR: "a file stands where a folder is needed: remove or rename it, or give another path",
    errno.EROFS: "it cannot be written here: give a writable path, or make it writable",
    errno.EACCES: "it cannot be written here: give a writable path, or make it writable",
    errno.EPERM: "it cannot be written here: give a writable path, or make it writable",
    errno.ENOSPC: "the outputs written before are intact: free space there and rerun",
    errno.EDQUOT: "the outputs written before are intact: free space there and rerun",
}


def os_error_hint(exc: OSError) -> str | None:
    """What to do after ``exc`` (None: nothing this package can say); a full device is
    recognised by pyarrow's words too, which carry no errno."""
    if exc.errno in _HINTS:
        return _HINTS[exc.errno]
    if "No space left on device" in str(exc):
        return _HINTS[errno.ENOSPC]
    return None
