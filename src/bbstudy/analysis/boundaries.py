"""Where, and how, a map's fixed point loses stability: boundaries by continuation.

Any map family will do (the simplified model's reduced map, a reading of it, the
restitution map of MODEL 6): :class:`MapFamily` gives the map, its Jacobian and a
fixed-point solver over named parameters. Design notes: ``docs/design.md``, section
``bbstudy.analysis.boundaries``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from itertools import combinations

import numpy as np

#: the codimension-one losses of stability of a fixed point of a map
NEIMARK_SACKER, FLIP, FOLD = "neimark_sacker", "flip", "fold"
BOUNDARY_TYPES = (NEIMARK_SACKER, FLIP, FOLD)

#: a boundary point must reach this residual (fixed point and test function)
RESIDUAL_TOLERANCE = 1e-10
#: an eigenvalue with |Im| above this (relative to its modulus) is one of a complex pair
COMPLEX_TOLERANCE = 1e-7

Params = Mapping[str, np.ndarray]


@dataclass(frozen=True)
class MapFamily:
    """A map ``x -> f(x; p)`` on ``n`` states with named scalar parameters, batched.

    Attributes
    ----------
    step : callable
        ``step(x (N, n), p) -> (N, n)``, NaN where the map fails; ``p`` maps each name
        of ``parameters`` to an array ``(N,)``.
    jacobian : callable
        ``jacobian(x, p) -> (N, n, n)``, ``J[i, j] = d f_i / d x_j``.
    fixed_point : callable
        ``fixed_point(p, guess (N, n) or None) -> (N, n)``, NaN where none is found.
    parameters : tuple of str
    state_names : tuple of str
    scales : dict
        A typical size of each parameter [its unit], for finite-difference steps.
    """

    step: Callable[[np.ndarray, Params], np.ndarray]
    jacobian: Callable[[np.ndarray, Params], np.ndarray]
    fixed_point: Callable[[Params, np.ndarray | None], np.ndarray]
    parameters: tuple[str, ...]
    state_names: tuple[str, ...]
    scales: Mapping[str, float]


def second_compound(J):
    """The second multiplicative compound ``C2(J)`` (2x2 minors, pairs in lexicographic
    order): its eigenvalues are the products ``mu_i mu_j``, i < j, of ``J``'s."""
    n = J.shape[-1]
    pairs = list(combinations(range(n), 2))
    C = np.empty((*J.shape[:-2], len(pairs), len(pairs)))
    for a, (p, q) in enumerate(pairs):
        for b, (r, s) in enumerate(pairs):
            C[..., a, b] = J[..., p, r] * J[..., q, s] - J[..., p, s] * J[..., q, r]
    return C


def defining_function(J, kind: str):
    """The test function of each boundary type, zero on it (Govaerts 2000):
    ``det(J - I)`` (fold, an eigenvalue +1), ``det(J + I)`` (flip, -1) and
    ``det(C2(J) - I)`` (Neimark-Sacker: a product ``mu_i mu_j = 1``, which for a complex
    pair is ``|mu|^2 = 1``; :func:`critical_eigenvalues` tells a pair from a neutral saddle)."""
    if kind == FOLD:
        return np.linalg.det(J - np.eye(J.shape[-1]))
    if kind == FLIP:
        return np.linalg.det(J + np.eye(J.shape[-1]))
    if kind == NEIMARK_SACKER:
        C = second_compound(J)
        return np.linalg.det(C - np.eye(C.shape[-1]))
    raise ValueError(f"boundary type {kind!r}: expected one of {', '.join(BOUNDARY_TYPES)}")


def spectral_radius(J):
    """``max |mu|`` per Jacobian; NaN for a non-finite one."""
    ok = np.isfinite(J).all(axis=(-2, -1))
    ev = np.linalg.eigvals(np.where(ok[..., None, None], J, 0.0))
    return np.where(ok, np.abs(ev).max(axis=-1), np.nan)


