"""Parameter importances of the sensitivity study: fANOVA and PED-ANOVA, explicitly
chosen and seeded, and the paper's ratio importance(lambda) / importance(stiffness).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping

import optuna
import pandas as pd

from bbstudy.config import derived_seed
from bbstudy.studies.sensitivity.space import EVALUATORS, PARAMETERS
from bbstudy.studies.sensitivity.storage import optuna_quiet
from bbstudy.studies.sensitivity.workers import study_from_trials

FANOVA_SETTINGS = {"n_trees": 64, "max_depth": 64}
PED_ANOVA_SETTINGS = {"target_quantile": 0.1, "region_quantile": 1.0, "evaluate_on_local": True}


def evaluators(cfg: Mapping) -> dict:
    """The two importance evaluators, with every setting explicit."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return {
            "fanova": optuna.importance.FanovaImportanceEvaluator(seed=fanova_seed(cfg), **FANOVA_SETTINGS),
            "ped_anova": optuna.importance.PedAnovaImportanceEvaluator(**PED_ANOVA_SETTINGS),
        }


def fanova_seed(cfg: Mapping) -> int:
    """``derived_seed(cfg, "sensitivity", "fanova")``: the random forest's seed."""
    return derived_seed(cfg, "sensitivity", "fanova")


def evaluator_settings(cfg: Mapping) -> dict:
    """What :func:`evaluators` uses (recorded in the provenance)."""
    return {
        "fanova": {"class": "FanovaImportanceEvaluator", "seed": fanova_seed(cfg), **FANOVA_SETTINGS},
        "ped_anova": {"class": "PedAnovaImportanceEvaluator", **PED_ANOVA_SETTINGS},
    }


def importance_table(trials: pd.DataFrame, cfg: Mapping) -> pd.DataFrame:
    """Parameter importances from both evaluators, side by side.

    Returns
    -------
    DataFrame
        ``evaluator``, ``parameter``, ``importance`` (normalised: sums to 1 per
        evaluator), ``importance_raw`` (the evaluator's own scale: fANOVA's fraction of
        variance, PED-ANOVA's divergence), ``rank`` (1 = most important),
        ``n_complete``. Empty when fewer than 2 trials completed.
    """
    columns = ["evaluator", "parameter", "importance", "importance_raw", "rank", "n_complete"]
    n_complete = int((trials["state"] == "COMPLETE").sum())
    if n_complete < 2:
        return pd.DataFrame(
            {c: pd.Series(dtype=t) for c, t in zip(columns, [str, str, float, float, "int64", "int64"], strict=True)}
        )
    study = study_from_trials(trials, cfg)
    rows = []
    for name, evaluator in evaluators(cfg).items():
        with warnings.catch_warnings(), optuna_quiet():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            raw = optuna.importance.get_param_importances(
                study, evaluator=evaluator, params=list(PARAMETERS), normalize=False
            )
        total = float(sum(raw.values()))
        order = sorted(PARAMETERS, key=lambda p: (-raw[p], PARAMETERS.index(p)))
        for param in PARAMETERS:
            rows.append(
                {
                    "evaluator": name,
                    "parameter": param,
                    "importance": float(raw[param]) / total if total > 0 else float("nan"),
                    "importance_raw": float(raw[param]),
                    "rank": order.index(param) + 1,
                    "n_complete": n_complete,
                }
            )
    return pd.DataFrame(rows, columns=columns)


def importance_ratio_table(importances: pd.DataFrame) -> pd.DataFrame:
    """The paper's question as numbers: importance(lambda) / importance(stiffness).

    Returns
    -------
    DataFrame
        Per evaluator: ``importance_gain``, ``importance_arm_stiffness``, ``ratio``
        (``inf`` when the stiffness's importance is 0), ``rank_gain``,
        ``rank_arm_stiffness``, ``n_complete``.
    """
    rows = []
    for name in EVALUATORS:
        sub = importances[importances.evaluator == name].set_index("parameter")
        if sub.empty:
            continue
        g, k = float(sub.loc["gain", "importance"]), float(sub.loc["arm_stiffness", "importance"])
        ratio = g / k if k > 0 else (float("inf") if g > 0 else float("nan"))
        rows.append(
            {
                "evaluator": name,
                "importance_gain": g,
                "importance_arm_stiffness": k,
                "ratio": ratio,
                "rank_gain": int(sub.loc["gain", "rank"]),
                "rank_arm_stiffness": int(sub.loc["arm_stiffness", "rank"]),
                "n_complete": int(sub["n_complete"].iloc[0]),
            }
        )
    return pd.DataFrame(
        rows,
        columns=[
            "evaluator",
            "importance_gain",
            "importance_arm_stiffness",
            "ratio",
            "rank_gain",
            "rank_arm_stiffness",
            "n_complete",
        ],
    )
