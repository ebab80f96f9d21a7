# The nearest model (bbstudy.studies.nearest, bbstudy.claims.nearest): per cheap claim,
# and for all together, the nearest parameters within the declared plausible ranges
# (config nearest) that reproduce it, by an Optuna search of the claims' margins against
# the distance from this config, resumable on its journal. Not yet a final product: the
# rule all, the report's findings and the generated readings nearest_<target> of the
# readings stage (bbstudy.studies.nearest.readings) come with the DAG integration.


rule nearest:
    input:
        pointer=POINTER,
    output:
        journal=f"{OUT}/nearest/{config['nearest']['journal']}",
        trials=out("nearest_trials"),
        pareto=out("nearest_pareto"),
        table=out("nearest_table"),
        single=out("nearest_single"),
        findings=out("nearest_findings"),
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
