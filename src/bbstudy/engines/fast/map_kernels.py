"""The simplified model's map, compiled: the cycle of :mod:`bbstudy.engines.map`
(``simulate_map`` without a schedule), one run per row, under ``reset`` (:func:`_map_batch`)
and ``persist`` (:func:`_persist_map_batch`); :mod:`.map_loop` calls them.

The complex operations are written as numpy evaluates them (a product of two complex
numbers with FMA, as numpy's SIMD loop; a quotient by numpy's Smith division, which
multiplies by the reciprocal, where numba's divides): so the two engines agree to the bit
on this CPU, and a row's bits never depend on its batch. Every kernel has
``error_model="numpy"``, as in :mod:`.dop853`.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from llvmlite import ir
from numba.extending import intrinsic

from bbstudy.model import status as st

OK, PHASE, FLIGHT, NOT_RISING, DIVERGED = st.OK, st.PHASE, st.FLIGHT, st.NOT_RISING, st.DIVERGED
_EPS = float(np.finfo(float).eps)

#: the map's output fields, in the order of bbstudy.engines.map.MapRun (rows of ``out``)
MAP_FIELDS = ("amplitude", "phase", "flight", "omega", "apex", "x_b", "x_r", "v_b", "v_r")
_TWO_PI = 2.0 * np.pi


@intrinsic
def _fma(typingctx, a, b, c):
    """``a * b + c`` rounded once (LLVM's ``fma``: the CPU's instruction where it has one)."""
    sig = nb.float64(nb.float64, nb.float64, nb.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        return builder.call(builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d])), args)

    return sig, codegen


@nb.njit(cache=True, error_model="numpy")
def _cmul(a, b):
    """``a * b`` of two complex numbers as numpy's SIMD loop computes it (with FMA, on a
    CPU that has it: x86-64-v3 and up); a complex times a real needs no care (exact zeros)."""
    return complex(_fma(a.real, b.real, -(a.imag * b.imag)), _fma(a.real, b.imag, a.imag * b.real))


@nb.njit(cache=True, error_model="numpy")
def _minimum(a, b):
    """``np.minimum`` of two floats: NaN when either is, else the smaller."""
    if np.isnan(a) or np.isnan(b):
        return a + b
    return min(a, b)


@nb.njit(cache=True, error_model="numpy")
def _cdiv(a, b):
    """``a / b`` as numpy's complex division computes it (Smith's, times the reciprocal)."""
    ar, ai, br, bi = a.real, a.imag, b.real, b.imag
    abr, abi = abs(br), abs(bi)
    if abr >= abi:
        if abr == 0.0 and abi == 0.0:
            return complex(ar / abr, ai / abr)
        rat = bi / br
        scl = 1.0 / (br + bi * rat)
        return complex((ar + ai * rat) * scl, (ai - ar * rat) * scl)
    rat = br / bi
    scl = 1.0 / (bi + br * rat)
    return complex((ar * rat + ai) * scl, (ai * rat - ar) * scl)


@nb.njit(cache=True, error_model="numpy")
def _cexp(z):
    """``e^z`` as numpy's (glibc's ``cexp``) for a finite ``z``."""
    e = np.exp(z.real)
    return complex(e * np.cos(z.imag), e * np.sin(z.imag))


@nb.njit(cache=True, error_model="numpy")
def _expm1_over_x(x):
    """``(e^x - 1) / x`` of complex ``x`` as :func:`bbstudy.model.contact._expm1_over_x`."""
    if np.hypot(x.real, x.imag) < 1e-8:
        return 1.0 + _cdiv(x, complex(2.0, 0.0))
    a = np.sin(x.imag / 2)  # numpy's complex expm1
    em1 = complex(np.expm1(x.real) * np.cos(x.imag) - 2 * a * a, np.exp(x.real) * np.sin(x.imag))
    return _cdiv(em1, x)


@nb.njit(cache=True, error_model="numpy")
def _map_row(
    A, xb, vb, xr, r, g, T, gain, target, acap, vcap, valid, mu, V, W, eT, ct, fw, forced, rw, rs, bound, out, status
):
    """Iterate one run of the map (:func:`bbstudy.engines.map.simulate_map`) into ``out``
    ``(9, K)`` and ``status`` ``(K,)``; ``eT``, ``ct`` the contact's parameter-only factors,
    ``acap``, ``vcap`` the actuator's caps (``inf``: none); ``forced``: the arm law forces
    the racket by the reference, weights ``rw``, spring ``rs`` (ContactModes.racket_*)."""
    K = status.shape[0]
    vr = np.nan
    for k in range(K):
        # eqs. (7)-(8) and classify_cycle, first failure wins
        ratio = xr / A
        phase = np.arcsin(ratio) if abs(ratio) <= 1.0 else np.nan
        disc = vb * vb + 2.0 * g * (xb - r)
        flight = (vb + np.sqrt(disc)) / g
        if not (disc >= 0.0 and flight > 0.0):
            flight = np.nan
        code = OK
        if not (np.isfinite(A) and np.isfinite(vb)) or A <= 0 or abs(vb) > bound:
            code = DIVERGED
        elif np.isnan(phase):
            code = PHASE
        elif vb <= 0:
            code = NOT_RISING
        elif not flight > 0:
            code = FLIGHT
        elif not valid:  # _undefined_contact
            code = DIVERGED
        if code != OK:  # sticky: the rest of the run is NaN
            for j in range(k, K):
                status[j] = code
                for f in range(out.shape[0]):
                    out[f, j] = np.nan
            return
        # contact_cycle: the laws, then contact k + 1 from phase 2 pi
        omega = (_TWO_PI - phase) / flight
        apex = xb + vb * vb / (2.0 * g)
        # eq. (1) under the actuator's caps (bbstudy.model.control.saturated)
        A_next = _minimum(A + gain * (target - apex), acap)
        if np.isfinite(vcap):
            A_next = _minimum(A_next, vcap / omega)
        v_in = vb - g * flight
        z0 = (r, 0.0, v_in - A * omega, 0.0)
        s, c = np.sin(omega * T), np.cos(omega * T)
        wwA = omega * omega * A
        z_0 = z_1 = z_2 = z_3 = 0.0  # the relative state at the contact's end
        for m in range(4):
            q0 = W[m, 0] * z0[0]  # (V^-1 z0)_m, j ascending as bbstudy.model.contact._matvec
            for j in range(1, 4):
                q0 = q0 + W[m, j] * z0[j]
            forcing = _cdiv(omega * eT[m] - mu[m] * s - omega * c, _cmul(mu[m], mu[m]) + omega * omega)
            q = _cmul(eT[m], q0) + ct[m] + _cmul(fw[m] * wwA, forcing)
            if forced:  # as contact_propagator: the arm law's term, after the ball's
                q = q + _cmul(rw[m] * ((omega * omega + rs) * A), forcing)
            # the real part of V q, mode m's term (m ascending, as _matvec)
            z_0 += _fma(V[0, m].real, q.real, -(V[0, m].imag * q.imag))
            z_1 += _fma(V[1, m].real, q.real, -(V[1, m].imag * q.imag))
            z_2 += _fma(V[2, m].real, q.real, -(V[2, m].imag * q.imag))
            z_3 += _fma(V[3, m].real, q.real, -(V[3, m].imag * q.imag))
        out[0, k], out[1, k], out[2, k], out[3, k], out[4, k] = A, phase, flight, omega, apex
        out[5, k], out[6, k], out[7, k], out[8, k] = xb, xr, vb, vr
        status[k] = OK
        x_u, v_u = A * s, A * omega * c
        A, xb, xr, vb, vr = A_next, x_u + z_0, x_u + z_1, v_u + z_2, v_u + z_3


@nb.njit(cache=True, parallel=True, error_model="numpy")
def _contact_factors(P, mu, cw):
    """The propagator's parameter-only factors per set (``P[u, 2]`` its contact time):
    ``e^{mu T}`` and the constant forcing's term, ``(U, 4)`` each."""
    U = P.shape[0]
    eT = np.empty((U, 4), dtype=np.complex128)
    ct = np.empty((U, 4), dtype=np.complex128)
    for u in nb.prange(U):
        T = P[u, 2]
        for m in range(4):
            mT = mu[u, m] * T
            eT[u, m] = _cexp(mT)
            ct[u, m] = _cmul(cw[u, m] * T, _expm1_over_x(mT))
    return eT, ct


