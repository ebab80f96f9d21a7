"""Fixed-point and eigenvalue sweeps over parameter grids (paper Fig. 4, 5; IV.A.1).

Tables only (no I/O): :func:`eigen_sweep_table` and :func:`phase_plane_tables`.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from bbstudy.analysis.eigen import (
    PERSIST_STATE_NAMES,
    STATE_NAMES,
    analyse,
    follow_branches,
    reduced_jacobian_fd,
)
from bbstudy.analysis.fixed_point import solve_along, solve_fixed_points
from bbstudy.engines.map import simulate_map, start_state
from bbstudy.model.parameters import (
    control_parameters,
    impact_parameters,
)
from bbstudy.studies.grids import linear_grid, stiffness_levels


def eigen_sweep_table(cfg, jacobian=None):
    """Fixed points and eigen-analysis on the ``eigen_sweep`` grid.

    The grid is ball mass x stiffness (K_low, K_high) x target height x gain. Fixed points
    are found by continuation along ball mass (all stiffnesses and heights at once; the
    fixed point does not depend on the gain), then the Jacobian is evaluated for every
    gain.

    Parameters
    ----------
    cfg : dict
    jacobian : callable, optional
        ``jacobian(state, params, control) -> (N, n, n)``; the symbolic Jacobian
        (:mod:`bbstudy.analysis.symbolic`) in the pipeline, central differences when omitted.

    Returns
    -------
    DataFrame
        One row per grid point; its ``n`` eigenvalues (4, or 6 under ``racket.flight:
        persist``, whose fixed point's deviation is in ``e``, ``e_rate``) sorted by modulus (``ev{i}_re/im``) and by
        branch (``branch{b}_re/im``, followed along ball mass by eigenvector
        continuity), their labels, participation factors ``p{i}_{state}`` and the
        dominant state of each eigenvalue. Points without a fixed point keep their row,
        with the reason.
    """
    jacobian = jacobian or reduced_jacobian_fd
    es = cfg["eigen_sweep"]
    masses = linear_grid(es["ball_mass"])
    levels = stiffness_levels(cfg)
    heights = np.asarray(es["target_heights"], float)
    # batch over (stiffness, height), continuation over mass
    K_lab = [label for label in levels for _ in heights]
    K_val = np.array([levels[label] for label in K_lab], float)
    H = np.tile(heights, len(levels))
    steps_p = [impact_parameters(cfg, ball_mass=np.full(K_val.shape, m), arm_stiffness=K_val) for m in masses]
    steps_c = [control_parameters(cfg, target_height=H) for _ in masses]
    fps = solve_along(steps_p, steps_c)
    frames = []
    for gain in np.asarray(es["gains"], float):
        rows = []
        for m, p, fp in zip(masses, steps_p, fps, strict=True):
            c = control_parameters(cfg, gain=np.full(H.shape, gain), target_height=H)
            a = analyse(jacobian(fp.state, p, c))
            point = {"ball_mass": m, "stiffness_level": K_lab, "stiffness": K_val, "target_height": H, "gain": gain}
            rows.append((_eigen_rows(point, fp, a), a))
        frames.append(_with_branches(rows, len(masses), len(H)))
    out = pd.concat(frames, ignore_index=True)
    return out.sort_values(["gain", "stiffness_level", "target_height", "ball_mass"], kind="stable").reset_index(
        drop=True
    )


def _eigen_rows(point, fp, a):
    """The rows of one grid mass at one gain: the point, its fixed point and residual, and
    each eigenvalue with its label, dominant state and participation factors."""
    row = pd.DataFrame(
        {
            **point,
            "A": fp.state[:, 0],
            "phi": fp.state[:, 1],
            "dt": fp.state[:, 2],
            "V": fp.state[:, 3],
            **_deviation_columns(fp.state),
            "residual": fp.residual,
            "converged": fp.converged,
            "reason": fp.reason.astype(str),
            "spectral_radius": a["spectral_radius"],
            "stable": a["stable"] & fp.converged,
        }
    )
    names = _state_names(fp.state)
    for i in range(len(names)):
        row[f"ev{i}_re"] = a["eigenvalues"][:, i].real
        row[f"ev{i}_im"] = a["eigenvalues"][:, i].imag
        row[f"ev{i}_abs"] = np.abs(a["eigenvalues"][:, i])
        row[f"ev{i}_label"] = a["labels"][:, i].astype(str)
        row[f"ev{i}_dominant"] = a["dominant_state"][:, i].astype(str)
        for j, s in enumerate(names):
            row[f"p{i}_{s}"] = a["participation"][:, i, j]
    return row


def _with_branches(rows, n_masses, n_columns):
    """The rows of one gain with each eigenvalue's branch (``branch{b}_re/im``), followed
    along ball mass by eigenvector continuity in each (stiffness, height) column."""
    table = pd.concat([r for r, _ in rows], ignore_index=True)
    n_states = rows[0][1]["eigenvalues"].shape[1]
    for b in range(n_states):
        table[f"branch{b}_re"] = np.nan
        table[f"branch{b}_im"] = np.nan
    for j in range(n_columns):
        ev = np.array([a["eigenvalues"][j] for _, a in rows])
        R = np.array([a["right"][j] for _, a in rows])
        order = follow_branches(ev, R)
        idx = np.arange(n_masses) * n_columns + j
        for b in range(n_states):
            vals = ev[np.arange(n_masses), order[:, b]]
            table.loc[idx, f"branch{b}_re"] = vals.real
            table.loc[idx, f"branch{b}_im"] = vals.imag
    return table


def _state_names(state):
    """The names of a reduced state's columns: 4, or 6 under ``racket.flight: persist``."""
    return STATE_NAMES if np.shape(state)[-1] == 4 else PERSIST_STATE_NAMES


def _deviation_columns(state):
    """``e`` [m] and ``e_rate`` [m/s] of a ``persist`` fixed point (MODEL 9 item 1); none
    for the 4-state map, whose tables keep their columns."""
    if np.shape(state)[-1] == 4:
        return {}
    return {"e": state[:, 4], "e_rate": state[:, 5]}


def phase_plane_tables(cfg):
    """Fig. 4 data: full-map trajectories at K_low and K_high and their fixed points.

    Returns
    -------
    trajectories : DataFrame
        ``stiffness_level, stiffness, start, k, amplitude, v_b, apex, status``.
    fixed_points : DataFrame
        ``stiffness_level, stiffness, A, phi, dt, V, residual, reason``.
    """
    pp = cfg["phase_plane"]
    c = control_parameters(cfg)
    traj, fixed = [], []
    for label, k in stiffness_levels(cfg).items():
        p = impact_parameters(cfg, arm_stiffness=k)
        s = pp["starts"]
        A, xb, vb, xr = start_state(
            [x["amplitude"] for x in s], [x["phase"] for x in s], [x["ball_velocity"] for x in s], p.ball_radius
        )
        run = simulate_map(A, xb, vb, xr, pp["bounces"], p, c)
        n, K = run.amplitude.shape
        traj.append(
            pd.DataFrame(
                {
                    "stiffness_level": label,
                    "stiffness": k,
                    "start": np.repeat(np.arange(n), K),
                    "k": np.tile(np.arange(K), n),
                    "amplitude": run.amplitude.ravel(),
                    "v_b": run.v_b.ravel(),
                    "apex": run.apex.ravel(),
                    "status": run.status.ravel().astype(np.int16),
                }
            )
        )
        fp = solve_fixed_points(p, c)
        fixed.append(
            pd.DataFrame(
                {
                    "stiffness_level": [label],
                    "stiffness": [k],
                    "A": fp.state[:, 0],
                    "phi": fp.state[:, 1],
                    "dt": fp.state[:, 2],
                    "V": fp.state[:, 3],
                    **_deviation_columns(fp.state),
                    "residual": fp.residual,
                    "reason": fp.reason.astype(str),
                }
            )
        )
    return pd.concat(traj, ignore_index=True), pd.concat(fixed, ignore_index=True)


def eigen_attribution_table(sweep):
    """Which state variable each eigenvalue belongs to, over the converged grid.

    Answers the question the paper left open (Section IV.A.1) with participation
    factors: for each eigenvalue class (``zero``, ``complex``, ``real``) and stiffness,
    the mean and range of each state's participation, how often the class occurs, and the
    state that dominates most often.

    Returns
    -------
    DataFrame
        One row per (stiffness_level, label, state).
    """
    ok = sweep[sweep.converged]
    names = PERSIST_STATE_NAMES if "ev5_re" in sweep else STATE_NAMES
    parts = []
    for i in range(len(names)):
        for s in names:
            parts.append(
                pd.DataFrame(
                    {
                        "stiffness_level": ok.stiffness_level.to_numpy(),
                        "label": ok[f"ev{i}_label"].to_numpy(),
                        "dominant": ok[f"ev{i}_dominant"].to_numpy(),
                        "state": s,
                        "participation": ok[f"p{i}_{s}"].to_numpy(),
                    }
                )
            )
    long = pd.concat(parts, ignore_index=True)
    grouped = long.groupby(["stiffness_level", "label", "state"], as_index=False).agg(
        mean_participation=("participation", "mean"),
        min_participation=("participation", "min"),
        max_participation=("participation", "max"),
        eigenvalues=("participation", "size"),
    )
    dom = (
        long[long.state == STATE_NAMES[0]]
        .groupby(["stiffness_level", "label"])["dominant"]
        .agg(lambda d: str(d.value_counts().sort_index().idxmax()))  # a state's name
        .rename("most_often_dominant")
    )
    return grouped.join(dom, on=["stiffness_level", "label"])
