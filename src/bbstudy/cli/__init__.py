"""The ``bbstudy`` command line: the second front end of the stages (the first is Snakemake).

Conventions: ``docs/design.md``, section ``bbstudy.cli``.
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path

from bbstudy import __version__
from bbstudy.cli import matsuoka, nearest, readings, results, sensitivity, simulation
from bbstudy.cli.options import PART_LIMIT, PROG, Command, Parser, UsageError, printable, report, shorten
from bbstudy.config import ConfigError
from bbstudy.io.os_errors import PATH_ERRORS, os_error_hint
from bbstudy.io.provenance import mask_url_password
from bbstudy.io.tables import UnreadableTable

__all__ = ["COMMANDS", "DEBUG_VARIABLE", "Command", "UsageError", "build_parser", "main"]

#: set (to anything but ``""`` or ``0``) to get the traceback of an error instead of its line
DEBUG_VARIABLE = "BBSTUDY_DEBUG"

#: The subcommands, in the order ``--help`` lists them.
COMMANDS: tuple[Command, ...] = (
    *simulation.COMMANDS,
    *matsuoka.COMMANDS,
    *sensitivity.COMMANDS,
    *results.COMMANDS,
    *readings.COMMANDS,
    *nearest.COMMANDS,
)


def build_parser() -> argparse.ArgumentParser:
    """The ``bbstudy`` argument parser, with one subparser per :data:`COMMANDS` entry."""
    parser = Parser(prog=PROG, description="Arm stiffness and stability in the ball-bouncing task.")
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=Parser)
    for command in COMMANDS:
        p = sub.add_parser(command.name, help=command.help, description=command.help)
        command.add_arguments(p)
        p.set_defaults(_run=command.run)
    parser.commands = tuple(c.name for c in COMMANDS)
    return parser


def _debug() -> bool:
    return os.environ.get(DEBUG_VARIABLE, "") not in ("", "0")


def _os_error_line(exc: OSError) -> str:
    """``bbstudy: error: <path>: <reason>``, the OS's words for the reason (an error that
    names no file: its message)."""
    reason = os.strerror(exc.errno) if exc.errno else (exc.strerror or type(exc).__name__)
    names = [shorten(os.fspath(f)) for f in (exc.filename, exc.filename2) if f is not None]
    text = f"{' -> '.join(names)}: {reason}" if names else (" ".join(str(exc).split()) or reason)
    hint = os_error_hint(exc)
    return printable(f"{PROG}: error: {shorten(text, 2 * PART_LIMIT)}" + (f" ({hint})" if hint else ""))


def _internal_error_line(exc: BaseException) -> str:
    """``bbstudy: internal error: <type>: <message> (at <file>:<line>; ...)``: the innermost
    frame of bbstudy's own code, where the bug most likely is."""
    frames = traceback.extract_tb(exc.__traceback__)
    ours = [f for f in frames if "bbstudy" in Path(f.filename).parts] or frames
    at = ""
    if ours:
        parts = Path(ours[-1].filename).parts
        top = len(parts) - 1 - parts[::-1].index("bbstudy") if "bbstudy" in parts else len(parts) - 1
        name = "/".join(parts[top:])
        at = f"at {name}:{ours[-1].lineno}; "
    message = shorten(" ".join(str(exc).split()))
    return printable(
        f"{PROG}: internal error: {type(exc).__name__}{': ' + message if message else ''} "
        f"({at}set {DEBUG_VARIABLE}=1 for the traceback)"
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    code : int
        0 on success; 2 on bad input (a :class:`~bbstudy.config.ConfigError`, an input
        table that cannot be read, or an ``OSError`` of a path the user chose: a folder
        where a file goes, a read-only place, :data:`bbstudy.io.os_errors.PATH_ERRORS`);
        1 on a fault of the environment (another ``OSError``: a full disk) or an internal
        error; 130 on Ctrl-C. Each after one line
        on stderr; with ``BBSTUDY_DEBUG=1`` all but bad command-line input raise instead
        (the traceback). Outputs are written atomically, so none is left by a failure.
    """
    try:
        args, extra = build_parser().parse_known_args(argv)
        if extra:
            raise UsageError(extra[0], " ".join(extra), f"unrecognized argument; see '{PROG} --help'")
        return int(args._run(args))
    except ConfigError as exc:
        report(exc)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `bbstudy inspect FILE | head`: the reader left, not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        return 0
    except UnreadableTable as exc:
        if _debug():
            raise
        report(UsageError("input table", exc.path, f"{exc.reason}; write it again (its stage, or the DAG)"))
        return 2
    except OSError as exc:
        if _debug():
            raise
        print(mask_url_password(_os_error_line(exc)), file=sys.stderr)
        return 2 if exc.errno in PATH_ERRORS else 1
    except Exception as exc:
        if _debug():
            raise
        print(mask_url_password(_internal_error_line(exc)), file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
