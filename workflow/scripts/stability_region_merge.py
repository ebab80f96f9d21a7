"""Snakemake script of rule stability_region_merge (see bbstudy.pipeline.stability_region_merge)."""

from bbstudy.pipeline import stability_region_merge
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    stability_region_merge(snakemake.params.stage, snakemake.config, snakemake.input.shards, *snakemake.output)  # noqa: F821
