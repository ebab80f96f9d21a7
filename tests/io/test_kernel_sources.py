"""The fingerprint of the kernels' sources (bbstudy.io.kernel_sources) and numba's cache
folder keyed on it (bbstudy.io.paths.numba_cache_dir), without numba.

A small package in a temporary folder shows what the static reading of the imports
follows (module-level imports, relative ones, transitively) and what it leaves out
(imports in a function's body, modules nothing imports, a mention of numba in a
docstring); the real package's kernel modules and the folder's name are checked too.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap

import pytest

from bbstudy.io import kernel_sources as ks
from bbstudy.io.paths import numba_cache_base, numba_cache_dir

FILES = {
    "__init__.py": '"""top."""\n',
    "kernel.py": """\
        import os
        import numba as nb
        from bbstudy.consts import LIMIT
        from . import codes as _codes
        import bbstudy.sub.deep as deep

        def lazy():
            from bbstudy import later
            return later
        """,
    "consts.py": "from bbstudy.base import BASE\nLIMIT = 2 * BASE\n",
    "base.py": "import numpy as np\nBASE = 3\n",
    "codes.py": "OK = 0\n",
    "sub/__init__.py": "",
    "sub/deep.py": "from .. import codes\nDEEP = codes.OK\n",
    "later.py": "LATER = 1\n",
    "unrelated.py": "import scipy\nOTHER = 4\n",
    "prose.py": '"""Speaks of numba only here."""\n',
}


@pytest.fixture
def package(tmp_path):
    root = tmp_path / "bbstudy"
    for rel, text in FILES.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return root


def test_the_kernels_sources_are_what_they_import_at_module_level_transitively(package):
    assert ks.kernel_modules(package) == ["bbstudy.kernel"]
    modules, others = ks.kernel_sources(package)
    assert set(modules) == {
        "bbstudy",  # `from . import codes` reads the package's namespace
        "bbstudy.kernel",
        "bbstudy.consts",
        "bbstudy.base",  # through consts
        "bbstudy.codes",
        "bbstudy.sub.deep",
        # `import bbstudy.sub.deep as deep` binds the module itself, not bbstudy.sub
    }
    assert modules["bbstudy.sub.deep"] == package / "sub" / "deep.py"
    assert others == {"numba", "numpy"}  # os: the standard library; scipy: unrelated's


def test_the_fingerprint_changes_with_a_module_a_kernel_reads_and_only_then(package, tmp_path):
    before = ks.kernel_fingerprint(package)
    assert set(before["packages"]) == {"numba", "numpy"}
    for rel in ("later.py", "unrelated.py", "prose.py"):
        (package / rel).write_text((package / rel).read_text() + "CHANGED = 1\n")
    assert ks.kernel_fingerprint(package) == before
    base = package / "base.py"
    base.write_text(base.read_text().replace("BASE = 3", "BASE = 5"))
    after = ks.kernel_fingerprint(package)
    assert after["sha256"] != before["sha256"]
    assert {m for m in after["modules"] if after["modules"][m] != before["modules"][m]} == {"bbstudy.base"}
    # a copy elsewhere of the same source: the same fingerprint (numba keeps paths apart)
    copy = tmp_path / "elsewhere" / "bbstudy"
    shutil.copytree(package, copy)
    assert ks.kernel_fingerprint(copy) == after


def test_an_import_of_a_missing_module_is_an_error_not_a_gap(package):
    (package / "kernel.py").write_text("import numba\nfrom bbstudy.gone import X\n")
    with pytest.raises(ValueError, match=r"kernel\.py:2: bbstudy\.gone is not a module"):
        ks.kernel_fingerprint(package)


def test_the_package_s_kernel_modules_are_found():
    modules, others = ks.kernel_sources()
    found = ks.kernel_modules()
    assert set(found) == {
        "bbstudy.engines.fast.dop853",
        "bbstudy.engines.fast.exact",
        "bbstudy.engines.fast.loop_law",
        "bbstudy.engines.fast.map_kernels",
    }
    for name in found:
        assert "numba" in ks.module_imports(name)[1]
    # the constants of the issue: ode's contact limit, the status codes, the state count
    assert {"bbstudy.engines.ode", "bbstudy.model.status", "bbstudy.model.matsuoka"} <= set(modules)
    assert {"numba", "scipy", "numpy"} <= others
    assert not any(name.startswith(("bbstudy.cli", "bbstudy.stages", "bbstudy.io")) for name in modules)


def test_numba_s_folder_is_the_fingerprint_s_in_the_base_and_does_not_nest(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba"))
    folder = numba_cache_dir()
    assert folder == tmp_path / "numba" / f"kernels-{ks.kernel_fingerprint()['sha256'][:16]}"
    # a process that imported bbstudy.engines.fast hands its children that folder
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(folder))
    assert numba_cache_base() == tmp_path / "numba" and numba_cache_dir() == folder
    # or another fingerprint's (its own source differs): this one's, beside it
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba" / "kernels-0123456789abcdef"))
    assert numba_cache_dir() == folder
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setenv("BBSTUDY_CACHE_DIR", str(tmp_path / "user"))
    assert numba_cache_dir().parent == tmp_path / "user" / "numba"


def test_the_fingerprint_imports_no_numba_nor_numpy():
    code = (
        "import sys\nfrom bbstudy.io.paths import numba_cache_dir\nnumba_cache_dir()\n"
        "sys.exit(sorted(m for m in ('numba', 'numpy', 'scipy', 'llvmlite') if m in sys.modules) or 0)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
