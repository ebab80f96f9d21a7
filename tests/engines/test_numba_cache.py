"""numba's cache never serves a kernel compiled before an edit of a module it reads.

In a copy of the package, a small kernel that returns a status code (``SOLVER``, a
constant of ``bbstudy.model.status`` that it compiles in) runs in fresh processes: the
first compiles it, the second loads it; after the constant is edited in the copy (the
kernel's own file untouched) the next compiles it again, into another folder, and
returns the new value. The same process with numba's folder pinned as it was before the
folder was keyed on the fingerprint loads the old machine code and returns the old value.
And each global of a kernel module that comes from the package comes from a module the
fingerprint covers.
"""

from __future__ import annotations

import importlib
import json
import os
import shutil
import sys
import types
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import watched  # tests/watched.py: subprocesses under a hang guard

import bbstudy
from bbstudy.io.kernel_sources import kernel_modules, kernel_sources

pytestmark = pytest.mark.numba

#: the kernel's status at the end of a contact when the release state is not finite
#: (its warm-up failed): SOLVER, compiled in from bbstudy.model.status
PROBE = """
import json, sys
import numpy as np
if sys.argv[1] == "pinned":  # numba's folder as before it was keyed on the fingerprint
    import bbstudy.io.paths as paths
    paths.numba_cache_dir = paths.numba_cache_base
import bbstudy
from bbstudy.engines.fast import CACHE_DIR, loop_law
from bbstudy.model import status
kernel = loop_law._contact_end_code
code = kernel(np.full(8, np.nan), 0, 1.0, 1.0, 1.0, loop_law.param_record(fill=1.0), True, False, 0)
print(json.dumps({
    "package": bbstudy.__file__, "cache_dir": str(CACHE_DIR), "code": int(code),
    "SOLVER": status.SOLVER, "hits": sum(kernel.stats.cache_hits.values()),
    "misses": sum(kernel.stats.cache_misses.values()),
}))
"""


def probe(copy: Path, cache: Path, mode: str = "keyed") -> dict:
    env = {**os.environ, "PYTHONPATH": str(copy.parent), "NUMBA_CACHE_DIR": str(cache)}
    done = watched.run(
        [sys.executable, "-c", PROBE, mode], env=env, capture_output=True, text=True, check=False, cwd=copy.parent
    )
    assert done.returncode == 0, done.stderr[-4000:]
    info = json.loads(done.stdout.strip().splitlines()[-1])
    assert Path(info["package"]).is_relative_to(copy)  # the copy's package, not the checkout's
    return info


def test_an_edited_constant_in_another_module_recompiles_the_kernel(tmp_path):
    copy = tmp_path / "src" / "bbstudy"
    shutil.copytree(Path(bbstudy.__file__).parent, copy, ignore=shutil.ignore_patterns("__pycache__"))
    cache = tmp_path / "numba"
    status_py = copy / "model" / "status.py"
    old = status_py.read_text()

    first, second = probe(copy, cache), probe(copy, cache)
    assert (first["hits"], first["misses"], first["code"]) == (0, 1, first["SOLVER"])
    assert (second["hits"], second["misses"], second["code"]) == (1, 0, first["SOLVER"])
    assert Path(first["cache_dir"]).parent == cache and second["cache_dir"] == first["cache_dir"]
    pinned = probe(copy, cache, "pinned")  # compiled into the folder numba used before
    assert (pinned["cache_dir"], pinned["misses"], pinned["code"]) == (str(cache), 1, first["SOLVER"])

    edited = first["SOLVER"] + 10
    assert f"SOLVER = {first['SOLVER']}\n" in old
    status_py.write_text(old.replace(f"SOLVER = {first['SOLVER']}\n", f"SOLVER = {edited}\n"))
    after = probe(copy, cache)
    assert after["SOLVER"] == edited
    assert (after["hits"], after["misses"], after["code"]) == (0, 1, edited)  # compiled afresh
    assert Path(after["cache_dir"]).parent == cache and after["cache_dir"] != first["cache_dir"]
    # what numba's own check serves in the folder of before: the old code, a stale value
    stale = probe(copy, cache, "pinned")
    assert stale["SOLVER"] == edited
    assert (stale["hits"], stale["misses"], stale["code"]) == (1, 0, first["SOLVER"])


def test_every_bbstudy_global_of_a_kernel_module_comes_from_a_fingerprinted_module():
    """The static reading of the imports against the imported modules: each global of
    a kernel module that is a module of the package, or a function, kernel, class or
    instance defined in one, comes from a module the fingerprint covers."""
    modules, _ = kernel_sources()
    names = kernel_modules()
    assert names
    seen = set()
    for name in names:
        for value in vars(importlib.import_module(name)).values():
            if isinstance(value, types.ModuleType):
                origin = value.__name__
            else:
                origin = getattr(getattr(value, "py_func", value), "__module__", None)
            if isinstance(origin, str) and origin.split(".")[0] == "bbstudy":
                seen.add(origin)
                assert origin in modules, f"{name} reads {origin}, which the fingerprint misses"
    assert {"bbstudy.model.status", "bbstudy.engines.fast.loop_law"} <= seen  # st, and the engines' imports
