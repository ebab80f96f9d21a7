"""Snakemake script of rule sensitivity_importances (see bbstudy.stages.sensitivity_importances)."""

from bbstudy.stages import sensitivity_importances
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    sensitivity_importances(snakemake.params.stage, snakemake.config, snakemake.input.trials, *snakemake.output)  # noqa: F821
