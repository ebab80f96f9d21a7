"""Snakemake script of rule floquet_figure (see bbstudy.stages.floquet_figure)."""

from bbstudy.stages import floquet_figure
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    i = snakemake.input  # noqa: F821
    floquet_figure(i.eigen, i.summary, *snakemake.output)  # noqa: F821
