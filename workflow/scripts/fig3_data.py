"""Snakemake script of rule fig3_data (see bbstudy.pipeline.fig3_data)."""

from bbstudy.pipeline import fig3_data
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    fig3_data(snakemake.params.stage, snakemake.config, *snakemake.output)  # noqa: F821
