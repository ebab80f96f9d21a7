"""Snakemake script of rule phase_plane (see bbstudy.stages.phase_plane)."""

from bbstudy.stages import phase_plane
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    phase_plane(snakemake.params.stage, snakemake.config, *snakemake.output)  # noqa: F821
