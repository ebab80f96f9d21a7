"""The configuration's error: one line naming the dotted key, the value and what is allowed."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any


class _Missing:
    """Sentinel for a required key that is absent (prints as ``<missing>``)."""

    def __repr__(self) -> str:
        return "<missing>"


#: Value reported for a required key that is absent.
MISSING = _Missing()


class ConfigError(Exception):
    """A configuration value that is not allowed.

    Parameters
    ----------
    key : str
        Dotted key (``ball.mass``, ``fig3.starts.0.phase``) or command-line option.
    value : object
        The offending value (:data:`MISSING` when a required key is absent).
    allowed : str
        What is allowed instead, e.g. ``must be > 0 (ball mass m_b [kg])``.
    source : str, optional
        Where the value came from (a config file, ``--config``).

    Notes
    -----
    ``str(error)`` is one line: ``config error: <key> = <value!r>: <allowed>``, or
    ``config error in <source>: ...`` when the source (a file, ``--config``) is known.
    Keys and values are cut to a readable length.
    """

    def __init__(self, key: str, value: Any, allowed: str, source: str | None = None):
        key = " ".join(str(key).split())
        # A key is echoed, never trusted: a 100 000-character one is cut like a value.
        self.key = key if len(key) <= 120 else key[:117] + "..."
        self.value = value
        self.allowed = " ".join(str(allowed).split())  # one line, whatever the source
        self.source = None if source is None else " ".join(str(source).split())[:200]
        super().__init__(self.detail())

    def detail(self) -> str:
        """The message without its ``config error:`` prefix: ``key = value: allowed``."""
        return f"{self.key} = {_one_line_repr(self.value)}: {self.allowed}"

    def __str__(self) -> str:
        where = f" in {self.source}" if self.source else ""
        return f"config error{where}: {self.detail()}"


def _one_line_repr(value: Any) -> str:
    # repr of a str never has a raw newline; of a nested dict neither: keep it short.
    text = repr(value)
    return text if len(text) <= 100 else text[:97] + "..."


def _allowed_keys(node: Mapping, where: str) -> str:
    keys = ", ".join(sorted(map(str, node))) or "(none)"
    return f"unknown key; allowed keys at {where}: {keys}"
