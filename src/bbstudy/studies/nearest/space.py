"""The search space of the nearest model (config section ``nearest``), and the distance.

Each dimension is a dotted config key with a status (``stated`` by the paper, ``assumed``
by the model contract, a ``reading`` option) and either a plausible range ``[low,
high]`` on a ``scale`` (``log`` for positive physical values) or the ``values`` of a
categorical option (those of the options registry, :data:`bbstudy.model.readings.
OPTIONS`). A dimension may carry a ``grid``: the eigen grid's axis (a list) that follows
it, scaled by value / configured value (the grid's gains follow ``control.gain``, its
heights ``control.target_height``).

The distance of a parameter set from the configured one (the paper's point) is a
weighted L1 norm: each continuous dimension's change on its scale over its range's
width, each changed categorical 1, times the weight of the dimension's status
(``nearest.weights``: the paper's stated values cost the most to change).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from bbstudy.config import ConfigError, merge_config, validate_config
from bbstudy.model.ball import modal_forbidden_window
from bbstudy.model.readings import OPTIONS

__all__ = [
    "STATUSES",
    "Dimension",
    "apply_values",
    "changes",
    "dimensions",
    "distance",
    "get_key",
    "overrides",
    "reference_values",
    "trial_problem",
]

#: the statuses of a dimension, in the order of their usual weight
STATUSES = ("stated", "assumed", "reading")
#: the keys of the perturbation that a reading may move (Fig. 6's direction)
_PERTURBATION_VALUES = {"perturbation.factor"}


@dataclasses.dataclass(frozen=True)
class Dimension:
    """One dimension of the search (an item of ``nearest.dimensions``)."""

    key: str
    status: str
    source: str
    low: float | None = None
    high: float | None = None
    scale: str = "linear"
    choices: tuple | None = None  #: a categorical dimension's values (``values`` in the config)
    grid: str | None = None

    @property
    def categorical(self) -> bool:
        return self.choices is not None

    @property
    def options(self) -> tuple:
        """The values of a categorical dimension (``ValueError`` for a continuous one)."""
        if self.choices is None:
            raise ValueError(f"{self.key} is a continuous dimension: it has no values to choose from")
        return self.choices

    @property
    def ends(self) -> tuple[float, float]:
        """``(low, high)`` of a continuous dimension (``ValueError`` for a categorical one)."""
        if self.low is None or self.high is None:
            raise ValueError(f"{self.key} is a categorical dimension: it has no low and high")
        return self.low, self.high

    def position(self, value: float) -> float:
        """``value`` on the dimension's scale, 0 at ``low`` and 1 at ``high``."""
        low, high = self.ends
        if self.scale == "log":
            return (math.log(value) - math.log(low)) / (math.log(high) - math.log(low))
        return (value - low) / (high - low)

    def at(self, position: float) -> float:
        """The value at ``position`` on the scale (the inverse of :meth:`position`)."""
        low, high = self.ends
        if self.scale == "log":
            return math.exp(math.log(low) + position * (math.log(high) - math.log(low)))
        return low + position * (high - low)

    def step(self, value, reference) -> float:
        """The unweighted distance of ``value`` from ``reference``: the change on the
        scale over the range (continuous), 1 or 0 (categorical)."""
        if self.categorical:
            return 0.0 if value == reference else 1.0
        return abs(self.position(float(value)) - self.position(float(reference)))


def get_key(cfg: Mapping, key: str) -> Any:
    """The value at a dotted key (``KeyError`` naming the key when it is absent)."""
    node: Any = cfg
    for part in key.split("."):
        if not isinstance(node, Mapping) or part not in node:
            raise KeyError(key)
        node = node[part]
    return node


def _nested(key: str, value: Any) -> dict:
    out: Any = value
    for part in reversed(key.split(".")):
        out = {part: out}
    return out