@nb.njit(cache=True, parallel=True, error_model="numpy")
def _map_batch(A0, xb0, vb0, xr0, index, P, ctrl, mu, V, W, cw, fw, forced, rw, rs, valid, bound, out, status):
    """Runs ``i`` of the map with the parameter set ``index[i]`` (rows of ``P``: ``r, g, T``
    and of the modes), ``ctrl[i]`` the gain, target height and the actuator's amplitude and
    velocity caps; ``forced``, ``rw``, ``rs`` the arm law's racket forcing (``_map_row``);
    ``out`` ``(9, N, K)``."""
    N = A0.shape[0]
    eT, ct = _contact_factors(P, mu, cw)
    for i in nb.prange(N):
        u = index[i]
        _map_row(
            A0[i],
            xb0[i],
            vb0[i],
            xr0[i],
            P[u, 0],
            P[u, 1],
            P[u, 2],
            ctrl[i, 0],
            ctrl[i, 1],
            ctrl[i, 2],
            ctrl[i, 3],
            valid[u],
            mu[u],
            V[u],
            W[u],
            eT[u],
            ct[u],
            fw[u],
            forced,
            rw[u],
            rs[u],
            bound,
            out[:, i],
            status[i],
        )


# The persist cycle (MODEL 9 item 1, bbstudy.engines.map._persistent_contact): the deviation
# relaxes in flight, the contact starts where the ball meets x_u + e (Newton from dt), the
# reference at the phase it has reached. Its own kernel, so the reset kernel keeps its bits
# and its one signature; the same operations as numpy's where they matter (the contact), the
# scalar relaxation and Newton as bbstudy.model.flight (agreement to round-off is tested).

