"""Provenance metadata written into every output file.

Each Parquet table and MCAP log carries the resolved configuration, its hash, the
package version, the git commit, the versions of Python and of every runtime dependency
of the package (with their compiled companions: :data:`VERSIONED_PACKAGES`) and the
sha256 of ``requirements.lock`` (when the package runs from its checkout), as a flat
``str -> str`` map under the ``bbstudy.`` prefix. There is deliberately no timestamp:
the same configuration and code give the same bytes, so outputs can be compared by
checksum. Passwords inside URLs (an Optuna storage such as
``postgresql://user:secret@host/db``) are masked in everything written.
"""

from __future__ import annotations

import functools
import hashlib
import json
import platform
import re
import subprocess
import tomllib
from collections.abc import Mapping
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any

from bbstudy import __version__
from bbstudy.config import canonical_json, config_hash

__all__ = [
    "COMPANIONS",
    "LOCK_FILE",
    "PREFIX",
    "VERSIONED_PACKAGES",
    "checkout_root",
    "decode_provenance",
    "git_info",
    "lock_hash",
    "mask_url_password",
    "package_versions",
    "provenance_metadata",
]

#: Prefix of every provenance key.
PREFIX = "bbstudy."

#: Packages the dependencies compute with that are not themselves requirements of
#: bbstudy: numba compiles with llvmlite, scikit-learn (fANOVA) runs on joblib and
#: threadpoolctl, sympy on mpmath, optuna's RDB storage on SQLAlchemy.
COMPANIONS = {
    "numba": ("llvmlite",),
    "scikit-learn": ("joblib", "threadpoolctl"),
    "sympy": ("mpmath",),
    "optuna": ("sqlalchemy",),
}

#: The pinned environment beside the package in its checkout (the lock of ``make``).
LOCK_FILE = "requirements.lock"


