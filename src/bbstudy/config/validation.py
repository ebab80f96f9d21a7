"""Validation of a configuration: JSON-schema errors as one-line :class:`ConfigError`
messages, and the rules a JSON Schema cannot say.

Those rules, checked after the schema: every number is finite; with
``impact.ball_stiffness_rule: modal`` every arm stiffness lies outside the modal rule's
forbidden window (MODEL.md 2); ``study.stiffness_low < study.stiffness_high``, startup
trials at most the trials, every grid's ``start <= stop`` and every search range's
``low < high``; the Matsuoka CPG oscillates, ``1 + tau/tau' < w < 1 + beta`` (MODEL.md 8).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import jsonschema

from bbstudy.config.errors import MISSING, ConfigError, _allowed_keys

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
    "maxProperties": 5,
    "maxLength": 4,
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
        node = node.get("items") if isinstance(part, int) else node.get("properties", {}).get(part)
        if node is None:
            return None
    return node if isinstance(node, dict) else None


def _description(root: dict, path: Sequence[Any]) -> str:
    node = _subschema(root, path)
    if node is None:
        return ""
    if (
        not (node.get("description") or _resolve_ref(root, node).get("description"))
        and path
        and isinstance(path[-1], int)
    ):  # a list item without its own description: say what the list is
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
    # the schema keyword and its value: set on every error that validation raises
    kw = str(error.validator)
    val: Any = error.validator_value
    if kw == "additionalProperties" and isinstance(error.instance, dict):
        parent = _resolve_ref(root, error.schema) if isinstance(error.schema, dict) else {}
        known = parent.get("properties", {})
        extras = sorted((k for k in error.instance if k not in known), key=str)
        where = _dotted(path) if path else "top level"
        allowed = _allowed_keys(known, where)
        return [([*path, k], kw, ConfigError(_dotted([*path, k]), error.instance[k], allowed)) for k in extras]
    if kw == "required" and isinstance(error.instance, dict):
        missing = [k for k in val if k not in error.instance]
        return [
            (
                [*path, k],
                kw,
                ConfigError(
                    _dotted([*path, k]), MISSING, _with_description(root, [*path, k], "required key is missing")
                ),
            )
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
    elif kw == "maxLength":
        allowed = f"must be at most {val} characters"
    elif kw == "minItems":
        allowed = f"must be a list of at least {val} item(s)"
    elif kw == "maxItems":
        allowed = f"must be a list of at most {val} item(s)"
    elif kw == "maxProperties":
        allowed = (
            f"must have at most {val} entries, not {len(error.instance) if isinstance(error.instance, dict) else '?'}"
        )
    else:  # a keyword the schema may gain later: jsonschema's own words (which may hold the value)
        allowed = error.message if len(error.message) <= 200 else error.message[:200] + "..."
    return [(path, kw, ConfigError(_dotted(path), error.instance, _with_description(root, path, allowed)))]


def _path_sort_key(path: Sequence[Any]) -> tuple:
    # Shortest path first (a broken parent explains its children), then by key; list
    # indices sort numerically and before names.
    return (len(path), tuple((0, p, "") if isinstance(p, int) else (1, 0, str(p)) for p in path))


def _too_large(value: Any) -> bool:
    # An integer beyond a double's range (a 400-digit ball mass) has no float: every
    # computation would overflow, so it fails like inf does.
    if isinstance(value, int) and not isinstance(value, bool):
        try:
            float(value)
        except OverflowError:
            return True
    return False


def _non_finite(node: Any, path: list) -> Iterable[list]:
    if (isinstance(node, float) and not math.isfinite(node)) or _too_large(node):
        yield path
    elif isinstance(node, dict):
        for k in node:
            yield from _non_finite(node[k], [*path, k])
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _non_finite(v, [*path, i])


def _is_strict_integer(checker: Any, instance: Any) -> bool:
    return isinstance(instance, int) and not isinstance(instance, bool)


# Draft 2020-12 counts 3.0 as an integer; the code that reads an integer key (a bounce
# count, a seed) would then get a float. The package is stricter than the Snakefile's
# validation here, never looser.
_Validator = jsonschema.validators.extend(
    jsonschema.Draft202012Validator,
    type_checker=jsonschema.Draft202012Validator.TYPE_CHECKER.redefine("integer", _is_strict_integer),
)


def first_error(cfg: Mapping, schema: dict) -> ConfigError | None:
    validator = _Validator(schema)
    found: list[tuple[tuple, ConfigError]] = []
    for error in validator.iter_errors(cfg):
        for path, kw, exc in _candidates(error, schema):
            found.append(((_path_sort_key(path), _KEYWORD_RANK.get(kw, 9), kw, exc.allowed), exc))
    for path in _non_finite(cfg, []):
        value = _value_at(cfg, path)
        allowed = "must be finite" + (" (within a double's range, below 1.8e308)" if _too_large(value) else "")
        exc = ConfigError(_dotted(path), value, _with_description(schema, path, allowed))
        found.append(((_path_sort_key(path), _KEYWORD_RANK["finite"], "finite", exc.allowed), exc))
    if not found:
        return None
    found.sort(key=lambda item: item[0])
    return found[0][1]


def _value_at(cfg: Any, path: Sequence[Any]) -> Any:
    for part in path:
        cfg = cfg[part]
    return cfg


def check_config(cfg: Mapping, schema: dict) -> None:
    """Raise a :class:`ConfigError` for the first problem of ``cfg`` under ``schema`` and the
    rules above (:func:`bbstudy.config.validate_config` says which problem is first)."""
    if not isinstance(cfg, Mapping):
        raise ConfigError("(config)", cfg, "must be a mapping of keys to values")
    error = first_error(cfg, schema)
    if error is not None:
        raise error
    _check_cross_fields(cfg, schema)


def _check_cross_fields(cfg: Mapping, schema: dict) -> None:
    """The rules between fields the schema cannot state, in this order (the first broken
    one is the error)."""
    for check in (
        _check_calibration,
        _check_stiffness_order,
        _check_orderings,
        _check_actuator,
        _check_readings_include,
        _check_cpg,
        _check_modal_window,
    ):
        check(cfg, schema)


def _check_calibration(cfg: Mapping, schema: dict) -> None:
    calibration = cfg["matsuoka"]["calibration"]
    if calibration["per_stiffness"] and calibration.get("high_stiffness") is None:
        raise ConfigError(
            "matsuoka.calibration.high_stiffness",
            None,
            "per_stiffness: true needs the values calibrated at K_high (`make calibrate` writes them)",
        )


def _check_stiffness_order(cfg: Mapping, schema: dict) -> None:
    low, high = cfg["study"]["stiffness_low"], cfg["study"]["stiffness_high"]
    if not low < high:
        raise ConfigError(
            "study.stiffness_low",
            low,
            _with_description(
                schema, ["study", "stiffness_low"], f"must be < study.stiffness_high = {_fmt_bound(high)}"
            ),
        )


def _orderings(cfg: Mapping) -> list[tuple[list, list, str]]:
    """Every pair of values one of which must not exceed the other: ``(path, other, op)``."""
    orderings = [
        (["success", "judged"], ["success", "bounces"], "<="),
        (["perturbation", "impact"], ["perturbation", "bounces"], "<"),
        (["sensitivity", "startup_trials"], ["sensitivity", "trials"], "<="),
        (["matsuoka", "calibration", "startup_trials"], ["matsuoka", "calibration", "trials"], "<="),
    ]
    for section in (
        ["eigen_sweep"],
        ["stability_region"],
        ["perturbation"],
        ["matsuoka", "stability_region"],
        ["boundaries"],
    ):
        try:
            specs = _value_at(cfg, section)
        except (KeyError, IndexError, TypeError):
            continue
        for key, spec in specs.items():
            if isinstance(spec, Mapping) and {"start", "stop"} <= set(spec):
                orderings.append(([*section, key, "start"], [*section, key, "stop"], "<="))
    for section in (["sensitivity", "search_space"], ["matsuoka", "calibration", "search_space"], ["boundaries"]):
        try:
            specs = _value_at(cfg, section)
        except (KeyError, IndexError, TypeError):
            continue
        for name, spec in specs.items():
            if isinstance(spec, Mapping) and {"low", "high"} <= set(spec):
                orderings.append(([*section, name, "low"], [*section, name, "high"], "<"))
    return orderings


def _check_orderings(cfg: Mapping, schema: dict) -> None:
    for path, other, op in _orderings(cfg):
        try:
            a, b = _value_at(cfg, path), _value_at(cfg, other)
        except (KeyError, IndexError, TypeError):
            continue
        if not (a < b if op == "<" else a <= b):
            raise ConfigError(
                _dotted(path), a, _with_description(schema, path, f"must be {op} {_dotted(other)} = {_fmt_bound(b)}")
            )


def _check_actuator(cfg: Mapping, schema: dict) -> None:
    actuator = cfg.get("actuator")
    if actuator is not None and actuator["limit"] != "none" and actuator["max"] is None:
        path = ["actuator", "max"]
        allowed = f"must be a number > 0 or {{needed_at_height: h}} with actuator.limit = {actuator['limit']}"
        raise ConfigError(_dotted(path), None, _with_description(schema, path, allowed))


def _check_readings_include(cfg: Mapping, schema: dict) -> None:
    include = cfg.get("readings_stage", {}).get("include", "all")
    for i, name in enumerate([] if include == "all" else include):
        if name not in (cfg.get("readings") or {}):
            path = ["readings_stage", "include", i]
            allowed = f"must name a configured reading: {', '.join(cfg.get('readings') or {}) or 'none'}"
            raise ConfigError(_dotted(path), name, allowed)


def _check_cpg(cfg: Mapping, schema: dict) -> None:
    cpg = cfg.get("matsuoka", {}).get("cpg")
    if cpg is not None:
        # Matsuoka's oscillation condition (MODEL 8): outside it the CPG settles to rest,
        # its period is undefined and the loop has no rhythm to follow.
        w_low, w_high = 1.0 + 1.0 / cpg["tau_ratio"], 1.0 + cpg["beta"]
        if not w_low < cpg["w"] < w_high:
            allowed = (
                f"must lie strictly between 1 + tau/tau' = {w_low:.6g} and 1 + beta = "
                f"{w_high:.6g} (Matsuoka's oscillation condition, MODEL 8)"
            )
            raise ConfigError("matsuoka.cpg.w", cpg["w"], _with_description(schema, ["matsuoka", "cpg", "w"], allowed))


def _check_modal_window(cfg: Mapping, schema: dict) -> None:
    if cfg["impact"]["ball_stiffness_rule"] == "modal":
        # Imported here: reading a config file needs neither the physics nor numpy (the
        # CLI starts without them, about 50 ms); only the modal rule needs the window.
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
