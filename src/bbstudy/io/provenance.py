"""Provenance metadata written into every output file.

Each Parquet table and MCAP log carries the resolved configuration, its hash, the
package version, the git commit, the versions of Python and of every runtime dependency
of the package (with their compiled companions: :data:`VERSIONED_PACKAGES`) and the
sha256 of the runtime lock ``requirements/runtime.txt`` (when the package runs from its checkout), as a flat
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
from collections.abc import Iterator, Mapping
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
    "register_secret",
    "register_url_secrets",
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
LOCK_FILE = "requirements/runtime.txt"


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

#: what a masked secret is replaced by
MASK = "***"
#: secrets shorter than this are masked inside URLs only, never as bare text (masking
#: every "pw" or "1" of a text would garble it and protect nothing)
MIN_SECRET_LENGTH = 4
#: the environment variable libpq (psycopg2) reads a password from
PASSWORD_ENV = "PGPASSWORD"

_SCHEME_RE = re.compile(r"(?<![A-Za-z0-9+.\-])[A-Za-z][A-Za-z0-9+.\-]*://")
# a URL ends at white space or a quote around it (a password with either is still
# masked by value once seen: register_secret)
_URL_END_RE = re.compile(r"[\s'\"<>`]")
# the user, up to the first ":" (it may hold an unescaped "@", as Azure's "user@server")
_USER_RE = re.compile(r"[^/?#:]*:")
# what follows the "@" that ends the userinfo: a host[:port] without another "@", then a
# path, a query, a fragment or the end
_HOST_RE = re.compile(r"[^/?#@]*(?:[/?#]|$)")
# "host:8080/path?mail=a@b" has no password: a port, then a path or a query
_PORT_RE = re.compile(r"\d+[/?#]")
# password=... in a URL query (?password=, &sslpassword=) or a libpq key=value string
_PASSWORD_PARAM_RE = re.compile(
    r"(?i)(?P<key>(?<![A-Za-z0-9_])(?:ssl)?password\s*=\s*)(?P<value>'[^']*'|\"[^\"]*\"|[^\s&#;'\"]+)"
)

_SECRETS: set[str] = set()


def register_secret(secret: str | None) -> None:
    """Mask ``secret`` as bare text too, from now on, in every :func:`mask_url_password`.

    For a password that a library may echo out of its URL (a host name that took part of
    it, a decoded form); secrets shorter than :data:`MIN_SECRET_LENGTH` are ignored.
    """
    if secret and len(secret) >= MIN_SECRET_LENGTH:
        _SECRETS.add(str(secret))


def _secret_forms(secret: str) -> set[str]:
    """A secret as it may appear in a text: as is, percent-decoded or -encoded, escaped
    inside a JSON or Python string literal."""
    from urllib.parse import quote, unquote

    forms = {secret, unquote(secret), quote(secret, safe=""), quote(secret, safe="/"), json.dumps(secret)[1:-1]}
    forms.add(repr(secret)[1:-1])
    return {f for f in forms if len(f) >= MIN_SECRET_LENGTH}


def _url_passwords(text: str) -> Iterator[tuple[int, int]]:
    """(start, end) of the password of every ``scheme://user:password@host...`` in ``text``."""
    done = 0
    for match in _SCHEME_RE.finditer(text):
        start = match.end()
        if start < done:
            continue
        end_match = _URL_END_RE.search(text, start)
        url = text[start : end_match.start() if end_match else len(text)]
        user = _USER_RE.match(url)
        if user is None:
            continue
        at = url.find("@", user.end())
        while at != -1 and not _HOST_RE.match(url, at + 1):
            at = url.find("@", at + 1)  # an "@" inside the password: the userinfo ends at a later one
        password = url[user.end() : at] if at != -1 else ""
        if not password or _PORT_RE.match(password):
            continue
        done = start + at
        yield start + user.end(), done


def _mask_urls(text: str) -> str:
    out, done = [], 0
    for start, end in _url_passwords(text):
        out.append(text[done:start])
        out.append(MASK)
        done = end
    out.append(text[done:])
    return "".join(out)


def _mask_params(text: str) -> str:
    return _PASSWORD_PARAM_RE.sub(lambda m: f"{m['key']}{MASK}", text)


def register_url_secrets(url: str) -> None:
    """:func:`register_secret` every password of a URL (of its userinfo and its query),
    as written and percent-decoded, and the pieces of one holding ``@`` or ``/`` that
    another URL parser may take for a host or a path (SQLAlchemy's password ends at the
    first ``@``, libpq's at the first ``@`` or ``/``)."""
    from urllib.parse import unquote

    passwords = [url[start:end] for start, end in _url_passwords(url)]
    passwords += [m["value"].strip("'\"") for m in _PASSWORD_PARAM_RE.finditer(url)]
    for password in passwords:
        for secret in {password, unquote(password), *re.split(r"[@/]", password)}:
            register_secret(secret)


def _mask_literals(text: str) -> str:
    import os

    secrets = set(_SECRETS)
    env = os.environ.get(PASSWORD_ENV)
    if env and len(env) >= MIN_SECRET_LENGTH:
        secrets.add(env)
    forms = {f for s in secrets for f in _secret_forms(s) if f in text}
    for form in sorted(forms, key=len, reverse=True):
        text = text.replace(form, MASK)
    return text


def _mask_text(text: str) -> str:
    return _mask_literals(_mask_params(_mask_urls(text)))


def _mask_json_strings(value: Any) -> Any:
    if isinstance(value, str):
        return _mask_text(value)
    if isinstance(value, dict):
        return {_mask_text(k): _mask_json_strings(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_mask_json_strings(v) for v in value]
    return value


def mask_url_password(text: str) -> str:
    """Mask every password in a string: of URLs, of query parameters, and known secrets.

    Masked (replaced by ``***``):

    * the password of every ``scheme://user:password@host...``, also when it holds an
      unescaped ``/``, ``?``, ``#`` or ``@`` (the userinfo ends at the first ``@``
      followed by a host), percent-escaped or not, whatever the scheme
      (``postgresql+psycopg2://``);
    * the value of every ``password=`` and ``sslpassword=`` (a URL's query, a libpq
      ``key=value`` string);
    * as bare text, anywhere: each secret registered (:func:`register_secret`,
      :func:`register_url_secrets`: a storage URL's passwords, which a library may echo
      in parts) in its plain, percent-decoded, percent-encoded and string-escaped forms,
      and the value of ``$PGPASSWORD`` (which libpq reads), as it is when called; but not
      a secret shorter than :data:`MIN_SECRET_LENGTH`.

    A text that was JSON stays JSON: if masking a bare secret would break it, the
    secret is masked in its strings only.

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
    >>> mask_url_password("postgresql://optuna@db/study?password=s3cret&sslmode=require")
    'postgresql://optuna@db/study?password=***&sslmode=require'
    """
    masked = _mask_text(text)
    if masked != text and text and text[0] in '{["':
        try:
            value = json.loads(text)
        except ValueError:
            return masked
        try:
            json.loads(masked)
        except ValueError:  # a bare secret inside a number or between strings
            return canonical_json(_mask_json_strings(value))
    return masked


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
    """sha256 (hex) of the runtime lock ``requirements/runtime.txt`` at the root of the package's checkout.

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
