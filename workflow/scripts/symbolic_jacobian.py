"""Snakemake script of rule symbolic_jacobian (see bbstudy.stages.symbolic_jacobian)."""

from bbstudy.stages import symbolic_jacobian
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    symbolic_jacobian(snakemake.params.cache, snakemake.output.pointer)  # noqa: F821
