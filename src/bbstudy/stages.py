"""Pipeline stages: the I/O edge between Snakemake (or the CLI) and the physics.

Each stage reads its inputs, calls the pure functions of the package and writes
Parquet / MCAP / figures with provenance. The Snakemake scripts in
``workflow/scripts/`` are one-line calls of these.

``stage_cfg`` is the part of the config the stage depends on (what the rule passes as
``params``, so that a what-if change reruns exactly the dependent stages); ``full_cfg`` is
the whole resolved config, recorded in the provenance.
"""

from __future__ import annotations

from bbstudy.config import merge_config, validate_config
from bbstudy.io.mcap_log import write_trajectories_mcap
from bbstudy.io.tables import read_table, write_table
from bbstudy.studies import montecarlo


def resolved(full_cfg, stage_cfg):
    """The config a stage computes with: the full config with the stage's values on top."""
    return validate_config(merge_config(full_cfg, stage_cfg))


def fig3_data(stage_cfg, full_cfg, out_bounces, out_differences, out_mcap):
    """Fig. 3 data: map against continuous simulator, tables and MCAP log."""
    from bbstudy.studies.experiments import fig3_tables

    cfg = resolved(full_cfg, stage_cfg)
    bounces, differences, trajectories = fig3_tables(cfg, log=True)
    write_table(bounces, out_bounces, cfg, extra={"stage": "fig3_data"})
    write_table(differences, out_differences, cfg, extra={"stage": "fig3_data"})
    write_trajectories_mcap(out_mcap, trajectories, cfg, extra={"stage": "fig3_data"})


def fig3_figure(bounces_path, out_png, out_pdf):
    """Fig. 3 figure from its cached table."""
    from bbstudy.report.figures import save_figure
    from bbstudy.report.figures.fig3 import draw_fig3

    bounces, prov = read_table(bounces_path)
    fig = draw_fig3(bounces, contact_end=prov["bbstudy.config"]["simulation"]["contact_end"])
    save_figure(fig, [out_png, out_pdf])


def symbolic_jacobian(cache_dir, out_pointer):
    """Generate (or verify and reuse) the symbolic map and Jacobian; write a pointer.

    The pointer (JSON) names the artifact's directory, structure hash and generation
    time; it depends on no config value, so what-if runs reuse it.
    """
    import json

    from bbstudy.io.atomic import atomic_output
    from bbstudy.analysis.symbolic import generate

    sym = generate(cache_dir)
    info = {"path": str(sym.path), "structure_hash": sym.structure_hash,
            "generation_seconds": sym.generation_seconds, "regenerated": sym.regenerated}
    with atomic_output(out_pointer) as tmp:
        tmp.write_text(json.dumps(info, indent=2, sort_keys=True) + "\n")
    return info


def load_symbolic(pointer_path):
    """The symbolic map named by a pointer file (verified, regenerated if invalid)."""
    import json
    from pathlib import Path

    from bbstudy.analysis.symbolic import generate

    info = json.loads(Path(pointer_path).read_text())
    return generate(Path(info["path"]).parent)


def eigen_sweep(stage_cfg, full_cfg, pointer_path, out_sweep, out_attribution):
    """Fixed points and eigen-analysis on the eigen_sweep grid (Fig. 5 data)."""
    from bbstudy.studies.sweeps import eigen_attribution_table, eigen_sweep_table

    cfg = resolved(full_cfg, stage_cfg)
    sym = load_symbolic(pointer_path)
    table = eigen_sweep_table(cfg, jacobian=sym.jacobian)
    extra = {"stage": "eigen_sweep", "jacobian": "symbolic", "symbolic_structure_hash": sym.structure_hash}
    write_table(table, out_sweep, cfg, extra=extra)
    write_table(eigen_attribution_table(table), out_attribution, cfg, extra=extra)


def phase_plane(stage_cfg, full_cfg, out_trajectories, out_fixed_points):
    """Fig. 4 data: map trajectories and fixed points at K_low and K_high."""
    from bbstudy.studies.sweeps import phase_plane_tables

    cfg = resolved(full_cfg, stage_cfg)
    traj, fixed = phase_plane_tables(cfg)
    write_table(traj, out_trajectories, cfg, extra={"stage": "phase_plane"})
    write_table(fixed, out_fixed_points, cfg, extra={"stage": "phase_plane"})


