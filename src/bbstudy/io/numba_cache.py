"""numba's cache files checked before numba reads them: a damaged entry (a garbage or cut
``.nbi`` index, a cut ``.nbc`` kernel) is removed, so its kernel compiles again instead of
failing every run that loads it with numba's ``UnpicklingError``."""

from __future__ import annotations

import contextlib
import io
import os
import pickletools
import sys
from pathlib import Path

__all__ = ["discard_damaged_entries"]

#: numba's files and how many pickles each holds back to back: an index (its format's
#: version, then the stamp and overloads), a kernel (numba.core.caching.IndexDataCacheFile)
_PICKLES = {".nbi": 2, ".nbc": 1}


def _complete(data: bytes, count: int) -> bool:
    """Whether ``data`` is ``count`` whole pickles and nothing more (their opcodes walked,
    no object built: nothing in the file runs)."""
    stream = io.BytesIO(data)
    try:
        for _ in range(count):
            for _opcode in pickletools.genops(stream):
                pass
    except Exception:  # noqa: BLE001 - any failure to walk them is damage
        return False
    return stream.read(1) == b""


def discard_damaged_entries(folder: str | os.PathLike, say: bool = True) -> list[Path]:
    """Remove the damaged entries of numba's cache ``folder``: an index that is not whole
    (and with it its kernels, which it names) and a kernel that is not whole. Says so in
    one line on stderr when ``say`` and any was found.

    Returns
    -------
    removed : list of Path
        The files removed, sorted.
    """
    removed = []
    for path in sorted(Path(folder).rglob("*.nb[ic]")):
        try:
            data = path.read_bytes()
        except OSError:
            continue  # gone meanwhile (another job's cleanup), or unreadable: numba will say
        if _complete(data, _PICKLES[path.suffix]):
            continue
        doomed = [path]
        if path.suffix == ".nbi":  # its kernels: <stem>.<n>.nbc beside it
            doomed += sorted(path.parent.glob(f"{path.stem}.*.nbc"))
        for file in doomed:
            with contextlib.suppress(FileNotFoundError):
                file.unlink()
                removed.append(file)
    if removed and say:
        sys.stderr.write(
            f"bbstudy: numba's cache {folder} held {len(removed)} damaged file(s); removed, "
            "their kernels compile again\n"
        )
    return sorted(set(removed))
