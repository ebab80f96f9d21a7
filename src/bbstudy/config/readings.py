"""Named readings of the paper (config section ``readings``, MODEL 9): each a mapping of
dotted config keys to values, applied over the config like ``--set``.

A config's validation checks every reading at load: its keys, the values the schema
allows there, none of :data:`FORBIDDEN`. The rules between fields are checked where a
reading is applied (:func:`apply_reading`: ``--reading``, ``bbstudy readings``), as one
reading's cross-field rule (the modal rule's stiffness window) may not hold for a config
that is itself valid.
"""

from __future__ import annotations

import json
from collections.abc import Mapping

from bbstudy.config import apply_overrides, validate_config
from bbstudy.config.errors import ConfigError

__all__ = ["FORBIDDEN", "apply_reading", "included_readings", "reading_names", "reading_overrides"]

#: keys a reading may not change: the run's name and seed (every reading of a run draws
#: the same random starts, so their verdicts differ by the model alone) and the readings
FORBIDDEN = ("run", "seed", "readings", "readings_stage")


def reading_names(cfg: Mapping) -> tuple[str, ...]:
    """The configured readings, in config order."""
    return tuple(cfg.get("readings") or {})


def included_readings(cfg: Mapping) -> tuple[str, ...]:
    """The readings the readings stage runs (``readings_stage.include``: ``all``, the
    configured ones in config order, or a list of their names)."""
    include = cfg.get("readings_stage", {}).get("include", "all")
    return reading_names(cfg) if include == "all" else tuple(include)


def reading_overrides(cfg: Mapping, name: str) -> list[str]:
    """The reading ``name`` as ``KEY=VALUE`` overrides (values as JSON, which YAML reads).

    Raises
    ------
    ConfigError
        ``--reading`` not one of the configured readings, or a reading that changes a
        :data:`FORBIDDEN` key.
    """
    readings = cfg.get("readings") or {}
    if name not in readings:
        raise ConfigError("--reading", name, f"must be one of the configured readings: {', '.join(readings) or 'none'}")
    out = []
    for key, value in (readings[name] or {}).items():
        if str(key).split(".")[0] in FORBIDDEN:
            raise ConfigError(f"readings.{name}.{key}", value, f"a reading may not change {', '.join(FORBIDDEN)}")
        out.append(f"{key}={json.dumps(value)}")
    return out


def apply_reading(cfg: Mapping, name: str) -> dict:
    """``cfg`` under the reading ``name``, validated; an invalid override raises a
    :class:`ConfigError` named ``readings.<name>.<key>``."""
    try:
        return dict(validate_config(apply_overrides(cfg, reading_overrides(cfg, name))))  # a new dict
    except ConfigError as error:
        if error.key == "--reading" or error.key.startswith("readings."):
            raise
        raise ConfigError(f"readings.{name}.{error.key}", error.value, error.allowed) from None
