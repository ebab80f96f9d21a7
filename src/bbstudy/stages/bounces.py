"""Bounce sequences: Fig. 3 (map against the continuous simulator) and ``bbstudy simulate``."""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from typing import Any

import pandas as pd

from bbstudy.io.atomic import atomic_output
from bbstudy.io.mcap_log import write_trajectories_mcap
from bbstudy.io.tables import write_table
from bbstudy.model.registry import engines_of
from bbstudy.stages.common import PathLike, atomic_outputs, provenance, resolved
from bbstudy.studies import experiments

__all__ = ["fig3_data", "simulate"]


def fig3_data(stage: Mapping, config: Mapping, bounces: PathLike, differences: PathLike, mcap: PathLike) -> None:
    """Fig. 3 data: map against continuous simulator, tables and MCAP log."""
    cfg = resolved(config, stage)
    bounce_table, difference_table, trajectories = experiments.fig3_tables(cfg, log=True)
    extra = provenance("fig3_data")
    write_table(bounce_table, bounces, cfg, extra=extra)
    write_table(difference_table, differences, cfg, extra=extra)
    write_trajectories_mcap(mcap, trajectories, cfg, extra=extra)


def simulate(
    config: Mapping,
    table: PathLike,
    mcap: PathLike | None = None,
    *,
    model: str,
    engine: str,
    bounces: int,
    starts: Sequence | None = None,
    command: str | None = None,
) -> pd.DataFrame:
    """Bounce sequences of one racket model and engine (``bbstudy simulate``).

    Parameters
    ----------
    config : mapping
        The validated config (``simulation.contact_end`` is the contact end).
    table, mcap : path-like
        The bounce table and, optionally, the MCAP log of the trajectories: both files or
        neither.
    model : {'sinus', 'matsuoka'}
        :data:`bbstudy.model.registry.MODELS`; ``engine`` one of that model's engines.
    bounces : int
    starts : sequence, optional
        sinus: ``{"amplitude", "phase", "ball_velocity"}`` each (default ``fig3.starts``);
        matsuoka: ``(x_b0, v_b0)`` releases (default the nominal ``matsuoka.start``), run at
        K_low and K_high.
    command : str, optional
        The CLI command, for the provenance.

    Returns
    -------
    table : pandas.DataFrame
    """
    if engine not in engines_of(model):
        raise ValueError(f"engine {engine!r} is not one of {engines_of(model)} (model {model!r})")
    contact_end = config["simulation"]["contact_end"]
    log = mcap is not None
    run: dict[str, Any]  # the starts or releases, for the provenance
    if model == "sinus":
        starts = copy.deepcopy(list(config["fig3"]["starts"])) if starts is None else list(starts)
        result = experiments.simulate(
            config, model=model, engine=engine, bounces=bounces, starts=starts, contact_end=contact_end, log=log
        )
        bounce_table, trajectories = result.table, result.trajectories
        run = {"starts": starts}
    else:
        releases = None if starts is None else [tuple(s) for s in starts]
        bounce_table, trajectories = experiments.matsuoka_runs(
            config, bounces=bounces, releases=releases, log=log, engine=engine
        )
        run = {"releases": releases}
    extra = provenance("simulate", command, model=model, engine=engine, bounces=bounces, **run, contact_end=contact_end)
    with atomic_output(table) as table_tmp, atomic_outputs(mcap) as (mcap_tmp,):  # both files or neither
        write_table(bounce_table, table_tmp, config, seed=None, extra=extra)
        if mcap_tmp is not None:
            write_trajectories_mcap(mcap_tmp, trajectories, config, seed=None, extra=extra)
    return bounce_table
