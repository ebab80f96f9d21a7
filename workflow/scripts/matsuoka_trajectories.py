"""Snakemake script of rule matsuoka_trajectories (see bbstudy.pipeline.matsuoka_trajectories)."""

from bbstudy.pipeline import matsuoka_trajectories
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    matsuoka_trajectories(snakemake.params.stage, snakemake.config, snakemake.output.bounces,  # noqa: F821
                          snakemake.output.mcap)  # noqa: F821