def _normalise(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()  # PEP 503


def _src_checkout_root() -> Path | None:
    # <root>/src/bbstudy/io/provenance.py; an installed package may sit less deep.
    parents = Path(__file__).resolve().parents
    return parents[3] if len(parents) > 3 else None


_REPO_ROOT = _src_checkout_root()


def _runtime_requirements() -> tuple[str, ...]:
    """Names of bbstudy's runtime dependencies (no extras) and their companions, sorted."""
    try:
        lines = importlib_metadata.requires("bbstudy") or []
    except importlib_metadata.PackageNotFoundError:  # run from a source tree without installing
        lines = []
        try:
            if _REPO_ROOT is not None:
                with (_REPO_ROOT / "pyproject.toml").open("rb") as fh:
                    lines = tomllib.load(fh)["project"]["dependencies"]
        except (OSError, KeyError, tomllib.TOMLDecodeError):
            lines = []
    names: set[str] = set()
    for line in lines:
        requirement, _, marker = line.partition(";")
        if "extra" in marker:
            continue
        match = re.match(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)", requirement)
        if match:
            name = _normalise(match[1])
            names.update((name, *COMPANIONS.get(name, ())))
    return tuple(sorted(names))


#: Distributions whose versions are recorded (besides Python itself): every runtime
#: requirement of bbstudy (its metadata, extras left out) and their :data:`COMPANIONS`.
#: A fixed list, not the modules a process happens to have imported, so two runs of the
#: same command record the same versions.
VERSIONED_PACKAGES = _runtime_requirements()

# scheme://user:password@host — userinfo cannot contain / ? # @ (RFC 3986), so the
# password ends at the first of those; a port ("host:8080/") has no "@" and is kept.
_URL_PASSWORD_RE = re.compile(r"(?P<head>[A-Za-z][A-Za-z0-9+.\-]*://[^\s/?#@:]*:)(?P<password>[^\s/?#@]+)(?P<at>@)")


def mask_url_password(text: str) -> str:
    """Replace the password of every ``scheme://user:password@host`` in a string.

    Parameters
    ----------
    text : str
        Any string.

    Returns
    -------
    masked : str
        ``text`` with each such password replaced by ``***``; everything else intact.

    Examples
    --------
    >>> mask_url_password("postgresql://optuna:s3cret@db:5432/study")
    'postgresql://optuna:***@db:5432/study'
    """
    return _URL_PASSWORD_RE.sub(lambda m: f"{m['head']}***{m['at']}", text)


def _mask_tree(value: Any) -> Any:
    # Mask before encoding: JSON may escape characters, so a password inside an
    # encoded string need not match the pattern any more.
    if isinstance(value, str):
        return mask_url_password(value)
    if isinstance(value, Mapping):
        return {_mask_tree(k) if isinstance(k, str) else k: _mask_tree(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_mask_tree(v) for v in value]
    return value


def _run_git(*args: str) -> str | None:
    if _REPO_ROOT is None or not _REPO_ROOT.is_dir():
        return None
    try:
        done = subprocess.run(
            ["git", "-C", str(_REPO_ROOT), *args],
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


@functools.lru_cache(maxsize=1)
def checkout_root() -> Path | None:
    """The root of the git checkout the package runs from, or None (e.g. installed from a wheel).

    Only the package's own checkout counts (``src/bbstudy`` under the top level), not
    some repository that happens to contain the site-packages directory.
    """
    top = _run_git("rev-parse", "--show-toplevel")
    if top is None or Path(top).resolve() != _REPO_ROOT:
        return None
    return _REPO_ROOT


@functools.lru_cache(maxsize=1)
def git_info() -> tuple[str, str]:
    """Commit and dirtiness of the checkout the package runs from.

    Returns
    -------
    (commit, dirty) : tuple of str
        ``git rev-parse HEAD`` and ``"true"``/``"false"`` (uncommitted changes to
        tracked or untracked, not ignored, files); ``("none", "none")`` when the
        package is not in a git checkout (e.g. installed from a wheel).

    Notes
    -----
    Cached for the process: the code that runs does not change while it runs, and two
    files written by one process must not differ because someone edited the tree
    between them.
    """
    if checkout_root() is None:
        return "none", "none"
    commit = _run_git("rev-parse", "HEAD")
    status = _run_git("status", "--porcelain")
    if commit is None:  # a repository without commits yet
        return "none", "none"
    dirty = "none" if status is None else ("true" if status else "false")
    return commit, dirty


@functools.lru_cache(maxsize=1)
def lock_hash() -> str:
    """sha256 (hex) of ``requirements.lock`` at the root of the package's checkout.

    Returns
    -------
    digest : str
        ``"none"`` when the package does not run from its checkout (an installed package
        has no lock) or the checkout has no lock file. Cached for the process, like
        :func:`git_info`.
    """
    root = checkout_root()
    if root is None:
        return "none"
    try:
        return hashlib.sha256((root / LOCK_FILE).read_bytes()).hexdigest()
    except OSError:
        return "none"


@functools.lru_cache(maxsize=1)
def package_versions() -> dict[str, str]:
    """Versions of Python and of :data:`VERSIONED_PACKAGES`.

    Returns
    -------
    versions : dict of str to str
        ``{"python": "3.11.9", "numpy": "2.1.0", "scikit-learn": "1.5.0", ...}`` (PEP 503
        names); ``"none"`` for a package that is not installed.
    """
    versions = {"python": platform.python_version()}
    for name in VERSIONED_PACKAGES:
        try:
            versions[name] = importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:
            versions[name] = "none"
    return versions


def provenance_metadata(
    cfg: Mapping, seed: int | None = None, extra: Mapping[str, Any] | None = None
) -> dict[str, str]:
    """Provenance of an output file as a flat string map.

    Parameters
    ----------
    cfg : mapping
        The resolved configuration.
    seed : int, optional
        The seed the stage that writes the file drew its random numbers from;
        ``None`` (recorded as ``"none"``) for a stage that draws none.
    extra : mapping, optional
        More entries (command, model, engine, ...), stored as ``bbstudy.<key>``; values
        that are not strings are JSON-encoded (canonical form). They cannot replace
        the standard keys.

    Returns
    -------
    metadata : dict of str to str
        Keys ``bbstudy.config`` (canonical JSON of ``cfg``), ``bbstudy.config_hash``
        (:func:`bbstudy.config.config_hash` of ``cfg``), ``bbstudy.version``,
        ``bbstudy.git_commit``, ``bbstudy.git_dirty``, ``bbstudy.lock_sha256``
        (:func:`lock_hash`), ``bbstudy.seed``, ``bbstudy.versions`` (JSON,
        :func:`package_versions`) and the extras, in sorted key order. No timestamp.
        URL passwords are masked everywhere (the hash is of the unmasked config, so it
        still tells two configurations apart).
    """
    commit, dirty = git_info()
    meta = {
        "config": canonical_json(_mask_tree(cfg)),
        "config_hash": config_hash(cfg),
        "version": __version__,
        "git_commit": commit,
        "git_dirty": dirty,
        "lock_sha256": lock_hash(),
        "seed": "none" if seed is None else str(int(seed)),
        "versions": canonical_json(package_versions()),
    }
    for raw_key, raw_value in (extra or {}).items():
        key = str(raw_key).removeprefix(PREFIX)
        if key in meta:
            raise ValueError(f"extra provenance key {key!r} would replace a standard key")
        value = _mask_tree(raw_value)
        meta[key] = value if isinstance(value, str) else canonical_json(value)
    return {mask_url_password(PREFIX + k): mask_url_password(meta[k]) for k in sorted(meta)}


def decode_provenance(metadata: Mapping[Any, Any]) -> dict[str, Any]:
    """Read provenance back from a file's metadata.

    Parameters
    ----------
    metadata : mapping
        Keys and values as ``str`` or ``bytes`` (Parquet schema metadata is bytes);
        keys without the ``bbstudy.`` prefix are ignored.

    Returns
    -------
    provenance : dict
        Same keys; ``bbstudy.config`` and ``bbstudy.versions`` JSON-decoded, every
        other value the stored string.
    """
    out: dict[str, Any] = {}
    for raw_key, raw_value in metadata.items():
        key = raw_key.decode("utf-8") if isinstance(raw_key, bytes) else str(raw_key)
        if not key.startswith(PREFIX):
            continue
        text = raw_value.decode("utf-8") if isinstance(raw_value, bytes) else str(raw_value)
        out[key] = json.loads(text) if key in (PREFIX + "config", PREFIX + "versions") else text
    return dict(sorted(out.items()))
