"""Snakemake script of rule phase_plane (see bbstudy.pipeline.phase_plane)."""

from bbstudy.pipeline import phase_plane
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    phase_plane(snakemake.params.stage, snakemake.config, *snakemake.output)  # noqa: F821
