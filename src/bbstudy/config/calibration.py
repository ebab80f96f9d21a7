"""What the Matsuoka calibration depends on: the keys it writes and the fingerprint of the
physics it was calibrated for (``matsuoka.calibration.calibrated_for``).

Design notes: ``docs/design.md``, section ``bbstudy.config.calibration``.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

from bbstudy.config import config_hash
from bbstudy.model import readings

__all__ = ["CALIBRATED_KEYS", "CALIBRATION_PHYSICS", "calibration_current", "calibration_fingerprint"]

#: search-space name -> key path (under ``matsuoka``) of each value the calibration writes
CALIBRATED_KEYS = {
    "arm_gain": ("arm", "gain"),
    "tonic_input": ("laws", "tonic_input"),
    "law_gain": ("laws", "gain"),
    "period_filter": ("laws", "period_filter"),
    "tau_ratio": ("cpg", "tau_ratio"),
    "coupling_gain": ("coupling", "gain"),
    "period_law": ("laws", "period_law"),
}

#: The config the calibration's success depends on, as key paths: the physics of the
#: ball, racket, arm and contact, the success criterion, how a contact ends, the
#: Matsuoka loop (less the values it calibrates, see :func:`calibration_fingerprint`),
#: the release distribution and the heights the loop must serve. Not in it: seeds,
#: tolerances, the search's own settings (trials, starts, ranges) and what other stages
#: do with the loop (its region grid, Floquet settings, start counts).
CALIBRATION_PHYSICS = (
    ("gravity",),
    ("ball",),
    ("racket",),
    ("arm",),
    ("impact",),
    ("success",),
    ("simulation", "contact_end"),
    ("matsuoka", "engine"),
    ("matsuoka", "cpg"),
    ("matsuoka", "arm"),
    ("matsuoka", "laws"),
    ("matsuoka", "coupling"),
    ("matsuoka", "start", "ball_height"),
    ("matsuoka", "start", "ball_velocity"),
    ("matsuoka", "start", "height_spread"),
    ("matsuoka", "start", "velocity_spread"),
    ("matsuoka", "calibration", "target_heights"),
)

#: Key paths the Matsuoka loop does not read: the options that do not reach it, and the
#: keys they own (:data:`bbstudy.model.readings.NOT_MATSUOKA`, from the options registry)
NOT_MATSUOKA = tuple(tuple(key.split(".")) for key in readings.NOT_MATSUOKA)

#: hex digits kept of the SHA-256 (48 bits: a collision needs ~1e7 configs)
DIGITS = 12


def _get(cfg: Mapping, path: tuple[str, ...]) -> Any:
    node: Any = cfg
    for key in path:
        node = node[key]
    return node


def calibration_fingerprint(cfg: Mapping, level: str = "low") -> str:
    """Fingerprint of the physics a calibration of ``cfg`` is made for.

    The values the calibration itself writes (:data:`CALIBRATED_KEYS`) are left out, so
    adopting its result keeps the fingerprint, and so are those the loop does not read
    (:data:`NOT_MATSUOKA`); any other value in :data:`CALIBRATION_PHYSICS` changes it.
    The calibration at K_high (``level="high"``, ``matsuoka.calibration.per_stiffness``)
    depends on ``study.stiffness_high`` too.

    Parameters
    ----------
    cfg : mapping
        A validated configuration.
    level : {'low', 'high'}
        The stiffness the calibration runs at.

    Returns
    -------
    fingerprint : str
        :data:`DIGITS` hex digits of :func:`bbstudy.config.config_hash` of those values.
    """
    picked = {".".join(path): copy.deepcopy(_get(cfg, path)) for path in CALIBRATION_PHYSICS}
    for section, key in CALIBRATED_KEYS.values():
        picked[f"matsuoka.{section}"].pop(key, None)
    for *parents, key in NOT_MATSUOKA:
        node = picked.get(".".join(parents))  # a section the fingerprint does not hold: nothing to drop
        if node is not None:
            node.pop(key, None)
    if level == "high":
        picked["study.stiffness_high"] = cfg["study"]["stiffness_high"]
    elif level != "low":
        raise ValueError(f"level {level!r} is not one of ('low', 'high')")
    return config_hash(picked)[:DIGITS]


def calibration_current(cfg: Mapping) -> bool:
    """Whether the configured Matsuoka values were calibrated for this config's physics
    (``matsuoka.calibration.calibrated_for`` equals :func:`calibration_fingerprint`), and,
    with ``per_stiffness``, K_high's too (``high_stiffness.calibrated_for``)."""
    cal = cfg["matsuoka"]["calibration"]
    current = cal.get("calibrated_for") == calibration_fingerprint(cfg)
    if cal.get("per_stiffness"):
        current &= (cal.get("high_stiffness") or {}).get("calibrated_for") == calibration_fingerprint(cfg, "high")
    return current
