"""Snakemake script of rule claims (see bbstudy.stages.claims)."""

from bbstudy.stages import claims
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    tables = {k: v for k, v in snakemake.input.items() if k != "pointer"}  # noqa: F821
    claims(snakemake.params.stage, snakemake.config, tables, snakemake.input.pointer, *snakemake.output)  # noqa: F821
