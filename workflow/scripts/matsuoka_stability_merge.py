"""Snakemake script of rule matsuoka_stability_merge (see bbstudy.pipeline.stability_region_merge)."""

from bbstudy.pipeline import stability_region_merge
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    o = snakemake.output  # noqa: F821
    stability_region_merge(
        snakemake.params.stage,  # noqa: F821
        snakemake.config,  # noqa: F821
        list(snakemake.input.shards),  # noqa: F821
        o.region,
        o.highest,
        model="matsuoka",
    )
