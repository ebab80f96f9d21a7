# bbstudy: the full-paper rebuild. `make paper` runs this DAG on config.yaml.
# One rule file per stage in workflow/rules/; rules are thin and call the package.
from snakemake.utils import min_version

min_version("9.0")


configfile: "config.yaml"


# Shared definitions. It first validates the config as the CLI does (the schema
# workflow/schemas/config.schema.yaml and the cross-field rules, bbstudy.config), and
# stops with one line on a bad value, before any rule is planned.
include: "workflow/rules/common.smk"


# The HTML report: `snakemake --report results/<run>/report.html` after a run.
report: "workflow/report/workflow.rst"


# One file per stage. No file depends on another being included before it: a rule names
# another file's outputs by path (bbstudy.io.paths, through out() and fig() of
# common.smk), never by rules.<name>, and the lists of final products are read by input
# functions. The order of these lines is the order of the report's figures and tables.
include: "workflow/rules/claims.smk"
include: "workflow/rules/fig3.smk"
include: "workflow/rules/fixed_points.smk"
include: "workflow/rules/boundaries.smk"
include: "workflow/rules/matsuoka.smk"
include: "workflow/rules/montecarlo.smk"
include: "workflow/rules/sensitivity.smk"
include: "workflow/rules/readings.smk"
include: "workflow/rules/nearest.smk"
include: "workflow/rules/report.smk"


rule all:
    default_target: True
    input:
        [png for png, _ in FINAL_FIGURES],
        [png.replace(".png", ".pdf") for png, _ in FINAL_FIGURES],
        FINAL_TABLES,
        out("report"),