def fig4_figure(trajectories_path, fixed_points_path, out_png, out_pdf):
    """Fig. 4 figure from its cached tables."""
    from bbstudy.report.figures import save_figure
    from bbstudy.report.figures.fig4 import draw_fig4

    save_figure(draw_fig4(read_table(trajectories_path)[0], read_table(fixed_points_path)[0]), [out_png, out_pdf])


def fig5_figure(sweep_path, out_png, out_pdf):
    """Fig. 5 figure from the cached eigen sweep."""
    from bbstudy.report.figures import save_figure
    from bbstudy.report.figures.fig5 import draw_fig5

    save_figure(draw_fig5(read_table(sweep_path)[0]), [out_png, out_pdf])


def _progress_logger(label):
    import logging
    import sys

    log = logging.getLogger("bbstudy.progress")

    def progress(done, total):
        msg = f"{label}: {done}/{total}"
        log.info(msg)
        print(msg, file=sys.stderr, flush=True)

    return progress


# The two racket models' Monte Carlo stability regions (Fig. 8 and Fig. 7): the config
# section of the grid, the sweep function and the stage name in the provenance.
REGION_MODELS = {
    "sinus": (("stability_region",), montecarlo.stability_region, "stability_region"),
    "matsuoka": (("matsuoka", "stability_region"), montecarlo.matsuoka_stability_region, "matsuoka_stability"),
}


def _region_model(model):
    return REGION_MODELS[model]


def shard_masses(cfg, shard, shards, model="sinus"):
    """The ball masses of shard ``shard`` of ``shards`` (round robin over the grid)."""
    from bbstudy.studies.grids import linear_grid

    section, _, _ = _region_model(model)
    grid = cfg
    for key in section:
        grid = grid[key]
    return linear_grid(grid["ball_mass"])[shard::shards]


def stability_region_shard(stage_cfg, full_cfg, shard, shards, out_region, model="sinus"):
    """One shard of a Monte Carlo stability-region sweep (a subset of ball masses).

    ``model`` is ``sinus`` (Fig. 8, :func:`bbstudy.studies.montecarlo.stability_region`) or
    ``matsuoka`` (Fig. 7, :func:`bbstudy.studies.montecarlo.matsuoka_stability_region`)."""
    _, sweep, stage = _region_model(model)
    cfg = resolved(full_cfg, stage_cfg)
    masses = shard_masses(cfg, int(shard), int(shards), model)
    region, _ = sweep(cfg, masses, progress=_progress_logger(f"{stage} shard {shard}"))
    # the root seed; each ball mass's starts derive from it and the mass (shard-independent)
    write_table(region, out_region, cfg, seed=cfg["seed"], extra={"stage": stage, "shard": f"{shard}/{shards}"})


def stability_region_merge(stage_cfg, full_cfg, shard_paths, out_region, out_highest, model="sinus"):
    """Merge the shards; the result does not depend on the number of shards."""
    import pandas as pd

    from bbstudy.studies.montecarlo import highest_heights

    _, _, stage = _region_model(model)
    cfg = resolved(full_cfg, stage_cfg)
    region = pd.concat([read_table(p)[0] for p in shard_paths], ignore_index=True)
    region = region.sort_values(["ball_mass", "stiffness_level", "target_height"], kind="stable").reset_index(drop=True)
    write_table(region, out_region, cfg, seed=cfg["seed"], extra={"stage": stage})
    write_table(highest_heights(region), out_highest, cfg, seed=cfg["seed"], extra={"stage": stage})


def theory_vs_simulation(stage_cfg, full_cfg, pointer_path, region_path, out_table, out_summary):
    """Fixed-point spectral radius next to the Monte Carlo verdict on the same grid."""
    from bbstudy.studies.montecarlo import theory_against_simulation, theory_grid

    cfg = resolved(full_cfg, stage_cfg)
    sym = load_symbolic(pointer_path)
    table = theory_against_simulation(cfg, read_table(region_path)[0], theory_grid(cfg, sym.jacobian))
    summary = table.groupby(["stiffness_level", "agreement"], as_index=False).size().rename(columns={"size": "points"})
    write_table(table, out_table, cfg, extra={"stage": "theory_vs_simulation"})
    write_table(summary, out_summary, cfg, extra={"stage": "theory_vs_simulation"})


