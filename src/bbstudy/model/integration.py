"""The one integrator of the continuous models, DOP853 with a step limit.

Every numerical integration of the package (the continuous simulator's flights and
contacts, the Matsuoka warm-up, the CPG measurement) goes through :func:`integrate`:
scipy's DOP853, step for step, except that one call stops after :data:`MAX_STEPS`
accepted steps and reports a failure (``solve_ivp`` status -1, message
:data:`STEP_LIMIT_MESSAGE`), which the simulators record as a failed row with reason
``solver`` (:mod:`bbstudy.model.status`). An explicit method on a very stiff system (a
racket of 1e-12 kg: time constants of 1e-13 s over a 25 ms contact) would otherwise take
~1e10 steps, hours for one run. The fast engine (:mod:`bbstudy.engines.fast`) counts its
steps per segment the same way with the same limit, so both engines fail the same runs.

The limit is on steps, not on wall time: a step count is deterministic, so a run fails
(or not) the same way on every machine.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import DOP853, solve_ivp
from scipy.optimize import OptimizeResult

#: most accepted DOP853 steps of one integration segment (one ``solve_ivp`` call: a
#: flight to the apex, from the apex to the contact, a contact, the warm-up). The default
#: runs need at most ~800 (the 5 s warm-up), a flight under 100, a contact under 20.
#: At the limit the reference simulator has spent 1 to 4 s of wall time on the segment.
MAX_STEPS = 10_000

#: the step limit of the CPG measurement (:func:`bbstudy.model.matsuoka.measure_cpg`),
#: which integrates 80 nominal periods at once (~10 000 steps at the defaults; ~10 s of
#: wall time at the limit, once per CPG constants and process: the result is cached)
MAX_STEPS_CPG = 50_000

#: the smallest relative tolerance DOP853 uses: scipy raises a smaller ``rtol`` to it (and
#: warns); the fast engine does the same (``bbstudy.engines.fast.loop.simulate_fast``)
RTOL_FLOOR = 100 * np.finfo(float).eps

#: ``solve_ivp``'s message when a call stopped at its step limit
STEP_LIMIT_MESSAGE = "step limit: more than max_steps accepted steps (bbstudy.model.integration.MAX_STEPS)"

#: ``solve_ivp``'s message when a call stopped on a non-finite time, step or state
NON_FINITE_MESSAGE = "non-finite time, step size or state"


class BoundedDOP853(DOP853):
    """scipy's DOP853 that fails after ``max_steps`` accepted steps, or on a NaN step.

    Identical steps to :class:`scipy.integrate.DOP853` until it fails (the step
    implementation is the parent's; only a counter and a check are added). The check:
    scipy's DOP853 loops for ever when its step size is NaN (a non-finite initial state
    or derivative makes the initial step NaN, and a NaN step is never "below the
    minimum"), so a non-finite time, step size or state fails the call instead.
    """

    def __init__(self, fun, t0, y0, t_bound, max_steps=None, **options):
        super().__init__(fun, t0, y0, t_bound, **options)
        self.max_steps = int(MAX_STEPS if max_steps is None else max_steps)
        self.steps = 0

    def _step_impl(self):
        if self.steps >= self.max_steps:
            return False, STEP_LIMIT_MESSAGE
        if not (np.isfinite(self.t) and np.isfinite(self.h_abs) and np.isfinite(self.y).all()):
            return False, NON_FINITE_MESSAGE
        self.steps += 1
        return super()._step_impl()


def integrate(fun, t_span, y0, *, max_steps=None, **options):
    """``solve_ivp`` with :class:`BoundedDOP853`; numerical warnings inside are not raised.

    Overflow or an invalid value in the right-hand side is an expected way for an extreme
    parameter set to fail: the step is rejected and, if no step size helps, the solver
    stops (status -1). The caller checks ``status`` (and the finiteness of what it uses)
    and records the failure, so the floating-point warnings of the attempt are silenced
    here (``np.errstate``), not raised or printed.

    Parameters
    ----------
    fun, t_span, y0
        As :func:`scipy.integrate.solve_ivp`.
    max_steps : int, optional
        Accepted steps before the call fails; default :data:`MAX_STEPS` (read at each
        call, so a test can lower it).
    **options
        ``rtol``, ``atol``, ``events``, ``dense_output``, ... of ``solve_ivp``.

    Returns
    -------
    OdeResult
        ``solve_ivp``'s result, plus ``step_limit`` (bool): the call stopped at
        ``max_steps``. A non-finite initial state (which ``solve_ivp`` refuses with a
        ``ValueError``) gives a failed result (status -1, :data:`NON_FINITE_MESSAGE`,
        no step taken), never an exception.
    """
    y0 = np.asarray(y0)
    if not np.isfinite(y0).all():
        return _failed(t_span, y0, options)
    if "rtol" in options:  # scipy's own floor, without its UserWarning (simulation.rtol = 1e-300)
        options["rtol"] = np.maximum(options["rtol"], RTOL_FLOOR)
    with np.errstate(all="ignore"):
        sol = solve_ivp(fun, t_span, y0, method=BoundedDOP853, max_steps=max_steps, **options)
    sol.step_limit = sol.status == -1 and sol.message == STEP_LIMIT_MESSAGE
    return sol


def _failed(t_span, y0, options):
    """The result of a call that could not start (fields as ``solve_ivp``'s)."""
    events = options.get("events")
    n_events = 0 if events is None else (len(events) if isinstance(events, (list, tuple)) else 1)
    return OptimizeResult(
        t=np.array([float(t_span[0])]),
        y=np.array(y0, float).reshape(-1, 1),
        sol=None,
        t_events=[np.zeros(0) for _ in range(n_events)] if n_events else None,
        y_events=[np.zeros((0, y0.size)) for _ in range(n_events)] if n_events else None,
        nfev=0,
        njev=0,
        nlu=0,
        status=-1,
        message=NON_FINITE_MESSAGE,
        success=False,
        step_limit=False,
    )
