"""The cheap tables of one config, vectorised: what the cheap claims read, in milliseconds.

:func:`cheap_grid` solves every fixed point of the eigen grid (ball mass x stiffness x
target height; the fixed point does not depend on the gain) and the default point's at
both stiffnesses in one batch, evaluates the symbolic Jacobian at two gains (it is affine
in the gain at a fixed point: the gain enters only through ``A_{k+1}``, checked on every
call) and so has the Jacobian at every gain: the eigen grid's gains and, for the
boundary band of claim C7, the first loss of stability along ``boundaries.gain``: a
scan of the Schur-Cohn test on the characteristic polynomial (affine in the gain too)
refined by bisection. :class:`CheapGrid` holds the arrays (for the margins) and
writes them as the tables the claims read (``eigen_sweep``,
``phase_plane_fixed_points``, ``boundary_curves``), in the columns the claims' metrics
use.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np
import pandas as pd

from bbstudy.analysis.eigen import PERSIST_STATE_NAMES, STATE_NAMES, classify_eigenvalues
from bbstudy.analysis.fixed_point import solve_fixed_points, solve_fixed_points_two_pass
from bbstudy.model.parameters import control_parameters, impact_parameters
from bbstudy.studies.grids import linear_grid, stiffness_levels

__all__ = ["BAND_ROUNDS", "BAND_SECTIONS", "LEVELS", "CheapGrid", "cheap_grid", "schur_stable"]

#: the stiffness levels, in the order of the arrays' stiffness axis
LEVELS = ("low", "high")
#: rounds of the refinement from the scan's bracket to the first loss of stability, each
#: splitting the bracket into BAND_SECTIONS (it shrinks by 16^-8 = 2^-32: from 0.005 wide on
#: the default scan to about 1e-12 in the gain)
BAND_ROUNDS = 8
BAND_SECTIONS = 16
#: the Jacobian is taken as affine in the gain when its value at the config's gain is
#: the affine one to this, relative to its largest entry
AFFINE_TOLERANCE = 1e-9
#: the reasons of a mass's first loss along the gain (as the boundary curves name them)
OK, NEVER_STABLE, STABLE_THROUGHOUT, NO_FIXED_POINT = "ok", "never_stable", "stable_throughout", "no_fixed_point"


@dataclasses.dataclass(frozen=True)
class CheapGrid:
    """The eigen grid of one config, its default point and its boundary band.

    Axes: ``level`` (:data:`LEVELS`), ``height`` (``eigen_sweep.target_heights``),
    ``mass`` (``eigen_sweep.ball_mass``), ``gain`` (``eigen_sweep.gains``); ``n`` the
    map's states (4, or 6 under ``racket.flight: persist``).

    Attributes
    ----------
    masses, gains, heights : ndarray
        The grid's axes [kg], [-], [m].
    stiffness : ndarray, (2,)
        K_low, K_high [N/m].
    state : ndarray, (2, H, M, n)
        The fixed points (NaN where none converged).
    converged : ndarray of bool, (2, H, M)
    reason : ndarray of str, (2, H, M)
    eigenvalues : ndarray, complex (G, 2, H, M, n)
        By decreasing modulus (NaN where the fixed point did not converge).
    default_A : ndarray, (2,)
        A* at the config's ball and target at K_low, K_high [m] (NaN where none).
    default_reason : ndarray of str, (2,)
    gain_critical : ndarray, (2, H, M)
        The first gain in ``boundaries.gain`` where the fixed point loses stability
        (NaN without one).
    band_reason : ndarray of str, (2, H, M)
        ``ok``, ``never_stable``, ``stable_throughout`` or ``no_fixed_point``.
    affine : bool
        Whether the Jacobian was affine in the gain (else it was evaluated at every gain).
    """

    masses: np.ndarray
    gains: np.ndarray
    heights: np.ndarray
    stiffness: np.ndarray
    state: np.ndarray
    converged: np.ndarray
    reason: np.ndarray
    eigenvalues: np.ndarray
    default_A: np.ndarray
    default_reason: np.ndarray
    gain_critical: np.ndarray | None
    band_reason: np.ndarray | None
    affine: bool

    @property
    def modulus(self) -> np.ndarray:
        """``|eigenvalues|`` (G, 2, H, M, n)."""
        with np.errstate(all="ignore"):
            return np.abs(self.eigenvalues)

    @property
    def spectral_radius(self) -> np.ndarray:
        """(G, 2, H, M); NaN where no fixed point."""
        return self.modulus[..., 0]

    @property
    def labels(self) -> np.ndarray:
        """``zero``, ``complex``, ``real`` per eigenvalue (G, 2, H, M, n), as the eigen table."""
        ev = self.eigenvalues.reshape(-1, self.eigenvalues.shape[-1])
        return classify_eigenvalues(ev).reshape(self.eigenvalues.shape)

    # ---------------------------------------------------------------- the tables

    def eigen_sweep(self) -> pd.DataFrame:
        """The eigen table's columns the claims read, in the pipeline's row order
        (gain, stiffness level, target height, ball mass)."""
        G, _, H, M, n = self.eigenvalues.shape
        shape = (G, 2, H, M)
        level = np.array(LEVELS, dtype=object)
        ix = np.indices(shape).reshape(4, -1)
        state = np.broadcast_to(self.state[None], (G, 2, H, M, self.state.shape[-1])).reshape(-1, self.state.shape[-1])
        names = STATE_NAMES if n == 4 else PERSIST_STATE_NAMES
        ev = self.eigenvalues.reshape(-1, n)
        labels = self.labels.reshape(-1, n)
        converged = np.broadcast_to(self.converged[None], shape).reshape(-1)
        radius = self.spectral_radius.reshape(-1)
        columns = {
            "ball_mass": self.masses[ix[3]],
            "stiffness_level": level[ix[1]],
            "stiffness": self.stiffness[ix[1]],
            "target_height": self.heights[ix[2]],
            "gain": self.gains[ix[0]],
            "A": state[:, 0],
            "phi": state[:, 1],
            "dt": state[:, 2],
            "V": state[:, 3],
            **({} if n == 4 else {"e": state[:, 4], "e_rate": state[:, 5]}),
            "converged": converged,
            "reason": np.broadcast_to(self.reason[None], shape).reshape(-1).astype(str),
            "spectral_radius": radius,
            "stable": converged & (radius < 1.0),
        }
        for i in range(len(names)):
            columns[f"ev{i}_re"] = ev[:, i].real
            columns[f"ev{i}_im"] = ev[:, i].imag
            with np.errstate(all="ignore"):
                columns[f"ev{i}_abs"] = np.abs(ev[:, i])
            columns[f"ev{i}_label"] = labels[:, i].astype(str)
        table = pd.DataFrame(columns)
        # the pipeline's order: gain, then level (high before low: sorted by name), height, mass
        return table.sort_values(["gain", "stiffness_level", "target_height", "ball_mass"], kind="stable").reset_index(
            drop=True
        )

    def phase_plane_fixed_points(self) -> pd.DataFrame:
        """The default point's A* at K_low and K_high (the columns claim C2 reads)."""
        return pd.DataFrame(
            {
                "stiffness_level": list(LEVELS),
                "stiffness": self.stiffness,
                "A": self.default_A,
                "reason": self.default_reason.astype(str),
            }
        )

    def boundary_curves(self) -> pd.DataFrame | None:
        """The ball-mass curves of the first loss along the gain (the columns the boundary
        band reads); None when the band was not computed."""
        if self.gain_critical is None or self.band_reason is None:  # computed together
            return None
        ix = np.indices(self.gain_critical.shape).reshape(3, -1)
        return pd.DataFrame(
            {
                "curve": "ball_mass",
                "reason": self.band_reason.reshape(-1).astype(str),
                "stiffness_level": np.array(LEVELS, dtype=object)[ix[0]],
                "stiffness": self.stiffness[ix[0]],
                "parameter": "ball_mass",
                "parameter_value": self.masses[ix[2]],
                "gain_critical": self.gain_critical.reshape(-1),
                "base_target_height": self.heights[ix[1]],
            }
        )

    def tables(self) -> dict[str, pd.DataFrame]:
        """The cheap tables by their names in :data:`bbstudy.io.paths.OUTPUTS`."""
        out = {"eigen_sweep": self.eigen_sweep(), "phase_plane_fixed_points": self.phase_plane_fixed_points()}
        curves = self.boundary_curves()
        if curves is not None:
            out["boundary_curves"] = curves
        return out

    def points(self) -> list[dict]:
        """Every eigen-grid point: its config keys (``ball.mass``, ``control.gain``,
        ``control.target_height``), ``rho_low`` and ``rho_high`` (None where no fixed
        point converged at that stiffness), for a check by an independent model."""
        rho = self.spectral_radius
        out = []
        for g, gain in enumerate(self.gains):
            for h, height in enumerate(self.heights):
                for m, mass in enumerate(self.masses):
                    pair = [float(rho[g, k, h, m]) if self.converged[k, h, m] else None for k in range(2)]
                    out.append(
                        {
                            "ball.mass": float(mass),
                            "control.gain": float(gain),
                            "control.target_height": float(height),
                            "rho_low": pair[0],
                            "rho_high": pair[1],
                        }
                    )
        return out


