# The readings study (MODEL 9): per reading one job computes the claim tables it
# changes (a cluster runs the readings side by side) and one judges its claims, by the
# main claims' rules; then the matrix of verdicts, its figure and its findings. A reading
# reuses every table of the main run whose config it leaves alone
# (bbstudy.config.stages), so it reruns only when its own overrides or the config of the
# tables it computes change. Every configured reading is checked here, before anything is
# planned.
#
# With readings_stage.nearest, the nearest model's sets join them as generated readings
# nearest_<target> (bbstudy.studies.nearest.readings): the checkpoint nearest writes their
# overrides, and the input and params functions of common.smk read them once it has run
# (a rule whose params read a checkpoint names its file as an input too).
from bbstudy.config.readings import apply_reading, included_readings, reading_names
from bbstudy.studies.nearest.readings import PREFIX as NEAREST_PREFIX

try:
    for _name in reading_names(config):  # every configured reading, included or not
        apply_reading(config, _name)
    READINGS = included_readings(config)
    CONFIRM_NEAREST = bool(READINGS) and config["readings_stage"]["nearest"]
    for _name in reading_names(config) if CONFIRM_NEAREST else ():
        if _name.startswith(NEAREST_PREFIX):
            raise ConfigError(
                f"readings.{_name}",
                config["readings"][_name],
                f"a name starting {NEAREST_PREFIX} belongs to the nearest model's generated readings "
                "(readings_stage.nearest: true); rename it",
            )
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
    reading="|".join(
        [*READINGS, *([f"{NEAREST_PREFIX}[a-z0-9_]+"] if CONFIRM_NEAREST else [])]
    )
    or "(?!)",


rule reading_tables:
    input:
        unpack(generated_input),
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
        stage=reading_stage,
    script:
        STAGE_SCRIPT


rule reading_claims:
    input:
        unpack(reused_tables),
        unpack(generated_input),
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
        | {
            "readings": {
                wildcards.reading: reading_config(wildcards.reading)["readings"][
                    wildcards.reading
                ]
            }
        },
    script:
        STAGE_SCRIPT


rule readings_matrix:
    input:
        # the configured readings' apart from the generated ones': while the checkpoint
        # is to (re)run, a dry run still plans the configured readings' jobs
        claims=expand(out("reading_claims"), reading=READINGS),
        generated_claims=lambda wildcards: expand(
            out("reading_claims"), reading=generated_readings()
        ),
        generated=lambda wildcards: (
            [ancient(checkpoints.nearest.get().output.readings)]
            if CONFIRM_NEAREST
            else []
        ),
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
        stage=lambda wildcards: {
            "readings": {name: config["readings"][name] for name in READINGS}
            | generated_readings(),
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
