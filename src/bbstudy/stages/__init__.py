"""Stages: the I/O edge between the two front ends (Snakemake, the CLI) and the physics.

Each stage reads its inputs, calls the pure functions of the package and writes
Parquet / MCAP / figures with provenance. Both front ends call the same functions: a
rule's script (``workflow/scripts/stage.py``, the one script of every rule) calls
``bbstudy.stages.<rule name>``, and each ``bbstudy`` command one of these stages.

Convention
----------
A stage's parameters are named after its rule's named ``params``, wildcards, ``input``
and ``output``, in this order:

``stage``
    The config slice the stage depends on (the rule's ``params: stage=``, so that a
    what-if change reruns exactly the dependent stages); ``{}`` or None from the CLI.
``config``
    The whole config; the stage computes with it, ``stage`` on top
    (:func:`bbstudy.stages.common.resolved`), and records it in the provenance. A stage
    has ``config`` exactly when its rule has ``params: stage=``; a figure drawn from
    cached tables has neither and reads the config from the tables' provenance.
then the rule's other params (``shards``, ``cache``, ``captions``), its wildcards
(``shard``), its inputs and its outputs (paths), each in the order the rule lists them,
e.g. ``eigen_sweep(stage, config, pointer, sweep, attribution)``. The rule script passes
everything by keyword; positional calls keep this order. The one exception is
:func:`claims`, which takes the run's tables (the rule's unpacked inputs) as
``**tables``. An output a rule always writes but a command may skip defaults to None;
options only the CLI uses are keyword-only: ``command`` (the ``bbstudy`` command,
recorded in the provenance) and ``cache`` (a symbolic-map cache directory instead of the
rule's ``pointer`` file). Stages only CLI commands use (``simulate``, ``fixed_point``,
``stability_region``, ``sensitivity``, ``claims_readme``, ``compare``, ``inspect``) take
the resolved ``config`` and keyword options.

Modules, one per group (named unlike any stage): :mod:`.bounces` (Fig. 3 data,
``simulate``), :mod:`.fixed_points` (Fig. 4, 5 data), :mod:`.regions` (Fig. 6 data, both
models' stability regions), :mod:`.optuna_study` (sensitivity), :mod:`.matsuoka`,
:mod:`.figures` (every figure, from the cached tables: the one module with matplotlib),
:mod:`.results` (claims, README, compare, report), :mod:`.inspection`; :mod:`.common`
holds what they share. This package exports every stage by name and
imports a group's module on first use of one of its stages: the groups between them
load numba, sympy, optuna and matplotlib (about a second), which a figure rule, ``bbstudy
--help`` or a usage error does not need (PEP 562 module ``__getattr__``).
"""

from __future__ import annotations

import importlib
from typing import Any

#: stage name -> the module of its group (bbstudy.stages.<module>)
STAGES: dict[str, str] = {
    name: module
    for module, names in {
        "bounces": ("fig3_data", "simulate"),
        "fixed_points": ("symbolic_jacobian", "eigen_sweep", "phase_plane", "fixed_point"),
        "regions": (
            "perturbation_study",
            "stability_region_shard",
            "stability_region_merge",
            "matsuoka_stability_shard",
            "matsuoka_stability_merge",
            "stability_region",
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
            "matsuoka_vs_simplified",
            "matsuoka_floquet",
            "floquet_vs_monte_carlo",
            "matsuoka_trajectories",
        ),
        "figures": (
            "fig3_figure",
            "fig4_figure",
            "fig5_figure",
            "fig6_figure",
            "fig7_figure",
            "fig7_vs_fig8_figure",
            "fig8_figure",
            "floquet_figure",
            "sensitivity_importances_figure",
            "sensitivity_slices_figure",
            "sensitivity_contour_figure",
            "sensitivity_partial_dependence_figure",
        ),
        "results": ("claims", "claims_readme", "compare", "report"),
        "inspection": ("inspect", "UnreadableFile"),
    }.items()
    for name in names
}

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
