"""Snakemake script of rule sensitivity_importances (see bbstudy.pipeline.sensitivity_importances)."""

from bbstudy.pipeline import sensitivity_importances
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    sensitivity_importances(snakemake.params.stage, snakemake.config, snakemake.input.trials, *snakemake.output)  # noqa: F821
