"""The reduced map and its Jacobian, paper eqs. (12)-(13), derived with sympy and emitted
as numpy code.

The map is :func:`bbstudy.engines.map.reduced_map` (MODEL.md 5) in the same formulas,
the contact in the modal closed form of :func:`bbstudy.model.contact.contact_propagator`;
the Jacobian is sympy's derivative. The structure hash covers the source of the
generating functions of this module (:data:`_GENERATORS`).
"""

from __future__ import annotations

import hashlib
import inspect
import json

import sympy as sp
from sympy.codegen.cfunctions import expm1
from sympy.printing.numpy import NumPyPrinter

#: bump to force regeneration when the generated text changes for a reason the hashed
#: source does not show (e.g. a helper outside the hashed functions)
STRUCTURE_VERSION = "1"

MODULE_FILE = "reduced_map_generated.py"

#: the reduced state, eq. (12), in the column order of ``state``
STATE_NAMES = ("A", "phi", "dt", "v")


def _symbols():
    """The sympy symbols and, for each modal symbol, how the generated code reads it.

    Returns
    -------
    state : tuple of Symbol
        ``A, phi, dt, v`` (real).
    physical : tuple of Symbol
        ``g, r, T, lam, hp`` (real): gravity, ball radius, contact time, gain, target.
    modal : dict
        ``mu, V1, V2, W0, W2, W3, cw, fw``: lists of 4 complex symbols (no assumptions):
        eigenvalues, rows 1 and 2 of ``V``, columns 0, 2 and 3 of ``V^-1``, weights.
    reads : dict
        symbol name -> ``(argument, index)`` for the unpacking lines of the module.
    """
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
    family("W3", "Vinv", lambda i: (i, 3))
    family("cw", "cw", lambda i: (i,))
    family("fw", "fw", lambda i: (i,))
    return state, physical, modal, reads


#: the actuator limits the generated module has a variant for (MODEL 9 item 4): ``none``
#: as ever; ``amplitude``, ``velocity`` with one more argument, ``cap`` [m or m/s]
LIMITS = ("none", "amplitude", "velocity")


def variant_suffix(racket_forced, limit):
    """The generated functions' name suffix of a variant: ``_racket`` where the arm law
    forces the racket by the reference (MODEL 9 item 3, ``anchored`` and ``printed``:
    one more argument, ``ks`` [1/s^2], :func:`bbstudy.model.contact.arm_law_terms`'s
    ``spring``), then ``_<limit>`` under an actuator limit."""
    return ("_racket" if racket_forced else "") + ("" if limit == "none" else f"_{limit}")


def build_expressions(limit="none", racket_forced=False):
    """The reduced map and its Jacobian as sympy expressions, under the actuator limit
    ``limit`` (:data:`LIMITS`): ``A' = min(A + lam (hp - apex), cap)`` or
    ``min(..., cap / omega)``; ``cap`` is a positive symbol, ``min``'s derivative sympy's
    (a Heaviside step, 1/2 on the kink). ``racket_forced``: the contact's reference
    forcing on the racket, ``(omega^2 + ks) x_u`` in modal weights ``V^-1 e_4``
    (:func:`bbstudy.model.contact.contact_propagator`); ``ks`` a real symbol.

    Returns
    -------
    dict
        ``state`` (the 4 state symbols), ``map`` (Matrix 4x1: ``A', phi', dt', v_b'``),
        ``jacobian`` (Matrix 4x4, ``d map_i / d state_j``), ``end_of_contact``
        (Matrix 3x1: ``A', x_r', v_b'``, for the status of a row), ``reads``.
    """
    state, physical, m, reads = _symbols()
    A, phi, dt, v = state
    g, r, T, lam, hp = physical

    # flight k and the amplitude law (discrete_map.contact_cycle, control.*)
    x_r = A * sp.sin(phi)
    omega = (2 * sp.pi - phi) / dt
    apex = x_r + r + v**2 / (2 * g)
    A_next = A + lam * (hp - apex)
    if limit not in LIMITS:
        raise ValueError(f"limit {limit!r} is not one of {LIMITS}")
    cap = sp.Symbol("cap", positive=True)
    if limit == "amplitude":
        A_next = sp.Min(A_next, cap)
    elif limit == "velocity":
        A_next = sp.Min(A_next, cap / omega)
    # contact k+1 from z0 = (r, 0, v - g dt - A omega, 0) (contact.contact_propagator,
    # phase 0): q0 = Vinv z0, only columns 0 and 2 of Vinv meet a nonzero entry of z0
    u = v - g * dt - A * omega
    s, c = sp.sin(omega * T), sp.cos(omega * T)
    ks = sp.Symbol("ks", real=True)
    z1 = z2 = sp.Integer(0)
    for i in range(4):
        mu = m["mu"][i]
        E = sp.exp(mu * T)
        q0 = m["W0"][i] * r + m["W2"][i] * u
        i_sin = (omega * E - mu * s - omega * c) / (mu**2 + omega**2)
        q = E * q0 + m["cw"][i] * T * expm1(mu * T) / (mu * T) + m["fw"][i] * (omega**2 * A) * i_sin
        if racket_forced:
            q += m["W3"][i] * ((omega**2 + ks) * A) * i_sin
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

    class _Printer(NumPyPrinter):
        def _print_Min(self, expr):  # elementwise, broadcasting (numpy.amin of a tuple does not)
            first, *rest = expr.args
            out = self._print(first)
            for arg in rest:
                out = f"numpy.minimum({out}, {self._print(arg)})"
            return out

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


