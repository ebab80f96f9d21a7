"""Snakemake script of rule theory_vs_simulation (see bbstudy.stages.theory_vs_simulation)."""

from bbstudy.stages import theory_vs_simulation
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    theory_vs_simulation(snakemake.params.stage, snakemake.config, snakemake.input.pointer, snakemake.input.region, *snakemake.output)  # noqa: F821