def _batch(cfg: Mapping):
    """The rows of the one solve: (level, height, mass) of the grid, then the default
    point at each level."""
    es = cfg["eigen_sweep"]
    masses = linear_grid(es["ball_mass"])
    heights = np.asarray(es["target_heights"], float)
    stiffness = np.array([stiffness_levels(cfg)[level] for level in LEVELS], float)
    K, H, M = np.meshgrid(stiffness, heights, masses, indexing="ij")
    k = np.r_[K.ravel(), stiffness]
    h = np.r_[H.ravel(), np.full(2, float(cfg["control"]["target_height"]))]
    m = np.r_[M.ravel(), np.full(2, float(cfg["ball"]["mass"]))]
    return masses, heights, stiffness, k, h, m


def _eigenvalues(J):
    """Eigenvalues by decreasing modulus (NaN rows for a non-finite Jacobian), as
    :func:`bbstudy.analysis.eigen.analyse` sorts them."""
    n = J.shape[-1]
    flat = J.reshape(-1, n, n)
    bad = ~np.isfinite(flat).all(axis=(-2, -1))
    with np.errstate(all="ignore"):
        ev = np.linalg.eigvals(np.where(bad[:, None, None], np.eye(n), flat)).astype(complex)
        ev[bad] = np.nan
        ev[~np.isfinite(ev).all(axis=-1)] = np.nan
        order = np.argsort(-np.where(np.isfinite(ev), np.abs(ev), -1.0), axis=-1, kind="stable")
    return np.take_along_axis(ev, order, axis=-1).reshape(*J.shape[:-2], n)