def critical_eigenvalues(J):
    """Type and eigenvalue of the crossing nearest the unit circle, per Jacobian.

    Returns
    -------
    kind : ndarray of str
        ``neimark_sacker`` (a complex pair), ``flip`` (real, negative) or ``fold`` (real,
        positive); ``none`` for a non-finite Jacobian.
    eigenvalue : complex ndarray
        The critical eigenvalue (of a pair, the one with positive imaginary part).
    """
    J = np.asarray(J, float)
    J = J[None] if J.ndim == 2 else J
    ok = np.isfinite(J).all(axis=(-2, -1))
    ev = np.linalg.eigvals(np.where(ok[:, None, None], J, 0.0))
    idx = np.argmin(np.abs(np.abs(ev) - 1.0), axis=-1)
    mu = ev[np.arange(len(ev)), idx]
    pair = np.abs(mu.imag) > COMPLEX_TOLERANCE * np.maximum(np.abs(mu), 1e-300)
    kind = np.where(pair, NEIMARK_SACKER, np.where(mu.real < 0, FLIP, FOLD)).astype(object)
    kind[~ok] = "none"
    mu = np.where(pair & (mu.imag < 0), np.conj(mu), mu)
    return kind, mu


def _with(p: Params, name: str, values) -> dict[str, np.ndarray]:
    n = np.size(values)
    out = {k: np.repeat(np.asarray(v, float)[:1], n) for k, v in p.items()}
    out[name] = np.asarray(values, float).reshape(n)
    return out


@dataclass(frozen=True)
class Bracket:
    """The first loss of stability along a parameter, located on a scan."""

    kind: str  #: boundary type, or why there is none (``never_stable``, ``stable_throughout``, ``no_fixed_point``)
    low: float  #: last stable value [parameter unit]; NaN without a loss
    high: float  #: first unstable value
    state: np.ndarray  #: fixed point at ``high`` (n,)


def first_loss(family: MapFamily, p: Params, name: str, low: float, high: float, points: int) -> Bracket:
    """The first value of ``name`` in ``[low, high]`` where the fixed point, stable just
    below it, is unstable: a scan of ``points`` values (one batched evaluation), typed by
    the eigenvalue that crossed. It brackets the boundary; :func:`solve_boundary` finds it."""
    values = np.linspace(low, high, int(points))
    q = _with(p, name, values)
    x = family.fixed_point(q, None)
    rho = spectral_radius(family.jacobian(x, q))
    found = np.isfinite(rho)
    if not found.any():
        return Bracket("no_fixed_point", np.nan, np.nan, np.full(len(family.state_names), np.nan))
    stable = found & (rho < 1.0)
    if not stable.any():
        return Bracket("never_stable", np.nan, np.nan, x[0])
    losses = np.flatnonzero(stable[:-1] & ~stable[1:] & found[1:])
    if losses.size == 0:
        return Bracket("stable_throughout", np.nan, np.nan, x[-1])
    i = losses[0]
    kind, _ = critical_eigenvalues(family.jacobian(x[i + 1 : i + 2], _with(p, name, values[i + 1 : i + 2])))
    return Bracket(str(kind[0]), float(values[i]), float(values[i + 1]), x[i + 1])


@dataclass(frozen=True)
class BoundaryPoint:
    """A point of a stability boundary: the defining system solved."""

    value: float  #: the critical parameter value
    state: np.ndarray  #: the fixed point there (n,)
    kind: str  #: boundary type asked for
    eigenvalue: complex  #: the critical eigenvalue
    residual: float  #: max of |f(x) - x| and the scaled |test function|
    iterations: int  #: Newton iterations
    converged: bool


def _defining_system(family, x, mu, p, name, kind, h_x, h_mu):
    """Residual G = (f(x) - x, psi(J(x))) and its Jacobian by differences, one batch."""
    n = x.size
    # rows: base, x_j + h (n), mu + h
    X = np.repeat(x[None, :], n + 2, axis=0)
    X[1 : n + 1] += np.diag(h_x)
    M = np.full(n + 2, mu)
    M[n + 1] += h_mu
    q = _with(p, name, M)
    F = family.step(X, q) - X
    J = family.jacobian(X, q)
    psi = defining_function(J, kind)
    G = np.append(F[0], psi[0])
    D = np.empty((n + 1, n + 1))
    D[:n, :n] = J[0] - np.eye(n)  # row 0 of the batch is (x, mu) itself
    D[:n, n] = (F[n + 1] - F[0]) / h_mu
    D[n, :n] = (psi[1 : n + 1] - psi[0]) / h_x
    D[n, n] = (psi[n + 1] - psi[0]) / h_mu
    return G, D


