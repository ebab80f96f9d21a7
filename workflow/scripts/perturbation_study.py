"""Snakemake script of rule perturbation_study (see bbstudy.stages.perturbation_study)."""

from bbstudy.stages import perturbation_study
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    perturbation_study(snakemake.params.stage, snakemake.config, *snakemake.output)  # noqa: F821
