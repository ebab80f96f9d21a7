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
STRUCTURE_VERSION = "2"

MODULE_FILE = "reduced_map_generated.py"

#: the reduced state, eq. (12), in the column order of ``state``
STATE_NAMES = ("A", "phi", "dt", "v")

#: the reduced state under ``racket.flight: persist`` (MODEL 9 item 1): the deviation
#: ``e`` [m] and its rate ``ed`` [m/s] at the end of contact join it
PERSIST_STATE_NAMES = (*STATE_NAMES, "e", "ed")

#: the arguments the ``persist`` functions take after ``fw``, computed numerically for its
#: state (:func:`bbstudy.model.flight.contact_start_time`, :func:`~bbstudy.model.flight.
#: relaxation`): the contact's start ``tc`` [s], ``Ec`` [-] and ``Es`` [s] at ``tc``, and
#: the relaxation's ``gam`` [1/s] and ``dd`` [1/s^2]
PERSIST_ARGUMENTS = ("tc", "Ec", "Es", "gam", "dd")

#: the arguments every function takes last, the structural options as numbers: the
#: actuator's limit (MODEL 9 item 4), its code in :data:`LIMITS` and its ``cap`` [m or
#: m/s] (read only under a limit). The arm law (item 3) enters through the reference's
#: modal weights ``fw`` (of ``omega^2 A``) and ``fr`` (of ``A``), which carry its forcing
#: on the racket (:func:`_contact_end`)
OPTION_ARGUMENTS = ("limit", "cap")

#: the actuator limits (MODEL 9 item 4) by their code, the ``limit`` argument: ``none``,
#: ``A' = min(A + lam (hp - apex), cap)``, ``min(..., cap / omega)``
LIMITS = ("none", "amplitude", "velocity")


def _symbols():
    """The sympy symbols and, for each modal symbol, how the generated code reads it.

    Returns
    -------
    state : tuple of Symbol
        ``A, phi, dt, v, e, ed`` (real; the last two of ``persist`` only).
    physical : tuple of Symbol
        ``g, r, T, lam, hp`` (real): gravity, ball radius, contact time, gain, target.
    modal : dict
        ``mu, V1, V2, V3, W0, W1, W2, W3, cw, fw, fr``: lists of 4 complex symbols (no
        assumptions): eigenvalues, rows 1 to 3 of ``V``, columns of ``V^-1``, weights
        (of the constant forcing; of the reference's, in ``omega^2 A`` and in ``A``).
    reads : dict
        symbol name -> ``(argument, index)`` for the unpacking lines of the module.
    """
    state = sp.symbols(" ".join(PERSIST_STATE_NAMES), real=True)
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
    family("V3", "V", lambda i: (3, i))
    family("W0", "Vinv", lambda i: (i, 0))
    family("W1", "Vinv", lambda i: (i, 1))
    family("W2", "Vinv", lambda i: (i, 2))
    family("W3", "Vinv", lambda i: (i, 3))
    family("cw", "cw", lambda i: (i,))
    family("fw", "fw", lambda i: (i,))
    family("fr", "fr", lambda i: (i,))
    return state, physical, modal, reads


class capped(sp.Function):
    """The amplitude law's command under the actuator limit of code ``limit``
    (:data:`LIMITS`), ``capped(x, omega, limit, cap)``: ``x``, ``min(x, cap)`` or
    ``min(x, cap / omega)``. Its derivatives are ``min``'s (a Heaviside step, 1/2 on the
    kink, as sympy differentiates ``Min``), in ``x`` and in ``omega``; the generated
    module defines the three as numpy functions (:data:`_CAPPED_SOURCE`)."""

    nargs = 4

    def fdiff(self, argindex=1):
        if argindex == 1:
            return capped_slope(*self.args)
        if argindex == 2:
            return capped_omega_slope(*self.args)
        return sp.Integer(0)  # the limit's code and cap are not differentiated


class capped_slope(sp.Function):
    """``d capped / d x``."""

    nargs = 4


class capped_omega_slope(sp.Function):
    """``d capped / d omega``."""

    nargs = 4


