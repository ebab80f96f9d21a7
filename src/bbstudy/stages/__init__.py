"""Stages: the I/O edge between the two front ends (Snakemake, the CLI) and the physics.

One function per rule (and per CLI command), exported here by name.

Conventions: ``docs/design.md``, section ``bbstudy.stages``.
"""

from __future__ import annotations

import importlib
from typing import Any

#: stage name -> the module of its group (bbstudy.stages.<module>)
STAGES: dict[str, str] = {
    name: module
    for module, names in {
        "bounces": ("fig3_data", "simulate"),
        "fixed_points": (
            "symbolic_jacobian",
            "eigen_sweep",
            "phase_plane",
            "fixed_point",
            "boundary_curves",
            "boundary",
        ),
        "regions": (
            "perturbation_study",
            "stability_region_shard",
            "matsuoka_stability_shard",
            "stability_region",
            "region_highest",
            "theory_vs_simulation",
            "shard_masses",
        ),
        "optuna_study": (
            "sensitivity_study",
            "sensitivity_importances",
            "sensitivity_partial_dependence",
            "sensitivity",
        ),
        "matsuoka": (
            "matsuoka_calibration",
            "matsuoka_calibration_check",
            "matsuoka_floquet",
            "matsuoka_trajectories",
        ),
        "merges": (
            "stability_region_merge",
            "matsuoka_stability_merge",
            "matsuoka_vs_simplified",
            "floquet_vs_monte_carlo",
        ),
        "figures": (
            "fig3_figure",
            "fig4_figure",
            "fig5_figure",
            "stability_boundaries_figure",
            "fig6_figure",
            "fig7_figure",
            "fig7_vs_fig8_figure",
            "fig8_figure",
            "floquet_figure",
            "readings_matrix_figure",
            "nearest_figure",
        ),
        "sensitivity_figures": (
            "sensitivity_importances_figure",
            "sensitivity_slices_figure",
            "sensitivity_contour_figure",
            "sensitivity_partial_dependence_figure",
        ),
        "results": ("claims", "claims_readme", "claims_what_ifs", "compare", "report", "runs"),
        "inspection": ("inspect", "UnreadableFile"),
        "readings": ("reading_tables", "reading_claims", "readings_matrix"),
        "nearest_study": (
            "nearest",
            "nearest_findings",
            "nearest_search",
            "nearest_study_journal",
        ),
        "generated_readings": ("read_nearest_readings",),
    }.items()
    for name in names
}

#: the stages that run the fast engine's compiled kernels, and the kernel groups each runs
#: (bbstudy.engines.fast.warmup.KERNEL_GROUPS; ``loop``: the Matsuoka loop's engine of the
#: config, see kernel_groups): their jobs warm numba's cache up first
#: (bbstudy.stages.compiled.warm_up_numba, called by workflow/scripts/stage.py), so that
#: jobs starting together on an empty cache compile each group once
COMPILED_KERNELS: dict[str, tuple[str, ...]] = {
    "matsuoka_calibration": ("loop",),
    "matsuoka_calibration_check": ("loop",),
    "matsuoka_floquet": ("loop",),
    "matsuoka_stability_shard": ("loop",),
    "reading_tables": ("map", "loop"),
    "stability_region_shard": ("map",),
}
COMPILED = frozenset(COMPILED_KERNELS)

#: the kernel group of each engine of the Matsuoka loop (config ``matsuoka.engine``)
_LOOP_GROUP = {"exact": "exact", "fast": "dop853"}


def kernel_groups(stage: str, config: Any) -> tuple[str, ...]:
    """The kernel groups a job of ``stage`` runs under ``config``: those of
    :data:`COMPILED_KERNELS`, ``loop`` the group of ``matsuoka.engine``."""
    engine = _LOOP_GROUP[config["matsuoka"]["engine"]]
    return tuple(engine if group == "loop" else group for group in COMPILED_KERNELS[stage])


#: the stages that draw figures, or merge, join and judge other stages' tables, and
#: compute nothing new: their jobs import neither numba, sympy nor scipy's integrators
#: (half a second and more of a job's start-up), only pandas, pyarrow, matplotlib and
#: the like (tests/workflow/test_job_imports.py holds every figure and merge rule to it)
LIGHT = frozenset(
    {
        *(name for name, module in STAGES.items() if module in ("figures", "sensitivity_figures", "merges")),
        "claims",
        "reading_claims",
        "readings_matrix",
        "report",
    }
)

__all__ = tuple(sorted(STAGES))  # the same names in the same order, in a form ruff reads (PLE0605)


def __getattr__(name: str) -> Any:
    if name not in STAGES:
        raise AttributeError(f"module {__name__!r} has no stage {name!r}; stages: {', '.join(__all__)}")
    module = importlib.import_module(f"{__name__}.{STAGES[name]}")
    for stage, group in STAGES.items():  # the whole group: from now on plain attributes
        if group == STAGES[name]:
            globals()[stage] = getattr(module, stage)
    return globals()[name]


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