def perturbation_study(stage_cfg, full_cfg, out_cases, out_runs):
    """Fig. 6 data: the limit-case search and the runs of the representative case."""
    import pandas as pd

    from bbstudy.studies.perturbation import limit_cases, perturbed_runs

    cfg = resolved(full_cfg, stage_cfg)
    cases = limit_cases(cfg)
    found = cases[cases.case == "high_returns_low_diverges"]
    # representative: the paper's case with the largest margin, else the closest point
    pick = (found if len(found) else cases).sort_values(["closeness", "gain", "target_height", "ball_mass"],
                                                        ascending=[False, True, True, True], kind="stable").iloc[0]
    runs = perturbed_runs(cfg, pick.gain, pick.target_height, pick.ball_mass)
    for key in ("gain", "target_height", "ball_mass", "case"):
        runs[key] = pick[key]
    runs["is_limit_case"] = bool(len(found))
    runs["limit_cases_in_grid"] = int(len(found))
    extra = {"stage": "perturbation", "limit_cases": int(len(found)), "grid_points": int(len(cases))}
    write_table(cases, out_cases, cfg, extra=extra)
    write_table(pd.DataFrame(runs), out_runs, cfg, extra=extra)


def fig6_figure(runs_path, out_png, out_pdf):
    """Fig. 6 figure from the cached representative runs."""
    from bbstudy.report.figures import save_figure
    from bbstudy.report.figures.fig6 import draw_fig6

    runs, prov = read_table(runs_path)
    cfg = prov["bbstudy.config"]
    case = runs.iloc[0][["gain", "target_height", "ball_mass", "case", "is_limit_case"]].to_dict()
    fig = draw_fig6(runs, case, cfg["success"]["tolerance"], cfg["perturbation"]["impact"])
    save_figure(fig, [out_png, out_pdf])


def fig8_figure(highest_path, out_png, out_pdf):
    """Fig. 8 figure from the merged stability region."""
    from bbstudy.report.figures import save_figure
    from bbstudy.report.figures.fig8 import draw_stability_region

    fig = draw_stability_region(read_table(highest_path)[0],
                                "Fig. 8: stability region of the simplified (sinusoidal) model")
    save_figure(fig, [out_png, out_pdf])


def claims(stage_cfg, full_cfg, table_paths, pointer_path, out_table, out_markdown):
    """The claims stage: every claim's verdict from the run's tables (issue 8).

    Parameters
    ----------
    table_paths : mapping
        Table name (:data:`bbstudy.claims.verdicts.TABLE_PATHS`) to path, for the tables this run has.
    """
    from bbstudy.claims.verdicts import claims_markdown
    from bbstudy.claims.evaluate import evaluate_claims
    from bbstudy.config import config_hash
    from bbstudy.io.atomic import atomic_output
    from bbstudy.io.provenance import git_info

    cfg = resolved(full_cfg, stage_cfg)
    tables = {name: read_table(path)[0] for name, path in table_paths.items()}
    sym = load_symbolic(pointer_path) if pointer_path else None
    table = evaluate_claims(tables, cfg, jacobian=None if sym is None else sym.jacobian,
                            cache_dir=_symbolic_cache_dir(pointer_path) if pointer_path else None)
    write_table(table, out_table, cfg, extra={"stage": "claims"})
    text = claims_markdown(table, cfg["run"], config_hash(full_cfg), git_info()[0])
    with atomic_output(out_markdown) as tmp:
        tmp.write_text(text)
    return table, text


# ------------------------------------------------------------------ sensitivity study


def _symbolic_cache_dir(pointer_path):
    """The cache root of the symbolic artifact a pointer file names."""
    import json
    from pathlib import Path

    return Path(json.loads(Path(pointer_path).read_text())["path"]).parent


def sensitivity_study(stage_cfg, full_cfg, pointer_path, out_journal, out_trials):
    """The Optuna study (one worker, seeded TPE: reproducible), its journal and trials.

    ``out_trials`` holds the values, the same bytes on every rerun; the start and end
    time of each trial, which no rerun reproduces, stay in the journal only (the CLI
    also exports them, to ``trials_timing.parquet``).
    """
    import logging

    from bbstudy.studies import sensitivity as sens

    cfg = resolved(full_cfg, stage_cfg)
    n_trials = int(cfg["sensitivity"]["trials"])
    spec = sens.StorageSpec("journal", str(out_journal))
    logger = logging.getLogger("bbstudy.studies.sensitivity")
    report = sens.run_study(cfg, spec, n_trials, cache_dir=_symbolic_cache_dir(pointer_path), progress=logger.info)
    if not report.finished:
        raise RuntimeError(f"sensitivity study {report.study_name}: {report.total} of {n_trials} trials, "
                           f"{report.running} running")
    logger.info("%d trials in %.2f s = %.1f trials/s; objective %.2f ms/trial; %d complete, %d failed",
                report.evaluated, report.seconds, report.trials_per_second, report.objective_ms, report.complete,
                report.failed)
    trials, _ = sens.trials_tables(sens.load_trials(cfg, spec))
    extra = sens.provenance_extra(cfg, "sensitivity_study", spec, n_trials=n_trials, workers=1)
    write_table(trials, out_trials, cfg, seed=sens.sampler_seed(cfg), extra=extra)