#: the numpy definitions of :class:`capped` and its derivatives in the generated module
_CAPPED_SOURCE = """
def capped(x, omega, limit, cap):
    if limit == 0:
        return x
    return numpy.minimum(x, cap if limit == 1 else cap / omega)


def capped_slope(x, omega, limit, cap):
    if limit == 0:
        return 1.0
    return numpy.heaviside((cap if limit == 1 else cap / omega) - x, 0.5)


def capped_omega_slope(x, omega, limit, cap):
    if limit != 2:
        return 0.0
    return numpy.heaviside(x - cap / omega, 0.5) * (-cap / omega**2)
"""


def _option_symbols():
    """The symbols of :data:`OPTION_ARGUMENTS` (``limit`` an integer, ``cap`` positive)."""
    return sp.Symbol("limit", integer=True), sp.Symbol("cap", positive=True)


def _contact_end(m, A, omega, T, z0, theta):
    """The relative state ``(z1, z2, z3)`` (``e``, ``y'``, ``e'``) at the end of a contact
    of length ``T`` from ``z0`` (its entries at ``V^-1`` columns 0 to 3), the reference
    ``A sin(omega t + theta)``, in the modal closed form of
    :func:`bbstudy.model.contact.contact_propagator`. The reference forces the ball and,
    by the arm law, the racket, ``omega^2 A e_3 + (inertia omega^2 + spring) A e_4``
    (:func:`bbstudy.model.contact.racket_forcing`): in modal weights
    ``fw = V^-1 (e_3 + inertia e_4)`` of ``omega^2 A`` and ``fr = spring V^-1 e_4`` of
    ``A`` (``fw`` the ball's alone and ``fr`` zero under the impedance law)."""
    s, c = sp.sin(omega * T), sp.cos(omega * T)
    z1 = z2 = z3 = sp.Integer(0)
    for i in range(4):
        mu = m["mu"][i]
        E = sp.exp(mu * T)
        q0 = sum((m[f"W{j}"][i] * z0[j] for j in range(4)), sp.Integer(0))
        i_sin = omega * E - mu * s - omega * c
        i_cos = mu * E - mu * c + omega * s
        forcing = (sp.cos(theta) * i_sin + sp.sin(theta) * i_cos) / (mu**2 + omega**2)  # theta 0: i_sin only
        q = E * q0 + m["cw"][i] * T * expm1(mu * T) / (mu * T) + (m["fw"][i] * omega**2 + m["fr"][i]) * A * forcing
        z1 += m["V1"][i] * q
        z2 += m["V2"][i] * q
        z3 += m["V3"][i] * q
    return z1, z2, z3


def build_expressions():
    """The reduced map and its Jacobian as sympy expressions, with the structural options
    as arguments: the amplitude law's command ``capped(A + lam (hp - apex), omega, limit,
    cap)`` (:class:`capped`, :data:`OPTION_ARGUMENTS`), the arm law's forcing on the
    racket in the reference's modal weights ``fw`` and ``fr`` (:func:`_contact_end`).

    Returns
    -------
    dict
        ``state`` (the 4 state symbols), ``map`` (Matrix 4x1: ``A', phi', dt', v_b'``),
        ``jacobian`` (Matrix 4x4, ``d map_i / d state_j``), ``end_of_contact``
        (Matrix 3x1: ``A', x_r', v_b'``, for the status of a row), ``reads``.
    """
    state, physical, m, reads = _symbols()
    state = state[:4]
    A, phi, dt, v = state
    g, r, T, lam, hp = physical
    limit, cap = _option_symbols()

    # flight k and the amplitude law (discrete_map.contact_cycle, control.*)
    x_r = A * sp.sin(phi)
    omega = (2 * sp.pi - phi) / dt
    apex = x_r + r + v**2 / (2 * g)
    A_next = capped(A + lam * (hp - apex), omega, limit, cap)
    # contact k+1 from z0 = (r, 0, v - g dt - A omega, 0), phase 0 (contact.contact_propagator)
    z0 = (r, sp.Integer(0), v - g * dt - A * omega, sp.Integer(0))
    z1, z2, _ = _contact_end(m, A, omega, T, z0, sp.Integer(0))
    x_r_next = A * sp.sin(omega * T) + z1
    v_next = A * omega * sp.cos(omega * T) + z2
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


