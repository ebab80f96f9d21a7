"""The ``bbstudy`` command line: the second front end of the stages (the first is Snakemake).

Conventions: ``docs/design.md``, section ``bbstudy.cli``.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from bbstudy import __version__
from bbstudy.cli import matsuoka, results, sensitivity, simulation
from bbstudy.cli.options import PROG, Command, Parser, UsageError, report
from bbstudy.config import ConfigError

__all__ = ["COMMANDS", "Command", "UsageError", "build_parser", "main"]

#: The subcommands, in the order ``--help`` lists them.
COMMANDS: tuple[Command, ...] = (*simulation.COMMANDS, *matsuoka.COMMANDS, *sensitivity.COMMANDS, *results.COMMANDS)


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


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    code : int
        0 on success, 2 on bad input (after one line on stderr).
    """
    try:
        args, extra = build_parser().parse_known_args(argv)
        if extra:
            raise UsageError(extra[0], " ".join(extra), f"unrecognized argument; see '{PROG} --help'")
        return int(args._run(args))
    except ConfigError as exc:
        report(exc)
        return 2
    except BrokenPipeError:  # `bbstudy inspect FILE | head`: the reader left, not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        return 0


if __name__ == "__main__":
    sys.exit(main())
