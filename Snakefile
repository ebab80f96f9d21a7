# bbstudy: the full-paper rebuild. `make paper` runs this DAG on config.yaml.
# One rule file per stage in workflow/rules/; rules are thin and call the package.
from pathlib import Path

from snakemake.utils import min_version, validate

min_version("9.0")


configfile: "config.yaml"


# Shared definitions; also reads nested `--config key='{a: 0.1}'` values as YAML.
include: "workflow/rules/common.smk"


validate(config, "workflow/schemas/config.schema.yaml")


# The HTML report: `snakemake --report results/<run>/report.html` after a run.
report: "workflow/report/workflow.rst"


# Every stage file, in sorted (fixed) order: a new stage is a new file, no edit here.
# A stage may use `rules.<name>` of stages in files that sort before it only.
STAGE_FILES = sorted(
    path.name
    for path in Path(workflow.basedir, "workflow", "rules").glob("*.smk")
    if path.name not in ("common.smk", "report.smk")
)


for stage_file in STAGE_FILES:

    include: f"workflow/rules/{stage_file}"


include: "workflow/rules/report.smk"


rule all:
    default_target: True
    input:
        [png for png, _ in FIGURES],
        [png.replace(".png", ".pdf") for png, _ in FIGURES],
        TABLES,
        REPORT,