def build_persist_expressions():
    """:func:`build_expressions` under ``racket.flight: persist`` (MODEL 9 item 1): the map
    ``(A, phi, dt, v, e, ed) -> (A', phi', dt', v', e', ed')`` of
    :func:`bbstudy.engines.map.reduced_map` and its 6x6 Jacobian.

    The contact's start ``tc`` is implicit, the root of ``G = x_r + v tc - g tc^2 / 2 -
    A sin(phi + omega tc) - e(tc) = 0`` (the ball's bottom on the racket,
    :func:`bbstudy.model.flight.contact_start_time`): a symbol, whose derivatives come
    from the implicit function theorem, ``d tc / d s = -(dG/ds) / (dG/d tc)``. The
    relaxation ``e(t) = e Ec(t) + (ed + gam e) Es(t)`` enters through the symbols ``Ec``,
    ``Es`` (their values at ``tc``) and the rates ``Ec' = -dd Es - gam Ec``,
    ``Es' = Ec - gam Es`` (:func:`bbstudy.model.flight.relaxation`).

    The map and its derivatives are written in five intermediate quantities (the
    ``definitions``: ``omega``, the reference's phase at contact start, the deviation,
    its rate and the ball's relative velocity then), and the chain rule runs through
    them (:func:`_implicit_jacobian`): differentiating the expanded map takes sympy
    minutes, this a second.

    Returns
    -------
    dict
        As :func:`build_expressions`, with 6 states, a 6x1 map, a 6x6 Jacobian, an
        ``end_of_contact`` of ``(A', x_r', v_b', x_u')``, all in the intermediate
        symbols, and ``definitions``, the list of ``(symbol, expression)`` that defines
        them from the state and the arguments (in order).
    """
    state, physical, m, reads = _symbols()
    A, phi, dt, v, e0, r0 = state
    g, r, T, lam, hp = physical
    tc, Ec, Es, gam, dd = sp.symbols(" ".join(PERSIST_ARGUMENTS), real=True)
    limit, cap = _option_symbols()
    w, th, ec, rc, u = sp.symbols("omega_c theta_c e_c ed_c u_c", real=True)

    # flight k: the reference through its own position, the racket at x_u + e (eq. 12);
    # contact k+1 starts at tc with the reference at phase theta, the ball's bottom on
    # the racket, z0 = (r + e, e, v - g tc - A omega cos(theta), e')
    x_r = A * sp.sin(phi) + e0
    u1 = r0 + gam * e0
    definitions = [
        (w, (2 * sp.pi - phi) / dt),
        (th, phi + w * tc - 2 * sp.pi),
        (ec, e0 * Ec + u1 * Es),
        (rc, e0 * (-dd * Es - gam * Ec) + u1 * (Ec - gam * Es)),
        (u, v - g * tc - A * w * sp.cos(th)),
    ]
    apex = x_r + r + v**2 / (2 * g)
    A_next = capped(A + lam * (hp - apex), w, limit, cap)
    gap = x_r + v * tc - g * tc**2 / 2 - A * sp.sin(th) - ec
    z1, z2, z3 = _contact_end(m, A, w, T, (r + ec, ec, u, rc), th)
    x_u_next = A * sp.sin(w * T + th)
    x_r_next = x_u_next + z1
    v_next = A * w * sp.cos(w * T + th) + z2
    # re-phasing through the reference's position, eq. (7); the flight time, eq. (8)
    phi_next = sp.asin(x_u_next / A_next)
    dt_next = (v_next + sp.sqrt(v_next**2 + 2 * g * x_r_next)) / g
    f = [A_next, phi_next, dt_next, v_next, z1, z3]
    rates = {tc: sp.Integer(1), Ec: -dd * Es - gam * Ec, Es: Ec - gam * Es}
    return {
        "state": state,
        "map": sp.Matrix(f),
        "jacobian": _implicit_jacobian(f, state, definitions, gap, rates),
        "end_of_contact": sp.Matrix([A_next, x_r_next, v_next, x_u_next]),
        "definitions": definitions,
        "reads": reads,
    }


