# bbstudy: the full-paper rebuild. `make paper` runs this DAG on config.yaml.
# One rule per stage in workflow/rules/; rules are thin and call the package.
from snakemake.utils import min_version, validate

min_version("9.0")


configfile: "config.yaml"


validate(config, "workflow/schemas/config.schema.yaml")


include: "workflow/rules/common.smk"
include: "workflow/rules/fig3.smk"


rule all:
    input:
        FIG3_FIGURES,
    default_target: True
