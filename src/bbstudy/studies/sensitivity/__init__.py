"""Optuna sensitivity study (paper IV.A.2): which parameters move the largest eigenvalue.

The paper says the gain ``lambda`` matters "far more" for the stability of the
simplified model than the arm stiffness, checked with Optuna; this package repeats the
check, in ``sensitivity.studies`` independent studies (each its own seeds), so that the
claim is judged on the spread over studies, not on one. Submodules: :mod:`.space`
(search space, study names, samplers), :mod:`.objective` (spectral radius at the fixed
point, eqs. 13-14), :mod:`.storage` (journal file or PostgreSQL with heartbeats, the
studies), :mod:`.journal` (the journal file checked, repaired, and which processes
hold it), :mod:`.workers` (trial budget, workers, tables), :mod:`.importance` (fANOVA,
PED-ANOVA), :mod:`.dependence` (partial dependence, grid), :mod:`.export`.

Every name below is exported here and imports its submodule on first use (PEP 562
module ``__getattr__``), so a job that needs only the search space and the labels (a
sensitivity figure: :mod:`.space`, Optuna) does not import the objective's fixed points
and symbolic map (sympy).

Design notes: ``docs/design.md``, section ``bbstudy.studies.sensitivity``.
"""

from __future__ import annotations

import importlib
from typing import Any

#: exported name -> its submodule (bbstudy.studies.sensitivity.<module>)
_EXPORTS: dict[str, str] = {
    name: module
    for module, names in {
        "dependence": (
            "GRID_POINTS",
            "PD_BINS",
            "PD_POINTS",
            "PD_SAMPLES",
            "dependence_ranges",
            "grid_table",
            "partial_dependence_table",
            "uniform_samples",
        ),
        "export": ("TABLE_FILES", "export_tables", "provenance_extra"),
        "importance": (
            "IMPORTANCE_COLUMNS",
            "RATIO_COLUMNS",
            "evaluator_settings",
            "fanova_seed",
            "importance_ratio_table",
            "importance_table",
        ),
        "journal": ("JournalDamaged", "JournalInUse", "JournalUse", "check_journal", "move_damaged_tail"),
        "objective": ("FAILURE_ATTR", "TrialFailed", "evaluate_batch", "evaluate_parameters", "make_objective"),
        "space": (
            "CONFIG_KEYS",
            "EVALUATORS",
            "LABELS",
            "OBJECTIVE_VERSION",
            "PARAMETERS",
            "PD_PARAMETERS",
            "default_values",
            "make_sampler",
            "n_studies",
            "physical_parameters",
            "sampler_seed",
            "search_space",
            "study_labels",
            "study_name",
            "study_slice",
        ),
        "storage": (
            "JOURNAL_FILE",
            "METRIC_NAME",
            "StorageError",
            "StorageSpec",
            "fail_running",
            "open_storage",
            "open_study",
            "optuna_quiet",
            "parse_storage",
        ),
        "workers": (
            "LOST_REASON",
            "WORKER_ATTR",
            "Budget",
            "StudiesReport",
            "budget",
            "load_studies",
            "load_trials",
            "run_studies",
            "run_study",
            "run_worker",
            "study_from_trials",
            "trials_tables",
        ),
    }.items()
    for name in names
}
_SUBMODULES = frozenset(_EXPORTS.values())

__all__ = tuple(sorted(_EXPORTS))  # in a form ruff reads (PLE0605)


def __getattr__(name: str) -> Any:
    if name in _SUBMODULES:  # ``sens.workers``: the submodule itself
        return importlib.import_module(f"{__name__}.{name}")
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    globals()[name] = value  # from now on a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__, *_SUBMODULES})
