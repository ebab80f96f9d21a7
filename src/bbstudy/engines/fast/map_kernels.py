"""The simplified model's map, compiled: the cycle of :mod:`bbstudy.engines.map`
(``simulate_map`` without a schedule), one run per row, under either racket in flight
(one kernel, :func:`_map_batch`); :mod:`.map_loop` calls it.

The complex operations are written as numpy evaluates them (a product of two complex
numbers with FMA, as numpy's SIMD loop; a quotient by numpy's Smith division, which
multiplies by the reciprocal, where numba's divides): so the two engines agree to the bit
on this CPU, and a row's bits never depend on its batch. Every kernel has
``error_model="numpy"``, as in :mod:`.dop853`.
"""

from __future__ import annotations

from collections import namedtuple
from collections.abc import Callable
from typing import cast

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


def _fma_intrinsic(typingctx, a, b, c):
    """``a * b + c`` rounded once (LLVM's ``fma``: the CPU's instruction where it has one)."""
    sig = nb.float64(nb.float64, nb.float64, nb.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        return builder.call(builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d])), args)

    return sig, codegen


# typed for the checker as what the kernels call: a function of three floats
_fma = cast(Callable[[float, float, float], float], intrinsic(_fma_intrinsic))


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


@nb.njit(cache=True, parallel=True, error_model="numpy")
def _contact_factors(contact_time, mu, cw):
    """The propagator's parameter-only factors per set ``u`` of contact time ``T[u]``:
    ``e^{mu T}`` and the constant forcing's term, ``(U, 4)`` each."""
    U = contact_time.shape[0]
    eT = np.empty((U, 4), dtype=np.complex128)
    ct = np.empty((U, 4), dtype=np.complex128)
    for u in nb.prange(U):
        T = contact_time[u]
        for m in range(4):
            mT = mu[u, m] * T
            eT[u, m] = _cexp(mT)
            ct[u, m] = _cmul(cw[u, m] * T, _expm1_over_x(mT))
    return eT, ct


# Under persist (MODEL 9 item 1, bbstudy.engines.map.contact_cycle) the deviation
# relaxes in flight, the contact starts where the ball meets x_u + e (Newton from dt), the
# reference at the phase it has reached: the scalar relaxation and Newton as
# bbstudy.model.flight (agreement to round-off is tested).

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


#: a batch's runs as the kernel reads them, one entry per run ``i``: the state at the end
#: of contact 0 (``A`` [m], ``x_b`` [m], ``v_b`` [m/s], ``x_r`` [m]), its parameter set
#: (a row of :data:`MapSets`), the amplitude law's gain [-] and target height [m], and the
#: actuator's amplitude [m] and velocity [m/s] caps (``inf``: none)
MapRuns = namedtuple(
    "MapRuns", ("amplitude", "x_b", "v_b", "x_r", "set_index", "gain", "target", "amplitude_cap", "velocity_cap")
)

#: a batch's distinct parameter sets as the kernel reads them, one entry per set ``u``:
#: ``r`` [m], ``g`` [m/s^2], ``T`` [s]; the arm in flight under ``persist``, ``k_f``
#: [N/m], ``c_r`` [N s/m], ``m_r`` [kg]; whether the contact is defined; its modes
#: (bbstudy.model.contact.ContactModes: ``mu``, ``V``, ``V^-1``, forcing weights ``fw``),
#: the propagator's parameter-only factors ``e^{mu T}`` and ``ct`` (:func:`_contact_factors`),
#: and the arm law's forcing on the racket, weights ``rw``, ``inertia`` [-] and ``spring``
#: [1/s^2] (bbstudy.model.contact.racket_forcing; zero weights where the law has none)
MapSets = namedtuple(
    "MapSets",
    (
        "radius",
        "gravity",
        "contact_time",
        "flight_stiffness",
        "flight_damping",
        "racket_mass",
        "valid",
        "mu",
        "V",
        "W",
        "eT",
        "ct",
        "fw",
        "rw",
        "inertia",
        "spring",
    ),
)


@nb.njit(cache=True, error_model="numpy", inline="always")  # a step of _map_row: no call per cycle
def _cycle_status(A, phase, flight, vb, bound):
    """``classify_cycle`` of a row's cycle (first failure wins)."""
    if not (np.isfinite(A) and np.isfinite(vb)) or A <= 0 or abs(vb) > bound:
        return DIVERGED
    if np.isnan(phase):
        return PHASE
    if vb <= 0:
        return NOT_RISING
    if not flight > 0:
        return FLIGHT
    return OK


