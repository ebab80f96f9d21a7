"""Export of finished sensitivity studies: every table, with its provenance."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from bbstudy.config import derived_seed
from bbstudy.io.paths import OUTPUTS
from bbstudy.io.tables import write_table
from bbstudy.studies.sensitivity.dependence import (
    GRID_POINTS,
    PD_BINS,
    PD_POINTS,
    PD_SAMPLES,
    grid_table,
    partial_dependence_table,
)
from bbstudy.studies.sensitivity.importance import (
    evaluator_settings,
    fanova_seed,
    importance_ratio_table,
    importance_table,
)
from bbstudy.studies.sensitivity.space import (
    OBJECTIVE_VERSION,
    n_studies,
    sampler_seed,
    sampler_settings,
    study_name,
)
from bbstudy.studies.sensitivity.storage import StorageSpec
from bbstudy.studies.sensitivity.workers import trials_tables

#: the files an export writes into the output directory
#: (file names from :data:`bbstudy.io.paths.OUTPUTS`, key ``sensitivity_<key>``)
TABLE_FILES = {
    key: Path(OUTPUTS[f"sensitivity_{key}"]).name
    for key in ("trials", "timing", "importances", "ratio", "partial_dependence", "grid")
}


def provenance_extra(cfg: Mapping, stage: str, spec: StorageSpec | None = None, **more) -> dict:
    """Provenance entries of a sensitivity table (the storage masked): study 0's name and
    sampler, and every study's name and sampler seed (worker 0's), in study order."""
    studies = range(n_studies(cfg))
    extra = {
        "stage": stage,
        "study_name": study_name(cfg),
        "sampler": sampler_settings(cfg),
        "studies": len(studies),
        "study_names": [study_name(cfg, s) for s in studies],
        "sampler_seeds": [sampler_seed(cfg, 0, s) for s in studies],
        "objective_version": OBJECTIVE_VERSION,
    }
    if spec is not None:
        extra["storage"] = spec.describe()
    extra.update(more)
    return extra


def export_tables(
    cfg: Mapping,
    trials_list,
    out_dir,
    sym,
    *,
    spec: StorageSpec | None = None,
    extra: Mapping | None = None,
    points: int = PD_POINTS,
    samples: int = PD_SAMPLES,
    grid_points: int = GRID_POINTS,
) -> dict[str, Path]:
    """Write every table of :data:`TABLE_FILES` for finished studies into ``out_dir``.

    ``trials_list``: the trials of every study (:func:`~bbstudy.studies.sensitivity.
    workers.load_studies`), or of study 0 alone (a list). The partial dependence's trial
    bins average over the trials of every study.
    """
    out_dir = Path(out_dir)
    paths = {k: out_dir / v for k, v in TABLE_FILES.items()}
    trials, timing = trials_tables(trials_list)
    base = provenance_extra(cfg, "sensitivity", spec, **dict(extra or {}))
    seed = sampler_seed(cfg)
    write_table(trials, paths["trials"], cfg, seed=seed, extra=base)
    write_table(timing, paths["timing"], cfg, seed=seed, extra={**base, "deterministic": False})
    imp = importance_table(trials, cfg)
    ev = {**base, "evaluators": evaluator_settings(cfg)}
    write_table(imp, paths["importances"], cfg, seed=fanova_seed(cfg), extra=ev)
    write_table(importance_ratio_table(imp), paths["ratio"], cfg, seed=fanova_seed(cfg), extra=ev)
    pd_seed = derived_seed(cfg, "sensitivity", "partial_dependence")
    write_table(
        partial_dependence_table(cfg, sym, trials, points=points, samples=samples),
        paths["partial_dependence"],
        cfg,
        seed=pd_seed,
        extra={**base, "points": points, "samples": samples, "bins": PD_BINS},
    )
    write_table(grid_table(cfg, sym, grid_points), paths["grid"], cfg, extra={**base, "points": grid_points})
    return paths
