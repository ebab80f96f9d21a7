"""Optuna sensitivity study (paper IV.A.2): which parameters move the largest eigenvalue.

The paper says the gain ``lambda`` matters "far more" for the stability of the
simplified model than the arm stiffness, checked with Optuna; this package repeats the
check. Submodules: :mod:`.space` (search space, study name, sampler), :mod:`.objective`
(spectral radius at the fixed point, eqs. 13-14), :mod:`.storage` (journal file or
PostgreSQL with heartbeats, the study), :mod:`.journal` (the journal file checked,
repaired, and which processes hold it), :mod:`.workers` (trial budget, workers, tables),
:mod:`.importance` (fANOVA, PED-ANOVA), :mod:`.dependence` (partial dependence, grid),
:mod:`.export`.

Design notes: ``docs/design.md``, section ``bbstudy.studies.sensitivity``.
"""

from bbstudy.studies.sensitivity.dependence import (
    GRID_POINTS,
    PD_BINS,
    PD_PARAMETERS,
    PD_POINTS,
    PD_SAMPLES,
    dependence_ranges,
    grid_table,
    partial_dependence_table,
    uniform_samples,
)
from bbstudy.studies.sensitivity.export import TABLE_FILES, export_tables, provenance_extra
from bbstudy.studies.sensitivity.importance import (
    EVALUATORS,
    evaluator_settings,
    fanova_seed,
    importance_ratio_table,
    importance_table,
)
from bbstudy.studies.sensitivity.journal import (
    JournalDamaged,
    JournalInUse,
    JournalUse,
    check_journal,
    move_damaged_tail,
)
from bbstudy.studies.sensitivity.objective import (
    FAILURE_ATTR,
    TrialFailed,
    evaluate_batch,
    evaluate_parameters,
    make_objective,
)
from bbstudy.studies.sensitivity.space import (
    CONFIG_KEYS,
    LABELS,
    OBJECTIVE_VERSION,
    PARAMETERS,
    default_values,
    make_sampler,
    physical_parameters,
    sampler_seed,
    search_space,
    study_name,
    study_slice,
)
from bbstudy.studies.sensitivity.storage import (
    JOURNAL_FILE,
    METRIC_NAME,
    StorageError,
    StorageSpec,
    fail_running,
    open_storage,
    open_study,
    optuna_quiet,
    parse_storage,
)
from bbstudy.studies.sensitivity.workers import (
    LOST_REASON,
    WORKER_ATTR,
    Budget,
    budget,
    load_trials,
    run_study,
    run_worker,
    study_from_trials,
    trials_tables,
)

__all__ = [
    "CONFIG_KEYS",
    "EVALUATORS",
    "FAILURE_ATTR",
    "GRID_POINTS",
    "JOURNAL_FILE",
    "LABELS",
    "LOST_REASON",
    "METRIC_NAME",
    "OBJECTIVE_VERSION",
    "PARAMETERS",
    "PD_BINS",
    "PD_PARAMETERS",
    "PD_POINTS",
    "PD_SAMPLES",
    "TABLE_FILES",
    "WORKER_ATTR",
    "Budget",
    "JournalDamaged",
    "JournalInUse",
    "JournalUse",
    "StorageError",
    "StorageSpec",
    "TrialFailed",
    "budget",
    "check_journal",
    "default_values",
    "dependence_ranges",
    "evaluate_batch",
    "evaluate_parameters",
    "evaluator_settings",
    "export_tables",
    "fail_running",
    "fanova_seed",
    "grid_table",
    "importance_ratio_table",
    "importance_table",
    "load_trials",
    "make_objective",
    "make_sampler",
    "move_damaged_tail",
    "open_storage",
    "open_study",
    "optuna_quiet",
    "parse_storage",
    "partial_dependence_table",
    "physical_parameters",
    "provenance_extra",
    "run_study",
    "run_worker",
    "sampler_seed",
    "search_space",
    "study_from_trials",
    "study_name",
    "study_slice",
    "trials_tables",
    "uniform_samples",
]
