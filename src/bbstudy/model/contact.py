"""The compliant ball-racket contact: two coupled spring-dampers (paper eqs. 4-5, 10).

Design notes: ``docs/design.md``, section ``bbstudy.model.contact``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from bbstudy.model.readings import option_values

#: index of the ball's and the racket's velocity in the relative state (where the
#: reference forcing enters)
_YDOT, _EDOT = 2, 3

#: the arm's laws in contact (MODEL 9 item 3; ``arm.law``), the default first
ARM_LAWS = option_values("arm.law")


@dataclass(frozen=True)
class ArmLaw:
    """An arm law in contact as the coefficients of one linear form, the racket's
    ``m_r a_r = F + feedforward m_r a_u + k_r (reference x_u - spring x_r)
    + damper c_r (v_u - v_r)``, with ``x_u`` the reference and ``F`` the ball's tension.
    Every engine reads a law through these four numbers [-]."""

    feedforward: float
    reference: float
    spring: float
    damper: float


def arm_law(law):
    """The coefficients of the arm law ``law`` (MODEL 9 item 3), the one place a law is
    written: ``impedance`` ``m_r a_r = m_r a_u + k_r (x_u - x_r) + c_r (v_u - v_r) + F``
    (MODEL 3), ``anchored`` ``m_r a_r = -k_r x_r + c_r (v_u - v_r) + F``, ``printed``
    (eq. (5) as printed) ``m_r a_r = k_r x_r + c_r (v_r - v_u) + F``.

    Parameters
    ----------
    law : str
        One of :data:`ARM_LAWS`.

    Returns
    -------
    ArmLaw
    """
    coefficients = {
        "impedance": ArmLaw(feedforward=1.0, reference=1.0, spring=1.0, damper=1.0),
        "anchored": ArmLaw(feedforward=0.0, reference=0.0, spring=1.0, damper=1.0),
        "printed": ArmLaw(feedforward=0.0, reference=0.0, spring=-1.0, damper=-1.0),
    }
    if law not in ARM_LAWS or law not in coefficients:
        raise ValueError(f"arm.law {law!r} is not one of {ARM_LAWS}")
    return coefficients[law]


def racket_forcing(p):
    """The reference's forcing on the racket's relative equation, ``e = x_r - x_u``, under
    the arm law of ``p``: ``m_r e'' = -(spring k_r e + damper c_r e') + F
    + m_r (inertia omega^2 + stiffness) x_u`` for the sinusoid ``a_u = -omega^2 x_u``.

    Parameters
    ----------
    p : ImpactParameters

    Returns
    -------
    inertia : float
        [-] ``1 - feedforward``: the reference's acceleration the law does not feed forward.
    stiffness : float or ndarray
        [1/s^2] ``(reference - spring) k_r / m_r``.
    forced : bool
        Whether the law forces the racket at all (the impedance law does not: its
        feed-forward and spring about ``x_u`` leave the reference out of ``e``'s equation).
    """
    law = arm_law(p.arm_law)
    with np.errstate(all="ignore"):  # extreme parameters overflow: see contact_defined
        ratio = np.asarray(p.arm_stiffness, float) / np.asarray(p.racket_mass, float)
        stiffness = (law.reference - law.spring) * ratio
    inertia = 1.0 - law.feedforward
    return inertia, stiffness, bool(inertia != 0.0 or law.reference != law.spring)


def contact_matrix(p):
    """Contact matrix ``M`` in relative coordinates ``(y, e, y', e')`` (MODEL.md 3).

    Parameters
    ----------
    p : bbstudy.model.parameters.ImpactParameters
        Fields may be arrays of a common shape ``S``.

    Returns
    -------
    M : ndarray, shape S + (4, 4)
        [1/s^2 and 1/s entries].
    """
    m_b, m_r = np.asarray(p.ball_mass, float), np.asarray(p.racket_mass, float)
    k_b, c_b = np.asarray(p.ball_stiffness, float), np.asarray(p.ball_damping, float)
    k_r, c_r = np.asarray(p.arm_stiffness, float), np.asarray(p.arm_damping, float)
    shape = np.broadcast(m_b, m_r, k_b, c_b, k_r, c_r).shape
    law = arm_law(p.arm_law)
    k_r, c_r = law.spring * k_r, law.damper * c_r  # the law's signs (1.0 x: the default's bits)
    M = np.zeros((*shape, 4, 4))
    M[..., 0, 2] = 1.0
    M[..., 1, 3] = 1.0
    with np.errstate(all="ignore"):  # extreme parameters overflow: see contact_defined
        M[..., 2, 0] = -k_b / m_b
        M[..., 2, 1] = k_b / m_b
        M[..., 2, 2] = -c_b / m_b
        M[..., 2, 3] = c_b / m_b
        M[..., 3, 0] = k_b / m_r
        M[..., 3, 1] = -(k_r + k_b) / m_r
        M[..., 3, 2] = c_b / m_r
        M[..., 3, 3] = -(c_r + c_b) / m_r
    return M


def contact_constant_forcing(p):
    """Constant forcing ``b = (0, 0, -g + k_b r / m_b, -k_b r / m_r)`` (paper's ``U``).

    Returns
    -------
    b : ndarray, shape S + (4,)
        [m/s^2].
    """
    m_b, m_r = np.asarray(p.ball_mass, float), np.asarray(p.racket_mass, float)
    k_b, r = np.asarray(p.ball_stiffness, float), np.asarray(p.ball_radius, float)
    g = np.asarray(p.gravity, float)
    shape = np.broadcast(m_b, m_r, k_b, r, g).shape
    b = np.zeros((*shape, 4))
    with np.errstate(all="ignore"):  # extreme parameters overflow: see contact_defined
        b[..., 2] = -g + k_b * r / m_b
        b[..., 3] = -k_b * r / m_r
    return b


def contact_defined(p):
    """Whether the contact dynamics of each parameter set are finite numbers.

    Schema-valid extremes (a ball of 1e308 kg, a contact time of 1e-308 s, a radius of
    1e308 m) overflow ``k_b``, ``c_b`` (:mod:`bbstudy.model.ball`) or an entry of the
    contact matrix or forcing; such a parameter set cannot be simulated by any engine.
    The engines record its runs as failed from their first row, reason ``diverged``
    (:mod:`bbstudy.model.status`), and the fixed-point solver gives reason
    ``invalid_parameters``.

    Returns
    -------
    ok : ndarray of bool, shape S
        Every entry of :func:`contact_matrix` and :func:`contact_constant_forcing` finite.
    """
    M, b = contact_matrix(p), contact_constant_forcing(p)
    shape = np.broadcast_shapes(M.shape[:-2], b.shape[:-1])
    return np.broadcast_to(np.isfinite(M).all(axis=(-2, -1)), shape) & np.broadcast_to(
        np.isfinite(b).all(axis=-1), shape
    )


@dataclass(frozen=True)
class ContactModes:
    """Eigen-decomposition ``M = V diag(mu) V^-1`` of the contact matrix.

    Parameter-only: computed once per parameter set and reused for every bounce.

    Attributes
    ----------
    eigenvalues : ndarray, shape S + (4,), complex
        ``mu`` [1/s].
    constant_weights : ndarray, shape S + (4,), complex
        ``V^-1 b`` (modal coordinates of the constant forcing).
    forcing_weights : ndarray, shape S + (4,), complex
        ``V^-1 e_3`` (modal coordinates of the reference forcing on the ball).
    eigenvectors, inverse : ndarray, shape S + (4, 4), complex
        ``V`` and ``V^-1``.
    valid : ndarray of bool, shape S
        The parameter set's contact is defined (:func:`contact_defined`) and its
        decomposition succeeded with finite results; every other field is NaN where not.
    racket_weights : ndarray, shape S + (4,), complex, or None
        ``V^-1 e_4`` (modal coordinates of the reference forcing on the racket), whose
        forcing is ``(racket_inertia omega^2 + racket_spring) x_u``; ``None`` where the
        arm law has none (:func:`racket_forcing`: the impedance law).
    racket_spring : float or ndarray or None
        [1/s^2] the law's ``stiffness`` (:func:`racket_forcing`).
    racket_inertia : float
        [-] the law's ``inertia`` (:func:`racket_forcing`).
    """

    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    inverse: np.ndarray
    constant_weights: np.ndarray
    forcing_weights: np.ndarray
    valid: np.ndarray
    racket_weights: np.ndarray | None = None
    racket_spring: np.ndarray | float | None = None
    racket_inertia: float = 0.0


def eig_with_inverse(M):
    """``(mu, V, V^-1)`` of a stack of finite square matrices; NaN for a matrix LAPACK fails on.

    The whole stack at once; only when that raises (``LinAlgError``: no convergence, or a
    singular eigenvector matrix) matrix by matrix, so one bad parameter set does not cost
    the others their decomposition. Also the eigen-analysis of the map's Jacobians
    (:mod:`bbstudy.analysis.eigen`).
    """
    try:
        mu, V = np.linalg.eig(M)
        return mu, V, np.linalg.inv(V)
    except np.linalg.LinAlgError:
        pass
    mu = np.full(M.shape[:-1], np.nan, dtype=complex)
    V = np.full(M.shape, np.nan, dtype=complex)
    W = np.full(M.shape, np.nan, dtype=complex)
    for i in np.ndindex(M.shape[:-2]):
        try:
            m, v = np.linalg.eig(M[i])
            w = np.linalg.inv(v)
        except np.linalg.LinAlgError:
            continue
        mu[i], V[i], W[i] = m, v, w
    return mu, V, W


def contact_modes(p):
    """Eigen-decomposition of the contact matrix of :func:`contact_matrix`.

    Parameter sets whose contact is not defined (:func:`contact_defined`) or whose
    decomposition fails get NaN modes and ``valid`` False; the others are computed as if
    alone (a batch never fails as a whole).

    Parameters
    ----------
    p : bbstudy.model.parameters.ImpactParameters

    Returns
    -------
    ContactModes
    """
    M = contact_matrix(p)
    b = contact_constant_forcing(p)
    shape = np.broadcast_shapes(M.shape[:-2], b.shape[:-1])
    M = np.broadcast_to(M, (*shape, 4, 4))
    b = np.broadcast_to(b, (*shape, 4)).astype(complex)
    defined = contact_defined(p)
    with np.errstate(all="ignore"):
        # an undefined row is decomposed as the identity (harmless) and masked below
        mu, V, W = eig_with_inverse(np.where(defined[..., None, None], M, np.eye(4)))
        cw = np.einsum("...ij,...j->...i", W, b)
    valid = (
        defined
        & np.isfinite(mu).all(axis=-1)
        & np.isfinite(V).all(axis=(-2, -1))
        & np.isfinite(W).all(axis=(-2, -1))
        & np.isfinite(cw).all(axis=-1)
    )
    if not valid.all():
        mu, V, W, cw = (
            np.where(valid.reshape(shape + (1,) * (a.ndim - len(shape))), a, np.nan) for a in (mu, V, W, cw)
        )
    inertia, spring, forced = racket_forcing(p)
    return ContactModes(
        eigenvalues=mu,
        eigenvectors=V,
        inverse=W,
        constant_weights=cw,
        forcing_weights=W[..., :, _YDOT],
        valid=valid,
        racket_weights=W[..., :, _EDOT] if forced else None,
        racket_spring=spring if forced else None,
        racket_inertia=inertia,
    )


def _expm1_over_x(x):
    """``(e^x - 1) / x``, continuous at 0."""
    x = np.asarray(x)
    small = np.abs(x) < 1e-8
    safe = np.where(small, 1.0, x)
    return np.where(small, 1.0 + x / 2.0, np.expm1(safe) / safe)


def _matvec(M, x):
    """``M x`` over the last axes, ``sum_j M[..., :, j] x[..., j]`` with j ascending."""
    out = M[..., :, 0] * x[..., 0, None]
    for j in range(1, M.shape[-1]):
        out = out + M[..., :, j] * x[..., j, None]
    return out


def contact_propagator(modes, z0, amplitude, omega, duration, phase=0.0):
    """Exact relative state after a contact of length ``T`` (modal closed form).

    The reference is ``x_u(t) = A sin(omega t + phase)`` with ``t = 0`` at contact start.

    Parameters
    ----------
    modes : ContactModes
        From :func:`contact_modes`; shape ``S`` broadcastable against the batch.
    z0 : ndarray, shape (..., 4)
        Relative state ``(y, e, y', e')`` at contact start [m, m, m/s, m/s].
    amplitude, omega, duration, phase : ndarray, shape (...)
        ``A`` [m], ``omega`` [rad/s], ``T`` [s], ``theta`` [rad].

    Returns
    -------
    z : ndarray, shape (..., 4)
        Relative state at ``t = T``.
    """
    mu = modes.eigenvalues
    A = np.asarray(amplitude, float)[..., None]
    w = np.asarray(omega, float)[..., None]
    T = np.asarray(duration, float)[..., None]
    th = np.asarray(phase, float)
    W, V = modes.inverse, modes.eigenvectors
    z0 = np.asarray(z0, float)
    # a row of undefined modes (ContactModes.valid False) or an overflowing input comes
    # back NaN or inf, without a warning; the engines classify it
    with np.errstate(all="ignore"):
        # the products with W and V as explicit sums over j in a fixed order, not BLAS or
        # einsum (faster for the map), so a row gets the same bits whether its
        # modes are the batch's one set or its own row of a batch (no FMA, no blocking)
        q0 = _matvec(W, z0)
        eT = np.exp(mu * T)
        s, c = np.sin(w * T), np.cos(w * T)
        den = mu * mu + w * w
        # int_0^T e^{mu (T - s)} (sin, cos)(omega s) ds = (omega e^{mu T} - mu sin wT - omega cos wT,
        # mu e^{mu T} - mu cos wT + omega sin wT) / (mu^2 + omega^2)
        forcing = w * eT - mu * s - w * c
        if th.ndim == 0 and th == 0.0:  # the map's contacts start at phase 0: no I_cos term
            forcing = forcing / den
        else:
            th = th[..., None]
            forcing = (np.cos(th) * forcing + np.sin(th) * (mu * eT - mu * c + w * s)) / den
        q = eT * q0 + modes.constant_weights * T * _expm1_over_x(mu * T) + modes.forcing_weights * (w * w * A) * forcing
        if modes.racket_weights is not None:  # the arm law's reference forcing on the racket
            spring = np.asarray(modes.racket_spring, float)[..., None]
            q = q + modes.racket_weights * ((modes.racket_inertia * w * w + spring) * A) * forcing
        return _matvec(V, q).real


def contact_propagator_expm(p, z0, amplitude, omega, duration, phase=0.0):
    """Exact relative state after a contact, by the augmented matrix exponential.

    The augmented state ``(z, 1, sin(omega t + theta), cos(omega t + theta))`` is linear
    time-invariant with matrix ``[[M, b, omega^2 A e_3 + (inertia omega^2 + stiffness) A e_4, 0],
    [0], [0, 0, 0, omega], [0, 0, -omega, 0]]`` (the racket's term by the arm law,
    :func:`racket_forcing`; none for impedance); its exponential gives the state at ``T`` (MODEL.md 3). Slower
    than :func:`contact_propagator`; kept as the independent reference.

    Parameters and returns as :func:`contact_propagator`, with ``p`` the
    :class:`~bbstudy.model.parameters.ImpactParameters`. A row whose augmented matrix
    ``G T`` is not finite (:func:`contact_defined`, or an overflowing ``omega^2 A T``)
    comes back NaN; the others are computed as if alone.
    """
    z0 = np.asarray(z0, float)
    A = np.asarray(amplitude, float)
    w = np.asarray(omega, float)
    T = np.asarray(duration, float)
    th = np.asarray(phase, float)
    M = contact_matrix(p)
    b = contact_constant_forcing(p)
    inertia, spring, forced = racket_forcing(p)
    shape = np.broadcast_shapes(z0.shape[:-1], A.shape, w.shape, T.shape, th.shape, M.shape[:-2], b.shape[:-1])
    G = np.zeros((*shape, 7, 7))
    with np.errstate(all="ignore"):
        G[..., :4, :4] = M
        G[..., :4, 4] = b
        G[..., _YDOT, 5] = w * w * A
        if forced:
            G[..., _EDOT, 5] = (inertia * w * w + spring) * A
        G[..., 5, 6] = w
        G[..., 6, 5] = -w
        xi0 = np.zeros((*shape, 7))
        xi0[..., :4] = z0
        xi0[..., 4] = 1.0
        xi0[..., 5] = np.sin(th)
        xi0[..., 6] = np.cos(th)
        GT = G * T[..., None, None]
        ok = np.isfinite(GT).all(axis=(-2, -1))
        # expm rejects a non-finite matrix: those rows get the zero matrix, then NaN
        E = scipy.linalg.expm(np.where(ok[..., None, None], GT, 0.0))
        z = np.einsum("...ij,...j->...i", E, xi0)[..., :4]
    return np.where(ok[..., None], z, np.nan)


def contact_force(p, x_b, x_r, v_b, v_r):
    """Spring-damper tension ``F = k_b (x_b - x_r - r) + c_b (v_b - v_r)`` [N]."""
    return p.ball_stiffness * (x_b - x_r - p.ball_radius) + p.ball_damping * (v_b - v_r)


def contact_rhs(p, X, x_u, v_u, a_u):
    """Absolute-coordinate contact dynamics, eqs. (4)-(5) as read in MODEL.md 3, the
    racket's by the arm law (:func:`arm_law`).

    Parameters
    ----------
    p : ImpactParameters
    X : ndarray, shape (4, ...)
        ``(x_b, x_r, v_b, v_r)`` [m, m, m/s, m/s].
    x_u, v_u, a_u : float or ndarray
        Reference position [m], velocity [m/s], acceleration [m/s^2] at this time.

    Returns
    -------
    dX : ndarray, shape (4, ...)
    """
    x_b, x_r, v_b, v_r = X
    F = contact_force(p, x_b, x_r, v_b, v_r)
    a_b = -p.gravity - F / p.ball_mass
    law = arm_law(p.arm_law)
    arm = p.arm_stiffness * (law.reference * x_u - law.spring * x_r) + law.damper * p.arm_damping * (v_u - v_r)
    a_r = law.feedforward * a_u + (arm + F) / p.racket_mass
    return np.array([v_b, v_r, a_b, a_r])
