"""Snakemake script of rule sensitivity_study (see bbstudy.stages.sensitivity_study)."""

from bbstudy.stages import sensitivity_study
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    sensitivity_study(snakemake.params.stage, snakemake.config, snakemake.input.pointer, *snakemake.output)  # noqa: F821
