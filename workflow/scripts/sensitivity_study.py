"""Snakemake script of rule sensitivity_study (see bbstudy.pipeline.sensitivity_study)."""

from bbstudy.pipeline import sensitivity_study
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    sensitivity_study(snakemake.params.stage, snakemake.config, snakemake.input.pointer, *snakemake.output)  # noqa: F821
