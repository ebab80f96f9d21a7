"""What a command says when it is done, as lines of text: the sensitivity study's summary
(its studies, this run's speed, the best trial, the importances and the ranges of the
partial dependence). The command line prints them; the stages gather the numbers."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import pandas as pd

__all__ = ["sensitivity_summary_lines", "sensitivity_unexported_lines"]


def _study_lines(report: Any, n_trials: int) -> list[str]:
    lines = [f"storage: {report.storage}, {len(report.studies)} studies"]
    for one in report.studies:
        lines.append(f"study {one.study}: {one.study_name}")
        lines.append(
            f"  trials: {one.total} of {n_trials} ({one.complete} complete, {one.failed} failed, {one.running} running)"
        )
        if one.failed_running:
            lines.append(f"  failed and queued again (left running by a killed worker): trials {one.failed_running}")
        if one.retried or one.beyond:
            lines.append(
                f"  not in the tables: {one.retried} trial(s) failed because their worker was lost (each run "
                f"again), {one.beyond} started past the budget by parallel workers"
            )
    return lines


def _speed_line(report: Any, workers: int) -> str:
    return (
        f"this run: {report.evaluated} trials in {report.seconds:.2f} s = {report.trials_per_second:.1f} trials/s "
        f"with {workers} worker(s); objective {report.objective_ms:.2f} ms/trial (fixed point + Jacobian)"
    )


def sensitivity_unexported_lines(report: Any, n_trials: int, workers: int, lost: str) -> list[str]:
    """The summary of a run whose tables wait for other workers' running trials; ``lost``
    says what becomes of a killed worker's trials on this storage."""
    return [
        *_study_lines(report, n_trials),
        _speed_line(report, workers),
        (
            f"not exported: {report.running} trial(s) still running in other workers; rerun this command when "
            f"they are done (it runs no new trial) to export the tables. Trials of a killed worker: {lost}"
        ),
    ]


def sensitivity_summary_lines(
    report: Any,
    n_trials: int,
    workers: int,
    *,
    trials: pd.DataFrame,
    importances: pd.DataFrame,
    ratio: pd.DataFrame,
    ranges: pd.DataFrame,
    parameters: Sequence[str],
    evaluators: Sequence[str],
    paths: Sequence[str],
) -> list[str]:
    """The summary of a run that exported its tables: its studies and speed, the best
    trial (lowest spectral radius), each evaluator's mean importances, the gain over arm
    stiffness ratio per study, each method's range of the partial dependence, the paths."""
    lines = [*_study_lines(report, n_trials), _speed_line(report, workers)]
    done = trials[trials.state == "COMPLETE"]
    if len(done):
        best = done.iloc[done.spectral_radius.argmin()]  # the position of the lowest (NaN skipped, as idxmin)
        values = ", ".join(f"{p}={best[p]:.4g}" for p in parameters)
        lines.append(
            f"best: spectral radius {best.spectral_radius:.4f} (study {int(best.study)}, trial "
            f"{int(best.number)}) at {values}"
        )
    n_studies = importances.study.nunique()
    for name in evaluators:
        sub = importances[importances.evaluator == name].groupby("parameter", sort=False).importance.mean()
        if len(sub):
            lines.append(
                f"importance {name} (mean over {n_studies} studies): "
                + ", ".join(f"{p} {v:.3f}" for p, v in sub.sort_values(ascending=False).items())
            )
    if len(ratio):
        lines.append(
            "importance(gain) / importance(arm_stiffness) per study: "
            + "; ".join(
                f"{name} " + ", ".join(f"{r:.3g}" for r in ratio[ratio.evaluator == name].ratio)
                for name in evaluators
                if (ratio.evaluator == name).any()
            )
        )
    for method in ("uniform_average", "sweep_at_defaults", "trial_bins"):
        rows = ranges[ranges.method == method]
        if len(rows):
            lines.append(
                f"spectral radius range along each parameter ({method}): "
                + ", ".join(f"{r.parameter} {r.range:.4f}" for r in rows.itertuples())
            )
    lines.append("tables: " + ", ".join(paths))
    return lines
