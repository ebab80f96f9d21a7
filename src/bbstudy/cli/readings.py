"""``bbstudy readings``: the configured readings of the paper (MODEL 9)."""

from __future__ import annotations

import argparse

from bbstudy.cli.options import Command, add_config_options, printable, resolve_config
from bbstudy.config.readings import apply_reading, reading_names, reading_overrides


def _add_readings(p: argparse.ArgumentParser) -> None:
    p.add_argument("--list", action="store_true", required=True, help="check and print each reading and its overrides")
    add_config_options(p)


def _run_readings(args: argparse.Namespace) -> int:
    cfg = resolve_config(args)
    for name in reading_names(cfg):
        apply_reading(cfg, name)  # each reading's config valid, or exit 2 naming its key
    for name in reading_names(cfg):
        overrides = reading_overrides(cfg, name)
        print(printable(f"{name}: {' '.join(overrides) if overrides else '(the config as it is)'}"))
    return 0


COMMANDS: tuple[Command, ...] = (
    Command(
        "readings", "the configured readings of the paper (MODEL 9) and their overrides", _add_readings, _run_readings
    ),
)
