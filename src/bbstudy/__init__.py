"""bbstudy: arm stiffness and stability in the ball-bouncing task, rebuilt from one command.

The public Python API (:mod:`bbstudy.api`) is available from the package itself:
``bbstudy.load_config()``, ``bbstudy.fixed_point(cfg)``, ... Its module is imported on
the first access of one of its names, so ``import bbstudy`` imports neither numpy,
pandas, sympy nor numba.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.2.0"

#: the public API: every name is a function of :mod:`bbstudy.api` (docs/api.md lists them)
__all__ = [
    "boundary",
    "eigen_sweep",
    "fixed_point",
    "judge_claims",
    "load_config",
    "read_table",
    "readings",
    "simulate",
    "stability_region",
    "units",
]


def __getattr__(name: str) -> Any:
    # importlib, not an import statement: the lower layers import __version__ from this
    # package, and a static import of bbstudy.api here would count, for import-linter, as
    # an import of bbstudy.stages by every one of them (tests/test_layers.py)
    if name in __all__:
        value = getattr(importlib.import_module("bbstudy.api"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'bbstudy' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
