"""Snakemake script of rule matsuoka_calibration (see bbstudy.pipeline.matsuoka_calibration)."""

from bbstudy.pipeline import matsuoka_calibration
from bbstudy.workflow_support import logged, use_threads

use_threads(snakemake.threads)  # noqa: F821 - injected by Snakemake
with logged(snakemake.log[0]):  # noqa: F821
    matsuoka_calibration(snakemake.params.stage, snakemake.config, snakemake.output.report,  # noqa: F821
                         snakemake.output.trials, snakemake.output.values)  # noqa: F821
