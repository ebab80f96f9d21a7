"""Perturbations (Fig. 6) and the Monte Carlo stability regions of both racket models
(Fig. 8: sinus, Fig. 7: matsuoka), sharded by ball mass, and theory against simulation.
(The shards' merge: :mod:`bbstudy.stages.merges`.)

Seeds: every region table records the root ``seed`` of the config, whichever front end
wrote it (a shard, the merge or ``bbstudy stability-region``). The random starts of ball
mass ``m`` and replicate ``r`` derive from it, ``m`` and ``r`` alone --
``replicate_seed(cfg, "starts", m, r)`` for the sinus model
(:func:`bbstudy.studies.grids.random_phases`), ``replicate_seed(cfg, "matsuoka_starts",
m, r)`` for the Matsuoka loop; replicate 0 keeps the one-replicate seed
``derived_seed(cfg, label, m)`` -- so a mass's rows are the same in any shard, in the
merged table and when the CLI runs that mass alone.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from bbstudy.io.progress import progress
from bbstudy.io.tables import read_table, write_table
from bbstudy.model.registry import MODELS
from bbstudy.stages.common import PathLike, provenance, resolved
from bbstudy.stages.merges import REGION_STAGE
from bbstudy.stages.symbolic import symbolic_map
from bbstudy.studies import montecarlo
from bbstudy.studies.grids import linear_grid
from bbstudy.studies.perturbation import limit_cases, perturbed_runs

__all__ = [
    "matsuoka_stability_shard",
    "perturbation_study",
    "region_highest",
    "shard_masses",
    "stability_region",
    "stability_region_shard",
    "theory_vs_simulation",
]

# Per racket model: the config section of its grid, its sweep and its stage name.
_REGIONS: dict[str, tuple[tuple[str, ...], Callable, str]] = {
    "sinus": (("stability_region",), montecarlo.stability_region, REGION_STAGE["sinus"]),
    "matsuoka": (("matsuoka", "stability_region"), montecarlo.matsuoka_stability_region, REGION_STAGE["matsuoka"]),
}
assert tuple(_REGIONS) == MODELS, "a stability region for every racket model of bbstudy.model.registry"


def perturbation_study(
    stage: Mapping | None, config: Mapping, cases: PathLike, runs: PathLike | None = None, *, command: str | None = None
) -> pd.DataFrame:
    """Fig. 6 data: the limit-case search and the runs of the representative case.

    ``runs`` is optional (``bbstudy perturb`` writes the search only). Returns the cases.
    """
    cfg = resolved(config, stage)
    table = limit_cases(cfg)
    found = table[table.case == "high_returns_low_diverges"]
    extra = provenance("perturbation", command, limit_cases=len(found), grid_points=len(table))
    if runs is None:
        write_table(table, cases, cfg, extra=extra)
        return table
    # representative: the paper's case with the largest margin, else the closest point
    # (ties: the lowest replicate, so a one-replicate run keeps its pick)
    pick = (
        (found if len(found) else table)
        .sort_values(
            ["closeness", "replicate", "gain", "target_height", "ball_mass"],
            ascending=[False, True, True, True, True],
            kind="stable",
        )
        .iloc[0]
    )
    rows = perturbed_runs(cfg, pick.gain, pick.target_height, pick.ball_mass, phase=pick.start_phase)
    for key in ("gain", "target_height", "ball_mass", "replicate", "start_phase", "case"):
        rows[key] = pick[key]
    rows["is_limit_case"] = bool(len(found))
    rows["limit_cases_in_grid"] = len(found)
    write_table(table, cases, cfg, extra=extra)
    write_table(pd.DataFrame(rows), runs, cfg, extra=extra)
    return table


def shard_masses(cfg: Mapping, shard: int, shards: int, model: str = "sinus") -> np.ndarray:
    """The ball masses of shard ``shard`` of ``shards`` (round robin over the model's grid)."""
    grid = cfg
    for key in _REGIONS[model][0]:
        grid = grid[key]
    return linear_grid(grid["ball_mass"])[shard::shards]


def _sweep(
    cfg: Mapping, model: str, masses: Sequence[float] | np.ndarray, label: str
) -> tuple[pd.DataFrame, pd.DataFrame]:
    _, sweep, _ = _REGIONS[model]
    # a unit: the runs of one ball mass at one stiffness level (every height and start)
    with progress(label, "batch") as update:
        return sweep(cfg, masses, progress=update)


def _shard(model: str, stage: Mapping, config: Mapping, shards: int, shard: str | int, region: PathLike) -> None:
    name = _REGIONS[model][2]
    cfg = resolved(config, stage)
    table, _ = _sweep(cfg, model, shard_masses(cfg, int(shard), int(shards), model), f"{name} shard {shard}")
    write_table(table, region, cfg, seed=cfg["seed"], extra=provenance(name, shard=f"{shard}/{shards}"))


def stability_region_shard(stage: Mapping, config: Mapping, shards: int, shard: str | int, region: PathLike) -> None:
    """One shard of the simplified model's Monte Carlo region (Fig. 8): a subset of the ball masses."""
    _shard("sinus", stage, config, shards, shard, region)


def matsuoka_stability_shard(stage: Mapping, config: Mapping, shards: int, shard: str | int, region: PathLike) -> None:
    """One shard of the Matsuoka loop's Monte Carlo region (Fig. 7): a subset of the ball masses."""
    _shard("matsuoka", stage, config, shards, shard, region)


def region_highest(config: Mapping, highest: PathLike, *, model: str, first_success: bool) -> pd.DataFrame:
    """The highest-heights table alone of a racket model's region, every ball mass in one
    job (a reading's claims read no more). ``first_success``: each cell's starts run only
    until one succeeds (:func:`bbstudy.studies.montecarlo.first_successes`), which gives
    the merged shards' table for fewer runs. Returns it."""
    _, sweep, name = _REGIONS[model]
    search = "first_success" if first_success else "every_start"
    with progress(f"{name} highest heights ({search})", "batch") as update:
        _, table = sweep(config, shard_masses(config, 0, 1, model), progress=update, first_success=first_success)
    extra = provenance(name, replicates=montecarlo.replicates(config), search=search)
    write_table(table, highest, config, seed=config["seed"], extra=extra)
    return table


def stability_region(
    config: Mapping, region: PathLike, *, model: str, ball_mass: float, command: str | None = None
) -> pd.DataFrame:
    """The Monte Carlo region of one ball mass, either racket model (``bbstudy stability-region``).

    The rows are those of ``ball_mass`` in the sharded stages' tables (same seeds, see
    the module docstring). Returns the highest heights (:func:`bbstudy.studies.region_summaries.highest_heights`).
    """
    name = _REGIONS[model][2]
    table, highest = _sweep(config, model, [ball_mass], f"{name} (ball masses)")
    write_table(
        table, region, config, seed=config["seed"], extra=provenance(name, command, model=model, ball_mass=ball_mass)
    )
    return highest


def theory_vs_simulation(
    stage: Mapping, config: Mapping, pointer: PathLike, region: PathLike, table: PathLike, summary: PathLike
) -> None:
    """Fixed-point spectral radius next to the Monte Carlo verdict on the same grid."""
    cfg = resolved(config, stage)
    sym = symbolic_map(pointer)
    joined = montecarlo.theory_against_simulation(cfg, read_table(region)[0], montecarlo.theory_grid(cfg, sym.jacobian))
    counts = joined.groupby(["stiffness_level", "agreement"], as_index=False).size().rename(columns={"size": "points"})
    write_table(joined, table, cfg, extra=provenance("theory_vs_simulation"))
    write_table(counts, summary, cfg, extra=provenance("theory_vs_simulation"))
