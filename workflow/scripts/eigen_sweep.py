"""Snakemake script of rule eigen_sweep (see bbstudy.stages.eigen_sweep)."""

from bbstudy.stages import eigen_sweep
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    eigen_sweep(snakemake.params.stage, snakemake.config, snakemake.input.pointer, *snakemake.output)  # noqa: F821
