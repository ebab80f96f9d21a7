"""The cache of the generated symbolic map: verified load, manifest, lock, regeneration,
and :class:`SymbolicMap`, which evaluates the generated code for any parameters.

:func:`generate` writes ``<cache_dir>/<structure_hash>/``: the generated module, the
sympy expressions (srepr) and a manifest of sha256 sums (written last). A missing,
corrupted or stale artifact is reported and regenerated, never trusted; the bytes that
are compiled are the bytes whose sha256 was checked (no bytecode cache).
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.machinery
import importlib.util
import json
import logging
import sys
import time
import warnings
from pathlib import Path
from types import ModuleType

import numpy as np
import sympy as sp  # not lazy: a cache hit needs sympy's version too (structure hash, manifest)
from sympy.codegen.cfunctions import expm1

from bbstudy.analysis.symbolic.derive import (
    LIMITS,
    MODULE_FILE,
    STRUCTURE_VERSION,
    _emit_module,
    capped,
    capped_omega_slope,
    capped_slope,
    structure_hash,
)
from bbstudy.engines.map import classify_cycle
from bbstudy.io.atomic import atomic_output
from bbstudy.model import status as st
from bbstudy.model.contact import contact_modes
from bbstudy.model.control import flight_time, period_law, racket_phase
from bbstudy.model.flight import contact_start_time, racket_flight, relaxation

EXPRESSIONS_FILE = "expressions.srepr.json"
MANIFEST_FILE = "manifest.json"
_LOCK_FILE = ".lock"

log = logging.getLogger("bbstudy.analysis.symbolic")


class SymbolicCacheWarning(UserWarning):
    """A cached symbolic artifact was missing, corrupted or stale and is regenerated."""


class _CacheInvalid(Exception):
    """The cache directory cannot be trusted (the message says why)."""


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


_MODULES: dict[tuple[str, str], ModuleType] = {}  # (module path, sha256) -> module, so a verified load is compiled once


def _import_module(path, sha256, structure_hash):
    key = (str(path), sha256)
    if key in _MODULES:
        return _MODULES[key]
    name = f"bbstudy._symbolic_generated_{structure_hash[:16]}"
    loader = _VerifiedLoader(name, str(path), sha256)
    spec = importlib.util.spec_from_file_location(name, str(path), loader=loader)
    if spec is None:
        raise _CacheInvalid(f"{path}: not importable")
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
    module = _import_module(directory / MODULE_FILE, manifest["files"][MODULE_FILE]["sha256"], expected_hash)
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
        # opened outside the `with` so that only this open, not the body, is caught as a read-only cache
        fh = (directory / _LOCK_FILE).open("a")  # closed by `with fh:` below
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
    with atomic_output(path) as tmp, tmp.open("w", encoding="utf-8", newline="\n") as fh:
        fh.write(text)


def _regenerate(directory, h):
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


def _arguments(state, params, control, modes):
    state = np.asarray(state, float)
    persist = racket_flight(params) == "persist"
    n = 6 if persist else 4
    if state.shape[-1:] != (n,):
        raise ValueError(
            f"state must have shape (..., {n}) under racket.flight {params.racket_flight!r}, got {state.shape}"
        )
    if modes is None:
        modes = contact_modes(params)

    def real(x):
        return np.asarray(x, float)

    # the reference's modal weights with the arm law's forcing on the racket (MODEL 9 item
    # 3, derive._contact_end): of omega^2 A the ball's plus inertia times the racket's, of A
    # the racket's times its spring
    fw, fr = modes.forcing_weights, np.zeros_like(modes.forcing_weights)
    if modes.racket_weights is not None:
        fw = fw + modes.racket_inertia * modes.racket_weights
        fr = real(modes.racket_spring)[..., None] * modes.racket_weights
    args = (
        *(state[..., i] for i in range(n)),
        real(params.gravity),
        real(params.ball_radius),
        real(params.contact_time),
        real(control.gain),
        real(control.target_height),
        modes.eigenvalues,
        modes.eigenvectors,
        modes.inverse,
        modes.constant_weights,
        fw,
        fr,
    )
    if persist:  # the contact's start and the relaxation after fr (MODEL 9 item 1)
        args = (*args, *_contact_start_arguments(state, params))
    # the actuator's limit (item 4), last (derive.OPTION_ARGUMENTS)
    limit = control.limit
    cap = control.velocity_cap if limit == "velocity" else control.amplitude_cap
    return state, (*args, LIMITS.index(limit), float(cap)), "_persist" if persist else ""


def _contact_start_arguments(state, params):
    """``tc, Ec, Es, gam, dd`` of a ``persist`` state (derive.PERSIST_ARGUMENTS): the
    contact's start found as :func:`bbstudy.engines.map.reduced_map` finds it, NaN where
    there is none, and the relaxation there."""
    A, phi, dt, v, e, rate = (state[..., i] for i in range(6))
    arm = (params.flight_stiffness, params.arm_damping, params.racket_mass)
    with np.errstate(all="ignore"):
        x_r = A * np.sin(phi) + e
        omega = period_law(phi, dt)
        tc = contact_start_time(x_r, v, A, phi, omega, e, rate, params.gravity, *arm, guess=dt)
        Ec, Es, gam, dd = relaxation(tc, *arm)
    return tc, Ec, Es, np.asarray(gam, float), np.asarray(dd, float)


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
        return (
            f"SymbolicMap(path={str(self.path)!r}, regenerated={self.regenerated}, "
            f"generation_seconds={self.generation_seconds:.3f})"
        )

    def __reduce__(self):  # for multiprocessing: reload (and re-verify) in the worker
        return (_reload, (str(self.path.parent),))

    # raw complex evaluation -----------------------------------------------------------

    def _function(self, name, variant):
        """The generated function ``name`` of a state size (``variant`` its suffix:
        ``_persist`` for 6 states, else none)."""
        return getattr(self.module, name + variant)

    def map_complex(self, state, params, control, modes=None):
        """Complex128 map ``(..., 4)`` before the real part is taken, no status masking."""
        _, args, variant = _arguments(state, params, control, modes)
        with np.errstate(all="ignore"):
            return self._function("reduced_map", variant)(*args)

    def jacobian_complex(self, state, params, control, modes=None):
        """Complex128 Jacobian ``(..., 4, 4)``, no status masking."""
        _, args, variant = _arguments(state, params, control, modes)
        with np.errstate(all="ignore"):
            return self._function("jacobian", variant)(*args)

    # public real evaluation -----------------------------------------------------------

    @staticmethod
    def _status(args, eoc, n):
        A, phi, dt, v = args[:4]
        g = args[n]
        A1, x_r1, v1 = (eoc[..., i].real for i in range(3))
        # persist: eq. (7) through the reference (x_u', the fourth), no contact: flight
        x_u1 = eoc[..., 3].real if n == 6 else x_r1
        code = classify_cycle(phi, dt, A, v)
        if n == 6:
            tc = args[n + 11]  # the first of derive.PERSIST_ARGUMENTS, after fr
            code = np.where((code == st.OK) & np.isnan(tc), st.FLIGHT, code)
        next_code = classify_cycle(racket_phase(x_u1, A1), flight_time(x_r1, v1, g), A1, v1)
        return np.where(code != st.OK, code, next_code).astype(np.int8)

    def _evaluate(self, name, state, params, control, modes):
        if modes is None:
            modes = contact_modes(params)
        state, args, variant = _arguments(state, params, control, modes)
        with np.errstate(all="ignore"):
            out = self._function(name, variant)(*args)
            code = self._status(args, self._function("end_of_contact", variant)(*args), state.shape[-1])
        # a parameter set without a defined contact fails its row, as in reduced_map
        bad = np.broadcast_to(~np.asarray(modes.valid), np.shape(code))
        code = np.where((code == st.OK) & bad, st.DIVERGED, code).astype(np.int8)
        return out, code

    def map(self, state, params, control, modes=None, return_status=False):
        """The reduced map, as :func:`bbstudy.engines.map.reduced_map`.

        Parameters
        ----------
        state : ndarray, shape (N, 4), or (N, 6) under ``racket.flight: persist``
            ``(A [m], phi [rad], dt [s], v_b [m/s])``, and then ``(e [m], e' [m/s])``.
        params : ImpactParameters
            Scalar fields, or arrays of shape ``(N,)`` (modes then computed batched).
        control : ControlParameters
        modes : ContactModes, optional
            From :func:`bbstudy.model.contact.contact_modes`; computed from ``params`` if omitted.
        return_status : bool
            Also return the status codes (:mod:`bbstudy.model.status`), as ``reduced_map`` does.

        Returns
        -------
        next_state : ndarray, the shape of ``state``
            NaN where the row failed.
        code : ndarray of int8, shape (N,)
            Only if ``return_status``.
        """
        out, code = self._evaluate("reduced_map", state, params, control, modes)
        out = out.real.copy()
        out[code != st.OK] = np.nan
        return (out, code) if return_status else out

    def jacobian(self, state, params, control, modes=None, return_status=False):
        """The Jacobian, eq. (13): ``J[..., i, j] = d next_i / d state_j``.

        Parameters as :meth:`map`. Returns ``(N, n, n)``, NaN where the row failed
        (and the codes if ``return_status``).
        """
        out, code = self._evaluate("jacobian", state, params, control, modes)
        out = out.real.copy()
        out[code != st.OK] = np.nan
        return (out, code) if return_status else out

    def map_and_jacobian(self, state, params, control, modes=None):
        """``(next_state (N, n), jacobian (N, n, n), code (N,))`` in one evaluation."""
        out, code = self._evaluate("map_and_jacobian", state, params, control, modes)
        out = out.real.copy()
        out[code != st.OK] = np.nan
        n = np.shape(state)[-1]
        return out[..., :n], out[..., n:].reshape((*out.shape[:-1], n, n)), code

    def expressions(self):
        """The sympy expressions, parsed back from the srepr file (sha256 re-checked).

        Returns
        -------
        dict
            ``map`` (Matrix 4x1), ``jacobian`` (Matrix 4x4), ``end_of_contact`` (3x1).
        """
        manifest = _read_manifest(self.path, self.structure_hash)
        data = (self.path / EXPRESSIONS_FILE).read_bytes()
        if _sha256(data) != manifest["files"][EXPRESSIONS_FILE]["sha256"]:
            raise _CacheInvalid(f"{self.path / EXPRESSIONS_FILE}: sha256 does not match the manifest")
        serial = json.loads(data)

        def parse(text):  # srepr text written by this module and verified above
            functions = {"expm1": expm1, "capped": capped, "capped_slope": capped_slope}
            functions["capped_omega_slope"] = capped_omega_slope
            return sp.parse_expr(text, local_dict=functions, transformations=(), evaluate=False)

        return {
            "map": sp.Matrix([parse(s) for s in serial["map"]]),
            "jacobian": sp.Matrix([[parse(s) for s in row] for row in serial["jacobian"]]),
            "end_of_contact": sp.Matrix([parse(s) for s in serial["end_of_contact"]]),
        }


def _reload(cache_dir):
    return generate(cache_dir)
