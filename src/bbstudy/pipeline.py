"""Pipeline stages: the I/O edge between Snakemake (or the CLI) and the physics.

Each stage reads its inputs, calls the pure functions of the package and writes
Parquet / MCAP / figures with provenance. The Snakemake scripts in
``workflow/scripts/`` are one-line calls of these.

``stage_cfg`` is the part of the config the stage depends on (what the rule passes as
``params``, so that a what-if change reruns exactly the dependent stages); ``full_cfg`` is
the whole resolved config, recorded in the provenance.
"""

from __future__ import annotations

from .config import merge_config, validate_config
from .io.mcap_log import write_trajectories_mcap
from .io.tables import read_table, write_table


def resolved(full_cfg, stage_cfg):
    """The config a stage computes with: the full config with the stage's values on top."""
    return validate_config(merge_config(full_cfg, stage_cfg))


def fig3_data(stage_cfg, full_cfg, out_bounces, out_differences, out_mcap):
    """Fig. 3 data: map against continuous simulator, tables and MCAP log."""
    from .experiments import fig3_tables

    cfg = resolved(full_cfg, stage_cfg)
    bounces, differences, trajectories = fig3_tables(cfg, log=True)
    write_table(bounces, out_bounces, cfg, extra={"stage": "fig3_data"})
    write_table(differences, out_differences, cfg, extra={"stage": "fig3_data"})
    write_trajectories_mcap(out_mcap, trajectories, cfg, extra={"stage": "fig3_data"})


def fig3_figure(bounces_path, out_png, out_pdf):
    """Fig. 3 figure from its cached table."""
    from .figures import save_figure
    from .figures.fig3 import draw_fig3

    bounces, prov = read_table(bounces_path)
    fig = draw_fig3(bounces, contact_end=prov["bbstudy.config"]["simulation"]["contact_end"])
    save_figure(fig, [out_png, out_pdf])
