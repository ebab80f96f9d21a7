# Perturbations (Fig. 6) and Monte Carlo stability regions (Fig. 8), discretized model.

MC_KEYS = (*PHYSICS_KEYS, "restitution", "success", "starts", "perturbation")
SHARDS = range(config["stability_region"]["shards"])

FIGURES.append(
    (
        f"{OUT}/figures/fig6.png",
        "Fig. 6: apex against impact number after a ball-mass perturbation, K_low against K_high",
    )
)
FIGURES.append(
    (
        f"{OUT}/figures/fig8.png",
        "Fig. 8: highest target height reached by at least one random start, simplified model",
    )
)
TABLES += [
    f"{OUT}/perturbation/limit_cases.parquet",
    f"{OUT}/stability/region.parquet",
    f"{OUT}/stability/highest.parquet",
    f"{OUT}/stability/theory_vs_simulation.parquet",
    f"{OUT}/stability/theory_vs_simulation_summary.parquet",
]


rule perturbation_study:
    output:
        cases=f"{OUT}/perturbation/limit_cases.parquet",
        runs=f"{OUT}/perturbation/representative_runs.parquet",
    log:
        f"{OUT}/logs/perturbation_study.log",
    benchmark:
        f"{OUT}/benchmarks/perturbation_study.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=stage_config(*MC_KEYS),
    script:
        "../scripts/perturbation_study.py"


rule fig6_figure:
    input:
        runs=rules.perturbation_study.output.runs,
    output:
        png=figure_report(f"{OUT}/figures/fig6.png", "fig6.rst"),
        pdf=f"{OUT}/figures/fig6.pdf",
    log:
        f"{OUT}/logs/fig6_figure.log",
    benchmark:
        f"{OUT}/benchmarks/fig6_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        "../scripts/fig6_figure.py"


# Scattered by ball mass: each shard is one job (one core locally, one node on a cluster).
rule stability_region_shard:
    output:
        region=f"{OUT}/stability/shards/region_{{shard}}.parquet",
    log:
        f"{OUT}/logs/stability_region_shard_{{shard}}.log",
    benchmark:
        f"{OUT}/benchmarks/stability_region_shard_{{shard}}.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=stage_config("seed", *MC_KEYS, "stability_region"),
        shards=config["stability_region"]["shards"],
        model="sinus",
    script:
        "../scripts/stability_region_shard.py"


rule stability_region_merge:
    input:
        shards=expand(f"{OUT}/stability/shards/region_{{shard}}.parquet", shard=SHARDS),
    output:
        region=f"{OUT}/stability/region.parquet",
        highest=f"{OUT}/stability/highest.parquet",
    log:
        f"{OUT}/logs/stability_region_merge.log",
    benchmark:
        f"{OUT}/benchmarks/stability_region_merge.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=stage_config(*MC_KEYS, "stability_region"),
        model="sinus",
    script:
        "../scripts/stability_region_merge.py"


rule theory_vs_simulation:
    input:
        pointer=rules.symbolic_jacobian.output.pointer,
        region=rules.stability_region_merge.output.region,
    output:
        table=f"{OUT}/stability/theory_vs_simulation.parquet",
        summary=f"{OUT}/stability/theory_vs_simulation_summary.parquet",
    log:
        f"{OUT}/logs/theory_vs_simulation.log",
    benchmark:
        f"{OUT}/benchmarks/theory_vs_simulation.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=stage_config(*MC_KEYS, "stability_region"),
    script:
        "../scripts/theory_vs_simulation.py"


rule fig8_figure:
    input:
        highest=rules.stability_region_merge.output.highest,
    output:
        png=figure_report(f"{OUT}/figures/fig8.png", "fig8.rst"),
        pdf=f"{OUT}/figures/fig8.pdf",
    log:
        f"{OUT}/logs/fig8_figure.log",
    benchmark:
        f"{OUT}/benchmarks/fig8_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        "../scripts/fig8_figure.py"
