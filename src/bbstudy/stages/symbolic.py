"""The symbolic map and Jacobian of the stages that need one (sympy: its own module)."""

from __future__ import annotations

import json
from pathlib import Path

from bbstudy.analysis.symbolic import SymbolicMap, generate
from bbstudy.stages.common import PathLike

__all__ = ["symbolic_cache_dir", "symbolic_map"]


def symbolic_cache_dir(pointer: PathLike) -> Path:
    """The cache root of the symbolic artifact a pointer file (rule symbolic_jacobian) names."""
    return Path(json.loads(Path(pointer).read_text())["path"]).parent


def symbolic_map(pointer: PathLike | None = None, cache: PathLike | None = None) -> SymbolicMap:
    """The symbolic map and Jacobian (verified, regenerated if invalid).

    From the ``pointer`` file of rule ``symbolic_jacobian`` (what the rules pass) or from
    the cache directory ``cache`` (the CLI's ``--cache``): exactly one of the two.
    """
    if pointer is not None and cache is None:
        return generate(symbolic_cache_dir(pointer))
    if pointer is None and cache is not None:
        return generate(cache)
    raise TypeError("give exactly one of pointer (a pointer file) and cache (a cache directory)")