def _implicit_jacobian(f, state, definitions, gap, rates):
    """``d f_i / d s_j`` through the intermediates of ``definitions`` and the implicit
    contact start ``tc``, the root of ``gap``: ``rates`` maps ``tc`` and each quantity
    evaluated at ``tc`` to its rate ``d / d tc``."""

    def d_dtc_direct(expr):  # through tc itself and through what is evaluated at tc
        return sum((sp.diff(expr, sym) * rate for sym, rate in rates.items()), sp.Integer(0))

    # intermediate -> (d/ds_j for j, d/dtc), in intermediates and earlier ones
    total: dict[sp.Symbol, tuple[list, sp.Expr]] = {}

    def derivatives(expr):
        """``(d expr / d s_j for j, d expr / d tc)`` with the intermediates' own chains."""
        ds = [sp.diff(expr, x) for x in state]
        dtc = d_dtc_direct(expr)
        for sym, (sym_ds, sym_dtc) in total.items():
            partial = sp.diff(expr, sym)
            if partial != 0:
                ds = [a + partial * b for a, b in zip(ds, sym_ds, strict=True)]
                dtc = dtc + partial * sym_dtc
        return ds, dtc

    for sym, expr in definitions:
        total[sym] = derivatives(expr)
    gap_ds, gap_dtc = derivatives(gap)
    dtc_ds = [-a / gap_dtc for a in gap_ds]
    rows = []
    for fi in f:
        ds, dtc = derivatives(fi)
        rows.append([a + dtc * b for a, b in zip(ds, dtc_ds, strict=True)])
    return sp.Matrix(rows)


def _make_printer():
    """numpy printer; integer and half-integer powers without a float exponent."""

    class _Printer(NumPyPrinter):
        def _print_Min(self, expr):  # elementwise, broadcasting (numpy.amin of a tuple does not)
            first, *rest = expr.args
            out = self._print(first)
            for arg in rest:
                out = f"numpy.minimum({out}, {self._print(arg)})"
            return out

        def _print_capped(self, expr):  # the generated module's own functions (_CAPPED_SOURCE)
            return f"{type(expr).__name__}({', '.join(self._print(a) for a in expr.args)})"

        _print_capped_slope = _print_capped_omega_slope = _print_capped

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


def _emit_function(name, exprs, shape, reads, printer, doc, persist=False, definitions=()):
    """Source text of one vectorised function of the generated module (CSE'd); a
    ``persist`` one takes the deviation's two states after ``v`` and
    :data:`PERSIST_ARGUMENTS` after ``fr``; every one :data:`OPTION_ARGUMENTS` last."""
    flat = list(exprs)
    replacements, reduced = sp.cse(flat, symbols=sp.numbered_symbols("t"), order="canonical")
    used = set().union(*(e.free_symbols for e in flat), *(e.free_symbols for _, e in definitions))
    states = ", ".join(PERSIST_STATE_NAMES if persist else STATE_NAMES)
    extra = ", ".join((*(PERSIST_ARGUMENTS if persist else ()), *OPTION_ARGUMENTS))
    lines = [
        f"def {name}({states}, g, r, T, lam, hp, mu, V, Vinv, cw, fw, fr, {extra}):",
        f'    """{doc}"""',
    ]
    for argument in ("mu", "V", "Vinv", "cw", "fw", "fr"):
        lines.append(f"    {argument} = numpy.asarray({argument})")
    for sym_name in sorted(n for n in reads if any(s.name == n for s in used)):
        argument, index = reads[sym_name]
        lines.append(f"    {sym_name} = {argument}[..., {', '.join(str(j) for j in index)}]")
    for sym, value in (*definitions, *replacements):  # the intermediates first (persist)
        lines.append(f"    {printer.doprint(sym)} = {printer.doprint(value)}")
    outs = ", ".join(printer.doprint(e) for e in reduced)
    lines.append(f"    return _pack(({outs},), {shape!r})")
    return "\n".join(lines) + "\n"


_ARGUMENTS_DOC = (
    "State arrays A [m], phi [rad], dt [s], v [m/s] of shape (N,) (or scalars); g, r, T, lam, "
    "hp real, broadcastable; mu, cw, fw, fr shape (4,) or (N, 4) and V, Vinv (4, 4) or (N, 4, 4), "
    "complex (bbstudy.model.contact.contact_modes; fw, fr the reference's weights with the arm "
    "law's racket forcing); limit the actuator limit's code in LIMITS, cap [m or m/s] its cap. "
    "Complex128 result; take the real part."
)

