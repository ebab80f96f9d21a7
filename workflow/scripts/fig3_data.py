"""Snakemake script of rule fig3_data (see bbstudy.stages.fig3_data)."""

from bbstudy.stages import fig3_data
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    fig3_data(snakemake.params.stage, snakemake.config, *snakemake.output)  # noqa: F821
