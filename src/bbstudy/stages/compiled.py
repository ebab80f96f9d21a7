"""The numba warm-up: the fast engine's kernels compiled into the DAG's numba cache
once, before the jobs that run them (rule ``numba_warmup``)."""

from __future__ import annotations

import json
import logging
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from bbstudy.io.atomic import atomic_output
from bbstudy.stages.common import PathLike

__all__ = ["numba_warmup"]

_log = logging.getLogger("bbstudy.stages.compiled")


def numba_warmup(cache: str, kernels: Mapping[str, str], stamp: PathLike) -> dict[str, Any]:
    """Compile every kernel of :mod:`bbstudy.engines.fast` into ``cache`` (or find it
    there) and write the ``stamp`` the numba rules wait for.

    ``cache`` is the folder the Snakefile gave the jobs as ``NUMBA_CACHE_DIR`` (numba
    caches in its subfolder for the kernels' fingerprint,
    :func:`bbstudy.io.paths.numba_cache_dir`) and ``kernels`` the keys of
    :func:`~bbstudy.engines.fast.warmup.kernels_fingerprint` it read (the rule reruns when
    either changes). The stamp (JSON) records what compiled, and the two as the rule gave
    them (``params``: the Snakefile compares its own with them).
    """
    from bbstudy.engines.fast.warmup import warm_up  # numba: only this stage's group loads it

    info = warm_up()
    if Path(info["cache_base"]).resolve() != Path(cache).resolve():
        raise RuntimeError(
            f"numba caches in {info['cache_dir']}, not in {cache}: NUMBA_CACHE_DIR did not reach the job"
        )
    seen = {key: info[key] for key in kernels}
    if seen != dict(kernels):
        _log.warning("the job's kernels %s differ from the Snakefile's %s", seen, dict(kernels))
    _log.info(
        "%s %d kernel signature(s) in %.1f s",
        "loaded" if info["loaded"] else "compiled",
        len(info["signatures"]),
        info["seconds"],
    )
    info = {**info, "params": {"cache": cache, "kernels": dict(kernels)}}
    with atomic_output(stamp) as tmp:
        tmp.write_text(json.dumps(info, indent=1, sort_keys=True) + "\n")
    return info
