"""The former module of every kernel, now split by what they integrate: :mod:`.loop_law`
(the loop's parameter row and shared laws), :mod:`.dop853` (the loop on DOP853) and
:mod:`.map_kernels` (the simplified model's map). Nothing in the package imports it.

It stays, with no kernel of its own, because the Snakefile's warm-up rule hashes this
file; a name asked of it comes from those modules. numba's cache does not depend on it (its
folder is keyed on every module a kernel reads: :mod:`bbstudy.io.kernel_sources`).
"""

from __future__ import annotations

from typing import Any

from bbstudy.engines.fast import dop853, loop_law, map_kernels


def __getattr__(name: str) -> Any:
    for module in (loop_law, dop853, map_kernels):
        if hasattr(module, name):
            return getattr(module, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
