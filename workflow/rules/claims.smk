# The claims report (issue 8): every claim of the paper, its metric and verdict.
# Reads the run's cached tables: those of TABLE_PATHS this DAG produces (an input
# function, evaluated once every stage file is included).
from bbstudy.claims.verdicts import TABLE_PATHS as CLAIMS_INPUTS

FINAL_TABLES.append(out("claims_table"))


rule claims:
    input:
        unpack(produced_tables(CLAIMS_INPUTS)),
        pointer=POINTER,
    output:
        table=out("claims_table"),
        markdown=report(
            out("claims_markdown"), caption="../report/claims.rst", category="Claims"
        ),
    log:
        f"{OUT}/logs/claims.log",
    benchmark:
        f"{OUT}/benchmarks/claims.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=stage_config(
            *PHYSICS_KEYS, "claims", "success", "starts", "perturbation", "sensitivity"
        ),
    script:
        STAGE_SCRIPT
