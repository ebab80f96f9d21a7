"""Snakemake script of rule matsuoka_trajectories (see bbstudy.stages.matsuoka_trajectories)."""

from bbstudy.stages import matsuoka_trajectories
from bbstudy.io.rule_log import logged, use_threads

use_threads(snakemake.threads)  # noqa: F821 - injected by Snakemake
with logged(snakemake.log[0]):  # noqa: F821
    matsuoka_trajectories(snakemake.params.stage, snakemake.config, snakemake.output.bounces,  # noqa: F821
                          snakemake.output.mcap)  # noqa: F821
