# The nearest model (bbstudy.studies.nearest, bbstudy.claims.nearest): per cheap claim,
# and for all together, the nearest parameters within the declared plausible ranges
# (config nearest) that reproduce it, by an Optuna search of the claims' margins against
# the distance from this config, resumable on its journal. A checkpoint: its reproducing
# sets become the readings stage's generated readings nearest_<target> (readings.smk),
# whose verdicts the findings then report.

FINAL_FIGURES.append(
    (
        fig("nearest"),
        "The nearest model: cheap claims reproduced against the distance from the paper's model (the configured point marked)",
    )
)
FINAL_TABLES += [out("nearest_pareto"), out("nearest_table"), out("nearest_single")]
NEAREST_FINDINGS = [out("nearest_findings")]


checkpoint nearest:
    input:
        pointer=POINTER,
    output:
        journal=f"{OUT}/nearest/{config['nearest']['journal']}",
        trials=out("nearest_trials"),
        pareto=out("nearest_pareto"),
        table=out("nearest_table"),
        single=out("nearest_single"),
        readings=out("nearest_readings"),
    log:
        f"{OUT}/logs/nearest.log",
    benchmark:
        f"{OUT}/benchmarks/nearest.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=rule_config("nearest"),
    script:
        STAGE_SCRIPT


rule nearest_findings:
    input:
        # the readings matrix judges the sets as generated readings (readings_stage.nearest)
        unpack(
            lambda wildcards: (
                {"matrix": out("readings_matrix")} if CONFIRM_NEAREST else {}
            )
        ),
        table=out("nearest_table"),
        single=out("nearest_single"),
    output:
        findings=out("nearest_findings"),
    log:
        f"{OUT}/logs/nearest_findings.log",
    benchmark:
        f"{OUT}/benchmarks/nearest_findings.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=stage_config("nearest", "claims"),
    script:
        STAGE_SCRIPT


rule nearest_figure:
    input:
        pareto=out("nearest_pareto"),
        table=out("nearest_table"),
    output:
        png=figure_report(fig("nearest"), "nearest.rst"),
        pdf=fig("nearest", ".pdf"),
    log:
        f"{OUT}/logs/nearest_figure.log",
    benchmark:
        f"{OUT}/benchmarks/nearest_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        STAGE_SCRIPT