def _emit_function(name, exprs, shape, reads, printer, doc, capped=False, racket_forced=False):
    """Source text of one vectorised function of the generated module (CSE'd); a
    ``racket_forced`` one takes the arm law's ``ks`` after ``fw``, a ``capped`` one the
    actuator's ``cap`` last."""
    flat = list(exprs)
    replacements, reduced = sp.cse(flat, symbols=sp.numbered_symbols("t"), order="canonical")
    used = set().union(*(e.free_symbols for e in flat))
    extra = (", ks" if racket_forced else "") + (", cap" if capped else "")
    lines = [
        f"def {name}(A, phi, dt, v, g, r, T, lam, hp, mu, V, Vinv, cw, fw{extra}):",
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
    state_names = [s.name for s in _symbols()[0]]  # the expressions come per limit, below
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
    blocks, serial_limits, serial_forced = [], {}, {}
    for racket_forced, limit in ((forced, limit) for forced in (False, True) for limit in LIMITS):
        ex = build_expressions(limit, racket_forced)
        suffix, capped = variant_suffix(racket_forced, limit), limit != "none"
        note = " Arm law forcing the racket: ks [1/s^2] after fw." if racket_forced else ""
        note += f" Actuator limit {limit}: cap [m or m/s] last." if capped else ""
        m, J, eoc = ex["map"], ex["jacobian"], ex["end_of_contact"]
        jac_flat = [J[i, j] for i in range(4) for j in range(4)]
        for name, exprs, shape, doc in (
            ("reduced_map", list(m), (4,), "(A', phi', dt', v') of the reduced map, shape (N, 4). "),
            ("jacobian", jac_flat, (4, 4), "Jacobian d(A', phi', dt', v')/d(A, phi, dt, v), shape (N, 4, 4). "),
            (
                "map_and_jacobian",
                list(m) + jac_flat,
                (20,),
                "Map (first 4) and row-major Jacobian (last 16), shape (N, 20). ",
            ),
            ("end_of_contact", list(eoc), (3,), "(A', x_r', v_b') at the end of the next contact, shape (N, 3). "),
        ):
            blocks.append(
                _emit_function(
                    name + suffix, exprs, shape, ex["reads"], printer, doc + args_doc + note, capped, racket_forced
                )
            )
        (serial_forced if racket_forced else serial_limits)[limit] = {
            "map": [sp.srepr(e) for e in m],
            "jacobian": [[sp.srepr(J[i, j]) for j in range(4)] for i in range(4)],
            "end_of_contact": [sp.srepr(e) for e in eoc],
        }
    m, J, eoc = (serial_limits["none"][k] for k in ("map", "jacobian", "end_of_contact"))
    module_text = header + "\n\n".join(blocks)
    compile(module_text, MODULE_FILE, "exec")  # fail here, not at import, on a printer bug
    serial = {
        "structure_hash": structure_hash,
        "sympy_version": sp.__version__,
        "state": state_names,
        "map": m,
        "jacobian": J,
        "end_of_contact": eoc,
        "limits": {k: v for k, v in serial_limits.items() if k != "none"},
        "racket_forced": serial_forced,
    }
    return module_text, json.dumps(serial, indent=1) + "\n"


_GENERATORS = (_symbols, variant_suffix, build_expressions, _make_printer, _emit_function, _emit_module)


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
    h = hashlib.sha256()
    for func in _GENERATORS:
        h.update(func.__qualname__.encode())
        h.update(b"\0")
        h.update(_source_of(func).encode())
        h.update(b"\0")
    h.update(f"STRUCTURE_VERSION={STRUCTURE_VERSION}\0sympy={sp.__version__}".encode())
    return h.hexdigest()
