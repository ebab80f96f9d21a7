"""The repository's files copied into a scratch folder, for tests that run it elsewhere."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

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
