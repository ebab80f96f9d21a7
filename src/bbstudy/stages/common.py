"""What every stage module shares: the resolved config, provenance entries and
all-or-none output. (Progress: :func:`bbstudy.io.progress.progress`.)"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from bbstudy.config import merge_config, validate_config
from bbstudy.config.errors import ConfigError
from bbstudy.io.atomic import atomic_output

__all__ = ["PathLike", "atomic_outputs", "provenance", "resolved"]

PathLike = str | os.PathLike


def resolved(config: Mapping, stage: Mapping | None) -> Mapping:
    """The config a stage computes with: the whole ``config`` with the ``stage`` slice
    (the rule's ``params: stage=``; ``{}`` or None from the CLI) on top, validated, an
    actuator cap ``{needed_at_height: h}`` computed (:func:`bbstudy.studies.actuator.
    resolve_actuator`; a height without a fixed point is a :class:`ConfigError`)."""
    cfg = validate_config(merge_config(config, stage or {}))
    if not isinstance(cfg["actuator"]["max"], Mapping) or cfg["actuator"]["limit"] == "none":
        return cfg
    from bbstudy.studies.actuator import resolve_actuator  # the solver, only for such a cap

    try:
        return resolve_actuator(cfg)
    except ValueError as error:
        raise ConfigError("actuator.max", cfg["actuator"]["max"], str(error)) from None


def provenance(stage: str, command: str | None = None, **more: Any) -> dict[str, Any]:
    """The stage's own provenance entries: ``stage`` (its name), ``command`` when the CLI
    ran it (``bbstudy <command>``), and ``more``."""
    return {"stage": stage, **({} if command is None else {"command": command}), **more}


@contextlib.contextmanager
def atomic_outputs(*paths: PathLike | None) -> Iterator[list[Path | None]]:
    """Write several files all or none: yields a temporary path for each target (None for
    a None target); every target appears, complete, only when the block succeeds."""
    with contextlib.ExitStack() as stack:
        yield [None if p is None else stack.enter_context(atomic_output(p)) for p in paths]
