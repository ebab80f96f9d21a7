# The claims report (issue 8): every claim of the paper, its metric and verdict.
# Reads the run's cached tables; its input list is built once all stages are included.
from bbstudy.claims.verdicts import TABLE_PATHS as CLAIMS_INPUTS

CLAIMS_TABLE = f"{OUT}/claims/claims.parquet"
CLAIMS_MD = f"{OUT}/claims/claims.md"
TABLES.append(CLAIMS_TABLE)


rule claims:
    input:
        unpack(produced_tables(CLAIMS_INPUTS)),
        pointer="results/symbolic/current.json",
    output:
        table=CLAIMS_TABLE,
        markdown=report(CLAIMS_MD, caption="../report/claims.rst", category="Claims"),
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
        "../scripts/claims.py"
