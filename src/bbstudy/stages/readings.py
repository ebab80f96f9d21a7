"""The readings stage: per reading, the claim tables it changes and its claims;
then the matrix of verdicts and its findings.

Design notes: ``docs/design.md``, section ``bbstudy.config.stages, bbstudy.stages.readings,
bbstudy.claims.readings``.
"""

from __future__ import annotations

import copy
import json
import shutil
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import pandas as pd
import yaml

from bbstudy.claims.readings import reading_claims_table, readings_findings
from bbstudy.claims.readings import readings_matrix as matrix_table
from bbstudy.claims.specs import SOURCE_TABLES
from bbstudy.config import merge_config
from bbstudy.config.calibration import calibration_current
from bbstudy.config.readings import apply_reading, reading_overrides
from bbstudy.config.stages import READING_TABLES, recomputed_tables
from bbstudy.io.atomic import atomic_output
from bbstudy.io.paths import OUTPUTS
from bbstudy.io.tables import read_table, write_table
from bbstudy.stages.common import PathLike, provenance, resolved
from bbstudy.studies.grids import linear_grid

__all__ = ["RECOMPUTED_FILE", "reading_claims", "reading_tables", "readings_matrix"]

#: in a reading's tables folder: which tables it computed, under which overrides
RECOMPUTED_FILE = "recomputed.json"


def within_grid(cfg: Mapping) -> dict:
    """``cfg`` without the regions' extension above their height grids: the claims judge
    the highest heights within the grid (``highest_in_grid``), the extension is a
    diagnostic of the main run's (its figure and its claims table), not a reading's."""
    out = copy.deepcopy(dict(cfg))
    for section in (out["stability_region"], out["matsuoka"]["stability_region"]):
        # a ceiling at the grid's top: no extension (and a config that stays valid)
        section["extension"]["ceiling"] = float(linear_grid(section["target_height"]).max())
    return out


def calibrated_for_itself(cfg: Mapping, path: Callable[..., Path]) -> tuple[dict, bool]:
    """``cfg`` with the Matsuoka loop calibrated for its own physics: the configured
    values where they were calibrated for it (:func:`bbstudy.config.calibration.
    calibration_current`), else the calibration search's (the main DAG's search, its
    report and values written into the reading's folder). Returns the config and whether
    the search ran."""
    if calibration_current(cfg):
        return dict(cfg), False
    from bbstudy.stages.matsuoka import matsuoka_calibration  # a reading job loads what it runs

    report, values = path("matsuoka_calibration_report"), path("matsuoka_calibrated_values")
    _, _, text = matsuoka_calibration(None, cfg, report, values=values)
    return merge_config(cfg, yaml.safe_load(text)), True


def _producers(cfg: Mapping, folder: Path, pointer: PathLike, info: dict) -> dict[str, Callable[[], None]]:
    """Table name -> how the reading computes it into ``folder``: the main run's stages,
    called with the reading's config (so the same code makes the same bytes); ``info``
    collects what the reading's record (:data:`RECOMPUTED_FILE`) says of them."""
    # imported here: a reading job loads only the studies it runs
    from bbstudy.stages import (
        boundary_curves,
        eigen_sweep,
        fig3_data,
        perturbation_study,
        phase_plane,
        region_highest,
        sensitivity_importances,
        sensitivity_study,
    )

    def path(name: str, **wildcards) -> Path:
        out = folder / OUTPUTS[name].format(**wildcards)
        out.parent.mkdir(parents=True, exist_ok=True)
        return out

    def matsuoka_highest():
        loop, searched = calibrated_for_itself(cfg, path)
        info["matsuoka_calibration"] = "searched for this reading's physics" if searched else "the configured values"
        region_highest(within_grid(loop), path("matsuoka_highest"), model="matsuoka", first_success=True)

    def sensitivity():
        trials = path("sensitivity_trials")
        sensitivity_study(None, cfg, pointer, journal=path("sensitivity_journal"), trials=trials)
        sensitivity_importances(
            None, cfg, trials, importances=path("sensitivity_importances"), ratio=path("sensitivity_ratio")
        )

    return {
        "fig3_differences": lambda: fig3_data(
            None,
            cfg,
            bounces=path("fig3_bounces"),
            differences=path("fig3_differences"),
            mcap=path("fig3_trajectories"),
        ),
        "phase_plane_fixed_points": lambda: phase_plane(
            None, cfg, trajectories=path("phase_plane_trajectories"), fixed_points=path("phase_plane_fixed_points")
        ),
        "eigen_sweep": lambda: eigen_sweep(None, cfg, pointer, sweep=path("eigen_sweep")),
        "sensitivity_importances": sensitivity,
        "limit_cases": lambda: perturbation_study(None, cfg, cases=path("limit_cases")),
        "boundary_curves": lambda: boundary_curves(None, cfg, pointer, curves=path("boundary_curves")),
        # A reading's claims read the regions' highest heights within the grid alone. The
        # Matsuoka loop's cells run their starts only until the first success (the merged
        # shards' table, in half the time: benchmarks/first_success.py); on the compiled
        # map the rounds of that search cost what the runs they save do, so Fig. 8's runs
        # every start.
        "stability_highest": lambda: region_highest(
            within_grid(cfg), path("stability_highest"), model="sinus", first_success=False
        ),
        "matsuoka_highest": matsuoka_highest,
    }