#: the persist map's output fields: the reset map's, then the deviation, its rate and the
#: flight's measured length (bbstudy.engines.map.PERSIST_ONLY)
PERSIST_MAP_FIELDS = (*MAP_FIELDS, "deviation", "deviation_rate", "contact_start")
_CONTACT_START_ITERATIONS = 40  # bbstudy.model.flight.CONTACT_START_ITERATIONS


@nb.njit(cache=True, error_model="numpy")
def _relaxation(t, k, c, m):
    """``(E_c, E_s, gamma, d)`` of :func:`bbstudy.model.flight.relaxation`, scalars."""
    gamma = c / (2.0 * m)
    d = k / m - gamma * gamma
    w = np.sqrt(abs(d))
    decay = np.exp(-gamma * t)
    if d > 0:
        return decay * np.cos(w * t), decay * np.sin(w * t) / w, gamma, d
    if d < 0:
        slow, fast = np.exp(-(gamma - w) * t), np.exp(-(gamma + w) * t)
        return 0.5 * (slow + fast), 0.5 * (slow - fast) / w, gamma, d
    return decay, decay * t, gamma, d


@nb.njit(cache=True, error_model="numpy")
def _deviation(e0, r0, t, k, c, m):
    """``(e, e')`` at ``t`` (:func:`bbstudy.model.flight.relaxed_deviation`)."""
    E_c, E_s, gamma, d = _relaxation(t, k, c, m)
    u1 = r0 + gamma * e0
    return e0 * E_c + u1 * E_s, e0 * (-d * E_s - gamma * E_c) + u1 * (E_c - gamma * E_s)


@nb.njit(cache=True, error_model="numpy")
def _contact_start(height, vb, A, phase, omega, e0, r0, g, k, c, m, guess):
    """:func:`bbstudy.model.flight.contact_start_time` for one row; NaN: none."""
    t = guess
    if not np.isfinite(t):
        return np.nan
    for _ in range(_CONTACT_START_ITERATIONS):
        e, rate = _deviation(e0, r0, t, k, c, m)
        theta = phase + omega * t
        value = height + vb * t - 0.5 * g * t * t - A * np.sin(theta) - e
        slope = vb - g * t - A * omega * np.cos(theta) - rate
        step = value / slope
        if not np.isfinite(step):
            break
        t = t - step
        if abs(step) <= 4.0 * _EPS * abs(t):
            break
    else:
        return np.nan
    e, rate = _deviation(e0, r0, t, k, c, m)
    slope = vb - g * t - A * omega * np.cos(phase + omega * t) - rate
    if np.isfinite(t) and t > 0.0 and slope < 0.0:
        return t
    return np.nan