def sensitivity_importances(stage_cfg, full_cfg, trials_path, out_importances, out_ratio):
    """fANOVA and PED-ANOVA importances from the cached trials, and the lambda/stiffness ratio."""
    from bbstudy.studies import sensitivity as sens

    cfg = resolved(full_cfg, stage_cfg)
    imp = sens.importance_table(read_table(trials_path)[0], cfg)
    extra = sens.provenance_extra(cfg, "sensitivity_importances", evaluators=sens.evaluator_settings(cfg))
    write_table(imp, out_importances, cfg, seed=sens.fanova_seed(cfg), extra=extra)
    write_table(sens.importance_ratio_table(imp), out_ratio, cfg, seed=sens.fanova_seed(cfg), extra=extra)


def sensitivity_partial_dependence(stage_cfg, full_cfg, pointer_path, trials_path, out_dependence, out_grid):
    """Spectral radius along lambda and along the stiffness, and on a lambda x stiffness grid."""
    from bbstudy.studies import sensitivity as sens
    from bbstudy.config import derived_seed

    cfg = resolved(full_cfg, stage_cfg)
    sym = load_symbolic(pointer_path)
    table = sens.partial_dependence_table(cfg, sym, read_table(trials_path)[0])
    extra = sens.provenance_extra(cfg, "sensitivity_partial_dependence", points=sens.PD_POINTS,
                                  samples=sens.PD_SAMPLES, bins=sens.PD_BINS,
                                  symbolic_structure_hash=sym.structure_hash)
    write_table(table, out_dependence, cfg, seed=derived_seed(cfg, "sensitivity", "partial_dependence"), extra=extra)
    write_table(sens.grid_table(cfg, sym), out_grid, cfg,
                extra={**extra, "points": sens.GRID_POINTS})


def sensitivity_importances_figure(importances_path, ratio_path, out_png, out_pdf):
    """Bar chart of both evaluators' importances, from the cached tables."""
    from bbstudy.report.figures import save_figure
    from bbstudy.report.figures.sensitivity import draw_importances

    save_figure(draw_importances(read_table(importances_path)[0], read_table(ratio_path)[0]), [out_png, out_pdf])


def sensitivity_slices_figure(trials_path, out_png, out_pdf):
    """Spectral radius against each searched parameter, from the cached trials."""
    from bbstudy.report.figures import save_figure
    from bbstudy.report.figures.sensitivity import draw_slices

    trials, prov = read_table(trials_path)
    save_figure(draw_slices(trials, prov["bbstudy.config"]), [out_png, out_pdf])


def sensitivity_contour_figure(trials_path, grid_path, out_png, out_pdf):
    """lambda against stiffness, from the cached trials and grid."""
    from bbstudy.report.figures import save_figure
    from bbstudy.report.figures.sensitivity import draw_contour

    trials, prov = read_table(trials_path)
    save_figure(draw_contour(trials, read_table(grid_path)[0], prov["bbstudy.config"]), [out_png, out_pdf])


def sensitivity_partial_dependence_figure(dependence_path, out_png, out_pdf):
    """The spectral radius along lambda and along the stiffness, from the cached table."""
    from bbstudy.report.figures import save_figure
    from bbstudy.report.figures.sensitivity import draw_partial_dependence

    table, prov = read_table(dependence_path)
    save_figure(draw_partial_dependence(table, prov["bbstudy.config"]), [out_png, out_pdf])


# ---------------------------------------------------------------- Matsuoka loop (Fig. 7)
# Stages of the Matsuoka closed loop (bbstudy.model.matsuoka, .matsuoka_fast, .calibration,
# .floquet). Each takes the config slice its rule passes and writes tables / figures.