_HEADER = '''"""Generated by bbstudy.analysis.symbolic -- do not edit (regenerated when its sha256 changes).

Reduced map of the ball-bouncing task and its Jacobian, paper eqs. (12)-(13): one map and
one Jacobian per state size, the structural options as arguments.
Structure hash {structure_hash}; sympy {sympy_version}.
"""

import numpy

STRUCTURE_HASH = {structure_hash!r}
SYMPY_VERSION = {sympy_version!r}
STATE_NAMES = {state_names!r}
PERSIST_STATE_NAMES = {persist_state_names!r}
LIMITS = {limits!r}


def _pack(outs, shape):
    arrays = numpy.broadcast_arrays(*[numpy.asarray(o) for o in outs])
    batch = arrays[0].shape
    return numpy.stack(arrays, axis=-1).reshape(batch + shape)

'''


def _state_size_functions(ex, persist, printer):
    """The source of the four functions of one state size: the map, the Jacobian, both,
    and the state at the end of the next contact."""
    n = len(ex["state"])
    names = PERSIST_STATE_NAMES if persist else STATE_NAMES
    suffix = "_persist" if persist else ""
    note = " Racket in flight persist: e [m], ed [m/s] after v; tc, Ec, Es, gam, dd after fr." if persist else ""
    m, J, eoc = ex["map"], ex["jacobian"], ex["end_of_contact"]
    jac_flat = [J[i, j] for i in range(n) for j in range(n)]
    primed = ", ".join(f"{x}'" for x in names)
    eoc_names = "A', x_r', v_b'" + (", x_u'" if persist else "")
    functions = (
        ("reduced_map", list(m), (n,), f"({primed}) of the reduced map, shape (N, {n}). "),
        ("jacobian", jac_flat, (n, n), f"Jacobian d({primed})/d({', '.join(names)}), shape (N, {n}, {n}). "),
        (
            "map_and_jacobian",
            list(m) + jac_flat,
            (n + n * n,),
            f"Map (first {n}) and row-major Jacobian (last {n * n}), shape (N, {n + n * n}). ",
        ),
        (
            "end_of_contact",
            list(eoc),
            (len(eoc),),
            f"({eoc_names}) at the end of the next contact, shape (N, {len(eoc)}). ",
        ),
    )
    definitions = ex.get("definitions", ())
    return [
        _emit_function(
            name + suffix, exprs, shape, ex["reads"], printer, doc + _ARGUMENTS_DOC + note, persist, definitions
        )
        for name, exprs, shape, doc in functions
    ]


def _emit_module(structure_hash):
    """Text of the generated module and of the srepr serialisation of the expressions."""
    assert tuple(s.name for s in _symbols()[0]) == PERSIST_STATE_NAMES
    printer = _make_printer()
    reset, persist = build_expressions(), build_persist_expressions()
    header = _HEADER.format(
        structure_hash=structure_hash,
        sympy_version=sp.__version__,
        state_names=STATE_NAMES,
        persist_state_names=PERSIST_STATE_NAMES,
        limits=LIMITS,
    )
    blocks = [_CAPPED_SOURCE.strip() + "\n", *_state_size_functions(reset, False, printer)]
    blocks += _state_size_functions(persist, True, printer)
    module_text = header + "\n\n".join(blocks)
    compile(module_text, MODULE_FILE, "exec")  # fail here, not at import, on a printer bug
    n = len(reset["state"])
    serial = {
        "structure_hash": structure_hash,
        "sympy_version": sp.__version__,
        "state": list(STATE_NAMES),
        "map": [sp.srepr(e) for e in reset["map"]],
        "jacobian": [[sp.srepr(reset["jacobian"][i, j]) for j in range(n)] for i in range(n)],
        "end_of_contact": [sp.srepr(e) for e in reset["end_of_contact"]],
        # the persist Jacobian's chain-rule text would be megabytes: the module holds it,
        # the tests compare it with central differences of the map
        "persist": {
            "map": [sp.srepr(e) for e in persist["map"]],
            "end_of_contact": [sp.srepr(e) for e in persist["end_of_contact"]],
            "definitions": [[sym.name, sp.srepr(e)] for sym, e in persist["definitions"]],
        },
    }
    return module_text, json.dumps(serial, indent=1) + "\n"


_GENERATORS = (
    _symbols,
    capped,
    _option_symbols,
    _contact_end,
    build_expressions,
    build_persist_expressions,
    _implicit_jacobian,
    _make_printer,
    _emit_function,
    _state_size_functions,
    _emit_module,
)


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