def _number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def dimensions(cfg: Mapping) -> tuple[Dimension, ...]:
    """The dimensions of ``nearest.dimensions``, checked against the config.

    Raises
    ------
    ConfigError
        A key absent from the config or listed twice; a continuous dimension without
        ``low < high`` (``low > 0`` on a log scale), with the configured value outside
        its range, or whose ends the schema rejects; a categorical one with a value the
        options registry does not know (``perturbation.factor``: not a positive number),
        or without the configured value among its values; a ``grid`` that is not a
        list of numbers of the config.
    """
    out = []
    seen = set()
    for i, spec in enumerate(cfg["nearest"]["dimensions"]):
        where = f"nearest.dimensions.{i}"
        key = spec["key"]
        if key in seen:
            raise ConfigError(f"{where}.key", key, "must name each config key once")
        seen.add(key)
        try:
            current = get_key(cfg, key)
        except KeyError:
            raise ConfigError(f"{where}.key", key, "must be a dotted key of the config") from None
        if "values" in spec:
            out.append(_categorical(cfg, spec, where, current))
        else:
            out.append(_continuous(cfg, spec, where, current))
    return tuple(out)


def _categorical(cfg, spec, where, current) -> Dimension:
    key, values = spec["key"], tuple(spec["values"])
    if "low" in spec or "high" in spec:
        raise ConfigError(where, dict(spec), "has values (categorical) or low and high (continuous), not both")
    if key in OPTIONS:
        known = tuple(OPTIONS[key])
        bad = [v for v in values if v not in known]
        if bad:
            raise ConfigError(f"{where}.values", bad[0], f"must be a value of the option {key}: {list(known)}")
    elif key in _PERTURBATION_VALUES:
        bad = [v for v in values if not (_number(v) and v > 0)]
        if bad:
            raise ConfigError(f"{where}.values", bad[0], f"must be a positive number ({key})")
    else:
        options = ", ".join([*OPTIONS, *_PERTURBATION_VALUES])
        raise ConfigError(f"{where}.key", key, f"a categorical dimension must be a model option: {options}")
    if len(set(map(repr, values))) != len(values):
        raise ConfigError(f"{where}.values", list(values), "must list each value once")
    if current not in values:
        raise ConfigError(f"{where}.values", list(values), f"must hold the configured {key} = {current!r}")
    for v in values:  # each value valid alone (the schema's enum, a positive factor)
        _valid_with(cfg, key, v, f"{where}.values")
    return Dimension(key=key, status=spec["status"], source=spec["source"], choices=values)


def _continuous(cfg, spec, where, current) -> Dimension:
    key = spec["key"]
    if "low" not in spec or "high" not in spec:
        raise ConfigError(where, dict(spec), "needs low and high (a range), or values (a categorical option)")
    low, high, scale = float(spec["low"]), float(spec["high"]), spec.get("scale", "linear")
    if not _number(current):
        raise ConfigError(f"{where}.key", key, f"a range needs a number at {key}, not {current!r}")
    if not low < high:
        raise ConfigError(f"{where}.low", spec["low"], f"must be < {where}.high = {high:g}")
    if scale == "log" and low <= 0:
        raise ConfigError(f"{where}.low", spec["low"], "must be > 0 on a log scale")
    if not low <= current <= high:
        raise ConfigError(where, [low, high], f"must hold the configured {key} = {current!r}")
    grid = spec.get("grid")
    if grid is not None:
        try:
            axis = get_key(cfg, grid)
        except KeyError:
            raise ConfigError(f"{where}.grid", grid, "must be a dotted key of the config") from None
        if not (isinstance(axis, list) and axis and all(_number(x) for x in axis)):
            raise ConfigError(f"{where}.grid", grid, "must name a list of numbers (an axis of the eigen grid)")
        if current == 0:
            raise ConfigError(f"{where}.grid", grid, f"the grid is scaled by {key} / its configured value: not 0")
    dim = Dimension(key=key, status=spec["status"], source=spec["source"], low=low, high=high, scale=scale, grid=grid)
    for end in ("low", "high"):  # each end valid alone (a grid's scaled ends too)
        _valid_with(cfg, key, float(spec[end]), f"{where}.{end}", dim)
    return dim


def _valid_with(cfg, key, value, where, dim: Dimension | None = None) -> None:
    try:
        validate_config(apply_values(cfg, {key: value}, (dim,) if dim else ()))
    except ConfigError as error:
        raise ConfigError(where, value, f"{key} = {value!r} is not a valid config: {error.detail()}") from None


def reference_values(cfg: Mapping, dims: Iterable[Dimension]) -> dict[str, Any]:
    """The configured value of every dimension (the paper's point, distance 0)."""
    return {d.key: get_key(cfg, d.key) for d in dims}


