"""A batch of Matsuoka-loop runs as the compiled engines take and give it: the inputs as
fresh C arrays, the empty outputs, and the :class:`FastRuns` they become (no numba here).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from bbstudy.engines.fast.loop_law import NY, PARAM_DTYPE, LoopRows, LoopRules, LoopStarts

__all__ = ["SETTLE_RATIO", "SETTLE_WINDOW", "FastRuns", "batch_arrays", "batch_runs", "param_table"]

#: The early stop of :func:`simulate_fast` (``settle``): blocks of SETTLE_WINDOW apexes,
#: the largest state change of a block at most SETTLE_RATIO times the previous block's
#: (loop_law._settled_bound). On a sample of Fig. 7 runs the window hardly matters (2-6
#: stop the same runs, at bounce ~22 of 60) and 1 stopped a run that then failed. Not
#: exact: on the whole default grid (benchmarks/early_stop.py) 23 of 35 400 verdicts
#: differ from the full runs', runs that contract for a while and then drift off a slowly
#: unstable orbit; an exact stop needs that orbit's stability (its Jacobian), not the
#: run's history. So the Fig. 7 sweep leaves it off (matsuoka.stability_region.stop_settled).
SETTLE_WINDOW = 4
SETTLE_RATIO = 0.9


class FastRuns:
    """Per-run, per-bounce arrays from :func:`simulate_fast` (shape ``(N, n_bounces)``).

    ``apex`` [m], ``status`` codes, ``tonic`` and ``tau`` [s] in force from each end of
    contact, ``t`` [s] of each end of contact (from the release), ``t_apex`` [s] of each
    apex, ``apex_state`` ``(N, n, NY + 2)``: the state at each apex after the laws, then
    ``c`` and ``tau``;
    ``stopped`` ``(N,)``: the bounce after whose apex a run stopped early, -1 if it did
    not, and ``settled`` ``(N,)`` [m]: the bound on every later apex's distance from the
    target then (NaN if it did not stop; ``settle`` of :func:`simulate_fast`).
    """

    def __init__(self, **arrays):
        self.__dict__.update(arrays)


def param_table(params, N):
    """The parameter records of ``N`` runs as the kernels take them: a fresh C array of
    :data:`~.loop_law.PARAM_DTYPE` itself (whatever equivalent dtype ``params`` has), from
    one record (:func:`~.loop.param_row`) for every run or ``N`` of them."""
    params = np.asarray(params)
    if params.dtype.names != PARAM_DTYPE.names or params.ndim > 1:
        raise TypeError(f"parameters are a PARAM_DTYPE record (param_row) or a 1-d array of them, not {params.dtype}")
    table = np.empty(N, PARAM_DTYPE)
    table[...] = np.broadcast_to(params, (N,))  # field by field, into the one layout
    return table


def batch_arrays(states, tonic, tau, params, n_bounces, *, start_at_apex=False, t0=0.0, deadline=None, settle=None):
    """A batch's inputs and its empty outputs for a kernel of the loop (the arguments of
    :func:`simulate_fast`), as one namespace: ``N`` runs, the kernels' ``starts``
    (:data:`~.loop_law.LoopStarts`), ``rules`` (:data:`~.loop_law.LoopRules`) and
    ``rows`` (:data:`~.loop_law.LoopRows`)."""
    # Fresh writable C arrays, never views: numba types a read-only array (a broadcast
    # scalar, a single run's row) apart from a writable one, so views would compile and
    # cache a second signature of the kernel for some calls (warmup.warm_up compiles one).
    Y0 = np.array(np.atleast_2d(states), dtype=float, order="C")
    N = Y0.shape[0]
    n = int(n_bounces)
    rule = np.zeros(4)  # tolerance 0: no early stop
    if settle is not None:
        tolerance, judged = settle
        rule[:] = float(tolerance), float(judged), float(SETTLE_WINDOW), float(SETTLE_RATIO)
    stop = np.empty((N, 2))
    stop[:, 0], stop[:, 1] = -1.0, np.nan

    def column(value):
        return np.array(np.broadcast_to(np.asarray(value, float), (N,)), order="C")

    starts = LoopStarts(
        y0=Y0,
        c0=column(tonic),
        tau0=column(tau),
        params=param_table(params, N),
        t0=column(t0),
        deadline=column(np.nan if deadline is None else deadline),
    )
    rows = LoopRows(
        apex=np.full((N, n), np.nan),
        status=np.zeros((N, n), dtype=np.int64),
        tonic=np.full((N, n), np.nan),
        tau=np.full((N, n), np.nan),
        t_end=np.full((N, n), np.nan),
        t_apex=np.full((N, n), np.nan),
        apex_state=np.full((N, n, NY + 2), np.nan),
        stop=stop,
    )
    return SimpleNamespace(N=N, starts=starts, rules=LoopRules(n, bool(start_at_apex), rule), rows=rows)


def batch_runs(b, **extra):
    """The :class:`FastRuns` of a batch the kernel has filled (``extra``: more arrays)."""
    r = b.rows
    return FastRuns(
        apex=r.apex,
        status=r.status.astype(np.int16),
        tonic=r.tonic,
        tau=r.tau,
        t=r.t_end,
        t_apex=r.t_apex,
        apex_state=r.apex_state,
        stopped=r.stop[:, 0].astype(np.int64),
        settled=r.stop[:, 1],
        **extra,
    )
