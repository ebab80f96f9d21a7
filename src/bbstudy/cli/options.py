"""What every ``bbstudy`` command shares: the one-line error, the argument parser that
produces it, the argument types and the config options.

Every problem with the command line is a :class:`UsageError` (a
:class:`~bbstudy.config.ConfigError`: key, value, what is allowed), reported by
:func:`report` as one line ``bbstudy: error: <key> = <value>: <what is allowed>``.
Argument types and choices are checked by argparse itself, through the ``type=``
callables below: each raises :class:`BadValue` (the value and what is allowed), which
:class:`Parser` turns into a :class:`UsageError` named after the argument -- no
message of argparse's is parsed for them.
"""

from __future__ import annotations

import argparse
import copy
import math
import os
import re
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

from bbstudy.config import (
    DEFAULT_CONFIG_PATH,
    MISSING,
    ConfigError,
    apply_overrides,
    load_config,
    load_schema,
    validate_config,
)
from bbstudy.config.readings import apply_reading
from bbstudy.io import progress
from bbstudy.io.paths import user_cache_dir
from bbstudy.io.provenance import mask_url_password

__all__ = [
    "PROG",
    "BadValue",
    "Command",
    "Parser",
    "UsageError",
    "add_cache_option",
    "add_config_options",
    "cache_dir",
    "choice",
    "distinct_outputs",
    "existing_file",
    "integer",
    "output_file",
    "parse_releases",
    "parse_starts",
    "path_name",
    "positive_number",
    "printable",
    "reading_name",
    "report",
    "resolve_config",
    "run_name",
    "schema_maximum",
    "shorten",
]

PROG = "bbstudy"
START_FIELDS = ("amplitude", "phase", "ball_velocity")
#: longest key or path in an error line (``allowed``: twice that; values: ConfigError cuts
#: their repr), and longest error line
PART_LIMIT = 200
LINE_LIMIT = 1000

# characters a terminal acts on or that break a line: C0 and C1 controls, DEL, zero-width
# and bidirectional formatting marks, line and paragraph separators, the BOM
_UNPRINTABLE = re.compile("[\x00-\x1f\x7f-\x9f\u200b-\u200f\u2028-\u202e\u2060-\u2069\ufeff]")
_NAMED_ESCAPES = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


class UsageError(ConfigError):
    """Bad command-line input: the same three parts as a :class:`ConfigError`."""


@dataclass(frozen=True)
class Command:
    """A subcommand: its name, one-line help, arguments and body (``run(args) -> exit code``)."""

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


def printable(text: str) -> str:
    """``text`` with every character a terminal would act on escaped (``\\n``, ``\\x1b``,
    ``\\u202e``): what any printed text read from a file or the command line goes through."""

    def escape(m: re.Match[str]) -> str:
        ch = m[0]
        return _NAMED_ESCAPES.get(ch) or (f"\\x{ord(ch):02x}" if ord(ch) < 0x100 else f"\\u{ord(ch):04x}")

    return _UNPRINTABLE.sub(escape, text)


