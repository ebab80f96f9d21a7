"""The stages that merge or join other stages' tables and compute nothing new: the shards
of both models' stability regions merged (Fig. 8: sinus, Fig. 7: matsuoka), the two
regions side by side, the Floquet multipliers against the Matsuoka region.

Their jobs import pandas and :mod:`bbstudy.studies.region_summaries`, not the
simulations (numba, sympy, scipy's integrators: half a second and more of each job's
start-up), as the figure stages do (:data:`bbstudy.stages.LIGHT`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import pandas as pd

from bbstudy.io.tables import read_table, write_table
from bbstudy.stages.common import PathLike, provenance, resolved
from bbstudy.studies.grids import linear_grid
from bbstudy.studies.region_summaries import (
    compare_regions,
    floquet_against_monte_carlo,
    highest_heights,
    replicates,
    success_fractions,
)

__all__ = [
    "REGION_STAGE",
    "floquet_vs_monte_carlo",
    "matsuoka_stability_merge",
    "matsuoka_vs_simplified",
    "stability_region_merge",
]

#: the provenance name of each racket model's region tables, its shards' too
#: (bbstudy.stages.regions)
REGION_STAGE = {"sinus": "stability_region", "matsuoka": "matsuoka_stability"}


def _merge(
    model: str,
    stage: Mapping,
    config: Mapping,
    shards: Sequence[PathLike],
    region: PathLike,
    highest: PathLike,
    success: PathLike | None = None,
) -> None:
    cfg = resolved(config, stage)
    table = pd.concat([read_table(p)[0] for p in shards], ignore_index=True)
    keys = ["ball_mass", "stiffness_level", "replicate", "target_height"]
    table = table.sort_values(keys, kind="stable").reset_index(drop=True)
    extra = provenance(REGION_STAGE[model], replicates=replicates(cfg))
    write_table(table, region, cfg, seed=cfg["seed"], extra=extra)
    # the claims judge the heights within the configured grid (highest_in_grid)
    section = cfg["stability_region"] if model == "sinus" else cfg["matsuoka"]["stability_region"]
    grid_top = float(linear_grid(section["target_height"]).max())
    write_table(highest_heights(table, grid_top), highest, cfg, seed=cfg["seed"], extra=extra)
    if success is not None:
        fractions = success_fractions(table, cfg["uncertainty"]["confidence"])
        write_table(fractions, success, cfg, seed=cfg["seed"], extra=extra)


def stability_region_merge(
    stage: Mapping,
    config: Mapping,
    shards: Sequence[PathLike],
    region: PathLike,
    highest: PathLike,
    success: PathLike | None = None,
) -> None:
    """Merge the Fig. 8 shards, with the highest heights and the success fractions; the
    result does not depend on the number of shards."""
    _merge("sinus", stage, config, shards, region, highest, success)


def matsuoka_stability_merge(
    stage: Mapping,
    config: Mapping,
    shards: Sequence[PathLike],
    region: PathLike,
    highest: PathLike,
    success: PathLike | None = None,
) -> None:
    """Merge the Fig. 7 shards, with the highest heights and the success fractions; the
    result does not depend on the number of shards."""
    _merge("matsuoka", stage, config, shards, region, highest, success)


def matsuoka_vs_simplified(highest: PathLike, simplified: PathLike, comparison: PathLike, summary: PathLike) -> None:
    """Fig. 7 against Fig. 8: highest heights of both models side by side, and per model
    the K_high minus K_low gain (claims C8, C9)."""
    matsuoka, prov = read_table(highest)
    joined, gains = compare_regions(matsuoka, read_table(simplified)[0])
    cfg = prov["bbstudy.config"]
    write_table(joined, comparison, cfg, extra=provenance("matsuoka_vs_simplified"))
    write_table(gains, summary, cfg, extra=provenance("matsuoka_vs_simplified"))


def floquet_vs_monte_carlo(summary: PathLike, region: PathLike, table: PathLike) -> None:
    """Whether the Floquet multipliers predict the Monte Carlo region of Fig. 7."""
    floquet, prov = read_table(summary)
    write_table(
        floquet_against_monte_carlo(floquet, read_table(region)[0]),
        table,
        prov["bbstudy.config"],
        extra=provenance("floquet_vs_monte_carlo"),
    )
