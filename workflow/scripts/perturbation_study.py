"""Snakemake script of rule perturbation_study (see bbstudy.pipeline.perturbation_study)."""

from bbstudy.pipeline import perturbation_study
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    perturbation_study(snakemake.params.stage, snakemake.config, *snakemake.output)  # noqa: F821
