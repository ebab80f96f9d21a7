"""Snakemake script of rule symbolic_jacobian (see bbstudy.pipeline.symbolic_jacobian)."""

from bbstudy.pipeline import symbolic_jacobian
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    symbolic_jacobian(snakemake.params.cache, snakemake.output.pointer)  # noqa: F821
