"""Configuration: load, override, validate, hash and derive seeds.

One schema, ``workflow/schemas/config.schema.yaml``, is the single source of truth for
the keys, their types, ranges and descriptions: the Snakefile validates with it
(``snakemake.utils.validate``) and so does this module, so a value that the pipeline
rejects is rejected by the package too, with the same wording of what is allowed.

Rules that a JSON Schema cannot say are checked here, after the schema:

- every number must be finite (JSON Schema lets ``nan`` through every bound);
- with ``impact.ball_stiffness_rule: modal`` every arm stiffness must lie outside the
  modal rule's forbidden window (MODEL.md section 2);
- ``study.stiffness_low < study.stiffness_high``; startup trials at most the trials;
  every grid's ``start <= stop`` and every search range's ``low < high``;
- the Matsuoka CPG must oscillate: ``1 + tau/tau' < w < 1 + beta`` (MODEL.md section 8).

Every error is a :class:`ConfigError` whose message is one line naming the dotted key,
the offending value and what is allowed.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
import math
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import jsonschema
import yaml

_REPO_ROOT = Path(__file__).resolve().parents[2]

#: The canonical schema (repo root, src layout); ``BBSTUDY_SCHEMA`` overrides it.
SCHEMA_PATH = Path(
    os.environ.get("BBSTUDY_SCHEMA") or _REPO_ROOT / "workflow" / "schemas" / "config.schema.yaml"
)
#: The default configuration (repo root); ``BBSTUDY_CONFIG`` overrides it.
DEFAULT_CONFIG_PATH = Path(os.environ.get("BBSTUDY_CONFIG") or _REPO_ROOT / "config.yaml")

__all__ = [
    "ConfigError",
    "MISSING",
    "SCHEMA_PATH",
    "DEFAULT_CONFIG_PATH",
    "load_config",
    "load_schema",
    "merge_config",
    "apply_overrides",
    "validate_config",
    "canonical_json",
    "config_hash",
    "derived_seed",
]


class _Missing:
    """Sentinel for a required key that is absent (prints as ``<missing>``)."""

    def __repr__(self) -> str:
        return "<missing>"


#: Value reported for a required key that is absent.
MISSING = _Missing()


class ConfigError(Exception):
    """A configuration value that is not allowed.

    Parameters
    ----------
    key : str
        Dotted key (``ball.mass``, ``fig3.starts.0.phase``) or command-line option.
    value : object
        The offending value (:data:`MISSING` when a required key is absent).
    allowed : str
        What is allowed instead, e.g. ``must be > 0 (ball mass m_b [kg])``.

    Notes
    -----
    ``str(error)`` is one line: ``config error: <key> = <value!r>: <allowed>``.
    """

    def __init__(self, key: str, value: Any, allowed: str):
        self.key = str(key)
        self.value = value
        self.allowed = " ".join(str(allowed).split())  # one line, whatever the source
        super().__init__(self.detail())

    def detail(self) -> str:
        """The message without its ``config error:`` prefix: ``key = value: allowed``."""
        return f"{self.key} = {_one_line_repr(self.value)}: {self.allowed}"

    def __str__(self) -> str:
        return f"config error: {self.detail()}"


def _one_line_repr(value: Any) -> str:
    # repr of a str never has a raw newline; of a nested dict neither: keep it short.
    text = repr(value)
    return text if len(text) <= 200 else text[:197] + "..."


# --------------------------------------------------------------------------- loading


@functools.lru_cache(maxsize=8)
def _load_schema_cached(path: str) -> dict:
    with open(path, encoding="utf-8") as fh:
        schema = yaml.safe_load(fh)
    jsonschema.Draft202012Validator.check_schema(schema)
    return schema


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
    try:
        with open(path, encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
    except FileNotFoundError:
        raise ConfigError("config", str(path), "no such file") from None
    except IsADirectoryError:
        raise ConfigError("config", str(path), "is a directory, not a YAML file") from None
    except yaml.YAMLError as exc:
        where = getattr(exc, "problem_mark", None)
        at = f" at line {where.line + 1}, column {where.column + 1}" if where else ""
        raise ConfigError("config", str(path), f"is not valid YAML{at}") from None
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
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        raise ConfigError(key, text, "is not a valid YAML value") from None
    is_number = isinstance(current, (int, float)) and not isinstance(current, bool)
    if is_number and isinstance(value, str) and _NUMBER_RE.match(value.strip()):
        value = float(value)
    return value


def _allowed_keys(node: Mapping, where: str) -> str:
    keys = ", ".join(sorted(map(str, node))) or "(none)"
    return f"unknown key; allowed keys at {where}: {keys}"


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


# ------------------------------------------------------------------------ validation

_TYPE_WORDS = {
    "number": "a number",
    "integer": "an integer",
    "string": "a string",
    "boolean": "true or false",
    "object": "a mapping",
    "array": "a list",
    "null": "null",
}

# When several checks fail at one key, report the most basic one first: a wrong type,
# then a non-finite number (-inf also fails "> 0", but "finite" says what is wrong).
_KEYWORD_RANK = {
    "type": 0,
    "finite": 0.5,
    "required": 1,
    "additionalProperties": 2,
    "enum": 3,
    "const": 3,
    "pattern": 4,
    "minItems": 5,
    "maxItems": 5,
}


def _dotted(path: Sequence[Any]) -> str:
    return ".".join(str(p) for p in path) or "(config)"


def _resolve_ref(root: dict, node: Any) -> Any:
    # Local refs only ("#/$defs/positive"): that is all the schema uses.
    seen = 0
    while isinstance(node, dict) and "$ref" in node and seen < 16:
        ref = node["$ref"]
        if not isinstance(ref, str) or not ref.startswith("#/"):
            break
        target: Any = root
        for token in ref[2:].split("/"):
            target = target[token.replace("~1", "/").replace("~0", "~")]
        node = {**target, **{k: v for k, v in node.items() if k != "$ref"}}
        seen += 1
    return node


def _subschema(root: dict, path: Sequence[Any]) -> dict | None:
    """The schema of the value at ``path`` (through properties, items and $ref)."""
    node: Any = root
    for part in path:
        node = _resolve_ref(root, node)
        if not isinstance(node, dict):
            return None
        if isinstance(part, int):
            node = node.get("items")
        else:
            node = node.get("properties", {}).get(part)
        if node is None:
            return None
    return node if isinstance(node, dict) else None


def _description(root: dict, path: Sequence[Any]) -> str:
    node = _subschema(root, path)
    if node is None:
        return ""
    if not (node.get("description") or _resolve_ref(root, node).get("description")):
        if path and isinstance(path[-1], int):  # a list item: say what the list is
            return _description(root, path[:-1])
    # The description sits beside the $ref at the property, so read it before resolving.
    desc = node.get("description") or _resolve_ref(root, node).get("description", "")
    return " ".join(str(desc).split())


def _with_description(root: dict, path: Sequence[Any], allowed: str) -> str:
    desc = _description(root, path)
    return f"{allowed} ({desc})" if desc else allowed


def _fmt_bound(value: Any) -> str:
    return repr(value) if isinstance(value, float) else str(value)


def _candidates(error: jsonschema.ValidationError, root: dict) -> list[tuple[list, str, ConfigError]]:
    """ConfigErrors (with their instance path and keyword) for one schema error."""
    path = list(error.absolute_path)
    kw = error.validator
    val = error.validator_value
    if kw == "additionalProperties" and isinstance(error.instance, dict):
        parent = _resolve_ref(root, error.schema) if isinstance(error.schema, dict) else {}
        known = parent.get("properties", {})
        extras = sorted((k for k in error.instance if k not in known), key=str)
        where = _dotted(path) if path else "top level"
        allowed = _allowed_keys(known, where)
        return [(path + [k], kw, ConfigError(_dotted(path + [k]), error.instance[k], allowed)) for k in extras]
    if kw == "required" and isinstance(error.instance, dict):
        missing = [k for k in val if k not in error.instance]
        return [
            (path + [k], kw, ConfigError(_dotted(path + [k]), MISSING, _with_description(root, path + [k], "required key is missing")))
            for k in missing
        ]
    if kw == "type":
        types = [val] if isinstance(val, str) else list(val)
        allowed = "must be " + " or ".join(_TYPE_WORDS.get(t, t) for t in types)
    elif kw == "minimum":
        allowed = f"must be >= {_fmt_bound(val)}"
    elif kw == "exclusiveMinimum":
        allowed = f"must be > {_fmt_bound(val)}"
    elif kw == "maximum":
        allowed = f"must be <= {_fmt_bound(val)}"
    elif kw == "exclusiveMaximum":
        allowed = f"must be < {_fmt_bound(val)}"
    elif kw == "enum":
        allowed = "must be one of " + ", ".join(repr(v) for v in val)
    elif kw == "const":
        allowed = f"must be {val!r}"
    elif kw == "pattern":
        allowed = f"must match the pattern {val}"
    elif kw == "minItems":
        allowed = f"must be a list of at least {val} item(s)"
    elif kw == "maxItems":
        allowed = f"must be a list of at most {val} item(s)"
    else:  # a keyword the schema may gain later: jsonschema's own words
        allowed = error.message
    return [(path, kw, ConfigError(_dotted(path), error.instance, _with_description(root, path, allowed)))]


def _path_sort_key(path: Sequence[Any]) -> tuple:
    # Shortest path first (a broken parent explains its children), then by key; list
    # indices sort numerically and before names.
    return (len(path), tuple((0, p, "") if isinstance(p, int) else (1, 0, str(p)) for p in path))


def _non_finite(node: Any, path: list) -> Iterable[list]:
    if isinstance(node, float) and not math.isfinite(node):
        yield path
    elif isinstance(node, dict):
        for k in node:
            yield from _non_finite(node[k], path + [k])
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _non_finite(v, path + [i])


def _is_strict_integer(checker: Any, instance: Any) -> bool:
    return isinstance(instance, int) and not isinstance(instance, bool)


# Draft 2020-12 counts 3.0 as an integer; the code that reads an integer key (a bounce
# count, a seed) would then get a float. The package is stricter than the Snakefile's
# validation here, never looser.
_Validator = jsonschema.validators.extend(
    jsonschema.Draft202012Validator,
    type_checker=jsonschema.Draft202012Validator.TYPE_CHECKER.redefine("integer", _is_strict_integer),
)


def _first_error(cfg: Mapping, schema: dict) -> ConfigError | None:
    validator = _Validator(schema)
    found: list[tuple[tuple, ConfigError]] = []
    for error in validator.iter_errors(cfg):
        for path, kw, exc in _candidates(error, schema):
            found.append(((_path_sort_key(path), _KEYWORD_RANK.get(kw, 9), kw, exc.allowed), exc))
    for path in _non_finite(cfg, []):
        exc = ConfigError(_dotted(path), _value_at(cfg, path), _with_description(schema, path, "must be finite"))
        found.append(((_path_sort_key(path), _KEYWORD_RANK["finite"], "finite", exc.allowed), exc))
    if not found:
        return None
    found.sort(key=lambda item: item[0])
    return found[0][1]


def _value_at(cfg: Any, path: Sequence[Any]) -> Any:
    for part in path:
        cfg = cfg[part]
    return cfg


def validate_config(cfg: Mapping, schema: dict | None = None) -> Mapping:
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
    if not isinstance(cfg, Mapping):
        raise ConfigError("(config)", cfg, "must be a mapping of keys to values")
    error = _first_error(cfg, schema)
    if error is not None:
        raise error
    _check_cross_fields(cfg, schema)
    return cfg


def _check_cross_fields(cfg: Mapping, schema: dict) -> None:
    low, high = cfg["study"]["stiffness_low"], cfg["study"]["stiffness_high"]
    if not low < high:
        raise ConfigError(
            "study.stiffness_low",
            low,
            _with_description(schema, ["study", "stiffness_low"], f"must be < study.stiffness_high = {_fmt_bound(high)}"),
        )
    orderings = [
        (["success", "judged"], ["success", "bounces"], "<="),
        (["perturbation", "impact"], ["perturbation", "bounces"], "<"),
        (["sensitivity", "startup_trials"], ["sensitivity", "trials"], "<="),
        (["matsuoka", "calibration", "startup_trials"], ["matsuoka", "calibration", "trials"], "<="),
    ]
    for section in (["eigen_sweep"], ["stability_region"], ["perturbation"], ["matsuoka", "stability_region"]):
        try:
            specs = _value_at(cfg, section)
        except (KeyError, IndexError, TypeError):
            continue
        for key, spec in specs.items():
            if isinstance(spec, Mapping) and {"start", "stop"} <= set(spec):
                orderings.append(([*section, key, "start"], [*section, key, "stop"], "<="))
    for section in (["sensitivity", "search_space"], ["matsuoka", "calibration", "search_space"]):
        try:
            specs = _value_at(cfg, section)
        except (KeyError, IndexError, TypeError):
            continue
        for name, spec in specs.items():
            if isinstance(spec, Mapping) and {"low", "high"} <= set(spec):
                orderings.append(([*section, name, "low"], [*section, name, "high"], "<"))
    for path, other, op in orderings:
        try:
            a, b = _value_at(cfg, path), _value_at(cfg, other)
        except (KeyError, IndexError, TypeError):
            continue
        if not (a < b if op == "<" else a <= b):
            raise ConfigError(_dotted(path), a, _with_description(schema, path, f"must be {op} {_dotted(other)} = {_fmt_bound(b)}"))
    cpg = cfg.get("matsuoka", {}).get("cpg")
    if cpg is not None:
        # Matsuoka's oscillation condition (MODEL 8): outside it the CPG settles to rest,
        # its period is undefined and the loop has no rhythm to follow.
        w_low, w_high = 1.0 + 1.0 / cpg["tau_ratio"], 1.0 + cpg["beta"]
        if not w_low < cpg["w"] < w_high:
            allowed = (f"must lie strictly between 1 + tau/tau' = {w_low:.6g} and 1 + beta = "
                       f"{w_high:.6g} (Matsuoka's oscillation condition, MODEL 8)")
            raise ConfigError("matsuoka.cpg.w", cpg["w"], _with_description(schema, ["matsuoka", "cpg", "w"], allowed))
    if cfg["impact"]["ball_stiffness_rule"] == "modal":
        # Imported here: the physics package must not be needed to read a config file.
        from bbstudy.model.ball import modal_forbidden_window

        w_low, w_high = modal_forbidden_window(
            cfg["ball"]["mass"], cfg["racket"]["mass"], cfg["impact"]["contact_time"]
        )
        for path in (["arm", "stiffness"], ["study", "stiffness_low"], ["study", "stiffness_high"]):
            k_r = _value_at(cfg, path)
            if w_low <= k_r <= w_high:
                allowed = (
                    f"must lie outside [{w_low:.10g}, {w_high:.10g}] N/m, where the modal rule "
                    f"has no positive ball stiffness (impact.ball_stiffness_rule = 'modal', MODEL 2)"
                )
                raise ConfigError(_dotted(path), k_r, _with_description(schema, path, allowed))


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
