"""The Matsuoka closed loop (paper Fig. 1, 7; MODEL 8): calibration, Floquet multipliers
and logged runs. (The region itself: :mod:`bbstudy.stages.regions`; its comparison with
the simplified model's and with the multipliers: :mod:`bbstudy.stages.merges`.)"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from bbstudy.io.atomic import atomic_output
from bbstudy.io.mcap_log import write_trajectories_mcap
from bbstudy.io.progress import progress
from bbstudy.io.tables import write_table
from bbstudy.stages.common import PathLike, atomic_outputs, provenance, resolved
from bbstudy.studies.calibration import calibrate, calibrated_fragment, check_calibration, sampler_seed
from bbstudy.studies.experiments import matsuoka_runs
from bbstudy.studies.floquet import floquet_table

__all__ = [
    "matsuoka_calibration",
    "matsuoka_calibration_check",
    "matsuoka_floquet",
    "matsuoka_trajectories",
]


def matsuoka_calibration(
    stage: Mapping | None,
    config: Mapping,
    report: PathLike,
    trials: PathLike | None = None,
    values: PathLike | None = None,
    *,
    command: str | None = None,
) -> tuple[dict[str, Any], pd.DataFrame, str]:
    """Calibrate the Matsuoka loop (seeded TPE): the report table (success before and
    after), and optionally every trial and the calibrated values (YAML); all files or none.

    Returns
    -------
    best : dict
        The calibrated values.
    report : pandas.DataFrame
    values : str
        The YAML fragment written to ``values``.
    """
    cfg = resolved(config, stage)
    with progress("matsuoka calibration", "trial") as update:
        best, table, trial_table = calibrate(cfg, progress=update)
    high = None
    if cfg["matsuoka"]["calibration"]["per_stiffness"]:
        # MODEL 9 item 6: K_high gets its own search; both in the report and the trials
        with progress("matsuoka calibration at K_high", "trial") as update:
            high, high_table, high_trials = calibrate(cfg, progress=update, level="high")
        table = pd.concat([table.assign(stiffness_level="low"), high_table.assign(stiffness_level="high")])
        trial_table = pd.concat([trial_table.assign(stiffness_level="low"), high_trials.assign(stiffness_level="high")])
        table, trial_table = (t.reset_index(drop=True) for t in (table, trial_table))
    extra = provenance("matsuoka_calibration", command, calibrated=best, **({"calibrated_high": high} if high else {}))
    seed = sampler_seed(cfg)  # the sampler's (K_low's; K_high's is sampler_seed(cfg, "high"))
    text = yaml.safe_dump(calibrated_fragment(best, cfg, high), sort_keys=True)
    with atomic_output(report) as report_tmp, atomic_outputs(trials, values) as (trials_tmp, values_tmp):  # all or none
        write_table(table, report_tmp, cfg, seed=seed, extra=extra)
        if trials_tmp is not None:
            write_table(trial_table, trials_tmp, cfg, seed=seed, extra=extra)
        if values_tmp is not None:
            Path(values_tmp).write_text(text)
    return best, table, text


def matsuoka_calibration_check(
    stage: Mapping | None, config: Mapping, check: PathLike | None = None, *, command: str | None = None
) -> pd.DataFrame:
    """The configured Matsuoka values checked without a search (one pass over the
    calibration's training and validation starts, beside the prototype's), and whether
    they were calibrated for this physics; the table, written to ``check`` if given."""
    cfg = resolved(config, stage)
    table = check_calibration(cfg)
    if check is not None:
        write_table(table, check, cfg, extra=provenance("matsuoka_calibration_check", command))
    return table


def matsuoka_floquet(
    stage: Mapping | None,
    config: Mapping,
    summary: PathLike | None = None,
    eigen: PathLike | None = None,
    *,
    command: str | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Floquet multipliers at K_low and K_high beside the simplified map's eigenvalues.

    Both tables are optional (the CLI may only print them); both files or neither.
    Returns the summary and the multipliers tables.
    """
    cfg = resolved(config, stage)
    with progress("matsuoka floquet", "orbit") as update:
        summary_table, eigen_table = floquet_table(cfg, progress=update)
    extra = provenance("matsuoka_floquet", command)
    with atomic_outputs(summary, eigen) as (summary_tmp, eigen_tmp):
        if summary_tmp is not None:
            write_table(summary_table, summary_tmp, cfg, extra=extra)
        if eigen_tmp is not None:
            write_table(eigen_table, eigen_tmp, cfg, extra=extra)
    return summary_table, eigen_table


def matsuoka_trajectories(stage: Mapping, config: Mapping, bounces: PathLike, mcap: PathLike) -> None:
    """Reference (DOP853) runs of the Matsuoka loop at K_low and K_high with a CPG channel."""
    cfg = resolved(config, stage)
    table, trajectories = matsuoka_runs(cfg, log=True)
    write_table(table, bounces, cfg, extra=provenance("matsuoka_trajectories"))
    write_trajectories_mcap(mcap, trajectories, cfg, extra=provenance("matsuoka_trajectories"))