def cheap_grid(cfg: Mapping, sym, *, band: bool = True, band_scan: int | None = None) -> CheapGrid:
    """The eigen grid of ``cfg``, its default point and (``band``) its boundary band.

    Parameters
    ----------
    cfg : mapping
        A resolved config (``eigen_sweep``, ``study``, the physics; ``boundaries.gain``
        for the band).
    sym : bbstudy.analysis.symbolic.SymbolicMap
    band : bool
        Compute the first loss along the gain of every (stiffness, height, mass).
    band_scan : int, optional
        Gains of the scan that brackets each first loss (default
        ``boundaries.gain.scan``, the boundary curves' own).

    Returns
    -------
    CheapGrid
    """
    masses, heights, stiffness, k, h, m = _batch(cfg)
    gains = np.asarray(cfg["eigen_sweep"]["gains"], float)
    H, M = len(heights), len(masses)
    p = impact_parameters(cfg, ball_mass=m, arm_stiffness=k)
    c = control_parameters(cfg, target_height=h)
    # two passes: the rows that converge in a few iterations first, the slow ones alone
    fp = _continued(solve_fixed_points_two_pass(p, c), p, c, H, M)
    n = fp.state.shape[-1]
    grid = slice(0, 2 * H * M)
    state = fp.state[grid]
    with np.errstate(all="ignore"):
        J0 = sym.jacobian(
            state, _rows(p, grid), control_parameters(cfg, gain=np.zeros(2 * H * M), target_height=h[grid])
        )
        J1 = sym.jacobian(
            state, _rows(p, grid), control_parameters(cfg, gain=np.ones(2 * H * M), target_height=h[grid])
        )
        Jc = sym.jacobian(state, _rows(p, grid), _rows(c, grid))
        D = J1 - J0
        g0 = float(cfg["control"]["gain"])
        ok = np.isfinite(Jc).all(axis=(-2, -1)) & np.isfinite(D).all(axis=(-2, -1))
        scale = np.maximum(np.abs(Jc).max(axis=(-2, -1)), 1.0)
        error = np.abs(Jc - (J0 + g0 * D)).max(axis=(-2, -1)) / scale
    affine = bool(np.all(error[ok] <= AFFINE_TOLERANCE))
    if affine:
        J = J0[None] + gains[:, None, None, None] * D[None]
    else:  # an actuator cap that binds somewhere: the Jacobian at every gain itself
        J = np.stack([_jacobian_at(sym, state, p, cfg, h, grid, g) for g in gains])
    ev = _eigenvalues(J)
    ev[:, ~fp.converged[grid]] = np.nan
    ev = ev.reshape(len(gains), 2, H, M, n)
    gain_critical = band_reason = None
    if band:
        g = cfg["boundaries"]["gain"]
        stable_at = _stability_test(cfg, sym, state, p, h, grid, J0, D if affine else None, g0)
        gain_critical, band_reason = _first_loss(
            stable_at, fp.converged[grid], float(g["low"]), float(g["high"]), int(band_scan or g["scan"])
        )
        gain_critical, band_reason = gain_critical.reshape(2, H, M), band_reason.reshape(2, H, M)
    default = slice(2 * H * M, 2 * H * M + 2)
    return CheapGrid(
        masses=masses,
        gains=gains,
        heights=heights,
        stiffness=stiffness,
        state=state.reshape(2, H, M, n),
        converged=fp.converged[grid].reshape(2, H, M),
        reason=fp.reason[grid].astype(str).reshape(2, H, M),
        eigenvalues=ev,
        default_A=np.where(fp.converged[default], fp.state[default, 0], np.nan),
        default_reason=fp.reason[default].astype(str),
        gain_critical=gain_critical,
        band_reason=band_reason,
        affine=affine,
    )


