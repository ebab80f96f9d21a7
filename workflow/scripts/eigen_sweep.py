"""Snakemake script of rule eigen_sweep (see bbstudy.pipeline.eigen_sweep)."""

from bbstudy.pipeline import eigen_sweep
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    eigen_sweep(snakemake.params.stage, snakemake.config, snakemake.input.pointer, *snakemake.output)  # noqa: F821
