# Perturbations (Fig. 6) and Monte Carlo stability regions (Fig. 8), discretized model.

SHARDS = range(config["stability_region"]["shards"])

FINAL_FIGURES.append(
    (
        fig("fig6"),
        "Fig. 6: apex against impact number after a ball-mass perturbation, K_low against K_high",
    )
)
FINAL_FIGURES.append(
    (
        fig("fig8"),
        "Fig. 8: success fraction and highest target height reached by at least one random start, simplified model",
    )
)
FINAL_TABLES += [
    out("limit_cases"),
    out("stability_region"),
    out("stability_highest"),
    out("stability_success"),
    out("theory_vs_simulation"),
    out("theory_vs_simulation_summary"),
]


rule perturbation_study:
    output:
        cases=out("limit_cases"),
        runs=out("representative_runs"),
    log:
        f"{OUT}/logs/perturbation_study.log",
    benchmark:
        f"{OUT}/benchmarks/perturbation_study.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        # seed: the random start phases of replicates 1, 2, ...
        stage=rule_config("perturbation_study"),
    script:
        STAGE_SCRIPT


rule fig6_figure:
    input:
        runs=rules.perturbation_study.output.runs,
    output:
        png=figure_report(fig("fig6"), "fig6.rst"),
        pdf=fig("fig6", ".pdf"),
    log:
        f"{OUT}/logs/fig6_figure.log",
    benchmark:
        f"{OUT}/benchmarks/fig6_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        STAGE_SCRIPT


# Scattered by ball mass: each shard is one job (one core locally, one node on a cluster).
rule stability_region_shard:
    output:
        region=out("stability_shard"),
    log:
        f"{OUT}/logs/stability_region_shard_{{shard}}.log",
    benchmark:
        f"{OUT}/benchmarks/stability_region_shard_{{shard}}.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=rule_config("stability_region_shard"),
        shards=config["stability_region"]["shards"],
    script:
        STAGE_SCRIPT


rule stability_region_merge:
    input:
        shards=expand(out("stability_shard"), shard=SHARDS),
    output:
        region=out("stability_region"),
        highest=out("stability_highest"),
        success=out("stability_success"),
    log:
        f"{OUT}/logs/stability_region_merge.log",
    benchmark:
        f"{OUT}/benchmarks/stability_region_merge.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=rule_config("stability_region_merge"),
    script:
        STAGE_SCRIPT


rule theory_vs_simulation:
    input:
        pointer=POINTER,
        region=rules.stability_region_merge.output.region,
    output:
        table=out("theory_vs_simulation"),
        summary=out("theory_vs_simulation_summary"),
    log:
        f"{OUT}/logs/theory_vs_simulation.log",
    benchmark:
        f"{OUT}/benchmarks/theory_vs_simulation.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=rule_config("theory_vs_simulation"),
    script:
        STAGE_SCRIPT


rule fig8_figure:
    input:
        highest=rules.stability_region_merge.output.highest,
        success=rules.stability_region_merge.output.success,
    output:
        png=figure_report(fig("fig8"), "fig8.rst"),
        pdf=fig("fig8", ".pdf"),
    log:
        f"{OUT}/logs/fig8_figure.log",
    benchmark:
        f"{OUT}/benchmarks/fig8_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        STAGE_SCRIPT
