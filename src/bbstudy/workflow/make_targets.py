"""``python -m bbstudy.workflow.make_targets TARGET``: the Makefile's Snakemake targets
(``paper``, ``calibrate``, ``smoke``), their commands built here as argument lists.

make passes its variables (``CONFIG``, ``RUN``, ``SET``, ``CORES``) as data: one shell
word each, never expanded by make or by the shell. ``SET`` is split here as the shell
would split it (``shlex``), and nothing in it runs: ``make smoke SET='x; touch f'`` asks
Snakemake for the config item ``x;`` (refused in one line) and creates no file.
"""

from __future__ import annotations

import argparse
import re
import shlex
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from bbstudy.config import ConfigError, load_config
from bbstudy.workflow import snakemake_lock

__all__ = ["TARGETS", "main", "snakemake_commands"]

#: the targets and the config files each reads (``paper`` and ``calibrate``: ``CONFIG``)
TARGETS = ("paper", "calibrate", "smoke")
_SMOKE_CONFIGS = ("config.yaml", "tests/smoke.yaml")
_PROFILE = "workflow/profiles/default"


class _Refused(Exception):
    """A make variable that cannot be used (the message names it, its value and what is allowed)."""


#: one item of Snakemake's ``--config``: a key (a dotted path allowed), ``=``, a YAML value
_ITEM = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*=")


def _settings(text: str) -> list[str]:
    """``SET``'s config items, split as the shell splits words (quotes kept as data)."""
    try:
        items = shlex.split(text)
    except ValueError as exc:  # an unbalanced quote
        raise _Refused(f"SET {text!r}: {exc}; give config items as key=value, quoted as the shell quotes") from exc
    for item in items:
        if not _ITEM.match(item):
            raise _Refused(f"SET item {item!r} is not allowed: config items are key=value (Snakemake's --config)")
    return items


def _cores(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise _Refused(f"CORES {text!r} is not allowed: a whole number of cores, at least 1")
    return int(text)


def snakemake_commands(target: str, config: str, run: str, settings: Sequence[str], cores: int) -> list[list[str]]:
    """The Snakemake commands ``target`` runs, in order: the run itself, and for ``paper``
    Snakemake's HTML report beside ``results/<run>/report.md``. The first's base (without
    the profile and targets) is also the command :mod:`.snakemake_lock` unlocks with."""
    snakemake = str(Path(sys.executable).with_name("snakemake"))
    local = ["--workflow-profile", _PROFILE, "--cores", str(cores)]
    if target == "smoke":
        base = [snakemake, "--configfile", *_SMOKE_CONFIGS, *(["--config", *settings] if settings else [])]
        return [base + local]
    base = [snakemake, "--configfile", config, "--config", f"run={run}", *settings]
    if target == "calibrate":
        return [[*base, *local, "matsuoka_calibration"]]
    return [base + local, [*base, "--report", f"results/{run}/report.html"]]


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m bbstudy.workflow.make_targets", description=__doc__)
    parser.add_argument("target", choices=TARGETS)
    parser.add_argument("--config", default="config.yaml", help="CONFIG: the config file (paper, calibrate)")
    parser.add_argument("--run", default="default", help="RUN: the run's name, results/<run>/")
    parser.add_argument("--set", default="", help="SET: more config items, key=value, shell-quoted")
    parser.add_argument("--cores", default="2", help="CORES: local cores")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Check the config files (one line and exit 2 on a bad one, as Snakemake would read
    them first and answer with a traceback), release a killed run's lock, then run the
    target's Snakemake commands; the exit code is the first failing command's."""
    args = _parser().parse_args(argv)
    try:
        settings, cores = _settings(args.set), _cores(args.cores)
        load_config(list(_SMOKE_CONFIGS) if args.target == "smoke" else [args.config])
    except (_Refused, ConfigError) as error:
        sys.stderr.write(f"{error}\n")
        return 2
    commands = snakemake_commands(args.target, args.config, args.run, settings, cores)
    base = commands[0][: commands[0].index("--workflow-profile")]
    unlocked = snakemake_lock.main(base)
    if unlocked != 0:
        return unlocked
    for command in commands:
        done = subprocess.run(command, check=False)
        if done.returncode != 0:
            return done.returncode
    return 0


if __name__ == "__main__":
    sys.exit(main())
