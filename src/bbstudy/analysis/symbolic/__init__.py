"""Symbolic reduced map and its Jacobian, paper eqs. (12)-(13), generated once and cached.

:mod:`.derive` writes the map with sympy and emits it as numpy code; :mod:`.cache`
stores, verifies and loads that code and evaluates it (:class:`SymbolicMap`) for any
parameter set.

Design notes: ``docs/design.md``, section ``bbstudy.analysis.symbolic``.
"""

from bbstudy.analysis.symbolic.cache import (
    EXPRESSIONS_FILE,
    MANIFEST_FILE,
    SymbolicCacheWarning,
    SymbolicMap,
    generate,
    load_symbolic_map,
)
from bbstudy.analysis.symbolic.derive import (
    MODULE_FILE,
    STATE_NAMES,
    STRUCTURE_VERSION,
    build_expressions,
    structure_hash,
)

__all__ = [
    "EXPRESSIONS_FILE",
    "MANIFEST_FILE",
    "MODULE_FILE",
    "STATE_NAMES",
    "STRUCTURE_VERSION",
    "SymbolicCacheWarning",
    "SymbolicMap",
    "build_expressions",
    "generate",
    "load_symbolic_map",
    "structure_hash",
]
