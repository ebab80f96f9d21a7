"""The names of the racket models, their engines and the contact ends, once.

The command line (its ``choices``), the stages, the studies and the engines take these
names from here; the config schema's ``simulation.contact_end`` enum lists the same
contact ends (``tests/cli/test_registry.py`` checks it).
"""

from __future__ import annotations

__all__ = ["ALL_ENGINES", "CONTACT_ENDS", "ENGINES", "MODELS", "engines_of"]

#: Racket reference models: the sinusoid of the simplified model (MODEL 5, Fig. 8) and
#: the Matsuoka closed loop (MODEL 8, Fig. 7).
MODELS: tuple[str, ...] = ("sinus", "matsuoka")

#: The engines each model runs on. sinus: ``map`` (the discretized map, MODEL 5) or
#: ``ode`` (DOP853 with event location); matsuoka: ``ode`` (DOP853 reference), ``fast``
#: (the compiled DOP853) or ``exact`` (piecewise-affine propagation, compiled).
ENGINES: dict[str, tuple[str, ...]] = {
    "sinus": ("map", "ode"),
    "matsuoka": ("ode", "fast", "exact"),
}

#: Every engine name, in order of first appearance in :data:`ENGINES`.
ALL_ENGINES: tuple[str, ...] = tuple(dict.fromkeys(e for model in MODELS for e in ENGINES[model]))

#: How a contact ends in the continuous simulator (MODEL 4): at separation (the
#: default) or after the fixed contact time T_c (as the map assumes).
CONTACT_ENDS: tuple[str, ...] = ("separation", "fixed")


def engines_of(model: str) -> tuple[str, ...]:
    """The engines of ``model``; ``ValueError`` naming the models for an unknown one."""
    if model not in ENGINES:
        raise ValueError(f"model {model!r} is not one of {MODELS}")
    return ENGINES[model]
