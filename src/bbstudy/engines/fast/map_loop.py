"""The simplified model's batched map on a compiled kernel (:func:`.map_kernels._map_batch`).

The same cycle, laws, contact propagator and status logic as
:func:`bbstudy.engines.map.simulate_map` (the numpy reference, kept for checking), one
run per row (``prange``). The contact's mode decomposition stays in numpy
(:func:`bbstudy.model.contact.contact_modes`), once per distinct parameter set. The
kernel reads a batch through two named tuples built here (:func:`map_runs`,
:func:`map_sets`).
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np

from bbstudy.engines.fast.map_kernels import (
    MAP_FIELDS,
    PERSIST_MAP_FIELDS,
    MapRuns,
    MapSets,
    _contact_factors,
    _map_batch,
)
from bbstudy.engines.map import DIVERGENCE_BOUND, MapRun
from bbstudy.model.contact import contact_modes
from bbstudy.model.flight import racket_flight
from bbstudy.model.parameters import ImpactParameters

__all__ = ["map_parameter_sets", "map_runs", "map_sets", "simulate_map_compiled"]

#: the fields of ImpactParameters that name a model variant for a whole batch
_BATCH_NAMES = ("arm_law", "racket_flight")

#: the fields of MapSets taken from the parameter sets as they are
_SET_FIELDS = {
    "radius": "ball_radius",
    "gravity": "gravity",
    "contact_time": "contact_time",
    "flight_stiffness": "flight_stiffness",
    "flight_damping": "arm_damping",
    "racket_mass": "racket_mass",
}


def map_parameter_sets(params, n):
    """The distinct parameter sets of a batch of ``n`` runs and each run's set.

    Parameters
    ----------
    params : ImpactParameters
        Fields scalar or of shape ``(n,)``.
    n : int
        Number of runs.

    Returns
    -------
    sets : ImpactParameters
        Fields of shape ``(U,)``, ``U`` the number of distinct sets (1 when every field
        is scalar).
    index : ndarray of int64, shape (n,)
        The set of each run.
    """
    # the numbers; the arm law and the racket's flight are one name each for the whole batch
    named = {name: getattr(params, name) for name in _BATCH_NAMES}
    names = [f.name for f in fields(ImpactParameters) if f.name not in named]

    def parameter_sets(columns):
        return ImpactParameters(**dict(zip(names, columns, strict=True)), **named)

    values = [np.asarray(getattr(params, name), float) for name in names]
    if all(v.ndim == 0 for v in values):
        return parameter_sets(v.reshape(1) for v in values), np.zeros(n, np.int64)
    table = np.stack([np.broadcast_to(v, (n,)) for v in values], axis=-1)
    # the same bits give the same modes: decompose each distinct row once. Grouped by bit
    # pattern (0.0 and -0.0 apart, like NaNs alike), by a lexsort: np.unique(axis=0) takes
    # ~0.3 s at n = 1e5, more than the kernel's parameter-free part of a short run
    bits = table.view(np.int64)
    if n == 0 or (bits == bits[0]).all():
        return parameter_sets(v.reshape(1) for v in table[:1].T), np.zeros(n, np.int64)
    order = np.lexsort(bits.T[::-1])
    ordered = bits[order]
    first = np.ones(n, dtype=bool)
    first[1:] = (ordered[1:] != ordered[:-1]).any(axis=1)
    index = np.empty(n, np.int64)
    index[order] = np.cumsum(first) - 1
    return parameter_sets(table[order[first]].T), index


def simulate_map_compiled(amplitude, x_b, v_b, x_r, n_bounces, params, control, schedule=None):
    """:func:`bbstudy.engines.map.simulate_map` on the compiled kernel.

    Parameters
    ----------
    amplitude, x_b, v_b, x_r : ndarray, shape (N,)
        State at the end of contact 0 [m, m, m/s, m]
        (:func:`bbstudy.engines.map.start_state`).
    n_bounces : int
        Number of rows ``K`` per run.
    params : ImpactParameters
        Fields scalar or of shape ``(N,)``.
    control : ControlParameters
        ``gain`` [-] and ``target_height`` [m], scalar or of shape ``(N,)``.
    schedule : None
        Parameters that change between cycles are not supported (use the numpy map).

    Returns
    -------
    MapRun
        As :func:`~bbstudy.engines.map.simulate_map` returns it; the values agree with
        it to round-off, the status codes row for row (tests/engines/test_map_compiled.py).
    """
    if schedule is not None:
        raise NotImplementedError("simulate_map_compiled runs one parameter set per run: use simulate_map")
    persist = racket_flight(params) == "persist"  # MODEL 9 item 1
    runs = map_runs(amplitude, x_b, v_b, x_r, control)
    N, K = runs.amplitude.shape[0], int(n_bounces)
    sets, index = map_parameter_sets(params, N)
    runs = runs._replace(set_index=index)
    fields_out = PERSIST_MAP_FIELDS if persist else MAP_FIELDS
    out = np.empty((len(fields_out), N, K))
    status = np.empty((N, K), dtype=np.int8)
    _map_batch(runs, map_sets(sets), persist, float(DIVERGENCE_BOUND), out, status)
    return MapRun(status=status, **{name: out[f] for f, name in enumerate(fields_out)})


def map_runs(amplitude, x_b, v_b, x_r, control, set_index=None):
    """The kernel's :data:`~.map_kernels.MapRuns` of a batch: the state at the end of
    contact 0 (as fresh writable C arrays of float64, never views: numba types a read-only
    or strided array apart, and would compile a second signature), each run's parameter
    set (``set_index``, zeros when omitted) and its control (``gain`` [-],
    ``target_height`` [m], the actuator's caps, bbstudy.model.control.ControlParameters)."""
    A = np.array(np.array(amplitude, float, ndmin=1).ravel(), dtype=np.float64, order="C")
    n = A.shape[0]

    def column(value):
        return np.array(np.broadcast_to(np.asarray(value, float), (n,)), np.float64, order="C")

    return MapRuns(
        amplitude=A,
        x_b=column(x_b),
        v_b=column(v_b),
        x_r=column(x_r),
        set_index=np.zeros(n, np.int64) if set_index is None else np.asarray(set_index, np.int64),
        gain=column(control.gain),
        target=column(control.target_height),
        amplitude_cap=column(control.amplitude_cap),
        velocity_cap=column(control.velocity_cap),
    )


def map_sets(sets):
    """The kernel's :data:`~.map_kernels.MapSets` of the parameter sets ``sets``
    (ImpactParameters of fields ``(U,)``, :func:`map_parameter_sets`): their numbers, the
    contact's modes and factors, and the arm law's forcing on the racket (zero weights
    where the law has none, bbstudy.model.contact.racket_forcing)."""
    modes = contact_modes(sets)
    mu, V, W, cw, fw = (
        np.array(a, np.complex128, order="C")
        for a in (modes.eigenvalues, modes.eigenvectors, modes.inverse, modes.constant_weights, modes.forcing_weights)
    )
    U = fw.shape[0]
    rw, spring = np.zeros_like(fw), np.zeros(U)
    if modes.racket_weights is not None:
        rw[:] = modes.racket_weights
        spring[:] = modes.racket_spring
    numbers = {name: np.array(getattr(sets, source), np.float64, order="C") for name, source in _SET_FIELDS.items()}
    eT, ct = _contact_factors(numbers["contact_time"], mu, cw)
    return MapSets(
        **numbers,
        valid=np.array(modes.valid, np.bool_, order="C"),
        mu=mu,
        V=V,
        W=W,
        eT=eT,
        ct=ct,
        fw=fw,
        rw=rw,
        inertia=np.full(U, float(modes.racket_inertia)),
        spring=spring,
    )
