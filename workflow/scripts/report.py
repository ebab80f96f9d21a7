"""Snakemake script of rule report (see bbstudy.report.markdown.write_report)."""

from bbstudy.report.markdown import write_report
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    write_report(
        snakemake.output[0],  # noqa: F821
        snakemake.params.figures,  # noqa: F821
        snakemake.input.tables,  # noqa: F821
        snakemake.params.run,  # noqa: F821
        snakemake.params.config,  # noqa: F821
        snakemake.input.claims,  # noqa: F821
    )
