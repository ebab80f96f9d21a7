"""YAML as hostile input: size, encoding, depth, aliases, duplicate and long keys bounded.

A configuration is small and flat-ish; anything far outside that is a mistake or an
attack (an alias bomb expands 442 bytes into gigabytes, 20 000 nested lists overflow
the stack), and each gets a one-line :class:`ConfigError` before it costs anything.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import yaml

from bbstudy.config.errors import ConfigError

__all__ = ["MAX_BYTES", "MAX_DEPTH", "MAX_KEY_LENGTH", "MAX_STRING_LENGTH", "load_yaml_file", "load_yaml_text"]

#: Largest config file read [bytes]; ``config.yaml`` is about 10 kB.
MAX_BYTES = 1 << 20
#: Deepest nesting of mappings and lists; the schema's deepest key is 5 levels down.
MAX_DEPTH = 32
#: Longest mapping key [characters]; the longest in the schema has 25.
MAX_KEY_LENGTH = 64
#: Longest string value [characters] (the run name has its own, shorter limit).
MAX_STRING_LENGTH = 1024


class _BoundedLoader(yaml.SafeLoader):
    """SafeLoader that refuses aliases and duplicate or long keys, and bounds depth."""

    source = "<string>"

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            mark = self.peek_event().start_mark
            # Refused outright: a config has no need of them, and expansion is the bomb.
            raise _Refused(_where(self, mark), "uses a YAML alias (*name); write the value out instead")
        self._depth = getattr(self, "_depth", 0) + 1
        try:
            if self._depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise _Refused(_where(self, mark), f"nests deeper than {MAX_DEPTH} levels")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        seen: dict[Any, Any] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if isinstance(key, str) and len(key) > MAX_KEY_LENGTH:
                raise _Refused(
                    _where(self, key_node.start_mark),
                    f"has a key of {len(key)} characters; keys have at most {MAX_KEY_LENGTH}",
                )
            if key in seen:
                raise _Refused(
                    _where(self, key_node.start_mark),
                    f"repeats the key {key!r} (first at line {seen[key].line + 1}); give each key once",
                )
            seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_str(self, node):
        value = super().construct_yaml_str(node)
        if len(value) > MAX_STRING_LENGTH:
            raise _Refused(
                _where(self, node.start_mark),
                f"has a string of {len(value)} characters; strings have at most {MAX_STRING_LENGTH}",
            )
        return value


_BoundedLoader.add_constructor("tag:yaml.org,2002:str", _BoundedLoader.construct_yaml_str)


class _Refused(Exception):
    def __init__(self, where: str, problem: str):
        super().__init__(f"{problem} ({where})" if where else problem)


def _where(loader: _BoundedLoader, mark: Any) -> str:
    return f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""


def load_yaml_text(text: str, key: str, value: Any) -> Any:
    """Parse YAML text with the bounds above.

    Parameters
    ----------
    text : str
        The YAML document.
    key, value : str, object
        What a :class:`ConfigError` names: ``("config", path)`` for a file,
        ``("ball.mass", "1e308")`` for a command-line value.

    Returns
    -------
    data : object
        The parsed value (``None`` for an empty document).

    Raises
    ------
    ConfigError
        Invalid YAML, an alias, nesting deeper than :data:`MAX_DEPTH`, a repeated key, a
        key longer than :data:`MAX_KEY_LENGTH` or a string longer than
        :data:`MAX_STRING_LENGTH`.
    """
    loader = None
    try:
        loader = _BoundedLoader(text)  # the reader refuses control characters here
        return loader.get_single_data()
    except _Refused as exc:
        raise ConfigError(key, value, f"is not allowed: it {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise ConfigError(key, value, f"is not valid YAML{at}") from None
    except RecursionError:  # deep flow nesting fails in the scanner before compose_node
        raise ConfigError(key, value, f"is not allowed: it nests deeper than {MAX_DEPTH} levels") from None
    finally:
        if loader is not None:
            loader.dispose()


def load_yaml_file(path: str | os.PathLike) -> Any:
    """Read and parse a YAML file with the bounds above.

    Raises
    ------
    ConfigError
        Missing, a directory, unreadable, larger than :data:`MAX_BYTES`, not UTF-8
        text, or any problem of :func:`load_yaml_text`; the value named is the path.
    """
    path = Path(path)
    name = str(path)
    try:
        with path.open("rb") as fh:
            data = fh.read(MAX_BYTES + 1)
    except FileNotFoundError:
        raise ConfigError("config", name, "no such file") from None
    except IsADirectoryError:
        raise ConfigError("config", name, "is a directory, not a YAML file") from None
    except PermissionError:
        raise ConfigError("config", name, "cannot be read (permission denied)") from None
    except OSError as exc:
        raise ConfigError("config", name, f"cannot be read ({exc.strerror or exc})") from None
    if len(data) > MAX_BYTES:
        raise ConfigError("config", name, f"is larger than {MAX_BYTES // 1024} KiB; a config is a few kB of YAML")
    if b"\x00" in data:
        raise ConfigError("config", name, "is a binary file, not YAML text")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError("config", name, f"is not UTF-8 text (byte {exc.start})") from None
    return load_yaml_text(text, "config", name)
