"""Snakemake script of rules stability_region_shard and matsuoka_stability_shard
(see bbstudy.stages.stability_region_shard; params.model picks the racket model)."""

from bbstudy.stages import stability_region_shard
from bbstudy.io.rule_log import logged, use_threads

use_threads(snakemake.threads)  # noqa: F821 - injected by Snakemake (numba: the Matsuoka loop)
with logged(snakemake.log[0]):  # noqa: F821
    p = snakemake.params  # noqa: F821
    stability_region_shard(p.stage, snakemake.config, snakemake.wildcards.shard, p.shards,  # noqa: F821
                           snakemake.output.region, model=p.model)  # noqa: F821
