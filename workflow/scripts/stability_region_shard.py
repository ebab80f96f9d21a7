"""Snakemake script of rule stability_region_shard (see bbstudy.pipeline.stability_region_shard)."""

from bbstudy.pipeline import stability_region_shard
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    stability_region_shard(snakemake.params.stage, snakemake.config, snakemake.wildcards.shard, snakemake.params.shards, snakemake.output.region)  # noqa: F821
