"""Snakemake script of rule sensitivity_partial_dependence (see bbstudy.pipeline.sensitivity_partial_dependence)."""

from bbstudy.pipeline import sensitivity_partial_dependence
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    sensitivity_partial_dependence(snakemake.params.stage, snakemake.config, snakemake.input.pointer, snakemake.input.trials, *snakemake.output)  # noqa: F821