def overrides(cfg: Mapping, values: Mapping[str, Any], dims: Sequence[Dimension]) -> dict[str, Any]:
    """The dotted overrides of a parameter set over ``cfg``: the dimensions it changes,
    then the grid axes that follow them (scaled lists), as a reading's ``{key: value}``."""
    changed = {d.key: values[d.key] for d in dims if values[d.key] != get_key(cfg, d.key)}
    return {**changed, **grid_overrides(cfg, changed, dims)}


def apply_values(cfg: Mapping, values: Mapping[str, Any], dims: Sequence[Dimension] = ()) -> dict:
    """``cfg`` with the dimensions' values (a reading's overrides), the grid axes that
    follow them scaled by value / configured value; not validated."""
    grids = {d.key: d.grid for d in dims if d.grid}
    update: dict = {}
    for key, value in values.items():
        update = merge_config(update, _nested(key, value))
        if grids.get(key):
            base = get_key(cfg, key)
            axis = get_key(cfg, grids[key])
            update = merge_config(update, _nested(grids[key], [float(x) * float(value) / float(base) for x in axis]))
    return merge_config(cfg, update) if update else copy.deepcopy(dict(cfg))


def grid_overrides(cfg: Mapping, values: Mapping[str, Any], dims: Sequence[Dimension]) -> dict[str, Any]:
    """The grid axes the changed dimensions move (``{grid key: the scaled list}``)."""
    out = {}
    for d in dims:
        if d.grid and d.key in values:
            base = float(get_key(cfg, d.key))
            out[d.grid] = [float(x) * float(values[d.key]) / base for x in get_key(cfg, d.grid)]
    return out


def distance(
    values: Mapping[str, Any], reference: Mapping[str, Any], dims: Sequence[Dimension], weights: Mapping[str, float]
) -> float:
    """The weighted L1 distance of ``values`` from ``reference`` (module docstring)."""
    return float(sum(weights[d.status] * d.step(values[d.key], reference[d.key]) for d in dims))


def changes(
    values: Mapping[str, Any], reference: Mapping[str, Any], dims: Iterable[Dimension], weights: Mapping[str, float]
) -> list[dict[str, Any]]:
    """Every changed dimension: ``key``, ``status``, ``reference``, ``value``, its
    ``relative`` change (value / reference - 1; None for a categorical or a zero
    reference) and its share of the distance (``cost``), by decreasing cost."""
    out = []
    for d in dims:
        v, r = values[d.key], reference[d.key]
        if v == r:
            continue
        relative = None if d.categorical or not r else float(v) / float(r) - 1.0
        cost = weights[d.status] * d.step(v, r)
        out.append({"key": d.key, "status": d.status, "reference": r, "value": v, "relative": relative, "cost": cost})
    return sorted(out, key=lambda c: -c["cost"])


def trial_problem(cfg: Mapping) -> str:
    """Why a trial's config is invalid, by the cross-field rules a search can break
    (``""``: none): K_low below K_high, the mass grid's start at most its stop, and under
    the modal ball stiffness every stiffness outside its forbidden window. The ranges'
    ends were validated alone (:func:`dimensions`); the nearest sets are validated whole."""
    low, high = cfg["study"]["stiffness_low"], cfg["study"]["stiffness_high"]
    if not low < high:
        return f"invalid_parameters: study.stiffness_low = {low:g} is not below study.stiffness_high = {high:g}"
    grid = cfg["eigen_sweep"]["ball_mass"]
    if not grid["start"] <= grid["stop"]:
        return f"invalid_parameters: eigen_sweep.ball_mass.start = {grid['start']:g} is above its stop"
    if cfg["impact"]["ball_stiffness_rule"] == "modal":
        w_low, w_high = modal_forbidden_window(
            cfg["ball"]["mass"], cfg["racket"]["mass"], cfg["impact"]["contact_time"]
        )
        for key in ("arm.stiffness", "study.stiffness_low", "study.stiffness_high"):
            k = get_key(cfg, key)
            if w_low <= k <= w_high:
                return (
                    f"invalid_parameters: {key} = {k:g} N/m lies in the modal rule's forbidden window "
                    f"[{w_low:.6g}, {w_high:.6g}] N/m (MODEL 2)"
                )
    return ""
