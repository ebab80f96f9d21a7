"""Snakemake script of rules stability_region_merge and matsuoka_stability_merge
(see bbstudy.stages.stability_region_merge; params.model picks the racket model)."""

from bbstudy.stages import stability_region_merge
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    o = snakemake.output  # noqa: F821
    stability_region_merge(snakemake.params.stage, snakemake.config, list(snakemake.input.shards),  # noqa: F821
                           o.region, o.highest, model=snakemake.params.model)  # noqa: F821