def solve_boundary(
    family: MapFamily, p: Params, name: str, kind: str, state, value: float, max_iter: int = 30
) -> BoundaryPoint:
    """Newton on the defining system ``f(x; mu) = x``, ``psi_kind(J(x; mu)) = 0`` for the
    fixed point ``x`` and the critical value ``mu`` of ``name`` (the Jacobian of the
    system: the family's ``J - I``, the rest by forward differences)."""
    x = np.asarray(state, float).copy()
    mu = float(value)
    scale_mu = float(family.scales[name])
    psi_scale = 1.0
    residual = np.inf
    for it in range(1, max_iter + 1):
        h_x = 1e-7 * np.maximum(np.abs(x), 1e-2)
        h_mu = 1e-7 * max(abs(mu), scale_mu)
        with np.errstate(all="ignore"):
            G, D = _defining_system(family, x, mu, p, name, kind, h_x, h_mu)
        if it == 1:
            psi_scale = max(np.abs(D[-1]).max() * max(np.abs(x).max(), scale_mu), 1e-300)
        residual = max(np.abs(G[:-1]).max(), abs(G[-1]) / psi_scale)
        if not np.all(np.isfinite(G)) or not np.all(np.isfinite(D)):
            break
        if residual <= RESIDUAL_TOLERANCE:
            break
        try:
            dz = np.linalg.solve(D, -G)
        except np.linalg.LinAlgError:
            break
        x = x + dz[:-1]
        mu = mu + dz[-1]
    J = family.jacobian(x[None, :], _with(p, name, [mu]))
    _, ev = critical_eigenvalues(J)
    ok = bool(np.isfinite(residual) and residual <= RESIDUAL_TOLERANCE)
    return BoundaryPoint(mu, x, kind, complex(ev[0]), float(residual), it, ok)


def locate(family: MapFamily, p: Params, name: str, low: float, high: float, points: int):
    """The first loss along ``name``: :func:`first_loss` brackets it, then the defining
    system of every type is solved from the bracket (:func:`solve_boundary`) and the
    lowest root inside it whose critical eigenvalue is of that type wins (two boundaries
    within one scan step: the scan alone cannot tell which comes first). Returns
    ``(Bracket, BoundaryPoint or None)``."""
    b = first_loss(family, p, name, low, high, points)
    if b.kind not in BOUNDARY_TYPES:
        return b, None
    step = (high - low) / max(int(points) - 1, 1)
    found = []
    for kind in (b.kind, *(k for k in BOUNDARY_TYPES if k != b.kind)):
        point = solve_boundary(family, p, name, kind, b.state, 0.5 * (b.low + b.high))
        if not point.converged or not (b.low - step <= point.value <= b.high + 1e-12 * abs(b.high)):
            continue
        seen, _ = critical_eigenvalues(family.jacobian(point.state[None, :], _with(p, name, [point.value])))
        if seen[0] == kind:
            found.append(point)
    if not found:
        return b, solve_boundary(family, p, name, b.kind, b.state, 0.5 * (b.low + b.high))
    return b, min(found, key=lambda q: q.value)


def stable_below(
    family: MapFamily, p: Params, name: str, low: float, value: float, points: int, state=None, margin=1e-6
):
    """Whether the fixed point is stable on a scan of ``[low, value (1 - margin)]``: the
    boundary at ``value`` is then the first loss (no earlier crossing of another type).
    ``state``: the fixed point at ``value``, the solver's first guess on the scan."""
    values = np.linspace(low, value * (1.0 - margin), int(points))
    q = _with(p, name, values)
    guess = None if state is None else np.repeat(np.asarray(state, float)[None, :], len(values), axis=0)
    rho = spectral_radius(family.jacobian(family.fixed_point(q, guess), q))
    return bool(np.all(rho < 1.0))


# ---- how the stability is lost: the normal form coefficients ------------------------


def _jacobian_forms(family, x, p, directions, h):
    """``B(u, .)`` and ``C(u, u, .)`` of ``f`` at ``x`` for real directions ``u`` (and
    ``C(u, v, .)`` for pairs), from the family's Jacobian at ``x +- h u`` (one batch):
    ``B(u, w) = (J(x + h u) - J(x - h u)) w / 2h``, ``C(u, u, w) = (J(x + h u) - 2 J(x)
    + J(x - h u)) w / h^2``, and ``C(u, v, .) = (C(u+v, u+v, .) - C(u-v, u-v, .)) / 4``."""
    keys = list(directions)
    pts = [x] + [x + s * h * directions[k] for k in keys for s in (1.0, -1.0)]
    P = np.asarray(pts)
    J = family.jacobian(P, {k: np.repeat(v[:1], len(P)) for k, v in p.items()})
    J0 = J[0]
    plus = {k: J[1 + 2 * i] for i, k in enumerate(keys)}
    minus = {k: J[2 + 2 * i] for i, k in enumerate(keys)}
    dJ = {k: (plus[k] - minus[k]) / (2.0 * h) for k in keys}  # B(u, .)
    d2J = {k: (plus[k] - 2.0 * J0 + minus[k]) / (h * h) for k in keys}  # C(u, u, .)
    return J0, dJ, d2J


