"""Snakemake script of rule floquet_vs_monte_carlo (see bbstudy.stages.floquet_vs_monte_carlo)."""

from bbstudy.stages import floquet_vs_monte_carlo
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    i = snakemake.input  # noqa: F821
    floquet_vs_monte_carlo(i.summary, i.region, snakemake.output.table)  # noqa: F821
