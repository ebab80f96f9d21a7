"""Snakemake script of rule sensitivity_partial_dependence (see bbstudy.stages.sensitivity_partial_dependence)."""

from bbstudy.stages import sensitivity_partial_dependence
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    sensitivity_partial_dependence(snakemake.params.stage, snakemake.config, snakemake.input.pointer, snakemake.input.trials, *snakemake.output)  # noqa: F821
