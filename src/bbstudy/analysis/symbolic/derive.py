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

#: the reduced state under ``racket.flight: persist`` (MODEL 9 item 1): the deviation
#: ``e`` [m] and its rate ``ed`` [m/s] at the end of contact join it
PERSIST_STATE_NAMES = (*STATE_NAMES, "e", "ed")

#: the arguments a ``persist`` variant takes after ``fw``, computed numerically for its
#: state (:func:`bbstudy.model.flight.contact_start_time`, :func:`~bbstudy.model.flight.
#: relaxation`): the contact's start ``tc`` [s], ``Ec`` [-] and ``Es`` [s] at ``tc``, and
#: the relaxation's ``gam`` [1/s] and ``dd`` [1/s^2]
PERSIST_ARGUMENTS = ("tc", "Ec", "Es", "gam", "dd")


def _symbols():
    """The sympy symbols and, for each modal symbol, how the generated code reads it.

    Returns
    -------
    state : tuple of Symbol
        ``A, phi, dt, v, e, ed`` (real; the last two of ``persist`` only).
    physical : tuple of Symbol
        ``g, r, T, lam, hp`` (real): gravity, ball radius, contact time, gain, target.
    modal : dict
        ``mu, V1, V2, V3, W0, W1, W2, W3, cw, fw``: lists of 4 complex symbols (no
        assumptions): eigenvalues, rows 1 to 3 of ``V``, columns of ``V^-1``, weights.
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
    return state, physical, modal, reads


#: the actuator limits the generated module has a variant for (MODEL 9 item 4): ``none``
#: as ever; ``amplitude``, ``velocity`` with one more argument, ``cap`` [m or m/s]
LIMITS = ("none", "amplitude", "velocity")


def variant_suffix(racket_forced, limit, persist=False):
    """The generated functions' name suffix of a variant: ``_persist`` where the racket
    carries its deviation through the flight (MODEL 9 item 1: 6 states, and the
    arguments :data:`PERSIST_ARGUMENTS` after ``fw``), ``_racket`` where the arm law
    forces the racket by the reference (MODEL 9 item 3, ``anchored`` and ``printed``:
    one more argument, ``ks`` [1/s^2], :func:`bbstudy.model.contact.arm_law_terms`'s
    ``spring``; under ``persist`` always, with ``kon``, 1 where the law forces the racket
    and 0 where not), then ``_<limit>`` under an actuator limit."""
    if persist:  # one variant for every arm law: ks and its switch kon are arguments
        return "_persist" + ("" if limit == "none" else f"_{limit}")
    return ("_racket" if racket_forced else "") + ("" if limit == "none" else f"_{limit}")


#: the variants of the generated module: (persist, racket_forced, limit); a ``persist``
#: variant serves every arm law (``racket_forced`` None)
VARIANTS = (
    *((False, forced, limit) for forced in (False, True) for limit in LIMITS),
    *((True, None, limit) for limit in LIMITS),
)


def _capped(A_next, omega, limit):
    """The amplitude law's command under the actuator ``limit`` (:data:`LIMITS`)."""
    if limit not in LIMITS:
        raise ValueError(f"limit {limit!r} is not one of {LIMITS}")
    cap = sp.Symbol("cap", positive=True)
    if limit == "amplitude":
        return sp.Min(A_next, cap)
    if limit == "velocity":
        return sp.Min(A_next, cap / omega)
    return A_next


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
    state = state[:4]
    A, phi, dt, v = state
    g, r, T, lam, hp = physical

    # flight k and the amplitude law (discrete_map.contact_cycle, control.*)
    x_r = A * sp.sin(phi)
    omega = (2 * sp.pi - phi) / dt
    apex = x_r + r + v**2 / (2 * g)
    A_next = _capped(A + lam * (hp - apex), omega, limit)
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


