"""Compile the kernels into numba's cache ahead of use, by group (what a job runs).

Jobs that start together on an empty cache would each compile the same kernels (tens of
seconds each); after :func:`warm_up` they all load the cached machine code. Every call of
the kernels goes through :func:`bbstudy.engines.fast.simulate_fast`,
:func:`bbstudy.engines.fast.simulate_map_compiled` or the exact engine's entry points,
which hand them one argument signature each, so compiling them for an empty batch
compiles what every run uses.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import time
from typing import Any

import numpy as np

from bbstudy.engines.fast import (
    CACHE_DIR,
    NY,
    dop853,
    exact,
    map_kernels,
    simulate_fast,
    simulate_map_compiled,
)
from bbstudy.engines.fast.loop_law import PARAM_DTYPE, param_record
from bbstudy.io.kernel_sources import kernel_fingerprint
from bbstudy.model.parameters import ControlParameters, ImpactParameters

__all__ = ["KERNEL_GROUPS", "kernels_fingerprint", "warm_up"]

#: any parameter set: the map's kernel has one signature whatever the numbers
_UNIT_IMPACT = ImpactParameters(
    ball_mass=1.0,
    ball_radius=1.0,
    ball_stiffness=1.0,
    ball_damping=1.0,
    racket_mass=1.0,
    arm_stiffness=1.0,
    arm_damping=1.0,
    contact_time=1.0,
    gravity=1.0,
)


def _warm_dop853():
    """The Matsuoka loop on the compiled DOP853: its batch, warm-up and CPG measurement."""
    simulate_fast(np.zeros((0, NY)), np.zeros(0), np.zeros(0), np.zeros(0, PARAM_DTYPE), 1)
    # the warm-up kernel, with the argument types of loop.warmup_states, over no time
    dop853._warm_generator(np.zeros(NY - 2), 1.0, 1.0, param_record(), 0.0, 1e-12, 1e-12, np.empty(NY - 2))
    # the CPG measurement of loop.cpg_constants_fast, with its argument types, over no time
    p = param_record(fill=1.0)
    dop853._cpg_crossings(np.zeros(4), p, 0.0, 0.0, 0.0, 1e-11, 1e-12, np.empty(0), np.empty((0, 4)))
    dop853._cpg_zeta(np.zeros(4), np.zeros(1), p, 1e-11, 1e-12, np.empty(1))
    return (dop853._run_batch, dop853._warm_generator, dop853._cpg_crossings, dop853._cpg_zeta)


def _warm_map():
    """The simplified model's map kernel through its entry point, on an empty batch under
    each racket in flight (reset, persist: one signature)."""
    for impact in (_UNIT_IMPACT, dataclasses.replace(_UNIT_IMPACT, racket_flight="persist", flight_stiffness=1.0)):
        simulate_map_compiled(
            np.zeros(0),
            np.zeros(0),
            np.zeros(0),
            np.zeros(0),
            1,
            impact,
            ControlParameters(gain=0.0, target_height=0.0),
        )
    return (map_kernels._map_batch,)


def _warm_exact():
    """The exact engine: its batch (an empty one builds no shared pieces: those too, for
    no parameter set), and its warm-up and CPG measurement with their callers' argument
    types, over no time."""
    p = param_record(fill=1.0)
    exact.simulate_exact(np.zeros((0, NY)), np.zeros(0), np.zeros(0), np.zeros(0, PARAM_DTYPE), 1)
    exact.build_groups(np.zeros(0, PARAM_DTYPE), np.zeros(0), exact.THETA, exact.new_pieces(1))
    exact.warm_generator(np.zeros(NY - 2), 1.0, 1.0, p, 0.0, np.empty(NY - 2))
    exact.cpg_measure(np.zeros(exact.NZ), p, 0.0, 0.0, np.empty(0), np.empty((0, 4)), 1, np.empty(1))
    exact.cpg_sample(np.zeros(exact.NZ), p, np.empty(0), np.empty(0))
    return (exact.run_batch, exact.build_groups, exact.warm_generator, exact.cpg_measure, exact.cpg_sample)


#: the kernels by what they integrate, each group compiled by one function: a job warms up
#: the groups its stage runs (bbstudy.stages.kernel_groups), each under its own lock
_WARM = {"map": _warm_map, "exact": _warm_exact, "dop853": _warm_dop853}
KERNEL_GROUPS = tuple(_WARM)


def kernels_fingerprint() -> dict[str, Any]:
    """What numba's cache of the kernels depends on: numba's version and the
    ``fingerprint`` of every module the kernels read and of the versions of the packages
    they import (:func:`bbstudy.io.kernel_sources.kernel_fingerprint`, which names the
    cache folder)."""
    return {"numba": importlib.metadata.version("numba"), "fingerprint": kernel_fingerprint()}


def warm_up(groups=KERNEL_GROUPS) -> dict[str, Any]:
    """Compile (or load from the cache) the kernels of ``groups`` (of
    :data:`KERNEL_GROUPS`: ``map``, the simplified model's map; ``exact``, the Matsuoka
    loop's exact engine; ``dop853``, the loop on the compiled DOP853) for the signatures
    their entry points use, on empty batches and over no time (nothing runs).

    Returns
    -------
    info : dict
        ``cache_dir`` (numba's folder for this fingerprint), ``cache_base`` (the folder
        it is in), the :func:`kernels_fingerprint`, the ``groups``, the compiled
        ``signatures``, ``loaded`` (True when the cache already held them) and ``seconds``.
    """
    unknown = sorted(set(groups) - set(_WARM))
    if unknown:
        raise ValueError(f"kernel groups {unknown} are not among {KERNEL_GROUPS}")
    t0 = time.perf_counter()
    compiled = [kernel for group in groups for kernel in _WARM[group]()]
    hits = sum(sum(k.stats.cache_hits.values()) for k in compiled)
    misses = sum(sum(k.stats.cache_misses.values()) for k in compiled)
    return {
        "cache_dir": str(CACHE_DIR),
        "cache_base": str(CACHE_DIR.parent),
        **kernels_fingerprint(),
        "groups": list(groups),
        "signatures": [str(sig) for k in compiled for sig in k.signatures],
        "loaded": bool(hits) and not misses,
        "seconds": round(time.perf_counter() - t0, 3),
    }