def shorten(text: str, limit: int = PART_LIMIT) -> str:
    """``text`` cut to ``limit`` characters (the cut marked ``...``)."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


def report(error: ConfigError) -> None:
    """Print ``error`` as the one line on stderr: key and what is allowed cut (to
    :data:`PART_LIMIT` and twice that), the value's repr as :class:`ConfigError` cuts it,
    the line to :data:`LINE_LIMIT`; a storage URL's password masked (in the value before it
    is cut, and in the line), control characters escaped (:func:`printable`)."""
    value = mask_url_password(error.value) if isinstance(error.value, str) else error.value
    detail = ConfigError(shorten(error.key), value, shorten(error.allowed, 2 * PART_LIMIT)).detail()
    line = shorten(printable(mask_url_password(f"{PROG}: error: {detail}")), LINE_LIMIT)
    print(line, file=sys.stderr)


# ------------------------------------------------------------------------- parser


class BadValue(argparse.ArgumentTypeError):
    """What an argument type raises: the value (as given, or as parsed) and what is allowed."""

    def __init__(self, value: Any, allowed: str):
        super().__init__(allowed)
        self.value = value
        self.allowed = allowed


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose every error is a :class:`UsageError` (raised, not printed:
    :func:`bbstudy.cli.main` reports it and exits 2).

    A bad value comes from a ``type=`` callable as :class:`BadValue`; argparse wraps it
    in an ``ArgumentError`` naming the argument (``exit_on_error=False`` lets that
    through), from which the error takes key, value and allowed. An unknown command is
    the one choice argparse checks by itself; :attr:`commands` names the allowed ones.
    """

    def __init__(self, *args: Any, **kwargs: Any):
        kwargs.setdefault("allow_abbrev", False)
        kwargs["exit_on_error"] = False  # a caller's own exit_on_error would be given twice
        super().__init__(*args, **kwargs)
        self.commands: tuple[str, ...] = ()
        self._argv: list[str] = []

    def parse_known_args(self, args: Sequence[str] | None = None, namespace: Any = None) -> Any:
        self._argv = list(sys.argv[1:] if args is None else args)
        try:
            return super().parse_known_args(self._attach_dash_values(self._argv), namespace)
        except argparse.ArgumentError as err:
            raise self._usage_error(err) from None

    def _attach_dash_values(self, argv: list[str]) -> list[str]:
        """``--starts -1,0`` as ``--starts=-1,0``: argparse takes a value that starts with
        a dash (and is not a negative number) for an option and reports the option's value
        as missing. An option of this parser that takes one value, followed by a word that
        starts with ``-`` and is none of this parser's options, gets that word as its value
        (so a bad one is reported as given); words after ``--`` are left alone."""
        options = {s for a in self._actions for s in a.option_strings}
        takes_value = {s for a in self._actions if a.nargs is None for s in a.option_strings}
        out: list[str] = []
        for i, word in enumerate(argv):
            if word == "--":
                return out + argv[i:]
            if out and out[-1] in takes_value and word.startswith("-") and word.split("=", 1)[0] not in options:
                out[-1] = f"{out[-1]}={word}"
                continue
            out.append(word)
        return out

    def _usage_error(self, err: argparse.ArgumentError) -> UsageError:
        bad = err.__context__
        if err.argument_name is None:  # not about one argument (Python 3.12+: a missing one)
            return self._message_error(err.message)
        if isinstance(bad, BadValue):
            return UsageError(err.argument_name, bad.value, bad.allowed)
        if self.commands and err.argument_name == "COMMAND":  # the subcommand, not one of self.commands
            given = next((a for a in self._argv if not a.startswith("-")), MISSING)
            return UsageError("COMMAND", given, "must be one of " + ", ".join(map(repr, self.commands)))
        # the rest concern the shape of the command line (an option without its value):
        # argparse's own words
        return UsageError(err.argument_name, MISSING, err.message)

    def _message_error(self, message: str) -> UsageError:
        # argparse reports a missing required argument as text only (3.11: through
        # error(); 3.12+: an ArgumentError naming no argument)
        required = "the following arguments are required: "
        if message.startswith(required):
            names = message[len(required) :].split(", ")
            also = f" (missing: {', '.join(names)})" if len(names) > 1 else ""
            return UsageError(names[0], MISSING, f"required{also}; see '{PROG} --help'")
        return UsageError("arguments", " ".join(self._argv), message)

    def error(self, message: str) -> NoReturn:
        raise self._message_error(message)


# ------------------------------------------------------------------ argument types


def _named(function: Callable, name: str) -> Callable:
    function.__name__ = name  # argparse names the type in its usage messages
    return function


def choice(names: Sequence[str], allowed: str | None = None) -> Callable[[str], str]:
    """Type: one of ``names`` (pass the same ``names`` as ``choices=`` for the help)."""
    allowed = allowed or "must be one of " + ", ".join(map(repr, names))

    def parse(text: str) -> str:
        if text not in names:
            raise BadValue(text, allowed)
        return text

    return _named(parse, "choice")


def integer(minimum: int, maximum: int | None = None) -> Callable[[str], int]:
    """Type: a decimal integer in ``[minimum, maximum]``."""
    allowed = f"must be an integer >= {minimum}" + ("" if maximum is None else f" and <= {maximum}")

    def parse(text: str) -> int:
        try:
            value = int(text.strip(), 10)
        except ValueError:
            raise BadValue(text, allowed) from None
        if value < minimum or (maximum is not None and value > maximum):
            raise BadValue(value, allowed)
        return value

    return _named(parse, "integer")