def build_persist_expressions(limit="none", racket_forced=None):
    """:func:`build_expressions` under ``racket.flight: persist`` (MODEL 9 item 1): the map
    ``(A, phi, dt, v, e, ed) -> (A', phi', dt', v', e', ed')`` of
    :func:`bbstudy.engines.map.reduced_map` and its 6x6 Jacobian.

    The contact's start ``tc`` is implicit, the root of ``G = x_r + v tc - g tc^2 / 2 -
    A sin(phi + omega tc) - e(tc) = 0`` (the ball's bottom on the racket,
    :func:`bbstudy.model.flight.contact_start_time`): a symbol, whose derivatives come
    from the implicit function theorem, ``d tc / d s = -(dG/ds) / (dG/d tc)``. The
    relaxation ``e(t) = e Ec(t) + (ed + gam e) Es(t)`` enters through the symbols ``Ec``,
    ``Es`` (their values at ``tc``) and the rates ``Ec' = -dd Es - gam Ec``,
    ``Es' = Ec - gam Es`` (:func:`bbstudy.model.flight.relaxation`). The arm law's
    forcing on the racket is ``kon (omega^2 + ks) x_u`` (``kon`` 0 for the impedance law,
    1 for the others): one variant per actuator limit serves every law
    (``racket_forced`` is unused).

    The map and its derivatives are written in five intermediate quantities (the
    ``definitions``: ``omega``, the reference's phase at contact start, the deviation,
    its rate and the ball's relative velocity then), and the chain rule runs through
    them: differentiating the expanded map takes sympy minutes, this a second.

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
    ks, kon = sp.symbols("ks kon", real=True)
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
    A_next = _capped(A + lam * (hp - apex), w, limit)
    gap = x_r + v * tc - g * tc**2 / 2 - A * sp.sin(th) - ec
    s, c = sp.sin(w * T), sp.cos(w * T)
    z1 = z2 = z3 = sp.Integer(0)
    for i in range(4):
        mu = m["mu"][i]
        E = sp.exp(mu * T)
        q0 = m["W0"][i] * (r + ec) + m["W1"][i] * ec + m["W2"][i] * u + m["W3"][i] * rc
        forcing = (sp.cos(th) * (w * E - mu * s - w * c) + sp.sin(th) * (mu * E - mu * c + w * s)) / (mu**2 + w**2)
        q = E * q0 + m["cw"][i] * T * expm1(mu * T) / (mu * T) + m["fw"][i] * (w**2 * A) * forcing
        q += kon * m["W3"][i] * ((w**2 + ks) * A) * forcing
        z1 += m["V1"][i] * q
        z2 += m["V2"][i] * q
        z3 += m["V3"][i] * q
    x_u_next = A * sp.sin(w * T + th)
    x_r_next = x_u_next + z1
    v_next = A * w * sp.cos(w * T + th) + z2
    # re-phasing through the reference's position, eq. (7); the flight time, eq. (8)
    phi_next = sp.asin(x_u_next / A_next)
    dt_next = (v_next + sp.sqrt(v_next**2 + 2 * g * x_r_next)) / g
    f = [A_next, phi_next, dt_next, v_next, z1, z3]

    # the chain rule: d/ds of an intermediate (through tc too), then of each output
    def d_dtc_direct(expr):  # through tc itself and through Ec(tc), Es(tc)
        return sp.diff(expr, tc) + sp.diff(expr, Ec) * (-dd * Es - gam * Ec) + sp.diff(expr, Es) * (Ec - gam * Es)

    total = {}  # intermediate -> (d/ds_j for j, d/dtc), in intermediates and earlier ones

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
    return {
        "state": state,
        "map": sp.Matrix(f),
        "jacobian": sp.Matrix(rows),
        "end_of_contact": sp.Matrix([A_next, x_r_next, v_next, x_u_next]),
        "definitions": definitions,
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


def _emit_function(
    name, exprs, shape, reads, printer, doc, capped=False, racket_forced=False, persist=False, definitions=()
):
    """Source text of one vectorised function of the generated module (CSE'd); a
    ``persist`` one takes the deviation's two states after ``v`` and
    :data:`PERSIST_ARGUMENTS` after ``fw``, a ``racket_forced`` one the arm law's ``ks``
    then, a ``capped`` one the actuator's ``cap`` last."""
    flat = list(exprs)
    replacements, reduced = sp.cse(flat, symbols=sp.numbered_symbols("t"), order="canonical")
    used = set().union(*(e.free_symbols for e in flat), *(e.free_symbols for _, e in definitions))
    states = ", ".join(PERSIST_STATE_NAMES if persist else STATE_NAMES)
    extra = ", " + ", ".join((*PERSIST_ARGUMENTS, "ks", "kon")) if persist else (", ks" if racket_forced else "")
    extra += ", cap" if capped else ""
    lines = [
        f"def {name}({states}, g, r, T, lam, hp, mu, V, Vinv, cw, fw{extra}):",
        f'    """{doc}"""',
    ]
    for argument in ("mu", "V", "Vinv", "cw", "fw"):
        lines.append(f"    {argument} = numpy.asarray({argument})")
    for sym_name in sorted(n for n in reads if any(s.name == n for s in used)):
        argument, index = reads[sym_name]
        lines.append(f"    {sym_name} = {argument}[..., {', '.join(str(j) for j in index)}]")
    for sym, value in (*definitions, *replacements):  # the intermediates first (persist)
        lines.append(f"    {printer.doprint(sym)} = {printer.doprint(value)}")
    outs = ", ".join(printer.doprint(e) for e in reduced)
    lines.append(f"    return _pack(({outs},), {shape!r})")
    return "\n".join(lines) + "\n"


def _emit_module(structure_hash):
    """Text of the generated module and of the srepr serialisation of the expressions."""
    state_names = [s.name for s in _symbols()[0]]  # the expressions come per variant, below
    assert tuple(state_names) == PERSIST_STATE_NAMES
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
STATE_NAMES = {STATE_NAMES!r}
PERSIST_STATE_NAMES = {PERSIST_STATE_NAMES!r}


def _pack(outs, shape):
    arrays = numpy.broadcast_arrays(*[numpy.asarray(o) for o in outs])
    batch = arrays[0].shape
    return numpy.stack(arrays, axis=-1).reshape(batch + shape)

'''
    blocks, serial_limits, serial_forced, serial_persist = [], {}, {}, {}
    for persist, racket_forced, limit in VARIANTS:
        ex = (build_persist_expressions if persist else build_expressions)(limit, racket_forced)
        suffix, capped = variant_suffix(racket_forced, limit, persist), limit != "none"
        n = len(ex["state"])
        note = (
            " Racket in flight persist: e [m], ed [m/s] after v; tc, Ec, Es, gam, dd, ks, kon after fw."
            if persist
            else ""
        )
        note += " Arm law forcing the racket: ks [1/s^2] after fw." if racket_forced else ""
        note += f" Actuator limit {limit}: cap [m or m/s] last." if capped else ""
        m, J, eoc = ex["map"], ex["jacobian"], ex["end_of_contact"]
        jac_flat = [J[i, j] for i in range(n) for j in range(n)]
        names = ", ".join(f"{x}'" for x in (PERSIST_STATE_NAMES if persist else STATE_NAMES))
        eoc_names = "A', x_r', v_b'" + (", x_u'" if persist else "")
        inputs = ", ".join(PERSIST_STATE_NAMES if persist else STATE_NAMES)
        for name, exprs, shape, doc in (
            ("reduced_map", list(m), (n,), f"({names}) of the reduced map, shape (N, {n}). "),
            ("jacobian", jac_flat, (n, n), f"Jacobian d({names})/d({inputs}), shape (N, {n}, {n}). "),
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
        ):
            blocks.append(
                _emit_function(
                    name + suffix,
                    exprs,
                    shape,
                    ex["reads"],
                    printer,
                    doc + args_doc + note,
                    capped,
                    racket_forced,
                    persist,
                    ex.get("definitions", ()),
                )
            )
        serial = {"map": [sp.srepr(e) for e in m], "end_of_contact": [sp.srepr(e) for e in eoc]}
        if persist:
            # the Jacobian's chain-rule text would be megabytes: the module holds it, the
            # tests compare it with central differences of the map
            serial["definitions"] = [[sym.name, sp.srepr(e)] for sym, e in ex["definitions"]]
            serial_persist[suffix] = serial
            continue
        if not racket_forced and limit == "none":  # the one SymbolicMap.expressions() reads back
            # (the other variants' Jacobians are in the module; srepr of each took a third
            # of the generation, for text nothing reads)
            serial["jacobian"] = [[sp.srepr(J[i, j]) for j in range(n)] for i in range(n)]
        (serial_forced if racket_forced else serial_limits)[limit] = serial
    m, J, eoc = (serial_limits["none"][k] for k in ("map", "jacobian", "end_of_contact"))
    module_text = header + "\n\n".join(blocks)
    compile(module_text, MODULE_FILE, "exec")  # fail here, not at import, on a printer bug
    serial = {
        "structure_hash": structure_hash,
        "sympy_version": sp.__version__,
        "state": list(STATE_NAMES),
        "map": m,
        "jacobian": J,
        "end_of_contact": eoc,
        "limits": {k: v for k, v in serial_limits.items() if k != "none"},
        "racket_forced": serial_forced,
        "persist": serial_persist,
    }
    return module_text, json.dumps(serial, indent=1) + "\n"


_GENERATORS = (
    _symbols,
    variant_suffix,
    _capped,
    build_expressions,
    build_persist_expressions,
    _make_printer,
    _emit_function,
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