#: passes of the neighbours' guesses for the fixed points the default guess misses
CONTINUATION_PASSES = 8


def _continued(fp, p, c, H, M):
    """The grid's fixed points the default guess missed, started again from the nearest
    mass's fixed point at the same stiffness and height (a pass over every such row at
    once, repeated while it finds more, each row started from a given mass once): what
    the eigen sweep's continuation along the mass finds, without its 60 sequential
    solves."""
    grid = 2 * H * M
    tried = np.full(grid, -1)  # the source each row was last started from
    index = np.arange(M)
    for _ in range(CONTINUATION_PASSES):
        ok = fp.converged[:grid].reshape(2 * H, M)
        # the nearest converged mass of each row's (level, height) line
        distance = np.where(ok[:, None, :], np.abs(index[None, :, None] - index[None, None, :]), M + 1)
        source = (np.arange(2 * H)[:, None] * M + distance.argmin(axis=2)).ravel()
        todo = (~ok & ok.any(axis=1, keepdims=True)).ravel() & (source != tried)
        if not todo.any():
            return fp
        rows = np.flatnonzero(todo)
        tried[rows] = source[rows]
        retry = solve_fixed_points(_rows(p, rows), _rows(c, rows), guess=fp.state[source[rows]][:, [1, 3]])
        take = rows[retry.converged]
        if not take.size:
            return fp
        fields = {}
        for f in dataclasses.fields(fp):
            a = np.array(getattr(fp, f.name), copy=True)
            a[take] = getattr(retry, f.name)[retry.converged]
            fields[f.name] = a
        fp = type(fp)(**fields)
    return fp


def _rows(params, rows):
    """The rows ``rows`` of a batch of parameters (scalars kept)."""
    return dataclasses.replace(
        params,
        **{
            f.name: np.asarray(v)[rows]
            for f in dataclasses.fields(params)
            if np.ndim(v := getattr(params, f.name)) == 1
        },
    )


def _jacobian_at(sym, state, p, cfg, h, grid, gain):
    n = len(state)
    with np.errstate(all="ignore"):
        return sym.jacobian(
            state, _rows(p, grid), control_parameters(cfg, gain=np.full(n, gain), target_height=h[grid])
        )


def _charpoly(A):
    """Characteristic polynomial coefficients of a stack of matrices (Faddeev-LeVerrier):
    ``c[..., k]`` of ``z^k``, ``c[..., n] = 1``."""
    n = A.shape[-1]
    c = np.zeros((*A.shape[:-2], n + 1))
    c[..., n] = 1.0
    M = np.zeros_like(A)
    identity = np.eye(n)
    with np.errstate(all="ignore"):
        for k in range(1, n + 1):
            M = A @ M + c[..., n - k + 1, None, None] * identity
            c[..., n - k] = -np.einsum("...ii->...", A @ M) / k
    return c


