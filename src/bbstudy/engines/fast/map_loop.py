"""The simplified model's batched map on a compiled kernel (:func:`.map_kernels._map_batch`).

The same cycle, laws, contact propagator and status logic as
:func:`bbstudy.engines.map.simulate_map` (the numpy reference, kept for checking), one
run per row (``prange``). The contact's mode decomposition stays in numpy
(:func:`bbstudy.model.contact.contact_modes`), once per distinct parameter set. Under
``racket.flight: persist`` (MODEL 9 item 1) the batch runs on its own kernel
(:func:`.map_kernels._persist_map_batch`), the reset kernel keeping its bits and signature.
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np

from bbstudy.engines.fast.map_kernels import MAP_FIELDS, PERSIST_MAP_FIELDS, _map_batch, _persist_map_batch
from bbstudy.engines.map import DIVERGENCE_BOUND, MapRun
from bbstudy.model.contact import contact_modes
from bbstudy.model.flight import racket_flight
from bbstudy.model.parameters import ImpactParameters

__all__ = ["map_parameter_sets", "simulate_map_compiled"]

#: the fields of ImpactParameters that name a model variant for a whole batch
_BATCH_NAMES = ("arm_law", "racket_flight")

#: the parameter table's columns read by the kernel (rows of P), besides the modes
_KERNEL_PARAMS = ("ball_radius", "gravity", "contact_time")
#: and by the persist kernel after them: the arm in flight (MODEL 9 item 1)
_PERSIST_PARAMS = ("flight_stiffness", "arm_damping", "racket_mass")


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
    persist = racket_flight(params) == "persist"  # MODEL 9 item 1: its own kernel
    starts = _start_arrays(amplitude, x_b, v_b, x_r)
    N, K = starts[0].shape[0], int(n_bounces)
    sets, index = map_parameter_sets(params, N)
    names = _KERNEL_PARAMS + (_PERSIST_PARAMS if persist else ())
    P = np.array(np.stack([getattr(sets, name) for name in names], axis=-1), np.float64, order="C")
    fields_out = PERSIST_MAP_FIELDS if persist else MAP_FIELDS
    out = np.empty((len(fields_out), N, K))
    status = np.empty((N, K), dtype=np.int8)
    (_persist_map_batch if persist else _map_batch)(
        *starts,
        index,
        P,
        _control_rows(control, N),
        *_mode_arrays(contact_modes(sets)),
        float(DIVERGENCE_BOUND),
        out,
        status,
    )
    return MapRun(status=status, **{name: out[f] for f, name in enumerate(fields_out)})


def _start_arrays(amplitude, x_b, v_b, x_r):
    """``(A, x_b, v_b, x_r)`` at the end of contact 0 as fresh writable C arrays of
    float64, never views: numba types a read-only or strided array apart, and would
    compile a second signature (warmup.warm_up compiles one)."""
    A = np.array(np.array(amplitude, float, ndmin=1).ravel(), dtype=np.float64, order="C")
    rest = (np.array(np.broadcast_to(np.asarray(a, float), A.shape), np.float64, order="C") for a in (x_b, v_b, x_r))
    return (A, *rest)


def _control_rows(control, n):
    """The kernels' control rows: gain, target height, amplitude cap, velocity cap."""
    ctrl = np.empty((n, 4))
    ctrl[:, 0] = np.broadcast_to(np.asarray(control.gain, float), (n,))
    ctrl[:, 1] = np.broadcast_to(np.asarray(control.target_height, float), (n,))
    ctrl[:, 2] = control.amplitude_cap
    ctrl[:, 3] = control.velocity_cap
    return ctrl


def _mode_arrays(modes):
    """The contact's modes per parameter set, as the kernels take them: eigenvalues,
    eigenvectors, inverse, constant and forcing weights, whether the arm law forces the
    racket (bbstudy.model.contact.arm_law_terms: none for the impedance law) with its
    weights and spring, and which sets are valid."""
    mu, V, W, cw, fw = (
        np.array(a, np.complex128, order="C")
        for a in (modes.eigenvalues, modes.eigenvectors, modes.inverse, modes.constant_weights, modes.forcing_weights)
    )
    racket_forced = modes.racket_weights is not None
    rw = np.zeros_like(fw)
    rs = np.zeros(fw.shape[0])
    if racket_forced:
        rw[:] = modes.racket_weights
        rs[:] = modes.racket_spring
    return mu, V, W, cw, fw, racket_forced, rw, rs, np.array(modes.valid, np.bool_, order="C")