def _reading(stage: Mapping | None, config: Mapping, reading: str) -> tuple[Mapping, Mapping, tuple[str, ...]]:
    # both resolved: a computed cap is a number in every table the reading writes
    main = resolved(config, stage)
    cfg = resolved(apply_reading(main, reading), None)
    return main, cfg, recomputed_tables(main, cfg)


def reading_tables(
    stage: Mapping | None,
    config: Mapping,
    reading: str,
    pointer: PathLike,
    tables: PathLike,
    generated: PathLike | None = None,
) -> None:
    """The claim tables the reading ``reading`` changes (:func:`bbstudy.config.stages.
    recomputed_tables`), computed under it into the folder ``tables`` (the paths of
    :data:`bbstudy.io.paths.OUTPUTS`), with :data:`RECOMPUTED_FILE` last; all or none: a
    failure removes the folder, and :func:`reading_claims` refuses one without that file.

    Parameters
    ----------
    stage : dict
        The config slice the reading depends on (:func:`bbstudy.config.stages.reading_dependencies`).
    reading : str
        A name of the config's ``readings``.
    pointer : path-like
        The symbolic Jacobian's pointer file.
    tables : path-like
        The output folder.
    generated : path-like, optional
        The nearest model's readings file, for a generated reading (``nearest_<target>``);
        the DAG's input only: its overrides come in ``stage``, as a configured reading's.
    """
    main, cfg, todo = _reading(stage, config, reading)
    # computed in place (a table's provenance names the files beside it, such as the
    # Optuna journal, by their final paths); RECOMPUTED_FILE, written last, marks the
    # folder complete, and a failure removes the folder
    target = Path(tables)
    shutil.rmtree(target, ignore_errors=True)
    target.mkdir(parents=True)
    try:
        notes: dict = {}
        producers = _producers(cfg, target, pointer, notes)
        for name in todo:
            producers[name]()
        info = {
            "reading": reading,
            "overrides": reading_overrides(main, reading),
            "recomputed": list(todo),
            "reused": [t for t in READING_TABLES if t not in todo],
            **notes,
        }
        with atomic_output(target / RECOMPUTED_FILE) as tmp:
            Path(tmp).write_text(json.dumps(info, indent=2) + "\n")
    except BaseException:
        shutil.rmtree(target, ignore_errors=True)
        raise


def reading_claims(
    stage: Mapping | None,
    config: Mapping,
    reading: str,
    tables: PathLike,
    claims: PathLike,
    generated: PathLike | None = None,
    **main: PathLike,
) -> pd.DataFrame:
    """Every claim under the reading ``reading``: on the tables it computed (the folder
    ``tables`` of :func:`reading_tables`) and the main run's for the others (``main``,
    by name; a table neither has makes its checks ``not_testable``). Writes ``claims``
    (:func:`bbstudy.claims.readings.reading_claims_table`) and returns it. ``generated``:
    as for :func:`reading_tables`."""
    _, cfg, todo = _reading(stage, config, reading)
    marker = Path(tables) / RECOMPUTED_FILE
    if not marker.is_file():
        raise RuntimeError(f"reading {reading}: {tables} is incomplete (no {RECOMPUTED_FILE}): rerun it")
    written = json.loads(marker.read_text())["recomputed"]
    if list(todo) != written:
        raise RuntimeError(f"reading {reading}: {tables} holds {written}, the config asks for {list(todo)}: rerun it")
    frames = {}
    for name in SOURCE_TABLES:
        if name in todo:
            frames[name] = read_table(Path(tables) / OUTPUTS[name])[0]
        elif name in main:
            frames[name] = read_table(main[name])[0]
    table = reading_claims_table(frames, cfg, reading, todo)
    extra = provenance("reading_claims", reading=reading)
    write_table(table, claims, cfg, extra=extra)
    return table


def readings_matrix(
    stage: Mapping | None,
    config: Mapping,
    claims: Sequence[PathLike],
    matrix: PathLike,
    findings: PathLike,
    generated_claims: Sequence[PathLike] = (),
    generated: Sequence[PathLike] = (),
) -> pd.DataFrame:
    """The matrix of every reading's claims (``claims``, one table per reading in the
    order of ``readings_stage.include``, then ``generated_claims``, the nearest model's
    generated readings') and its findings as Markdown (``findings``). ``generated``: the
    nearest model's readings file, the DAG's input only (their overrides come in
    ``stage``)."""
    cfg = resolved(config, stage)
    out = matrix_table([read_table(path)[0] for path in [*claims, *generated_claims]], cfg["readings"])
    # the run's config: the generated readings are the nearest model's output, not config
    main = resolved(config, {k: v for k, v in (stage or {}).items() if k != "readings"})
    generated_readings = {k: v for k, v in cfg["readings"].items() if k not in main["readings"]}
    write_table(out, matrix, main, extra=provenance("readings_matrix", generated_readings=generated_readings))
    with atomic_output(findings) as tmp:
        Path(tmp).write_text(readings_findings(out, cfg["claims"]))
    return out
