"""Parameter importances of the sensitivity studies: fANOVA and PED-ANOVA, explicitly
chosen and seeded, and the paper's ratio importance(lambda) / importance(stiffness), per
study (the ``study`` column of the trials).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any, cast

import optuna
import pandas as pd

from bbstudy.config import derived_seed
from bbstudy.studies.sensitivity.space import EVALUATORS, PARAMETERS, n_studies, study_labels
from bbstudy.studies.sensitivity.storage import optuna_quiet
from bbstudy.studies.sensitivity.workers import study_from_trials

FANOVA_SETTINGS: dict[str, Any] = {"n_trees": 64, "max_depth": 64}
PED_ANOVA_SETTINGS: dict[str, Any] = {"target_quantile": 0.1, "region_quantile": 1.0, "evaluate_on_local": True}


#: the columns of :func:`importance_table`
IMPORTANCE_COLUMNS = ("study", "evaluator", "parameter", "importance", "importance_raw", "rank", "n_complete")
#: the columns of :func:`importance_ratio_table`
RATIO_COLUMNS = (
    "study",
    "evaluator",
    "importance_gain",
    "importance_arm_stiffness",
    "ratio",
    "rank_gain",
    "rank_arm_stiffness",
    "n_complete",
)


def evaluators(cfg: Mapping, study: int = 0) -> dict:
    """The two importance evaluators of study ``study``, with every setting explicit."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return {
            "fanova": optuna.importance.FanovaImportanceEvaluator(seed=fanova_seed(cfg, study), **FANOVA_SETTINGS),
            "ped_anova": optuna.importance.PedAnovaImportanceEvaluator(**PED_ANOVA_SETTINGS),
        }


def fanova_seed(cfg: Mapping, study: int = 0) -> int:
    """The random forest's seed in study ``study``: ``derived_seed(cfg, "sensitivity",
    "fanova")`` for study 0, ``derived_seed(cfg, "sensitivity", "study", s, "fanova")``
    for study ``s > 0``. (PED-ANOVA draws nothing at random: it has no seed.)"""
    return derived_seed(cfg, "sensitivity", *study_labels(study), "fanova")


def evaluator_settings(cfg: Mapping) -> dict:
    """What :func:`evaluators` uses (recorded in the provenance): fANOVA's seed per study
    (``seeds``, in study order; ``seed`` is study 0's)."""
    seeds = [fanova_seed(cfg, s) for s in range(n_studies(cfg))]
    return {
        "fanova": {"class": "FanovaImportanceEvaluator", "seed": seeds[0], "seeds": seeds, **FANOVA_SETTINGS},
        "ped_anova": {"class": "PedAnovaImportanceEvaluator", **PED_ANOVA_SETTINGS},
    }


def importance_table(trials: pd.DataFrame, cfg: Mapping) -> pd.DataFrame:
    """Parameter importances from both evaluators, side by side, per study.

    Each study's completed trials (the ``study`` column; a table without it is study 0)
    are evaluated on their own, fANOVA seeded for that study (:func:`fanova_seed`).

    Returns
    -------
    DataFrame
        ``study``, ``evaluator``, ``parameter``, ``importance`` (normalised: sums to 1 per
        study and evaluator), ``importance_raw`` (the evaluator's own scale: fANOVA's
        fraction of variance, PED-ANOVA's divergence), ``rank`` (1 = most important),
        ``n_complete``. A study with fewer than 2 completed trials has its rows with NaN
        importances and rank 0 (never left out); the table is empty when no study has
        any trial.
    """
    if "study" not in trials.columns:
        trials = trials.assign(study=0)
    # a group's key is the study's number (to pandas-stubs any scalar)
    parts = [_study_importances(int(cast(int, s)), g, cfg) for s, g in trials.groupby("study", sort=True)]
    rows = [row for part in parts for row in part]
    if not rows:
        types: list[Any] = ["int64", str, str, float, float, "int64", "int64"]
        return pd.DataFrame({c: pd.Series(dtype=t) for c, t in zip(IMPORTANCE_COLUMNS, types, strict=True)})
    return pd.DataFrame(rows, columns=list(IMPORTANCE_COLUMNS))


def _study_importances(study: int, trials: pd.DataFrame, cfg: Mapping) -> list[dict]:
    """The rows of :func:`importance_table` of one study."""
    n_complete = int((trials["state"] == "COMPLETE").sum())
    if n_complete < 2:
        nan = float("nan")
        return [
            {
                "study": study,
                "evaluator": name,
                "parameter": param,
                "importance": nan,
                "importance_raw": nan,
                "rank": 0,
                "n_complete": n_complete,
            }
            for name in EVALUATORS
            for param in PARAMETERS
        ]
    optuna_study = study_from_trials(trials, cfg)
    rows = []
    for name, evaluator in evaluators(cfg, study).items():
        with warnings.catch_warnings(), optuna_quiet():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            raw = optuna.importance.get_param_importances(
                optuna_study, evaluator=evaluator, params=list(PARAMETERS), normalize=False
            )
        total = float(sum(raw.values()))
        order = sorted(PARAMETERS, key=lambda p: (-raw[p], PARAMETERS.index(p)))
        for param in PARAMETERS:
            rows.append(
                {
                    "study": study,
                    "evaluator": name,
                    "parameter": param,
                    "importance": float(raw[param]) / total if total > 0 else float("nan"),
                    "importance_raw": float(raw[param]),
                    "rank": order.index(param) + 1,
                    "n_complete": n_complete,
                }
            )
    return rows


def importance_ratio_table(importances: pd.DataFrame) -> pd.DataFrame:
    """The paper's question as numbers: importance(lambda) / importance(stiffness).

    Returns
    -------
    DataFrame
        Per study and evaluator: ``study``, ``evaluator``, ``importance_gain``,
        ``importance_arm_stiffness``, ``ratio`` (``inf`` when the stiffness's importance
        is 0, NaN when an importance is), ``rank_gain``, ``rank_arm_stiffness``,
        ``n_complete``. A table without a ``study`` column is study 0.
    """
    if "study" not in importances.columns:
        importances = importances.assign(study=0)
    rows = []
    for study in sorted(importances.study.unique()):
        of_study = importances[importances.study == study]
        for name in EVALUATORS:
            sub = of_study[of_study.evaluator == name].set_index("parameter")
            if sub.empty:
                continue
            g, k = float(sub.loc["gain", "importance"]), float(sub.loc["arm_stiffness", "importance"])
            ratio = g / k if k > 0 else (float("inf") if g > 0 else float("nan"))
            rows.append(
                {
                    "study": int(study),
                    "evaluator": name,
                    "importance_gain": g,
                    "importance_arm_stiffness": k,
                    "ratio": ratio,
                    "rank_gain": int(sub.loc["gain", "rank"]),
                    "rank_arm_stiffness": int(sub.loc["arm_stiffness", "rank"]),
                    "n_complete": int(sub["n_complete"].iloc[0]),
                }
            )
    table = pd.DataFrame(rows, columns=list(RATIO_COLUMNS))
    return table.astype({"study": "int64"}) if table.empty else table
