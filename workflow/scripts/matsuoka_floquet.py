"""Snakemake script of rule matsuoka_floquet (see bbstudy.stages.matsuoka_floquet)."""

from bbstudy.stages import matsuoka_floquet
from bbstudy.io.rule_log import logged, use_threads

use_threads(snakemake.threads)  # noqa: F821 - injected by Snakemake
with logged(snakemake.log[0]):  # noqa: F821
    o = snakemake.output  # noqa: F821
    matsuoka_floquet(snakemake.params.stage, snakemake.config, o.summary, o.eigen)  # noqa: F821
