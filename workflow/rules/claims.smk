# The claims report (issue 8): every claim of the paper, its metric and verdict.
# Reads the run's cached tables; its input list is built once all stages are included.

CLAIMS_TABLE = f"{OUT}/claims/claims.parquet"
CLAIMS_MD = f"{OUT}/claims/claims.md"
TABLES.append(CLAIMS_TABLE)


def claims_tables(wildcards):
    """The tables the claims read that this DAG produces (stages may be absent)."""
    from bbstudy.claims import TABLE_PATHS

    return {
        name: f"{OUT}/{rel}"
        for name, rel in TABLE_PATHS.items()
        if f"{OUT}/{rel}" in TABLES
    }


rule claims:
    input:
        unpack(claims_tables),
        pointer="results/symbolic/current.json",
    output:
        table=CLAIMS_TABLE,
        markdown=CLAIMS_MD,
    params:
        stage=stage_config(*PHYSICS_KEYS, "claims", "success", "starts", "perturbation"),
    log:
        f"{OUT}/logs/claims.log",
    benchmark:
        f"{OUT}/benchmarks/claims.tsv"
    script:
        "../scripts/claims.py"
