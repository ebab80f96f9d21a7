"""Snakemake script of rule matsuoka_trajectories (see bbstudy.pipeline.matsuoka_trajectories)."""

from bbstudy.pipeline import matsuoka_trajectories
from bbstudy.workflow_support import logged, use_threads

use_threads(snakemake.threads)  # noqa: F821 - injected by Snakemake
with logged(snakemake.log[0]):  # noqa: F821
    matsuoka_trajectories(snakemake.params.stage, snakemake.config, snakemake.output.bounces,  # noqa: F821
                          snakemake.output.mcap)  # noqa: F821