def positive_number(text: str) -> float:
    """Type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise BadValue(text, "must be a finite number > 0") from None
    if not math.isfinite(value) or value <= 0:
        raise BadValue(text, "must be a finite number > 0")
    return value


def writable_out_dir(out_dir: Path) -> Path:
    """``--out-dir`` as given, when it is a folder (or can become one) that can be
    written: else a :class:`UsageError` naming the folder that cannot."""
    if out_dir.exists() and not out_dir.is_dir():
        raise UsageError("--out-dir", str(out_dir), "is not a directory")
    existing = out_dir.absolute()
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise UsageError("--out-dir", str(out_dir), f"directory {str(existing)!r} is not writable")
    return out_dir


def _quoted(path: Path) -> str:
    """A path inside an ``allowed`` text: quoted and cut (the value itself is cut by repr)."""
    return repr(shorten(str(path)))


def _path_type(name: str, check: Callable[[str, Path], None]) -> Callable[[str], Path]:
    """A path type: ``check(text, path)`` raises :class:`BadValue`; an ``OSError`` while
    checking (a name too long, a component that is a file) becomes one too."""

    def parse(text: str) -> Path:
        path = Path(text)
        try:
            check(text, path)
        except OSError as exc:
            raise BadValue(
                text, "cannot be used: " + (os.strerror(exc.errno) if exc.errno else type(exc).__name__)
            ) from None
        return path

    return _named(parse, name)


def output_file(suffix: str) -> Callable[[str], Path]:
    """Type: a file to write, checked before anything is computed (its suffix, an existing
    writable directory, not a directory itself)."""

    def check(text: str, path: Path) -> None:
        if path.suffix != suffix or path.name == suffix:
            raise BadValue(text, f"must be a file name ending in {suffix}")
        parent = path.parent
        if not parent.is_dir():
            raise BadValue(text, f"directory {_quoted(parent)} does not exist")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise BadValue(text, f"directory {_quoted(parent)} is not writable")
        if path.is_dir():
            raise BadValue(text, "is a directory")

    return _path_type("output_file", check)


def existing_file(suffixes: Sequence[str] = ()) -> Callable[[str], Path]:
    """Type: an existing file (with one of ``suffixes``, if given)."""

    def check(text: str, path: Path) -> None:
        if not path.exists():
            raise BadValue(text, "no such file")
        if not path.is_file():
            raise BadValue(text, "not a file")
        if suffixes and path.suffix not in suffixes:
            raise BadValue(text, "must be a " + " or ".join(suffixes) + " file")

    return _path_type("existing_file", check)


def _check_cache_dir(text: str, path: Path) -> None:
    # A directory, or one to be made (where its nearest existing ancestor is a directory).
    # Whether it is writable is not checked: a read-only cache that holds the artifact is
    # valid; one that must be written fails at the write (exit 1, the path and the reason).
    for p in (path, *path.parents):
        if p.exists():
            if not p.is_dir():
                raise BadValue(text, "is not a directory" if p == path else f"{_quoted(p)} is not a directory")
            return


#: Type: a cache directory (``--cache``): an existing directory or one that can be made.
cache_dir = _path_type("cache_dir", _check_cache_dir)


def _check_usable(text: str, path: Path) -> None:
    path.exists()  # only that the OS takes the name (not too long, ...): OSError otherwise


#: Type: any path the OS can use as a name (``--results``: whether it exists is the command's
#: business).
path_name = _path_type("path_name", _check_usable)


def run_name(text: str) -> str:
    """Type: a run name (the folder under ``results/``), as the schema's ``run`` allows."""
    if not re.fullmatch(load_schema()["properties"]["run"]["pattern"], text):
        raise BadValue(text, "must be a run name (letters, digits, _ . -)")
    return text


class _Once(argparse.Action):
    """An option given at most once: a second one is a :class:`UsageError` naming both
    values (``--reading a --reading b`` would otherwise apply ``b`` alone)."""

    def __call__(self, parser, namespace, values, option_string=None):
        before = getattr(namespace, self.dest, None)
        if before is not None:
            raise UsageError(
                option_string or self.dest,
                values,
                f"is given twice (first {before!r}): give one; a combination is a reading of its own "
                "in the config's readings section",
            )
        setattr(namespace, self.dest, values)


def reading_name(text: str) -> str:
    """Type: a reading's name, as the schema's ``readings`` allows (which readings exist
    is the config's: :func:`bbstudy.config.readings.reading_overrides` checks that)."""
    names = load_schema()["properties"]["readings"]["propertyNames"]
    if len(text) > names["maxLength"] or not re.fullmatch(names["pattern"], text):
        raise BadValue(text, "must be a reading name (lower-case letters, digits, _)")
    return text


def schema_maximum(*keys: str) -> int | None:
    """The schema's ``maximum`` of the config value at ``keys`` (the CLI allows no more)."""
    node = load_schema()
    for key in keys:
        node = node["properties"][key]
    return node.get("maximum")


# ------------------------------------------------------------------ shared options


