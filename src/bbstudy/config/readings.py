"""Named readings of the paper (config section ``readings``, MODEL 9): each a mapping of
dotted config keys to values, applied over the config like ``--set``.

A config's validation checks every reading at load: its keys, the values the schema
allows there, none of :data:`FORBIDDEN`. The rules between fields are checked where a
reading is applied (:func:`apply_reading`: ``--reading``, ``bbstudy readings``), as one
reading's cross-field rule (the modal rule's stiffness window) may not hold for a config
that is itself valid.
"""

from __future__ import annotations

from collections.abc import Mapping

from bbstudy.config import READING_FORBIDDEN, apply_overrides, reading_overrides, validate_config
from bbstudy.config.errors import ConfigError

__all__ = ["FORBIDDEN", "apply_reading", "included_readings", "reading_names", "reading_overrides"]

#: keys a reading may not change (:data:`bbstudy.config.READING_FORBIDDEN`)
FORBIDDEN = READING_FORBIDDEN


def reading_names(cfg: Mapping) -> tuple[str, ...]:
    """The configured readings, in config order."""
    return tuple(cfg.get("readings") or {})


def included_readings(cfg: Mapping) -> tuple[str, ...]:
    """The readings the readings stage runs (``readings_stage.include``: ``all``, the
    configured ones in config order, or a list of their names)."""
    include = cfg.get("readings_stage", {}).get("include", "all")
    return reading_names(cfg) if include == "all" else tuple(include)


def apply_reading(cfg: Mapping, name: str) -> dict:
    """``cfg`` under the reading ``name``, validated; an invalid override raises a
    :class:`ConfigError` named ``readings.<name>.<key>``."""
    try:
        return dict(validate_config(apply_overrides(cfg, reading_overrides(cfg, name))))  # a new dict
    except ConfigError as error:
        if error.key == "--reading" or error.key.startswith("readings."):
            raise
        raise ConfigError(f"readings.{name}.{error.key}", error.value, error.allowed) from None
