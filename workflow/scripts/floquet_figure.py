"""Snakemake script of rule floquet_figure (see bbstudy.pipeline.floquet_figure)."""

from bbstudy.pipeline import floquet_figure
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    i = snakemake.input  # noqa: F821
    floquet_figure(i.eigen, i.summary, *snakemake.output)  # noqa: F821