@nb.njit(cache=True, error_model="numpy", inline="always")  # a step of _map_row: no call per cycle
def _contact_end(modes, A, omega, theta, s, c, racket, z0):
    """The relative state at the end of contact ``k + 1`` (``contact_propagator``) from
    ``z0`` at its start, the reference at phase ``theta`` then; ``modes`` the set's
    ``(mu, V, W, eT, ct, fw, rw)`` (:data:`MapSets`), ``s, c`` the sine and cosine of
    ``omega T``, ``racket`` the arm law's forcing on the racket per ``x_u`` [m/s^2]."""
    mu, V, W, eT, ct, fw, rw = modes
    cth, sth = 1.0, 0.0
    if theta != 0.0:
        cth, sth = np.cos(theta), np.sin(theta)
    wwA = omega * omega * A
    z_0 = z_1 = z_2 = z_3 = 0.0
    for m in range(4):
        q0 = W[m, 0] * z0[0]  # (V^-1 z0)_m, j ascending as bbstudy.model.contact._matvec
        for j in range(1, 4):
            q0 = q0 + W[m, j] * z0[j]
        forcing = omega * eT[m] - mu[m] * s - omega * c
        if theta != 0.0:  # as contact_propagator: a contact at phase 0 has no I_cos term
            forcing = cth * forcing + sth * (_cmul(mu[m], eT[m]) - mu[m] * c + omega * s)
        forcing = _cdiv(forcing, _cmul(mu[m], mu[m]) + omega * omega)
        q = _cmul(eT[m], q0) + ct[m] + _cmul(fw[m] * wwA, forcing)
        if racket != 0.0:  # the arm law's term, after the ball's (none: the impedance law)
            q = q + _cmul(rw[m] * racket, forcing)
        # the real part of V q, mode m's term (m ascending, as _matvec)
        z_0 += _fma(V[0, m].real, q.real, -(V[0, m].imag * q.imag))
        z_1 += _fma(V[1, m].real, q.real, -(V[1, m].imag * q.imag))
        z_2 += _fma(V[2, m].real, q.real, -(V[2, m].imag * q.imag))
        z_3 += _fma(V[3, m].real, q.real, -(V[3, m].imag * q.imag))
    return z_0, z_1, z_2, z_3


@nb.njit(cache=True, error_model="numpy")
def _map_row(runs, i, sets, persist, bound, out, status):
    """Iterate run ``i`` of the map (:func:`bbstudy.engines.map.simulate_map`) into ``out``
    ``(9, K)`` (``(12, K)`` under ``persist``: :data:`PERSIST_MAP_FIELDS`) and ``status``
    ``(K,)``; ``persist`` the racket's flight (MODEL 9 item 1), else ``reset``."""
    u = runs.set_index[i]
    r, g, T = sets.radius[u], sets.gravity[u], sets.contact_time[u]
    modes = (sets.mu[u], sets.V[u], sets.W[u], sets.eT[u], sets.ct[u], sets.fw[u], sets.rw[u])
    inertia, spring = sets.inertia[u], sets.spring[u]
    kf, cr, mr = sets.flight_stiffness[u], sets.flight_damping[u], sets.racket_mass[u]
    A, xb, vb, xr = runs.amplitude[i], runs.x_b[i], runs.v_b[i], runs.x_r[i]
    K = status.shape[0]
    vr, e, ed = np.nan, 0.0, 0.0  # the racket on its reference at the first release
    for k in range(K):
        ratio = (xr - e) / A  # eq. (7) through the reference, x_u = x_r - e
        phase = np.arcsin(ratio) if abs(ratio) <= 1.0 else np.nan
        disc = vb * vb + 2.0 * g * (xb - r)
        flight = (vb + np.sqrt(disc)) / g
        if not (disc >= 0.0 and flight > 0.0):
            flight = np.nan
        code = _cycle_status(A, phase, flight, vb, bound)
        omega = (_TWO_PI - phase) / flight
        t_c = flight  # reset: the contact starts at phase 2 pi
        if code == OK and persist:
            t_c = _contact_start(xb - r, vb, A, phase, omega, e, ed, g, kf, cr, mr, flight)
        if code == OK and np.isnan(t_c):
            code = FLIGHT
        elif code == OK and not sets.valid[u]:  # _undefined_contact
            code = DIVERGED
        if code != OK:  # sticky: the rest of the run is NaN
            for j in range(k, K):
                status[j] = code
                for f in range(out.shape[0]):
                    out[f, j] = np.nan
            return
        # contact_cycle: the laws, then contact k + 1
        apex = xb + vb * vb / (2.0 * g)
        # eq. (1) under the actuator's caps (bbstudy.model.control.saturated)
        A_next = _minimum(A + runs.gain[i] * (runs.target[i] - apex), runs.amplitude_cap[i])
        if np.isfinite(runs.velocity_cap[i]):
            A_next = _minimum(A_next, runs.velocity_cap[i] / omega)
        s, c = np.sin(omega * T), np.cos(omega * T)
        theta, e_c, r_c, v_u0, x_u, v_u = 0.0, 0.0, 0.0, A * omega, A * s, A * omega * c
        if persist:  # the reference at the phase it has reached when the contact starts
            e_c, r_c = _deviation(e, ed, t_c, kf, cr, mr)
            theta = phase + omega * t_c - _TWO_PI
            v_u0 = A * omega * np.cos(theta)
            x_u, v_u = A * np.sin(omega * T + theta), A * omega * np.cos(omega * T + theta)
        z0 = (r + e_c, e_c, vb - g * t_c - v_u0, r_c)
        racket = (inertia * omega * omega + spring) * A
        z_0, z_1, z_2, z_3 = _contact_end(modes, A, omega, theta, s, c, racket, z0)
        out[0, k], out[1, k], out[2, k], out[3, k], out[4, k] = A, phase, flight, omega, apex
        out[5, k], out[6, k], out[7, k], out[8, k] = xb, xr, vb, vr
        status[k] = OK
        if persist:
            out[9, k], out[10, k], out[11, k] = e, ed, t_c
            e, ed = z_1, z_3
        A, xb, xr, vb, vr = A_next, x_u + z_0, x_u + z_1, v_u + z_2, v_u + z_3


@nb.njit(cache=True, parallel=True, error_model="numpy")
def _map_batch(runs, sets, persist, bound, out, status):
    """Every run of :data:`MapRuns` ``runs`` (``prange``) with its parameter set of
    :data:`MapSets` ``sets`` (:func:`_map_row`); ``out`` ``(9 or 12, N, K)``."""
    for i in nb.prange(runs.amplitude.shape[0]):
        _map_row(runs, i, sets, persist, bound, out[:, i], status[i])
