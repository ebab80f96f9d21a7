"""Fast integration of the Matsuoka closed loop: many runs at once, compiled (numba).

The same model, DOP853 tableau, step control, events and failure codes as the
reference (:func:`bbstudy.engines.ode.simulate_matsuoka` on
:func:`bbstudy.engines.ode.simulate_continuous`), one independent run per row
(``prange``), with per-run parameters. :mod:`.loop_law` holds the parameter record (a
field per parameter, which the kernels read by name) and the laws both engines of the
loop share, :mod:`.dop853` the compiled DOP853's kernels, :mod:`.exact` the exact
engine's, :mod:`.batch` a batch's arrays, :mod:`.loop` the Python entry points,
:mod:`.warmup` what compiles them ahead of use. :mod:`.map_loop` runs the
simplified model's map (:mod:`bbstudy.engines.map`) on compiled kernels too
(:mod:`.map_kernels`).

numba caches the compiled kernels in :data:`CACHE_DIR`
(:func:`bbstudy.io.paths.numba_cache_dir`: a folder per fingerprint of every module the
kernels read, in ``$NUMBA_CACHE_DIR``, else in ``numba/`` of the bbstudy cache folder),
never beside the source: it is set here, before numba is first imported (and in numba's
config if something imported numba earlier). So every kernel can be cached: an edit of a
module a kernel reads, in any file, moves the cache to a new folder.

Design notes: ``docs/design.md``, section ``bbstudy.engines.fast``.
"""

import os
import sys

from bbstudy.io.numba_cache import discard_damaged_entries
from bbstudy.io.paths import numba_cache_dir

#: numba's cache folder for the kernels of this package (absolute)
CACHE_DIR = numba_cache_dir()
os.environ["NUMBA_CACHE_DIR"] = str(CACHE_DIR)  # numba reads it once, when first imported
discard_damaged_entries(CACHE_DIR)  # a damaged entry fails every load of its kernel: compile it again
if "numba" in sys.modules:  # imported before bbstudy: its config was read without ours
    sys.modules["numba"].core.config.CACHE_DIR = str(CACHE_DIR)

from bbstudy.engines.fast.batch import FastRuns  # noqa: E402  # after NUMBA_CACHE_DIR is set
from bbstudy.engines.fast.loop import (  # noqa: E402  # after NUMBA_CACHE_DIR is set
    MATSUOKA_ENGINES,
    cpg_constants_fast,
    cpg_constants_on,
    param_row,
    release_states,
    run_starts,
    simulate_fast,
    simulate_loop,
)
from bbstudy.engines.fast.loop_law import NY, PARAM_DTYPE, PARAM_NAMES, param_record  # noqa: E402  # after NUMBA_CACHE_DIR is set
from bbstudy.engines.fast.map_loop import simulate_map_compiled  # noqa: E402  # after NUMBA_CACHE_DIR is set

__all__ = [
    "CACHE_DIR",
    "MATSUOKA_ENGINES",
    "NY",
    "PARAM_DTYPE",
    "PARAM_NAMES",
    "FastRuns",
    "cpg_constants_fast",
    "cpg_constants_on",
    "param_record",
    "param_row",
    "release_states",
    "run_starts",
    "simulate_fast",
    "simulate_loop",
    "simulate_map_compiled",
]
