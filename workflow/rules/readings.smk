# The readings study (MODEL 9): per reading one job computes the claim tables it
# changes (a cluster runs the readings side by side) and one judges its claims, by the
# main claims' rules; then the matrix of verdicts, its figure and its findings. A reading
# reuses every table of the main run whose config it leaves alone
# (bbstudy.config.stages), so it reruns only when its own overrides or the config of the
# tables it computes change. Every configured reading is checked here, before anything is
# planned.
from bbstudy.config.readings import apply_reading, included_readings, reading_names
from bbstudy.config.stages import (
    READING_TABLES,
    reading_dependencies,
    recomputed_tables,
)

try:
    for _name in reading_names(config):  # every configured reading, included or not
        apply_reading(config, _name)
    READINGS = included_readings(config)
    READING_STAGES = {name: reading_dependencies(config, name) for name in READINGS}
    REUSED_TABLES = {
        name: [
            t
            for t in READING_TABLES
            if t not in recomputed_tables(config, apply_reading(config, name))
        ]
        for name in READINGS
    }
except ConfigError as _error:
    print(_error, file=sys.stderr)
    sys.exit(2)

if READINGS:
    FINAL_FIGURES.append(
        (
            fig("readings_matrix"),
            "Readings of the paper (MODEL 9): each claim's verdict under each reading, with its metric",
        )
    )
    FINAL_TABLES.append(out("readings_matrix"))
    READINGS_FINDINGS.append(out("readings_findings"))


wildcard_constraints:
    reading="|".join(READINGS) or "(?!)",


rule reading_tables:
    input:
        pointer=POINTER,
    output:
        tables=directory(out("reading_tables")),
    log:
        f"{OUT}/logs/reading_tables_{{reading}}.log",
    benchmark:
        f"{OUT}/benchmarks/reading_tables_{{reading}}.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=lambda wildcards: READING_STAGES[wildcards.reading],
    script:
        STAGE_SCRIPT


rule reading_claims:
    input:
        # the main run's claim tables the reading leaves alone (those this DAG makes)
        unpack(
            lambda wildcards: produced_tables(
                {name: OUTPUTS[name] for name in REUSED_TABLES[wildcards.reading]}
            )(wildcards)
        ),
        tables=out("reading_tables"),
    output:
        claims=out("reading_claims"),
    log:
        f"{OUT}/logs/reading_claims_{{reading}}.log",
    benchmark:
        f"{OUT}/benchmarks/reading_claims_{{reading}}.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=lambda wildcards: stage_config("claims", "uncertainty")
        | {"readings": {wildcards.reading: config["readings"][wildcards.reading]}},
    script:
        STAGE_SCRIPT


rule readings_matrix:
    input:
        claims=expand(out("reading_claims"), reading=READINGS),
    output:
        matrix=out("readings_matrix"),
        findings=out("readings_findings"),
    log:
        f"{OUT}/logs/readings_matrix.log",
    benchmark:
        f"{OUT}/benchmarks/readings_matrix.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        # the included readings' overrides only: another reading's change reruns nothing here
        stage={
            "readings": {name: config["readings"][name] for name in READINGS},
            "readings_stage": config["readings_stage"],
        },
    script:
        STAGE_SCRIPT


rule readings_matrix_figure:
    input:
        matrix=out("readings_matrix"),
    output:
        png=figure_report(fig("readings_matrix"), "readings_matrix.rst"),
        pdf=fig("readings_matrix", ".pdf"),
    log:
        f"{OUT}/logs/readings_matrix_figure.log",
    benchmark:
        f"{OUT}/benchmarks/readings_matrix_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        STAGE_SCRIPT
