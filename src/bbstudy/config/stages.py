"""The config each stage reads, once: the rules pass these slices through ``params:`` (so a
change reruns exactly the stages that read it), and the readings stage reuses a table of
the main run wherever a reading leaves its slice alone.

Design notes: ``docs/design.md``, section ``bbstudy.config.stages, bbstudy.stages.readings,
bbstudy.claims.readings``.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

from bbstudy.config.calibration import NOT_MATSUOKA
from bbstudy.config.errors import ConfigError
from bbstudy.config.readings import apply_reading

__all__ = [
    "PHYSICS_KEYS",
    "READING_TABLES",
    "STAGE_KEYS",
    "check_claims_replicates",
    "reading_dependencies",
    "reading_slice",
    "recomputed_tables",
    "stage_slice",
]

#: the sections every physics stage reads
PHYSICS_KEYS = ("gravity", "ball", "racket", "arm", "impact", "control", "actuator", "study")
_MONTE_CARLO = (*PHYSICS_KEYS, "restitution", "success", "starts")
_MATSUOKA = (*PHYSICS_KEYS, "success", "simulation", "matsuoka")
_SENSITIVITY = ("seed", *PHYSICS_KEYS, "sensitivity")

#: rule -> the config sections its stage reads ("seed": the root seed its seeds derive from)
STAGE_KEYS: dict[str, tuple[str, ...]] = {
    "fig3_data": (*PHYSICS_KEYS, "simulation", "fig3"),
    "eigen_sweep": (*PHYSICS_KEYS, "eigen_sweep"),
    "phase_plane": (*PHYSICS_KEYS, "phase_plane"),
    "boundary_curves": (*PHYSICS_KEYS, "eigen_sweep", "perturbation", "boundaries"),
    "perturbation_study": ("seed", *_MONTE_CARLO, "perturbation", "uncertainty"),
    "stability_region_shard": ("seed", *_MONTE_CARLO, "stability_region", "uncertainty"),
    "stability_region_merge": (*_MONTE_CARLO, "stability_region", "uncertainty"),
    "theory_vs_simulation": (*_MONTE_CARLO, "stability_region"),
    "sensitivity_study": _SENSITIVITY,
    "sensitivity_importances": _SENSITIVITY,
    "sensitivity_partial_dependence": _SENSITIVITY,
    "matsuoka_calibration": ("seed", *_MATSUOKA),
    "matsuoka_calibration_check": ("seed", *_MATSUOKA),
    "matsuoka_stability_shard": ("seed", *_MATSUOKA, "uncertainty"),
    "matsuoka_stability_merge": (*_MATSUOKA, "uncertainty"),
    "matsuoka_floquet": ("seed", *_MATSUOKA),
    "matsuoka_trajectories": _MATSUOKA,
    "claims": ("claims", "uncertainty"),
    # the nearest model: the cheap tables' sections, the thresholds, its search (seeded)
    "nearest": ("seed", *PHYSICS_KEYS, "eigen_sweep", "boundaries", "perturbation", "claims", "nearest"),
}

#: rule -> key paths inside its sections that its stage does not read: the options the
#: Matsuoka loop's stages leave out (the options registry, bbstudy.model.readings)
_IGNORED: dict[str, tuple[tuple[str, ...], ...]] = {
    rule: NOT_MATSUOKA for rule in STAGE_KEYS if rule.startswith("matsuoka_")
}

#: table a claim reads -> the rules that make it, in order (the readings stage runs them)
READING_TABLES: dict[str, tuple[str, ...]] = {
    "fig3_differences": ("fig3_data",),
    "phase_plane_fixed_points": ("phase_plane",),
    "eigen_sweep": ("eigen_sweep",),
    "sensitivity_importances": ("sensitivity_study", "sensitivity_importances"),
    "limit_cases": ("perturbation_study",),
    "boundary_curves": ("boundary_curves",),
    "stability_highest": ("stability_region_shard", "stability_region_merge"),
    "matsuoka_highest": ("matsuoka_stability_shard", "matsuoka_stability_merge"),
}


#: the fewest Monte Carlo replicates the claims stage judges on (an interval needs two)
MIN_CLAIMS_REPLICATES = 2


def check_claims_replicates(cfg: Mapping) -> None:
    """Refuse a config whose claims would stand on one replicate: a Monte Carlo check
    needs an interval over replicates (``uncertainty.replicates`` at least
    :data:`MIN_CLAIMS_REPLICATES`). Raises :class:`~bbstudy.config.errors.ConfigError`."""
    value = cfg["uncertainty"]["replicates"]
    if value < MIN_CLAIMS_REPLICATES:
        raise ConfigError(
            "uncertainty.replicates",
            value,
            f"must be at least {MIN_CLAIMS_REPLICATES} for the claims: a Monte Carlo check needs an interval over "
            "replicates (one replicate has none)",
        )


def stage_slice(cfg: Mapping, rule: str) -> dict[str, Any]:
    """The config ``rule``'s stage reads (:data:`STAGE_KEYS`, less what it ignores), a copy.

    Raises ``KeyError`` naming the known rules for an unknown ``rule``.
    """
    if rule not in STAGE_KEYS:
        raise KeyError(f"no config slice for rule {rule!r}; known: {', '.join(sorted(STAGE_KEYS))}")
    picked = {key: copy.deepcopy(cfg[key]) for key in STAGE_KEYS[rule]}
    for path in _IGNORED.get(rule, ()):
        node = picked
        for key in path[:-1]:
            node = node[key]
        node.pop(path[-1], None)
    return picked


def reading_slice(cfg: Mapping, table: str) -> dict[str, Any]:
    """The config the claim table ``table`` depends on: the slices of the rules that make
    it (:data:`READING_TABLES`), by rule."""
    return {rule: stage_slice(cfg, rule) for rule in READING_TABLES[table]}


def recomputed_tables(main: Mapping, reading: Mapping) -> tuple[str, ...]:
    """The claim tables a reading must compute itself: those whose config (:func:`reading_slice`)
    the reading's config ``reading`` changes from the main run's ``main``; every other one
    is the main run's, the same bytes."""
    return tuple(t for t in READING_TABLES if reading_slice(main, t) != reading_slice(reading, t))


def reading_dependencies(main: Mapping, name: str, *, extra: tuple[str, ...] = ()) -> dict[str, Any]:
    """The slice of the main config ``main`` that the reading ``name`` depends on: its own
    overrides (``readings.<name>``) and every section the rules of the tables it
    recomputes read (:func:`recomputed_tables`), with ``extra`` sections. As a rule's
    ``params: stage=``, it reruns the reading when one of those changes, and not when
    another reading's overrides or a section none of its tables reads does.

    Raises
    ------
    ConfigError
        The reading is not configured, or one of its overrides is invalid
        (:func:`bbstudy.config.readings.apply_reading`).
    """
    todo = recomputed_tables(main, apply_reading(main, name))
    sections = dict.fromkeys(key for table in todo for rule in READING_TABLES[table] for key in STAGE_KEYS[rule])
    picked = {key: copy.deepcopy(main[key]) for key in (*sections, *extra)}
    return picked | {"readings": {name: copy.deepcopy(main["readings"][name])}}