def lyapunov_coefficient(family: MapFamily, state, p: Params, h: float = 1e-4):
    """First Lyapunov coefficient ``d`` of a Neimark-Sacker point of the map (Kuznetsov,
    *Elements of Applied Bifurcation Theory*, 3rd ed., section 4.7):

    ``d = 1/2 Re{ e^{-i theta} <p, C(q,q,q*) + 2 B(q, (I - A)^-1 B(q,q*)) + B(q*, (e^{2 i theta} I - A)^-1 B(q,q))> }``

    with ``A q = e^{i theta} q``, ``A^T p = e^{-i theta} p``, ``|q| = 1``, ``<p, q> = 1``.
    ``d < 0``: supercritical (a small stable invariant circle is born past the boundary);
    ``d > 0``: subcritical (no nearby attractor). The forms come from the family's
    Jacobian differenced along ``Re q`` and ``Im q`` (step ``h``, error ``O(h^2)``).
    """
    x = np.asarray(state, float)
    p1 = {k: np.asarray(v, float).reshape(-1)[:1] for k, v in p.items()}
    A = family.jacobian(x[None, :], p1)[0]
    n = x.size
    ev, R = np.linalg.eig(A)
    pair = np.abs(ev.imag) > COMPLEX_TOLERANCE * np.maximum(np.abs(ev), 1e-300)
    if not pair.any():
        return np.nan
    k = int(np.argmin(np.where(pair & (ev.imag > 0), np.abs(np.abs(ev) - 1.0), np.inf)))
    mu = ev[k]
    q = R[:, k] / np.linalg.norm(R[:, k])
    evl, L = np.linalg.eig(A.T)
    pk = L[:, int(np.argmin(np.abs(evl - np.conj(mu))))]
    pv = pk / np.conj(np.vdot(pk, q))  # <p, q> = conj(p) . q = 1
    a, b = q.real, q.imag
    _, dJ, d2J = _jacobian_forms(family, x, p1, {"a": a, "b": b, "s": a + b, "d": a - b}, h)

    def B(u_re_im, w):  # B(u, w) for u = a (re) or b (im) parts, complex w
        return dJ[u_re_im] @ w

    B_qw = lambda w: B("a", w) + 1j * B("b", w)  # noqa: E731 - B(q, w)
    B_qbw = lambda w: B("a", w) - 1j * B("b", w)  # noqa: E731 - B(conj q, w)
    B_qq = B("a", a) - B("b", b) + 2j * B("a", b)
    B_qqb = B("a", a) + B("b", b)
    C_ab = (d2J["s"] - d2J["d"]) / 4.0  # C(a, b, .)
    qb = np.conj(q)
    C_qqw = lambda w: d2J["a"] @ w - d2J["b"] @ w + 2j * (C_ab @ w)  # noqa: E731 - C(q, q, w)
    eye = np.eye(n)
    inner = C_qqw(qb) + 2.0 * B_qw(np.linalg.solve(eye - A, B_qqb)) + B_qbw(np.linalg.solve(mu * mu * eye - A, B_qq))
    return 0.5 * float(np.real(np.conj(mu) / abs(mu) * np.vdot(pv, inner)))


def flip_coefficient(family: MapFamily, state, p: Params, h: float = 1e-4):
    """Normal form coefficient ``c`` of a flip point (Kuznetsov, section 4.7):
    ``c = 1/6 <p, C(q,q,q)> - 1/2 <p, B(q, (A - I)^-1 B(q,q))>``, ``A q = -q``,
    ``A^T p = -p``, ``<p, q> = 1``: ``c > 0`` supercritical (a stable period-2 orbit is
    born), ``c < 0`` subcritical."""
    x = np.asarray(state, float)
    p1 = {k: np.asarray(v, float).reshape(-1)[:1] for k, v in p.items()}
    A = family.jacobian(x[None, :], p1)[0]
    n = x.size
    ev, R = np.linalg.eig(A)
    q = np.real(R[:, int(np.argmin(np.abs(ev + 1.0)))])
    q = q / np.linalg.norm(q)
    evl, L = np.linalg.eig(A.T)
    pk = np.real(L[:, int(np.argmin(np.abs(evl + 1.0)))])
    pv = pk / np.dot(pk, q)
    _, dJ, d2J = _jacobian_forms(family, x, p1, {"q": q}, h)
    B_qq = dJ["q"] @ q
    inner = (d2J["q"] @ q) / 6.0 - 0.5 * (dJ["q"] @ np.linalg.solve(A - np.eye(n), B_qq))
    return float(np.dot(pv, inner))


