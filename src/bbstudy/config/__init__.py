"""Configuration: load, override, validate, hash and derive seeds.

One schema, ``schema.yaml`` in this package (``workflow/schemas/config.schema.yaml``
links to it), is the single source of truth for the keys, their types, ranges and
descriptions: the Snakefile validates with it (``snakemake.utils.validate``) and so does
this package (:mod:`.validation`, which also checks the rules a schema cannot say). The
default configuration, ``default.yaml`` here, is the repository's ``config.yaml`` (a
link to it); both files ship in the wheel, so an installed package needs no checkout.
Every error is a :class:`ConfigError` whose message is one line naming the dotted key,
the offending value and what is allowed.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import importlib.resources
import json
import math
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

import jsonschema
import yaml

from bbstudy.config.errors import MISSING, ConfigError, _allowed_keys
from bbstudy.config.validation import check_config, first_error
from bbstudy.config.yaml_input import load_yaml_file, load_yaml_text

#: a config validated and handed back as it came (a dict stays a dict)
_Config = TypeVar("_Config", bound=Mapping)


def _packaged(name: str) -> Path:
    """A data file of this package (importlib.resources; installed unzipped, as pip does)."""
    return Path(str(importlib.resources.files(__name__) / name))


#: The canonical schema, shipped in the package; ``BBSTUDY_SCHEMA`` overrides it.
SCHEMA_PATH = Path(os.environ.get("BBSTUDY_SCHEMA") or _packaged("schema.yaml"))
#: The default configuration, shipped in the package (the repository's ``config.yaml``
#: links to it); ``BBSTUDY_CONFIG`` overrides it.
DEFAULT_CONFIG_PATH = Path(os.environ.get("BBSTUDY_CONFIG") or _packaged("default.yaml"))

__all__ = [
    "DEFAULT_CONFIG_PATH",
    "MISSING",
    "READING_FORBIDDEN",
    "SCHEMA_PATH",
    "ConfigError",
    "apply_overrides",
    "canonical_json",
    "config_differences",
    "config_hash",
    "derived_seed",
    "load_config",
    "load_schema",
    "merge_config",
    "reading_overrides",
    "validate_config",
]


# --------------------------------------------------------------------------- loading


@functools.lru_cache(maxsize=8)
def _load_schema_cached(path: str) -> dict:
    with Path(path).open(encoding="utf-8") as fh:
        schema = yaml.safe_load(fh)
    _option_enums(schema)
    jsonschema.Draft202012Validator.check_schema(schema)
    return schema


def _option_enums(schema: dict) -> None:
    """Each model option's allowed values from the one registry of them
    (:data:`bbstudy.model.readings.OPTIONS`), not from the schema file: a new value is
    written in the registry alone."""
    from bbstudy.model.readings import OPTIONS

    for key, values in OPTIONS.items():
        node = schema
        for part in key.split("."):
            node = node["properties"][part]
        node["enum"] = list(values)


def load_schema(path: str | os.PathLike | None = None) -> dict:
    """Read the configuration schema.

    Parameters
    ----------
    path : path-like, optional
        Schema file; default :data:`SCHEMA_PATH`.

    Returns
    -------
    schema : dict
        A copy of the parsed JSON Schema (Draft 2020-12), checked to be a valid schema.
    """
    return copy.deepcopy(_load_schema_cached(str(path if path is not None else SCHEMA_PATH)))


def _read_yaml_mapping(path: Path) -> dict:
    data = load_yaml_file(path)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError("config", str(path), "must be a YAML mapping of keys to values")
    return data


def load_config(
    path: str | os.PathLike | Sequence[str | os.PathLike] | None = None,
    overrides: Iterable[str] = (),
) -> dict:
    """Read, override and validate a configuration.

    Parameters
    ----------
    path : path-like or sequence of path-like, optional
        YAML file; default :data:`DEFAULT_CONFIG_PATH`. Several files are layered in
        order with :func:`merge_config` (as Snakemake does with several
        ``--configfile``), so a partial file such as ``tests/smoke.yaml`` can follow
        ``config.yaml``.
    overrides : iterable of str
        Dotted overrides ``"ball.mass=0.1"``, applied in order by
        :func:`apply_overrides`.

    Returns
    -------
    cfg : dict
        The resolved, validated configuration.

    Raises
    ------
    ConfigError
        Missing or unreadable file, unknown override key, malformed override, or any
        value the schema or the cross-field rules reject.
    """
    if path is None:
        paths = [Path(DEFAULT_CONFIG_PATH)]
    elif isinstance(path, (str, os.PathLike)):
        paths = [Path(path)]
    else:
        paths = [Path(p) for p in path]
        if not paths:
            paths = [Path(DEFAULT_CONFIG_PATH)]
    cfg: dict = {}
    for p in paths:
        cfg = merge_config(cfg, _read_yaml_mapping(p))
    cfg = apply_overrides(cfg, overrides)
    return validate_config(cfg)


def merge_config(base: Mapping, update: Mapping) -> dict:
    """Deep-merge two configurations.

    Parameters
    ----------
    base : mapping
        Configuration to start from (not modified).
    update : mapping
        Values that win. Mappings are merged key by key, recursively; anything else
        (numbers, strings, lists) replaces the value in ``base``, as Snakemake does.

    Returns
    -------
    merged : dict
        A new dict; neither argument is modified.
    """
    merged = copy.deepcopy(dict(base))
    for key, value in update.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = merge_config(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


# A number as people type it on a command line; PyYAML (YAML 1.1) reads ``1e-3`` (no
# dot) as a string, which would then fail as "must be a number" for no good reason.
_NUMBER_RE = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def _parse_override_value(key: str, text: str, current: Any) -> Any:
    value = load_yaml_text(text, key, text)
    is_number = isinstance(current, (int, float)) and not isinstance(current, bool)
    if is_number and isinstance(value, str) and _NUMBER_RE.match(value.strip()):
        value = float(value)
    return value


def apply_overrides(cfg: Mapping, overrides: Iterable[str]) -> dict:
    """Apply dotted ``KEY=VALUE`` overrides to a configuration.

    Parameters
    ----------
    cfg : mapping
        Configuration (not modified).
    overrides : iterable of str
        ``"ball.mass=0.1"``, ``"fig3.starts.0.phase=0.3"`` (list items by index),
        ``"ball={mass: 0.1}"`` (a mapping is merged into the existing one). The value
        is parsed with ``yaml.safe_load``; a number written without a dot
        (``1e-3``) is read as a number where the key holds a number.

    Returns
    -------
    cfg : dict
        A new dict with the overrides applied (not validated).

    Raises
    ------
    ConfigError
        An override without ``=`` or with an empty key, or a key that is not already
        in the configuration (the error lists the keys allowed at that level).
    """
    out = copy.deepcopy(dict(cfg))
    if isinstance(overrides, str):  # a lone string is one override, not its characters
        overrides = [overrides]
    for item in overrides:
        text = str(item)
        if "=" not in text:
            raise ConfigError("--set", text, "must be KEY=VALUE with KEY a dotted config key")
        key, raw = text.split("=", 1)
        key = key.strip()
        parts = key.split(".")
        if not key or any(not p for p in parts):
            raise ConfigError("--set", text, "must be KEY=VALUE with KEY a dotted config key")
        node: Any = out
        for depth, part in enumerate(parts):
            where = ".".join(parts[:depth]) or "top level"
            last = depth == len(parts) - 1
            if isinstance(node, dict):
                if part not in node:
                    value = _parse_override_value(key, raw, None)
                    raise ConfigError(key, value, _allowed_keys(node, where))
                if last:
                    value = _parse_override_value(key, raw, node[part])
                    if isinstance(value, dict) and isinstance(node[part], dict):
                        node[part] = merge_config(node[part], value)
                    else:
                        node[part] = value
                else:
                    node = node[part]
            elif isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    value = _parse_override_value(key, raw, None)
                    allowed = f"unknown index; {where} is a list of {len(node)} item(s), indices 0 to {len(node) - 1}"
                    raise ConfigError(key, value, allowed)
                index = int(part)
                if last:
                    node[index] = _parse_override_value(key, raw, node[index])
                else:
                    node = node[index]
            else:
                value = _parse_override_value(key, raw, None)
                raise ConfigError(key, value, f"unknown key; {where} is a value, not a mapping")
    return out


def validate_config(cfg: _Config, schema: dict | None = None) -> _Config:
    """Validate a configuration against the schema and the cross-field rules.

    Parameters
    ----------
    cfg : mapping
        The configuration.
    schema : dict, optional
        JSON Schema; default the one at :data:`SCHEMA_PATH`.

    Returns
    -------
    cfg : mapping
        The same object, unchanged, when it is valid.

    Raises
    ------
    ConfigError
        For the first problem, chosen deterministically (shortest dotted path, then by
        key, then the most basic keyword): the key, the value and what is allowed, the
        latter derived from the failing schema keyword and followed by the property's
        ``description``. Non-finite numbers fail with ``must be finite``.
    """
    if schema is None:
        schema = _load_schema_cached(str(SCHEMA_PATH))
    check_config(cfg, schema)
    _check_readings(cfg, schema)
    return cfg


#: keys a reading may not change: the run's name and seed (every reading of a run draws
#: the same random starts, so their verdicts differ by the model alone) and the readings
READING_FORBIDDEN = ("run", "seed", "readings", "readings_stage")


def reading_overrides(cfg: Mapping, name: str) -> list[str]:
    """The reading ``name`` of ``cfg`` as ``KEY=VALUE`` overrides (values as JSON, which
    YAML reads).

    Raises
    ------
    ConfigError
        ``--reading`` not one of the configured readings, or a reading that changes a
        :data:`READING_FORBIDDEN` key.
    """
    readings = cfg.get("readings") or {}
    if name not in readings:
        raise ConfigError("--reading", name, f"must be one of the configured readings: {', '.join(readings) or 'none'}")
    out = []
    for key, value in (readings[name] or {}).items():
        if str(key).split(".")[0] in READING_FORBIDDEN:
            raise ConfigError(
                f"readings.{name}.{key}", value, f"a reading may not change {', '.join(READING_FORBIDDEN)}"
            )
        out.append(f"{key}={json.dumps(value)}")
    return out


def _check_readings(cfg: Mapping, schema: dict) -> None:
    """Each reading's overrides, at every load: keys the config has, none a reading may
    not change (:data:`READING_FORBIDDEN`), values the schema allows at their keys. The
    rules between fields are checked where a reading is applied
    (:func:`bbstudy.config.readings.apply_reading`): a reading's values may break one
    only together with another reading's, or the config's own."""
    readings = cfg.get("readings") or {}
    for name, reading in readings.items():
        overrides = reading_overrides(cfg, name)
        sections = sorted({str(key).split(".")[0] for key in reading})
        known = all(k in cfg for k in sections)  # else the whole config, for the error's allowed keys
        try:
            applied = apply_overrides({k: cfg[k] for k in sections} if known else cfg, overrides)
        except ConfigError as error:
            raise ConfigError(f"readings.{name}.{error.key}", error.value, error.allowed) from None
        touched = {**schema, "properties": {k: schema["properties"][k] for k in sections}, "required": []}
        found = first_error({k: applied[k] for k in sections}, touched)
        if found is not None:
            raise ConfigError(f"readings.{name}.{found.key}", found.value, found.allowed)


# ------------------------------------------------------------------ hashing, seeds


def canonical_json(obj: Any) -> str:
    """Canonical JSON: sorted keys, no spaces, ASCII only, no NaN.

    Parameters
    ----------
    obj : object
        JSON-serialisable value.

    Returns
    -------
    text : str
        The same value always gives the same text, on any machine.
    """
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


def config_hash(cfg: Mapping) -> str:
    """SHA-256 of the canonical JSON of a configuration.

    Parameters
    ----------
    cfg : mapping
        The (resolved) configuration.

    Returns
    -------
    digest : str
        64 hex digits.
    """
    return hashlib.sha256(canonical_json(cfg).encode("utf-8")).hexdigest()


def _seed_label(label: Any) -> str:
    # Type-tagged so "1" (a string) and 1 (a number) differ; numbers that compare equal
    # agree (1 == 1.0), and floats use repr so 0.05 and 0.050000001 differ.
    if isinstance(label, bool):
        return f"b:{label}"
    if isinstance(label, str):
        return f"s:{label}"
    if hasattr(label, "item") and not isinstance(label, (int, float)):
        label = label.item()  # numpy scalar -> Python scalar
    if isinstance(label, bool):
        return f"b:{label}"
    if isinstance(label, int):
        as_float = float(label) if abs(label) < 2**1023 else None
        return f"n:{as_float!r}" if as_float is not None and as_float == label else f"n:{label}"
    if isinstance(label, float):
        if not math.isfinite(label):
            raise ValueError(f"seed label {label!r} is not finite")
        return f"n:{float(label)!r}"
    raise TypeError(f"seed label {label!r} must be a str, int or float")


def derived_seed(cfg: Mapping, *labels: Any, bits: int = 32) -> int:
    """A seed derived from the root seed and labels, never from the clock.

    Parameters
    ----------
    cfg : mapping
        Configuration; its ``seed`` is the root seed.
    *labels : str, int or float
        What the seed is for, e.g. ``("stability-region", 0.05)``. Floats are compared
        by ``repr``: equal floats give the same seed, 0.05 and 0.050000001 do not.
    bits : int
        Size of the seed, 1 to 64; 32 (default) suits ``numpy.random.RandomState`` and
        Optuna samplers as well as ``numpy.random.default_rng``.

    Returns
    -------
    seed : int
        In ``[0, 2**bits)``.
    """
    if not 1 <= bits <= 64:
        raise ValueError(f"bits = {bits}: must be 1 to 64")
    root = int(cfg["seed"])
    text = json.dumps([root, *map(_seed_label, labels)], separators=(",", ":"), ensure_ascii=True)
    digest = hashlib.sha256(text.encode("utf-8")).digest()
    return int.from_bytes(digest[:8], "big") >> (64 - bits)


def config_differences(a: Any, b: Any, prefix: str = "") -> list[str]:
    """Dotted keys at which two configurations differ.

    Parameters
    ----------
    a, b : object
        Configurations (nested mappings, lists and scalars).
    prefix : str
        Dotted key of ``a`` and ``b`` themselves.

    Returns
    -------
    keys : list of str
        Sorted; a key present on one side only counts, a list that differs is one key.
    """
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        out: list[str] = []
        for key in sorted(set(a) | set(b), key=str):
            dotted = f"{prefix}.{key}" if prefix else str(key)
            if key not in a or key not in b:
                out.append(dotted)
            else:
                out.extend(config_differences(a[key], b[key], dotted))
        return out
    return [] if a == b else [prefix or "(config)"]
