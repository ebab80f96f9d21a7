"""Fast integration of the Matsuoka closed loop: many runs at once, compiled (numba).

The same model, DOP853 tableau, step control, events and failure codes as the
reference (:func:`bbstudy.engines.ode.simulate_matsuoka` on
:func:`bbstudy.engines.ode.simulate_continuous`), one independent run per row
(``prange``), with per-run parameters. :mod:`.kernels` holds the compiled kernels,
:mod:`.loop` the Python entry points.

Design notes: ``docs/design.md``, section ``bbstudy.engines.fast``.
"""

from bbstudy.engines.fast.kernels import NY, PARAM_NAMES
from bbstudy.engines.fast.loop import FastRuns, param_row, release_states, run_starts, simulate_fast

__all__ = ["NY", "PARAM_NAMES", "FastRuns", "param_row", "release_states", "run_starts", "simulate_fast"]