@nb.njit(cache=True, error_model="numpy")
def _persist_map_row(
    A,
    xb,
    vb,
    xr,
    r,
    g,
    T,
    kf,
    cr,
    mr,
    gain,
    target,
    acap,
    vcap,
    valid,
    mu,
    V,
    W,
    eT,
    ct,
    fw,
    forced,
    rw,
    rs,
    bound,
    out,
    status,
):
    """One run of the persist map into ``out`` ``(12, K)`` (:data:`PERSIST_MAP_FIELDS`) and
    ``status``; arguments as :func:`_map_row`, with ``kf, cr, mr`` the arm in flight."""
    K = status.shape[0]
    vr, e, ed = np.nan, 0.0, 0.0  # the racket on its reference at the first release
    for k in range(K):
        ratio = (xr - e) / A  # eq. (7) through the reference, x_u = x_r - e
        phase = np.arcsin(ratio) if abs(ratio) <= 1.0 else np.nan
        disc = vb * vb + 2.0 * g * (xb - r)
        flight = (vb + np.sqrt(disc)) / g
        if not (disc >= 0.0 and flight > 0.0):
            flight = np.nan
        code = OK
        if not (np.isfinite(A) and np.isfinite(vb)) or A <= 0 or abs(vb) > bound:
            code = DIVERGED
        elif np.isnan(phase):
            code = PHASE
        elif vb <= 0:
            code = NOT_RISING
        elif not flight > 0:
            code = FLIGHT
        omega = (_TWO_PI - phase) / flight
        t_c = np.nan
        if code == OK:
            t_c = _contact_start(xb - r, vb, A, phase, omega, e, ed, g, kf, cr, mr, flight)
            if np.isnan(t_c):
                code = FLIGHT
            elif not valid:
                code = DIVERGED
        if code != OK:
            for j in range(k, K):
                status[j] = code
                for f in range(out.shape[0]):
                    out[f, j] = np.nan
            return
        apex = xb + vb * vb / (2.0 * g)
        A_next = _minimum(A + gain * (target - apex), acap)
        if np.isfinite(vcap):
            A_next = _minimum(A_next, vcap / omega)
        e_c, r_c = _deviation(e, ed, t_c, kf, cr, mr)
        theta = phase + omega * t_c - _TWO_PI
        z0 = (r + e_c, e_c, vb - g * t_c - A * omega * np.cos(theta), r_c)
        s, c = np.sin(omega * T), np.cos(omega * T)
        cth, sth = np.cos(theta), np.sin(theta)
        wwA = omega * omega * A
        z_0 = z_1 = z_2 = z_3 = 0.0
        for m in range(4):
            q0 = W[m, 0] * z0[0]
            for j in range(1, 4):
                q0 = q0 + W[m, j] * z0[j]
            i_sin = omega * eT[m] - mu[m] * s - omega * c
            i_cos = _cmul(mu[m], eT[m]) - mu[m] * c + omega * s
            forcing = _cdiv(cth * i_sin + sth * i_cos, _cmul(mu[m], mu[m]) + omega * omega)
            q = _cmul(eT[m], q0) + ct[m] + _cmul(fw[m] * wwA, forcing)
            if forced:
                q = q + _cmul(rw[m] * ((omega * omega + rs) * A), forcing)
            z_0 += _fma(V[0, m].real, q.real, -(V[0, m].imag * q.imag))
            z_1 += _fma(V[1, m].real, q.real, -(V[1, m].imag * q.imag))
            z_2 += _fma(V[2, m].real, q.real, -(V[2, m].imag * q.imag))
            z_3 += _fma(V[3, m].real, q.real, -(V[3, m].imag * q.imag))
        out[0, k], out[1, k], out[2, k], out[3, k], out[4, k] = A, phase, flight, omega, apex
        out[5, k], out[6, k], out[7, k], out[8, k] = xb, xr, vb, vr
        out[9, k], out[10, k], out[11, k] = e, ed, t_c
        status[k] = OK
        x_u, v_u = A * np.sin(omega * T + theta), A * omega * np.cos(omega * T + theta)
        A, xb, xr, vb, vr, e, ed = A_next, x_u + z_0, x_u + z_1, v_u + z_2, v_u + z_3, z_1, z_3


@nb.njit(cache=True, parallel=True, error_model="numpy")
def _persist_map_batch(A0, xb0, vb0, xr0, index, P, ctrl, mu, V, W, cw, fw, forced, rw, rs, valid, bound, out, status):
    """:func:`_map_batch` of the persist map: ``P`` rows ``r, g, T, k_f, c_r, m_r``,
    ``out`` ``(12, N, K)``."""
    N = A0.shape[0]
    eT, ct = _contact_factors(P, mu, cw)
    for i in nb.prange(N):
        u = index[i]
        _persist_map_row(
            A0[i],
            xb0[i],
            vb0[i],
            xr0[i],
            P[u, 0],
            P[u, 1],
            P[u, 2],
            P[u, 3],
            P[u, 4],
            P[u, 5],
            ctrl[i, 0],
            ctrl[i, 1],
            ctrl[i, 2],
            ctrl[i, 3],
            valid[u],
            mu[u],
            V[u],
            W[u],
            eT[u],
            ct[u],
            fw[u],
            forced,
            rw[u],
            rs[u],
            bound,
            out[:, i],
            status[i],
        )
