"""Symbolic Jacobian, fixed points and eigen-analysis (Fig. 4 and 5, Section IV.A.1)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from bbstudy.analysis.eigen import PERSIST_STATE_NAMES, STATE_NAMES, analyse
from bbstudy.analysis.fixed_point import solve_fixed_points
from bbstudy.analysis.symbolic import generate
from bbstudy.io.atomic import atomic_output
from bbstudy.io.tables import write_table
from bbstudy.model.parameters import control_parameters, impact_parameters
from bbstudy.stages.common import PathLike, provenance, resolved
from bbstudy.stages.symbolic import symbolic_map
from bbstudy.studies.boundaries import boundary_curves as boundary_curves_table
from bbstudy.studies.boundaries import configured_boundary, criticality_check
from bbstudy.studies.sweeps import eigen_attribution_table, eigen_sweep_table, phase_plane_tables

__all__ = ["boundary", "boundary_curves", "eigen_sweep", "fixed_point", "phase_plane", "symbolic_jacobian"]


def symbolic_jacobian(cache: PathLike, pointer: PathLike) -> dict[str, Any]:
    """Generate (or verify and reuse) the symbolic map and Jacobian in ``cache``; write a pointer.

    The pointer (JSON) names the artifact's directory, structure hash and generation
    time; it depends on no config value, so what-if runs reuse it.
    """
    sym = generate(cache)
    info = {
        "path": str(sym.path),
        "structure_hash": sym.structure_hash,
        "generation_seconds": sym.generation_seconds,
        "regenerated": sym.regenerated,
    }
    with atomic_output(pointer) as tmp:
        Path(tmp).write_text(json.dumps(info, indent=2, sort_keys=True) + "\n")
    return info


def eigen_sweep(
    stage: Mapping | None,
    config: Mapping,
    pointer: PathLike | None,
    sweep: PathLike,
    attribution: PathLike | None = None,
    *,
    cache: PathLike | None = None,
    command: str | None = None,
) -> pd.DataFrame:
    """Fixed points and eigen-analysis on the ``eigen_sweep`` grid (Fig. 5 data).

    The symbolic Jacobian comes from ``pointer`` (the rules) or ``cache`` (the CLI); the
    attribution table is optional (the CLI writes the sweep only). Returns the sweep.
    """
    cfg = resolved(config, stage)
    sym = symbolic_map(pointer, cache)
    table = eigen_sweep_table(cfg, jacobian=sym.jacobian)
    extra = provenance("eigen_sweep", command, jacobian="symbolic", symbolic_structure_hash=sym.structure_hash)
    write_table(table, sweep, cfg, extra=extra)
    if attribution is not None:
        write_table(eigen_attribution_table(table), attribution, cfg, extra=extra)
    return table


def phase_plane(stage: Mapping, config: Mapping, trajectories: PathLike, fixed_points: PathLike) -> None:
    """Fig. 4 data: map trajectories and fixed points at K_low and K_high."""
    cfg = resolved(config, stage)
    traj, fixed = phase_plane_tables(cfg)
    write_table(traj, trajectories, cfg, extra=provenance("phase_plane"))
    write_table(fixed, fixed_points, cfg, extra=provenance("phase_plane"))


def _finite_or_none(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def fixed_point(config: Mapping, *, pointer: PathLike | None = None, cache: PathLike | None = None) -> dict[str, Any]:
    """The fixed point of the reduced map at the config's values, its residual and, when
    found, the Jacobian's eigenvalues (``bbstudy fixed-point``; writes nothing).

    Returns
    -------
    result : dict
        JSON-ready: the parameters, ``found``, ``reason``, ``residual`` and, when found,
        ``A``, ``phi``, ``dt``, ``v_b`` (and ``e``, ``e_rate`` under ``racket.flight:
        persist``), ``eigenvalues``, ``spectral_radius``, ``stable``.
    """
    p, c = impact_parameters(config), control_parameters(config)
    fp = solve_fixed_points(p, c)
    out: dict[str, Any] = {
        "arm_stiffness": config["arm"]["stiffness"],
        "ball_mass": config["ball"]["mass"],
        "gain": config["control"]["gain"],
        "target_height": config["control"]["target_height"],
        "found": bool(fp.converged[0]),
        "reason": str(fp.reason[0]),
        "residual": _finite_or_none(fp.residual[0]),
    }
    if fp.converged[0]:
        # A, phi, dt, v_b, and under racket.flight: persist the deviation e, e_rate
        names = STATE_NAMES if fp.state.shape[-1] == 4 else PERSIST_STATE_NAMES
        a = analyse(symbolic_map(pointer, cache).jacobian(fp.state, p, c))
        out.update(
            {
                **{name: float(x) for name, x in zip(names, fp.state[0], strict=True)},
                "eigenvalues": [
                    {
                        "re": float(e.real),
                        "im": float(e.imag),
                        "abs": float(abs(e)),
                        "label": str(lab),
                        "dominant_state": str(d),
                    }
                    for e, lab, d in zip(a["eigenvalues"][0], a["labels"][0], a["dominant_state"][0], strict=True)
                ],
                "spectral_radius": float(a["spectral_radius"][0]),
                "stable": bool(a["stable"][0]),
            }
        )
    return out


def boundary_curves(
    stage: Mapping | None,
    config: Mapping,
    pointer: PathLike | None,
    curves: PathLike,
    criticality: PathLike | None = None,
    *,
    cache: PathLike | None = None,
    command: str | None = None,
) -> pd.DataFrame:
    """The stability boundaries: every curve of :func:`bbstudy.studies.
    boundaries.boundary_curves` with the symbolic Jacobian, and the check of their
    Lyapunov coefficients by iterating the map (optional for the CLI). Returns the curves."""
    cfg = resolved(config, stage)
    sym = symbolic_map(pointer, cache)
    table = boundary_curves_table(cfg, jacobian=sym.jacobian)
    extra = provenance("boundary_curves", command, jacobian="symbolic", symbolic_structure_hash=sym.structure_hash)
    write_table(table, curves, cfg, extra=extra)
    if criticality is not None:
        write_table(criticality_check(cfg, table, jacobian=sym.jacobian), criticality, cfg, extra=extra)
    return table


def boundary(config: Mapping, *, pointer: PathLike | None = None, cache: PathLike | None = None) -> dict[str, Any]:
    """The first critical gain at the config's point, its type and Lyapunov coefficient
    (``bbstudy boundary --json``; writes nothing)."""
    return configured_boundary(config, jacobian=symbolic_map(pointer, cache).jacobian)