def schur_stable(c) -> np.ndarray:
    """Whether every root of the real polynomials ``c`` (``c[..., k]`` of ``z^k``) lies
    strictly inside the unit circle: the Schur-Cohn test (every reflection coefficient
    below 1 in modulus), elementwise arithmetic only. False for a non-finite row."""
    c = np.array(c, float)
    stable = np.isfinite(c).all(axis=-1)
    with np.errstate(all="ignore"):
        while c.shape[-1] > 1:
            lead, const = c[..., -1], c[..., 0]
            stable &= np.abs(const / lead) < 1.0
            reduced = lead[..., None] * c - const[..., None] * c[..., ::-1]
            c = reduced[..., 1:] / reduced[..., -1:]
    return stable & np.isfinite(c).all(axis=-1)


def _stability_test(cfg, sym, state, p, h, grid, J0, D, g0):
    """``stable(gains) -> bool`` of every fixed point at gains of shape (..., N): the
    Schur-Cohn test on the characteristic polynomial, whose coefficients are affine in
    the gain when the Jacobian's dependence on it has rank one (the gain enters through
    the amplitude alone; checked at the config's gain), else computed at each gain."""
    if D is None:  # the Jacobian itself is not affine in the gain
        return lambda gains: schur_stable(_charpoly(_jacobian_row_gains(sym, state, p, cfg, h, grid, gains)))
    C0, C1 = _charpoly(J0), _charpoly(J0 + D)
    Cg = _charpoly(J0 + g0 * D)
    with np.errstate(all="ignore"):
        scale = np.maximum(np.abs(C0).max(axis=-1, keepdims=True), 1.0)
        error = np.abs(Cg - (C0 + g0 * (C1 - C0))) / scale
    if np.all(error[np.isfinite(error)] <= AFFINE_TOLERANCE):
        slope = C1 - C0
        return lambda gains: schur_stable(C0 + np.asarray(gains, float)[..., None] * slope)
    return lambda gains: schur_stable(_charpoly(J0 + np.asarray(gains, float)[..., None, None] * D))


def _first_loss(stable_at, converged, low, high, scan):
    """The first gain in ``[low, high]`` where each fixed point loses stability: a scan
    of ``scan`` gains (``boundaries.gain.scan``, as the boundary curves') brackets it
    (the first stable gain followed by an unstable one), :data:`BAND_ROUNDS` rounds of
    :data:`BAND_SECTIONS`-sections refine it (to the first unstable point of each
    round); with the reasons of :func:`bbstudy.analysis.boundaries.first_loss` (a fixed
    point without a finite Jacobian: ``no_fixed_point``)."""
    values = np.linspace(low, high, scan)
    N = len(converged)
    stable = stable_at(np.broadcast_to(values[:, None], (scan, N))) & converged[None]
    loss = stable[:-1] & ~stable[1:]
    has_loss = loss.any(axis=0)
    first = np.argmax(loss, axis=0)
    reason = np.where(
        ~converged,
        NO_FIXED_POINT,
        np.where(~stable.any(axis=0), NEVER_STABLE, np.where(has_loss, OK, STABLE_THROUGHOUT)),
    ).astype(object)
    lo, hi = values[first], values[np.minimum(first + 1, scan - 1)]
    bracket = reason == OK
    inner = np.arange(1, BAND_SECTIONS)[:, None] / BAND_SECTIONS  # (S - 1, 1)
    for _ in range(BAND_ROUNDS):
        points = lo + inner * (hi - lo)  # (S - 1, N)
        inside = stable_at(points)
        # the last of the leading run of stable points: the new bracket's low end
        run = np.cumprod(inside, axis=0).sum(axis=0)
        k = np.arange(N)
        lo, hi = (
            np.where(run > 0, points[np.maximum(run - 1, 0), k], lo),
            np.where(run < BAND_SECTIONS - 1, points[np.minimum(run, BAND_SECTIONS - 2), k], hi),
        )
    return np.where(bracket, 0.5 * (lo + hi), np.nan), reason


def _jacobian_row_gains(sym, state, p, cfg, h, grid, gains):
    with np.errstate(all="ignore"):
        return sym.jacobian(state, _rows(p, grid), control_parameters(cfg, gain=gains, target_height=h[grid]))
