"""Snakemake script of rule matsuoka_vs_simplified (see bbstudy.stages.matsuoka_vs_simplified)."""

from bbstudy.stages import matsuoka_vs_simplified
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    i, o = snakemake.input, snakemake.output  # noqa: F821
    matsuoka_vs_simplified(i.highest, i.simplified, o.comparison, o.summary)