def add_config_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--config``, ``--set`` and ``--quiet`` (every subcommand that computes has them)."""
    parser.add_argument(
        "--config",
        action="append",
        metavar="PATH",
        default=None,
        type=existing_file(),
        help=f"configuration YAML (default {DEFAULT_CONFIG_PATH}); repeat to layer partial files in order",
    )
    parser.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        default=[],
        dest="overrides",
        help="override a configuration value, e.g. --set ball.mass=0.1 (repeatable)",
    )
    parser.add_argument(
        "--reading",
        metavar="NAME",
        default=None,
        type=reading_name,
        action=_Once,
        help="apply the configured reading NAME (config section readings, `bbstudy readings --list`) "
        "before the --set overrides",
    )
    parser.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        help="no progress on stderr (a bar with the ETA on a terminal, else a line every "
        f"{progress.LINE_INTERVAL:g} s); the summary on stdout stays",
    )


def add_cache_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--cache``: the symbolic Jacobian's cache directory (by default in the user's
    cache folder, :func:`bbstudy.io.paths.user_cache_dir`; never the working directory)."""
    default = user_cache_dir("symbolic")
    parser.add_argument(
        "--cache",
        metavar="DIR",
        type=cache_dir,
        default=default,
        help=f"symbolic Jacobian cache directory (default {default}: $BBSTUDY_CACHE_DIR/symbolic, "
        "else in $XDG_CACHE_HOME/bbstudy or ~/.cache/bbstudy; the DAG's is results/symbolic)",
    )


def resolve_config(args: argparse.Namespace) -> dict:
    """The validated configuration from ``--config`` (default :data:`DEFAULT_CONFIG_PATH`),
    ``--reading`` and ``--set``, in that order; :class:`ConfigError` for any invalid value. Also applies ``--quiet``
    (:func:`bbstudy.io.progress.set_enabled`) for the command about to compute."""
    progress.set_enabled(not getattr(args, "quiet", False))
    if args.config is None and not Path(DEFAULT_CONFIG_PATH).is_file():
        raise UsageError("--config", str(DEFAULT_CONFIG_PATH), "no such file (the default); give --config PATH")
    paths = args.config or [DEFAULT_CONFIG_PATH]
    reading = getattr(args, "reading", None)
    if reading is None:
        return load_config(paths, args.overrides)
    # the reading's own errors named readings.<name>.<key>, then --set over it
    return validate_config(apply_overrides(apply_reading(load_config(paths), reading), args.overrides))


def distinct_outputs(options: Iterable[tuple[str, Path | None]]) -> None:
    """Two output options naming one file would overwrite each other: refuse."""
    seen: dict[Path, str] = {}
    for option, path in options:
        if path is None:
            continue
        key = path.resolve()
        if key in seen:
            raise UsageError(option, str(path), f"must differ from {seen[key]}")
        seen[key] = option


def parse_starts(text: str, cfg: Mapping, option: str = "--starts") -> list[dict[str, float]]:
    """Parse ``"A,phi,vb;A,phi,vb"`` into the sinus model's starting states.

    Each is ``amplitude,phase,ball_velocity`` (m, rad, m/s), checked against the same
    schema as ``fig3.starts`` (amplitude > 0, ``|phase| <= pi/2``, ball velocity > 0,
    finite); errors are named ``--starts[i]`` or ``--starts[i].<field>`` (0-based ``i``).
    """
    starts: list[dict[str, float]] = []
    for i, entry in enumerate(text.split(";")):
        fields = entry.split(",")
        if not entry.strip() or len(fields) != len(START_FIELDS):
            raise UsageError(
                f"{option}[{i}]", entry, "must be three comma-separated numbers amplitude,phase,ball_velocity"
            )
        start: dict[str, float] = {}
        for name, raw in zip(START_FIELDS, fields, strict=True):
            try:
                start[name] = float(raw)
            except ValueError:
                raise UsageError(f"{option}[{i}].{name}", raw.strip(), "must be a number") from None
        starts.append(start)
    # Same bounds and wording as fig3.starts in the schema: one source of truth.
    trial = copy.deepcopy(dict(cfg))
    trial["fig3"]["starts"] = starts
    try:
        validate_config(trial)
    except ConfigError as exc:
        m = re.fullmatch(r"fig3\.starts\.(\d+)(\.(\w+))?", exc.key)
        if not m:
            raise
        raise UsageError(f"{option}[{m[1]}]" + (f".{m[3]}" if m[3] else ""), exc.value, exc.allowed) from None
    return starts


def parse_releases(text: str, option: str = "--starts") -> list[tuple[float, float]]:
    """Parse ``"x_b0,v_b0;..."`` into the Matsuoka model's ball releases (m, m/s)."""
    out = []
    for i, entry in enumerate(text.split(";")):
        fields = entry.split(",")
        if len(fields) != 2:
            raise UsageError(f"{option}[{i}]", entry, "must be two comma-separated numbers x_b0,v_b0 (matsuoka model)")
        try:
            x0, v0 = float(fields[0]), float(fields[1])
        except ValueError:
            raise UsageError(f"{option}[{i}]", entry, "must be two numbers x_b0 [m],v_b0 [m/s]") from None
        if not (math.isfinite(x0) and math.isfinite(v0)) or x0 <= 0:
            raise UsageError(f"{option}[{i}]", entry, "x_b0 must be finite and > 0 m, v_b0 finite")
        out.append((x0, v0))
    return out