def orbit_amplitudes(
    family: MapFamily,
    state,
    p: Params,
    name: str,
    values,
    *,
    kick: float = 1e-3,
    window: int = 200,
    max_windows: int = 100,
    settle: float = 0.01,
    escape: float = 0.5,
    observable: Callable[[np.ndarray], np.ndarray] | None = None,
):
    """Size of the attractor near the fixed point ``state`` at each value of ``name``
    past a boundary, by iterating the map (all values in one batch).

    Each orbit starts at a kick of relative size ``kick`` and runs in windows of
    ``window`` steps; its size is the largest ``observable(z)`` within a window (by
    default the distance from ``state``, max norm over the states, each relative to
    ``max(|x_j|, 1e-2)``; ``escape`` is in its units). Returns that size
    once two windows in a row agree to ``settle`` (relative), ``inf`` once the orbit
    fails or leaves beyond ``escape``, NaN if neither happens in ``max_windows``. Past a
    supercritical Neimark-Sacker point the size grows like the square root of the
    distance to the boundary; past a subcritical one the orbit escapes.
    """
    x = np.asarray(state, float)
    scale = np.maximum(np.abs(x), 1e-2)
    q = _with(p, name, values)
    n = len(q[name])
    z = np.repeat((x + kick * scale * np.linspace(1.0, -1.0, x.size))[None, :], n, axis=0)
    if observable is None:

        def observable(z):
            return np.max(np.abs(z - x) / scale, axis=1)

    size = np.full(n, np.nan)
    previous = np.full(n, np.nan)
    open_ = np.ones(n, bool)
    with np.errstate(all="ignore"):
        for _ in range(max_windows):
            worst = np.zeros(n)
            for _ in range(window):
                z = family.step(z, q)
                worst = np.fmax(worst, observable(z))
            bad = open_ & (~np.all(np.isfinite(z), axis=1) | (worst > escape))
            size[bad] = np.inf
            open_ &= ~bad
            done = open_ & (np.abs(worst - previous) <= settle * worst)
            size[done] = worst[done]
            open_ &= ~done
            previous = worst
            if not open_.any():
                break
    return size


# ---- curves: the boundary followed through a second parameter ------------------------


@dataclass(frozen=True)
class CurvePoint:
    """One point of a boundary curve (or why there is none at that value)."""

    along: float  #: value of the curve's parameter
    reason: str  #: ``ok``, ``switch`` (the first loss changes type here), or why no point
    point: BoundaryPoint | None
    step: int  #: continuation step (index along the curve)
    switch_from: str = ""  #: at a switch: the type before it


def _secant(prev, along):
    """Predicted (state, value) at ``along`` from the last one or two converged points."""
    (a1, p1) = prev[-1]
    if len(prev) < 2:
        return p1.state, p1.value
    (a0, p0) = prev[-2]
    t = (along - a1) / (a1 - a0)
    return p1.state + t * (p1.state - p0.state), p1.value + t * (p1.value - p0.value)


def _first_loss_point(family, p, name, low, high, points):
    b, point = locate(family, p, name, low, high, points)
    if point is None or not point.converged:
        return b.kind if point is None else "newton_failed", None
    return "ok", point


def _locate_switch(family, base, name, along_name, a, point_a, b, point_b, tol):
    """Where the first loss changes type between ``a`` (``point_a``) and ``b``
    (``point_b``, another type): bisection on ``along_name`` for the zero of
    ``value_a - value_b``, each boundary followed by Newton from its last point."""
    pa, pb = point_a, point_b
    for _ in range(80):
        if abs(b - a) <= tol * max(abs(a), abs(b), 1e-300):
            break
        mid = 0.5 * (a + b)
        q = {**base, along_name: np.array([mid])}
        ma = solve_boundary(family, q, name, pa.kind, pa.state, pa.value)
        mb = solve_boundary(family, q, name, pb.kind, pb.state, pb.value)
        if not (ma.converged and mb.converged):
            break
        if ma.value <= mb.value:  # still type a first
            a, pa = mid, ma
        else:
            b, pb = mid, mb
    return 0.5 * (a + b), pa


