# The claims report: every claim of the paper, its metric and verdict by
# the declared rules of bbstudy.claims.specs. Reads the run's cached tables: those of
# TABLE_PATHS this DAG produces (an input function, evaluated once every stage file is
# included). The what-if checks have their own rule, so a threshold change reruns only
# the verdicts.
from bbstudy.claims.verdicts import TABLE_PATHS as CLAIMS_INPUTS
from bbstudy.claims.specs import WHAT_IF_THRESHOLDS

FINAL_TABLES.extend([out("claims_what_ifs"), out("claims_table")])


rule claims_what_ifs:
    input:
        pointer=POINTER,
    output:
        table=out("claims_what_ifs"),
    log:
        f"{OUT}/logs/claims_what_ifs.log",
    benchmark:
        f"{OUT}/benchmarks/claims_what_ifs.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        # the what-if texts use these thresholds only: other thresholds do not rerun them
        stage=stage_config(
            "seed",
            *PHYSICS_KEYS,
            "restitution",
            "success",
            "starts",
            "perturbation",
            "sensitivity",
            "eigen_sweep",
        )
        | {"claims": {key: config["claims"][key] for key in WHAT_IF_THRESHOLDS}},
    script:
        STAGE_SCRIPT


rule claims:
    input:
        unpack(produced_tables(CLAIMS_INPUTS)),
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
        stage=rule_config("claims"),
    script:
        STAGE_SCRIPT
