"""Snakemake script of rule matsuoka_stability_shard (see bbstudy.pipeline.stability_region_shard)."""

from bbstudy.pipeline import stability_region_shard
from bbstudy.workflow_support import logged, use_threads

use_threads(snakemake.threads)  # noqa: F821 - injected by Snakemake
with logged(snakemake.log[0]):  # noqa: F821
    stability_region_shard(
        snakemake.params.stage,  # noqa: F821
        snakemake.config,  # noqa: F821
        snakemake.wildcards.shard,  # noqa: F821
        snakemake.params.shards,  # noqa: F821
        snakemake.output.region,  # noqa: F821
        model="matsuoka",
    )