def continue_boundary(
    family: MapFamily,
    base: Params,
    name: str,
    along_name: str,
    along,
    low: float,
    high: float,
    points: int,
    switch_tolerance: float = 1e-6,
) -> list[CurvePoint]:
    """The curve ``value_c(along)`` of the first loss of stability along ``name`` (in
    ``[low, high]``) as ``along_name`` runs through ``along``, by continuation.

    At each value: a secant predictor from the last two points, then Newton on the
    defining system (:func:`solve_boundary`); the point is kept if it converges, its
    critical eigenvalue is still of the curve's type and the fixed point is stable on a
    scan below it (:func:`stable_below`: still the *first* loss). Otherwise the first loss
    is located afresh (:func:`locate`), and if its type differs, the switch between the
    two values is located by bisection on ``along_name`` (to ``switch_tolerance``,
    relative) and recorded as its own point.
    """
    out: list[CurvePoint] = []
    prev: list[tuple[float, BoundaryPoint]] = []
    for i, a in enumerate(np.asarray(along, float)):
        p = {**base, along_name: np.array([a])}
        point = None
        if prev:
            x0, mu0 = _secant(prev, a)
            kind = prev[-1][1].kind
            cand = solve_boundary(family, p, name, kind, x0, mu0)
            if cand.converged:
                found, _ = critical_eigenvalues(family.jacobian(cand.state[None, :], _with(p, name, [cand.value])))
                inside = low < cand.value < high
                if found[0] == kind and inside and stable_below(family, p, name, low, cand.value, points, cand.state):
                    point = cand
        if point is None:
            reason, point = _first_loss_point(family, p, name, low, high, points)
            if point is None:
                out.append(CurvePoint(float(a), reason, None, i))
                prev = []
                continue
            if prev and point.kind != prev[-1][1].kind:
                a_prev, p_prev = prev[-1]
                s, sp = _locate_switch(family, base, name, along_name, a_prev, p_prev, a, point, switch_tolerance)
                out.append(CurvePoint(float(s), "switch", sp, i, switch_from=p_prev.kind))
                prev = []
        out.append(CurvePoint(float(a), "ok", point, i))
        prev.append((float(a), point))
    return out


def invariant_circle_radius(family: MapFamily, state, p: Params, name: str, value: float, distance):
    """Radius ``r`` of the invariant circle the normal form predicts at ``value (1 +
    distance)`` past a supercritical Neimark-Sacker point at ``value``, and the critical
    eigenvector ``q`` (``|q| = 1``): the orbit is ``x* + 2 Re(q r e^{i phi})`` with
    ``r^2 = -(|mu(value (1 + distance))| - 1) / d`` to leading order (``d`` from
    :func:`lyapunov_coefficient`); NaN radius when ``d >= 0``."""
    x = np.asarray(state, float)
    q1 = {**{k: np.asarray(v, float).reshape(-1)[:1] for k, v in p.items()}, name: np.array([value])}
    d = lyapunov_coefficient(family, x, q1)
    h = 1e-6 * max(abs(value), float(family.scales[name]))
    rho = spectral_radius(family.jacobian(np.repeat(x[None, :], 2, axis=0), _with(q1, name, [value - h, value + h])))
    slope = (rho[1] - rho[0]) / (2.0 * h)
    A = family.jacobian(x[None, :], q1)[0]
    ev, R = np.linalg.eig(A)
    k = int(np.argmin(np.abs(np.abs(ev) - 1.0) + 10.0 * (ev.imag <= 0)))
    q = R[:, k] / np.linalg.norm(R[:, k])
    growth = slope * np.asarray(distance, float) * value
    with np.errstate(invalid="ignore"):
        radius = np.sqrt(-growth / d) if d < 0 else np.full(np.shape(growth), np.nan)
    return radius, q


def finite_difference_jacobian(step: Callable[[np.ndarray, Params], np.ndarray], rel_step: float = 1e-6):
    """A family's Jacobian by central differences of its map (for maps without one)."""

    def jacobian(x, p):
        x = np.asarray(x, float)
        n = x.shape[-1]
        J = np.empty((*x.shape, n))
        for j in range(n):
            h = rel_step * np.maximum(np.abs(x[:, j]), 1e-2)
            xp, xm = x.copy(), x.copy()
            xp[:, j] += h
            xm[:, j] -= h
            J[:, :, j] = (step(xp, p) - step(xm, p)) / (2.0 * h[:, None])
        return J

    return jacobian