def matsuoka_calibration(stage_cfg, full_cfg, out_report, out_trials, out_values):
    """Calibrate the Matsuoka loop (seeded TPE); report table, trials and the values (YAML)."""
    import yaml

    from bbstudy.studies.calibration import calibrate, calibrated_fragment
    from bbstudy.io.atomic import atomic_output

    cfg = resolved(full_cfg, stage_cfg)
    best, report, trials = calibrate(cfg, progress=_progress_logger("matsuoka calibration trials"))
    from bbstudy.config import derived_seed

    extra = {"stage": "matsuoka_calibration", "calibrated": best}
    seed = derived_seed(cfg, "matsuoka_calibration", "optuna")  # the sampler's
    write_table(report, out_report, cfg, seed=seed, extra=extra)
    write_table(trials, out_trials, cfg, seed=seed, extra=extra)
    with atomic_output(out_values) as tmp:
        tmp.write_text(yaml.safe_dump(calibrated_fragment(best), sort_keys=True))
    return best, report


def matsuoka_vs_simplified(highest_path, simplified_highest_path, out_comparison, out_summary):
    """Fig. 7 against Fig. 8: highest heights of both models side by side, and per model
    the K_high minus K_low gain (claims C8, C9)."""
    from bbstudy.studies.montecarlo import compare_regions

    highest, prov = read_table(highest_path)
    simplified, _ = read_table(simplified_highest_path)
    joined, summary = compare_regions(highest, simplified)
    cfg = prov["bbstudy.config"]
    write_table(joined, out_comparison, cfg, extra={"stage": "matsuoka_vs_simplified"})
    write_table(summary, out_summary, cfg, extra={"stage": "matsuoka_vs_simplified"})


def fig7_figure(highest_path, out_png, out_pdf):
    """Fig. 7 from the cached Matsuoka highest-height table."""
    from bbstudy.report.figures import save_figure
    from bbstudy.report.figures.fig7 import draw_fig7

    highest, _ = read_table(highest_path)
    save_figure(draw_fig7(highest), [out_png, out_pdf])


def fig7_vs_fig8_figure(comparison_path, out_png, out_pdf):
    """Fig. 7 beside Fig. 8 from the cached comparison table."""
    from bbstudy.report.figures import save_figure
    from bbstudy.report.figures.fig7 import draw_comparison

    joined, _ = read_table(comparison_path)
    save_figure(draw_comparison(joined), [out_png, out_pdf])


def matsuoka_floquet(stage_cfg, full_cfg, out_summary, out_eigen):
    """Floquet multipliers at K_low and K_high beside the simplified map's eigenvalues."""
    from bbstudy.studies.floquet import floquet_table

    cfg = resolved(full_cfg, stage_cfg)
    summary, eigen = floquet_table(cfg, progress=_progress_logger("matsuoka floquet"))
    write_table(summary, out_summary, cfg, extra={"stage": "matsuoka_floquet"})
    write_table(eigen, out_eigen, cfg, extra={"stage": "matsuoka_floquet"})


def floquet_vs_monte_carlo(summary_path, region_path, out_table):
    """Whether the Floquet multipliers predict the Monte Carlo region of Fig. 7."""
    from bbstudy.studies.floquet import floquet_against_monte_carlo

    summary, prov = read_table(summary_path)
    region, _ = read_table(region_path)
    write_table(floquet_against_monte_carlo(summary, region), out_table, prov["bbstudy.config"],
                extra={"stage": "floquet_vs_monte_carlo"})


def floquet_figure(eigen_path, summary_path, out_png, out_pdf):
    """The multipliers figure from the cached tables of :func:`matsuoka_floquet`."""
    from bbstudy.report.figures import save_figure
    from bbstudy.report.figures.fig7 import draw_floquet

    eigen, _ = read_table(eigen_path)
    summary, _ = read_table(summary_path)
    save_figure(draw_floquet(eigen, summary), [out_png, out_pdf])


def matsuoka_trajectories(stage_cfg, full_cfg, out_bounces, out_mcap):
    """Reference (DOP853) runs of the Matsuoka loop at K_low and K_high with a CPG channel."""
    from bbstudy.studies.experiments import matsuoka_runs

    cfg = resolved(full_cfg, stage_cfg)
    table, trajectories = matsuoka_runs(cfg, log=True)
    write_table(table, out_bounces, cfg, extra={"stage": "matsuoka_trajectories"})
    write_trajectories_mcap(out_mcap, trajectories, cfg, extra={"stage": "matsuoka_trajectories"})
