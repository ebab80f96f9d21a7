"""Snakemake script of rule matsuoka_calibration (see bbstudy.stages.matsuoka_calibration)."""

from bbstudy.stages import matsuoka_calibration
from bbstudy.io.rule_log import logged, use_threads

use_threads(snakemake.threads)  # noqa: F821 - injected by Snakemake
with logged(snakemake.log[0]):  # noqa: F821
    matsuoka_calibration(snakemake.params.stage, snakemake.config, snakemake.output.report,  # noqa: F821
                         snakemake.output.trials, snakemake.output.values)  # noqa: F821
