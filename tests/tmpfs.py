"""A small tmpfs the tests mount (as root, as the tests and CI here run) for a full or a
read-only file system, unmounted on every exit path."""

from __future__ import annotations

import contextlib
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest


@contextlib.contextmanager
def mounted_tmpfs(folder: Path, options: str) -> Iterator[Path]:
    """``folder`` (created) as a tmpfs with mount ``options`` (``size=256k``, ``ro,...``);
    a skip naming why where this machine cannot mount one."""
    folder.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)], capture_output=True, check=False
    )
    if done.returncode != 0:
        pytest.skip(f"this machine cannot mount a tmpfs here: {done.stderr.decode().strip()}")
    try:
        yield folder
    finally:  # lazily: a writer that failed may still hold a file open there
        subprocess.run(["umount", "--lazy", str(folder)], check=False)
