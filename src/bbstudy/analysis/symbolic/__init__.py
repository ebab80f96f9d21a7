"""Symbolic reduced map and its Jacobian, paper eqs. (12)-(13), generated once and cached.

The reduced map ``f: (A, phi, dt, v_b) -> (A', phi', dt', v_b')`` of
:func:`bbstudy.engines.map.reduced_map` (MODEL.md 5) is written with sympy, in the same
formulas: ``x_r = A sin(phi)``, ``omega = (2 pi - phi) / dt``, ``h_a = x_r + r + v^2/(2g)``,
``A' = A + lambda (h_p - h_a)``; the contact starts at ``z0 = (r, 0, v - g dt - A omega, 0)``
and is propagated in the modal closed form of :func:`bbstudy.model.contact.contact_propagator`
(phase 0); ``x_r' = A sin(omega T) + z_1``, ``v_b' = A omega cos(omega T) + z_2``,
``phi' = asin(x_r' / A')``, ``dt' = (v_b' + sqrt(v_b'^2 + 2 g x_r')) / g``. Its 4x4
Jacobian, eq. (13), is obtained by sympy differentiation.

One artifact serves every parameter set. The physical parameters stay symbols
(``g, r, T, lam, hp``) and so do the parameter-only modal ingredients -- the eigenvalues
``mu_i`` of the contact matrix, the entries of ``V`` and ``V^-1`` that the map uses, and
the weights ``cw = V^-1 b`` and ``fw = V^-1 e_3``. They are complex, so the generated code
runs in complex128 and the real part is taken at the end (the imaginary parts cancel to
round-off: :meth:`SymbolicMap.map_complex` exposes them). The modal numbers come from
:func:`bbstudy.model.contact.contact_modes` at evaluation time.

Cache. :func:`generate` writes ``<cache_dir>/<structure_hash>/``:

``reduced_map_generated.py``
    numpy module (common subexpressions eliminated) with the vectorised functions
    ``reduced_map``, ``jacobian``, ``map_and_jacobian`` and ``end_of_contact``;
``expressions.srepr.json``
    the sympy expressions, ``sympy.srepr`` strings (:meth:`SymbolicMap.expressions`);
``manifest.json``
    sha256 of each file, sympy version, generation time [s] (written last: it commits
    the directory).

The structure hash is a sha256 of the source text of the generating functions of this
module, :data:`STRUCTURE_VERSION` and the sympy version, and of nothing numerical. A
directory whose manifest is missing, unreadable or for another hash, a file whose sha256
differs from the manifest, or a module that fails to import is reported (a
:class:`SymbolicCacheWarning` and a log line) and regenerated, never trusted. The module
is imported with importlib from its file path; the bytes that are compiled are the bytes
whose sha256 was checked (no bytecode cache is read or written).
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.machinery
import importlib.util
import inspect
import json
import logging
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from bbstudy.model import status as st
from bbstudy.model.contact import contact_modes
from bbstudy.model.control import flight_time, racket_phase
from bbstudy.engines.map import classify_cycle
from bbstudy.io.atomic import atomic_output

__all__ = [
    "STRUCTURE_VERSION",
    "MODULE_FILE",
    "EXPRESSIONS_FILE",
    "MANIFEST_FILE",
    "STATE_NAMES",
    "SymbolicCacheWarning",
    "SymbolicMap",
    "build_expressions",
    "structure_hash",
    "generate",
    "load_symbolic_map",
]

#: bump to force regeneration when the generated text changes for a reason the hashed
#: source does not show (e.g. a helper outside the hashed functions)
STRUCTURE_VERSION = "1"

MODULE_FILE = "reduced_map_generated.py"
EXPRESSIONS_FILE = "expressions.srepr.json"
MANIFEST_FILE = "manifest.json"
_LOCK_FILE = ".lock"

#: the reduced state, eq. (12), in the column order of ``state``
STATE_NAMES = ("A", "phi", "dt", "v")

log = logging.getLogger(__name__)


class SymbolicCacheWarning(UserWarning):
    """A cached symbolic artifact was missing, corrupted or stale and is regenerated."""


class _CacheInvalid(Exception):
    """The cache directory cannot be trusted (the message says why)."""


# ---------------------------------------------------------------------------------------
# Generation (the source of the functions below is hashed: see structure_hash)
# ---------------------------------------------------------------------------------------


def _symbols():
    """The sympy symbols and, for each modal symbol, how the generated code reads it.

    Returns
    -------
    state : tuple of Symbol
        ``A, phi, dt, v`` (real).
    physical : tuple of Symbol
        ``g, r, T, lam, hp`` (real): gravity, ball radius, contact time, gain, target.
    modal : dict
        ``mu, V1, V2, W0, W2, cw, fw``: lists of 4 complex symbols (no assumptions):
        eigenvalues, rows 1 and 2 of ``V``, columns 0 and 2 of ``V^-1``, weights.
    reads : dict
        symbol name -> ``(argument, index)`` for the unpacking lines of the module.
    """
    import sympy as sp

    state = sp.symbols("A phi dt v", real=True)
    physical = sp.symbols("g r T lam hp", real=True)
    modal, reads = {}, {}

    def family(key, argument, index_of):
        syms = []
        for i in range(4):
            index = index_of(i)
            name = f"{argument}_{'_'.join(str(j) for j in index)}"
            syms.append(sp.Symbol(name))  # complex: no real assumption
            reads[name] = (argument, index)
        modal[key] = syms

    family("mu", "mu", lambda i: (i,))
    family("V1", "V", lambda i: (1, i))
    family("V2", "V", lambda i: (2, i))
    family("W0", "Vinv", lambda i: (i, 0))
    family("W2", "Vinv", lambda i: (i, 2))
    family("cw", "cw", lambda i: (i,))
    family("fw", "fw", lambda i: (i,))
    return state, physical, modal, reads


def build_expressions():
    """The reduced map and its Jacobian as sympy expressions.

    Returns
    -------
    dict
        ``state`` (the 4 state symbols), ``map`` (Matrix 4x1: ``A', phi', dt', v_b'``),
        ``jacobian`` (Matrix 4x4, ``d map_i / d state_j``), ``end_of_contact``
        (Matrix 3x1: ``A', x_r', v_b'``, for the status of a row), ``reads``.
    """
    import sympy as sp
    from sympy.codegen.cfunctions import expm1

    state, physical, m, reads = _symbols()
    A, phi, dt, v = state
    g, r, T, lam, hp = physical

    # flight k and the amplitude law (discrete_map.contact_cycle, control.*)
    x_r = A * sp.sin(phi)
    omega = (2 * sp.pi - phi) / dt
    apex = x_r + r + v**2 / (2 * g)
    A_next = A + lam * (hp - apex)
    # contact k+1 from z0 = (r, 0, v - g dt - A omega, 0) (contact.contact_propagator,
    # phase 0): q0 = Vinv z0, only columns 0 and 2 of Vinv meet a nonzero entry of z0
    u = v - g * dt - A * omega
    s, c = sp.sin(omega * T), sp.cos(omega * T)
    z1 = z2 = sp.Integer(0)
    for i in range(4):
        mu = m["mu"][i]
        E = sp.exp(mu * T)
        q0 = m["W0"][i] * r + m["W2"][i] * u
        i_sin = (omega * E - mu * s - omega * c) / (mu**2 + omega**2)
        q = E * q0 + m["cw"][i] * T * expm1(mu * T) / (mu * T) + m["fw"][i] * (omega**2 * A) * i_sin
        z1 += m["V1"][i] * q
        z2 += m["V2"][i] * q
    x_r_next = A * s + z1
    v_next = A * omega * c + z2
    # re-phasing, eq. (7), and the flight time in reduced coordinates, eq. (8)
    phi_next = sp.asin(x_r_next / A_next)
    dt_next = (v_next + sp.sqrt(v_next**2 + 2 * g * x_r_next)) / g

    f = sp.Matrix([A_next, phi_next, dt_next, v_next])
    return {
        "state": state,
        "map": f,
        "jacobian": f.jacobian(sp.Matrix(state)),
        "end_of_contact": sp.Matrix([A_next, x_r_next, v_next]),
        "reads": reads,
    }


def _make_printer():
    """numpy printer; integer and half-integer powers without a float exponent."""
    import sympy as sp
    from sympy.printing.numpy import NumPyPrinter

    class _Printer(NumPyPrinter):
        def _print_Pow(self, expr, rational=False):
            base, e = expr.base, expr.exp
            if e.is_Integer:
                b = self._print(base) if base.is_Symbol else f"({self._print(base)})"
                n = int(e)
                if n == 1:
                    return b
                if n == -1:
                    return f"(1/{b})"
                if n > 0:
                    return f"{b}**{n}"
                return f"(1/{b}**{-n})"
            if e.is_Rational and e.q == 2 and e.p not in (1, -1):
                root = f"numpy.sqrt({self._print(base)})"
                n = int(e.p)
                return f"{root}**{n}" if n > 0 else f"(1/{root}**{-n})"
            return super()._print_Pow(expr, rational=rational)

    return _Printer({"fully_qualified_modules": True, "allow_unknown_functions": False})


def _emit_function(name, exprs, shape, reads, printer, doc):
    """Source text of one vectorised function of the generated module (CSE'd)."""
    import sympy as sp

    flat = list(exprs)
    replacements, reduced = sp.cse(flat, symbols=sp.numbered_symbols("t"), order="canonical")
    used = set().union(*(e.free_symbols for e in flat))
    lines = [
        f"def {name}(A, phi, dt, v, g, r, T, lam, hp, mu, V, Vinv, cw, fw):",
        f'    """{doc}"""',
    ]
    for argument in ("mu", "V", "Vinv", "cw", "fw"):
        lines.append(f"    {argument} = numpy.asarray({argument})")
    for sym_name in sorted(n for n in reads if any(s.name == n for s in used)):
        argument, index = reads[sym_name]
        lines.append(f"    {sym_name} = {argument}[..., {', '.join(str(j) for j in index)}]")
    for sym, value in replacements:
        lines.append(f"    {printer.doprint(sym)} = {printer.doprint(value)}")
    outs = ", ".join(printer.doprint(e) for e in reduced)
    lines.append(f"    return _pack(({outs},), {shape!r})")
    return "\n".join(lines) + "\n"


def _emit_module(structure_hash):
    """Text of the generated module and of the srepr serialisation of the expressions."""
    import sympy as sp

    ex = build_expressions()
    state_names = [s.name for s in ex["state"]]
    assert tuple(state_names) == STATE_NAMES
    printer = _make_printer()
    args_doc = (
        "State arrays A [m], phi [rad], dt [s], v [m/s] of shape (N,) (or scalars); g, r, T, lam, "
        "hp real, broadcastable; mu, cw, fw shape (4,) or (N, 4) and V, Vinv (4, 4) or (N, 4, 4), "
        "complex (bbstudy.model.contact.contact_modes). Complex128 result; take the real part."
    )
    header = f'''"""Generated by bbstudy.analysis.symbolic -- do not edit (regenerated when its sha256 changes).

Reduced map of the ball-bouncing task and its Jacobian, paper eqs. (12)-(13).
Structure hash {structure_hash}; sympy {sp.__version__}.
"""

import numpy

STRUCTURE_HASH = {structure_hash!r}
SYMPY_VERSION = {sp.__version__!r}
STATE_NAMES = {tuple(state_names)!r}


def _pack(outs, shape):
    arrays = numpy.broadcast_arrays(*[numpy.asarray(o) for o in outs])
    batch = arrays[0].shape
    return numpy.stack(arrays, axis=-1).reshape(batch + shape)

'''
    m, J, eoc = ex["map"], ex["jacobian"], ex["end_of_contact"]
    jac_flat = [J[i, j] for i in range(4) for j in range(4)]
    blocks = [
        _emit_function("reduced_map", list(m), (4,), ex["reads"], printer,
                       "(A', phi', dt', v') of the reduced map, shape (N, 4). " + args_doc),
        _emit_function("jacobian", jac_flat, (4, 4), ex["reads"], printer,
                       "Jacobian d(A', phi', dt', v')/d(A, phi, dt, v), shape (N, 4, 4). " + args_doc),
        _emit_function("map_and_jacobian", list(m) + jac_flat, (20,), ex["reads"], printer,
                       "Map (first 4) and row-major Jacobian (last 16), shape (N, 20). "
                       + args_doc),
        _emit_function("end_of_contact", list(eoc), (3,), ex["reads"], printer,
                       "(A', x_r', v_b') at the end of the next contact, shape (N, 3). " + args_doc),
    ]
    module_text = header + "\n\n".join(blocks)
    compile(module_text, MODULE_FILE, "exec")  # fail here, not at import, on a printer bug
    serial = {
        "structure_hash": structure_hash,
        "sympy_version": sp.__version__,
        "state": state_names,
        "map": [sp.srepr(e) for e in m],
        "jacobian": [[sp.srepr(J[i, j]) for j in range(4)] for i in range(4)],
        "end_of_contact": [sp.srepr(e) for e in eoc],
    }
    return module_text, json.dumps(serial, indent=1) + "\n"


_GENERATORS = (_symbols, build_expressions, _make_printer, _emit_function, _emit_module)


def _source_of(func):
    try:
        return inspect.getsource(func)
    except (OSError, TypeError):  # no source on disk: hash the compiled code instead
        code = func.__code__
        return repr((code.co_code, code.co_consts, code.co_names))


def structure_hash():
    """sha256 of the generating functions' source, STRUCTURE_VERSION and the sympy version.

    Numerical parameters play no part: one artifact serves every parameter set.
    """
    import sympy as sp

    h = hashlib.sha256()
    for func in _GENERATORS:
        h.update(func.__qualname__.encode())
        h.update(b"\0")
        h.update(_source_of(func).encode())
        h.update(b"\0")
    h.update(f"STRUCTURE_VERSION={STRUCTURE_VERSION}\0sympy={sp.__version__}".encode())
    return h.hexdigest()


# ---------------------------------------------------------------------------------------
# Cache: verify, load, (re)generate
# ---------------------------------------------------------------------------------------


def _sha256(data):
    return hashlib.sha256(data).hexdigest()


class _VerifiedLoader(importlib.machinery.SourceFileLoader):
    """Compile the module from bytes whose sha256 is checked; no bytecode cache."""

    def __init__(self, fullname, path, sha256):
        super().__init__(fullname, path)
        self._expected = sha256

    def get_code(self, fullname):
        data = self.get_data(self.path)
        if _sha256(data) != self._expected:
            raise _CacheInvalid(f"{self.path}: sha256 does not match the manifest")
        return compile(data, self.path, "exec", dont_inherit=True)


_MODULES = {}  # (module path, sha256) -> module, so a verified load is compiled once


def _import_module(path, sha256, structure_hash):
    key = (str(path), sha256)
    if key in _MODULES:
        return _MODULES[key]
    name = f"bbstudy._symbolic_generated_{structure_hash[:16]}"
    loader = _VerifiedLoader(name, str(path), sha256)
    spec = importlib.util.spec_from_file_location(name, str(path), loader=loader)
    module = importlib.util.module_from_spec(spec)
    try:
        loader.exec_module(module)
    except _CacheInvalid:
        raise
    except Exception as exc:  # SyntaxError, NameError, ...: the file is not what we wrote
        raise _CacheInvalid(f"{path}: import failed ({type(exc).__name__}: {exc})") from exc
    for attr in ("reduced_map", "jacobian", "map_and_jacobian", "end_of_contact"):
        if not callable(getattr(module, attr, None)):
            raise _CacheInvalid(f"{path}: no function {attr!r}")
    if getattr(module, "STRUCTURE_HASH", None) != structure_hash:
        raise _CacheInvalid(f"{path}: module is for another structure hash")
    _MODULES[key] = module
    return module


def _read_manifest(directory, expected_hash):
    """The parsed manifest of ``directory``, checked against the files; else raise."""
    import sympy as sp

    path = directory / MANIFEST_FILE
    if not path.is_file():
        raise FileNotFoundError(path)
    try:
        manifest = json.loads(path.read_text())
        files = manifest["files"]
        seconds = float(manifest["generation_seconds"])
    except (ValueError, KeyError, TypeError) as exc:
        raise _CacheInvalid(f"{path}: unreadable manifest ({exc})") from exc
    if manifest.get("structure_hash") != expected_hash:
        raise _CacheInvalid(f"{path}: manifest is for structure hash {manifest.get('structure_hash')!r}")
    if manifest.get("structure_version") != STRUCTURE_VERSION:
        version = manifest.get("structure_version")
        raise _CacheInvalid(f"{path}: manifest is for structure version {version!r}")
    if manifest.get("sympy_version") != sp.__version__:
        raise _CacheInvalid(f"{path}: manifest is for sympy {manifest.get('sympy_version')!r}")
    if not isinstance(files, dict) or set(files) != {MODULE_FILE, EXPRESSIONS_FILE}:
        raise _CacheInvalid(f"{path}: manifest lists {sorted(files) if isinstance(files, dict) else files!r}")
    for name, entry in files.items():
        f = directory / name
        try:
            data = f.read_bytes()
        except OSError as exc:
            raise _CacheInvalid(f"{f}: unreadable ({exc})") from exc
        if not isinstance(entry, dict) or _sha256(data) != entry.get("sha256"):
            raise _CacheInvalid(f"{f}: sha256 does not match the manifest")
    manifest["generation_seconds"] = seconds
    return manifest


def _load(directory, expected_hash):
    manifest = _read_manifest(directory, expected_hash)
    module = _import_module(directory / MODULE_FILE, manifest["files"][MODULE_FILE]["sha256"],
                            expected_hash)
    return module, manifest


@contextlib.contextmanager
def _locked(directory):
    """Exclusive lock on ``directory`` (other processes generating the same hash wait)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: atomic writes and verification still protect readers
        yield
        return
    try:
        fh = open(directory / _LOCK_FILE, "a")
    except OSError:  # read-only cache: nobody can be writing it, verification suffices
        yield
        return
    with fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def _write_text(path, text):
    with atomic_output(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)


def _regenerate(directory, h):
    import sympy as sp

    t0 = time.perf_counter()
    module_text, expressions_text = _emit_module(h)
    seconds = time.perf_counter() - t0
    # the manifest goes last: a crash in between leaves files the manifest does not vouch
    # for, which the next load detects
    with contextlib.suppress(FileNotFoundError):
        (directory / MANIFEST_FILE).unlink()
    files = {}
    for name, text in ((MODULE_FILE, module_text), (EXPRESSIONS_FILE, expressions_text)):
        data = text.encode("utf-8")
        _write_text(directory / name, text)
        files[name] = {"sha256": _sha256(data), "bytes": len(data)}
    manifest = {
        "structure_hash": h,
        "structure_version": STRUCTURE_VERSION,
        "sympy_version": sp.__version__,
        "numpy_version": np.__version__,
        "python_version": sys.version.split()[0],
        "generation_seconds": seconds,
        "files": files,
    }
    _write_text(directory / MANIFEST_FILE, json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    return seconds


def generate(cache_dir, force=False):
    """Load the symbolic map from ``cache_dir``, generating it if needed.

    Parameters
    ----------
    cache_dir : path-like
        Cache root; the artifact lives in ``<cache_dir>/<structure_hash>/`` (created).
    force : bool
        Regenerate even if a valid artifact is present.

    Returns
    -------
    SymbolicMap
        ``.regenerated`` says whether this call generated the artifact.
    """
    h = structure_hash()
    directory = Path(cache_dir) / h
    directory.mkdir(parents=True, exist_ok=True)
    with _locked(directory):
        if not force:
            try:
                module, manifest = _load(directory, h)
            except FileNotFoundError:
                log.info("symbolic map: no artifact in %s, generating", directory)
            except _CacheInvalid as exc:
                msg = f"symbolic map cache invalid, regenerating: {exc}"
                log.warning(msg)
                warnings.warn(msg, SymbolicCacheWarning, stacklevel=2)
            else:
                return SymbolicMap(directory, h, module, manifest, regenerated=False)
        seconds = _regenerate(directory, h)
        log.info("symbolic map: generated %s in %.2f s", directory, seconds)
        try:
            module, manifest = _load(directory, h)
        except (OSError, _CacheInvalid) as exc:  # a bug of the generator, or a racing writer
            raise RuntimeError(f"freshly generated symbolic map does not load: {exc}") from exc
    return SymbolicMap(directory, h, module, manifest, regenerated=True)


load_symbolic_map = generate


# ---------------------------------------------------------------------------------------
# Evaluation
# ---------------------------------------------------------------------------------------


def _arguments(state, params, control, modes):
    state = np.asarray(state, float)
    if state.shape[-1:] != (4,):
        raise ValueError(f"state must have shape (..., 4), got {state.shape}")
    if modes is None:
        modes = contact_modes(params)

    def real(x):
        return np.asarray(x, float)

    return state, (
        state[..., 0], state[..., 1], state[..., 2], state[..., 3],
        real(params.gravity), real(params.ball_radius), real(params.contact_time),
        real(control.gain), real(control.target_height),
        modes.eigenvalues, modes.eigenvectors, modes.inverse,
        modes.constant_weights, modes.forcing_weights,
    )


class SymbolicMap:
    """The generated reduced map and Jacobian, evaluated for any parameters.

    Attributes
    ----------
    path : Path
        The artifact's directory ``<cache_dir>/<structure_hash>``.
    structure_hash : str
    regenerated : bool
        Whether the call that returned this object generated the artifact.
    generation_seconds : float
        Wall time of the generation (of this call, or as recorded in the manifest).
    manifest : dict
    module : module
        The generated module (raw complex functions).
    """

    def __init__(self, path, structure_hash, module, manifest, regenerated):
        self.path = Path(path)
        self.structure_hash = structure_hash
        self.module = module
        self.manifest = manifest
        self.regenerated = bool(regenerated)
        self.generation_seconds = float(manifest["generation_seconds"])

    def __repr__(self):
        return (f"SymbolicMap(path={str(self.path)!r}, regenerated={self.regenerated}, "
                f"generation_seconds={self.generation_seconds:.3f})")

    def __reduce__(self):  # for multiprocessing: reload (and re-verify) in the worker
        return (_reload, (str(self.path.parent),))

    # raw complex evaluation -----------------------------------------------------------

    def map_complex(self, state, params, control, modes=None):
        """Complex128 map ``(..., 4)`` before the real part is taken, no status masking."""
        _, args = _arguments(state, params, control, modes)
        with np.errstate(all="ignore"):
            return self.module.reduced_map(*args)

    def jacobian_complex(self, state, params, control, modes=None):
        """Complex128 Jacobian ``(..., 4, 4)``, no status masking."""
        _, args = _arguments(state, params, control, modes)
        with np.errstate(all="ignore"):
            return self.module.jacobian(*args)

    # public real evaluation -----------------------------------------------------------

    @staticmethod
    def _status(args, eoc):
        A, phi, dt, v, g = args[:5]
        A1, x_r1, v1 = (eoc[..., i].real for i in range(3))
        code = classify_cycle(phi, dt, A, v)
        next_code = classify_cycle(racket_phase(x_r1, A1), flight_time(x_r1, v1, g), A1, v1)
        return np.where(code != st.OK, code, next_code).astype(np.int8)

    def _evaluate(self, func, state, params, control, modes):
        state, args = _arguments(state, params, control, modes)
        with np.errstate(all="ignore"):
            out = func(*args)
            code = self._status(args, self.module.end_of_contact(*args))
        return out, code

    def map(self, state, params, control, modes=None, return_status=False):
        """The reduced map, as :func:`bbstudy.engines.map.reduced_map`.

        Parameters
        ----------
        state : ndarray, shape (N, 4)
            ``(A [m], phi [rad], dt [s], v_b [m/s])``.
        params : ImpactParameters
            Scalar fields, or arrays of shape ``(N,)`` (modes then computed batched).
        control : ControlParameters
        modes : ContactModes, optional
            From :func:`bbstudy.model.contact.contact_modes`; computed from ``params`` if omitted.
        return_status : bool
            Also return the status codes (:mod:`bbstudy.model.status`), as ``reduced_map`` does.

        Returns
        -------
        next_state : ndarray, shape (N, 4)
            NaN where the row failed.
        code : ndarray of int8, shape (N,)
            Only if ``return_status``.
        """
        out, code = self._evaluate(self.module.reduced_map, state, params, control, modes)
        out = out.real.copy()
        out[code != st.OK] = np.nan
        return (out, code) if return_status else out

    def jacobian(self, state, params, control, modes=None, return_status=False):
        """The Jacobian, eq. (13): ``J[..., i, j] = d next_i / d state_j``.

        Parameters as :meth:`map`. Returns ``(N, 4, 4)``, NaN where the row failed
        (and the codes if ``return_status``).
        """
        out, code = self._evaluate(self.module.jacobian, state, params, control, modes)
        out = out.real.copy()
        out[code != st.OK] = np.nan
        return (out, code) if return_status else out

    def map_and_jacobian(self, state, params, control, modes=None):
        """``(next_state (N, 4), jacobian (N, 4, 4), code (N,))`` in one evaluation."""
        out, code = self._evaluate(self.module.map_and_jacobian, state, params, control, modes)
        out = out.real.copy()
        out[code != st.OK] = np.nan
        return out[..., :4], out[..., 4:].reshape(out.shape[:-1] + (4, 4)), code

    def expressions(self):
        """The sympy expressions, parsed back from the srepr file (sha256 re-checked).

        Returns
        -------
        dict
            ``map`` (Matrix 4x1), ``jacobian`` (Matrix 4x4), ``end_of_contact`` (3x1).
        """
        import sympy as sp

        manifest = _read_manifest(self.path, self.structure_hash)
        data = (self.path / EXPRESSIONS_FILE).read_bytes()
        if _sha256(data) != manifest["files"][EXPRESSIONS_FILE]["sha256"]:
            raise _CacheInvalid(f"{self.path / EXPRESSIONS_FILE}: sha256 does not match the manifest")
        serial = json.loads(data)
        from sympy.codegen.cfunctions import expm1

        def parse(text):  # srepr text written by this module and verified above
            return sp.parse_expr(text, local_dict={"expm1": expm1}, transformations=(), evaluate=False)

        return {
            "map": sp.Matrix([parse(s) for s in serial["map"]]),
            "jacobian": sp.Matrix([[parse(s) for s in row] for row in serial["jacobian"]]),
            "end_of_contact": sp.Matrix([parse(s) for s in serial["end_of_contact"]]),
        }


def _reload(cache_dir):
    return generate(cache_dir)
