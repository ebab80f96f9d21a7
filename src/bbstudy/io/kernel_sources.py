"""What numba's cached kernels depend on, read from the source without importing numba
or any module it names (cheap enough for the Snakefile): :func:`kernel_fingerprint`.

numba checks a cached kernel against its own file only (time and size), yet a kernel
compiles in the values of the globals it reads: constants, tables, the kernels it calls,
from whichever module they come. So the fingerprint covers the kernel modules (every
module of the package that imports numba), every module of the package they import at
module level, transitively (found in their ``import`` statements, not kept as a list),
and the versions of the other packages those import (numba and llvmlite, numpy, scipy
for the DOP853 tableau). numba's cache folder is keyed on it
(:func:`bbstudy.io.paths.numba_cache_dir`), so an edit of any of them compiles afresh.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.metadata
import json
import re
import sys
from pathlib import Path
from typing import Any

__all__ = ["PACKAGE", "kernel_fingerprint", "kernel_modules", "kernel_sources", "module_file", "module_imports"]

#: the folder of the package whose kernels are fingerprinted (this module's own)
PACKAGE = Path(__file__).resolve().parents[1]


def module_file(name: str, package: Path = PACKAGE) -> Path | None:
    """The file of module ``name`` (dotted, of ``package``), or None if there is none."""
    parts = name.split(".")
    if parts[0] != package.name:
        return None
    base = package.joinpath(*parts[1:])
    candidates = [base / "__init__.py"] if len(parts) == 1 else [base.with_suffix(".py"), base / "__init__.py"]
    return next((f for f in candidates if f.is_file()), None)


def _executed_imports(tree: ast.Module):
    """The import statements that run when the module is imported: all but those in a
    function's body (a class body and the branches of ``if`` and ``try`` run)."""
    stack: list[ast.AST] = list(tree.body)
    while stack:
        node = stack.pop()
        if isinstance(node, ast.Import | ast.ImportFrom):
            yield node
        elif not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
            stack.extend(ast.iter_child_nodes(node))


def module_imports(name: str, package: Path = PACKAGE) -> tuple[set[str], set[str]]:
    """``(modules, others)`` that module ``name`` imports at module level: the modules of
    ``package`` whose namespace a name it binds comes from (``from a.b import c``: ``a.b``,
    and ``a.b.c`` when that is a module), and the top-level names of the other packages
    (the standard library left out)."""
    path = module_file(name, package)
    if path is None:
        raise ValueError(f"no module {name} in {package}")
    tree = ast.parse(path.read_bytes(), filename=str(path))
    own, others = set(), set()

    def add(target: str, where: ast.stmt) -> None:
        top = target.partition(".")[0]
        if top != package.name:
            others.add(top)
        elif module_file(target, package) is None:
            raise ValueError(f"{path}:{where.lineno}: {target} is not a module of {package}")
        else:
            own.add(target)

    for node in _executed_imports(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name, node)
            continue
        if node.level:  # relative: from the module's package, one level up per extra dot
            base = name if path.name == "__init__.py" else name.rpartition(".")[0]
            for _ in range(node.level - 1):
                base = base.rpartition(".")[0]
            base = f"{base}.{node.module}" if node.module else base
        else:
            base = node.module or ""
        if base == "__future__":
            continue
        add(base, node)
        for alias in node.names:
            if module_file(f"{base}.{alias.name}", package) is not None:
                add(f"{base}.{alias.name}", node)
    return own, {n for n in others if n not in sys.stdlib_module_names and n != "__future__"}


#: a line that imports numba (a file without one needs no parsing)
_IMPORTS_NUMBA = re.compile(rb"^[ \t]*(?:import|from)[ \t]+numba\b", re.MULTILINE)


def kernel_modules(package: Path = PACKAGE) -> list[str]:
    """The modules of ``package`` that import numba (at module level): those that
    define compiled kernels."""
    found = []
    for path in sorted(package.rglob("*.py")):
        if not _IMPORTS_NUMBA.search(path.read_bytes()):
            continue
        rel = path.relative_to(package.parent).with_suffix("")
        name = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        if "numba" in module_imports(name, package)[1]:
            found.append(name)
    return found


def kernel_sources(package: Path = PACKAGE) -> tuple[dict[str, Path], set[str]]:
    """``(modules, others)``: every module of ``package`` whose values the kernels can read
    (the kernel modules and what they import at module level, transitively; name -> file)
    and the other packages those import (top-level names)."""
    todo = kernel_modules(package)
    modules: dict[str, Path] = {}
    others: set[str] = set()
    while todo:
        name = todo.pop()
        if name in modules:
            continue
        path = module_file(name, package)
        if path is None:
            raise ValueError(f"no module {name} in {package}")
        modules[name] = path
        own, more = module_imports(name, package)
        todo.extend(own - modules.keys())
        others |= more
    return dict(sorted(modules.items())), others


def _version(top: str) -> str:
    """The installed version of the distribution that provides import name ``top``."""
    try:
        return importlib.metadata.version(top)
    except importlib.metadata.PackageNotFoundError:
        dists = importlib.metadata.packages_distributions().get(top, [])
        return ",".join(sorted(f"{d}=={importlib.metadata.version(d)}" for d in dists)) or "unknown"


def kernel_fingerprint(package: Path = PACKAGE) -> dict[str, Any]:
    """What numba's cache of the kernels of ``package`` depends on: ``modules`` (module
    name -> sha256 of its file, for every module :func:`kernel_sources` finds),
    ``packages`` (the other packages they import -> version) and ``sha256``, the hash of
    both. Paths are left out: two copies of the same source have one fingerprint (numba
    keeps each file's cache apart by its path anyway)."""
    files, others = kernel_sources(package)
    content = {
        "modules": {name: hashlib.sha256(path.read_bytes()).hexdigest() for name, path in files.items()},
        "packages": {top: _version(top) for top in sorted(others)},
    }
    digest = hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()
    return {**content, "sha256": digest}
