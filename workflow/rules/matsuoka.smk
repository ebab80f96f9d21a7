# The Matsuoka closed loop (paper Fig. 1, 7; MODEL 8): calibration report, stability
# region (Fig. 7) and its comparison with Fig. 8, Floquet multipliers, MCAP trajectories.
# Sorted before montecarlo.smk: its tables are named by path here, not by rules.<name>.

MATSUOKA_KEYS = (*PHYSICS_KEYS, "success", "simulation", "matsuoka")
MATSUOKA_SHARDS = range(config["matsuoka"]["stability_region"]["shards"])

FIGURES.append(
    (
        f"{OUT}/figures/fig7.png",
        "Fig. 7: highest target height reached by at least one random start, Matsuoka loop",
    )
)
FIGURES.append(
    (
        f"{OUT}/figures/fig7_vs_fig8.png",
        "Fig. 7 against Fig. 8: Matsuoka loop and simplified model",
    )
)
FIGURES.append(
    (
        f"{OUT}/figures/matsuoka_floquet.png",
        "Floquet multipliers of the Matsuoka loop and the simplified map's eigenvalues",
    )
)
TABLES += [
    f"{OUT}/matsuoka/calibration_report.parquet",
    f"{OUT}/matsuoka/stability_region.parquet",
    f"{OUT}/matsuoka/highest.parquet",
    f"{OUT}/matsuoka/fig7_vs_fig8.parquet",
    f"{OUT}/matsuoka/fig7_vs_fig8_summary.parquet",
    f"{OUT}/matsuoka/floquet.parquet",
    f"{OUT}/matsuoka/floquet_multipliers.parquet",
    f"{OUT}/matsuoka/floquet_vs_monte_carlo.parquet",
    f"{OUT}/matsuoka/bounces.parquet",
]


rule matsuoka_calibration:
    output:
        report=f"{OUT}/matsuoka/calibration_report.parquet",
        trials=f"{OUT}/matsuoka/calibration_trials.parquet",
        values=f"{OUT}/matsuoka/calibrated_values.yaml",
    log:
        f"{OUT}/logs/matsuoka_calibration.log",
    benchmark:
        f"{OUT}/benchmarks/matsuoka_calibration.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=stage_config("seed", *MATSUOKA_KEYS),
    script:
        "../scripts/matsuoka_calibration.py"


rule matsuoka_stability_shard:
    output:
        region=f"{OUT}/matsuoka/shards/region_{{shard}}.parquet",
    log:
        f"{OUT}/logs/matsuoka_stability_shard_{{shard}}.log",
    benchmark:
        f"{OUT}/benchmarks/matsuoka_stability_shard_{{shard}}.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=stage_config("seed", *MATSUOKA_KEYS),
        shards=config["matsuoka"]["stability_region"]["shards"],
        model="matsuoka",
    script:
        "../scripts/stability_region_shard.py"


rule matsuoka_stability_merge:
    input:
        shards=expand(
            f"{OUT}/matsuoka/shards/region_{{shard}}.parquet", shard=MATSUOKA_SHARDS
        ),
    output:
        region=f"{OUT}/matsuoka/stability_region.parquet",
        highest=f"{OUT}/matsuoka/highest.parquet",
    log:
        f"{OUT}/logs/matsuoka_stability_merge.log",
    benchmark:
        f"{OUT}/benchmarks/matsuoka_stability_merge.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=stage_config(*MATSUOKA_KEYS),
        model="matsuoka",
    script:
        "../scripts/stability_region_merge.py"


rule matsuoka_vs_simplified:
    input:
        highest=rules.matsuoka_stability_merge.output.highest,
        simplified=f"{OUT}/stability/highest.parquet",  # montecarlo.smk sorts after this file
    output:
        comparison=f"{OUT}/matsuoka/fig7_vs_fig8.parquet",
        summary=f"{OUT}/matsuoka/fig7_vs_fig8_summary.parquet",
    log:
        f"{OUT}/logs/matsuoka_vs_simplified.log",
    benchmark:
        f"{OUT}/benchmarks/matsuoka_vs_simplified.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        "../scripts/matsuoka_vs_simplified.py"


rule fig7_figure:
    input:
        highest=rules.matsuoka_stability_merge.output.highest,
    output:
        png=figure_report(f"{OUT}/figures/fig7.png", "fig7.rst"),
        pdf=f"{OUT}/figures/fig7.pdf",
    log:
        f"{OUT}/logs/fig7_figure.log",
    benchmark:
        f"{OUT}/benchmarks/fig7_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        "../scripts/fig7_figure.py"


rule fig7_vs_fig8_figure:
    input:
        comparison=rules.matsuoka_vs_simplified.output.comparison,
    output:
        png=figure_report(f"{OUT}/figures/fig7_vs_fig8.png", "fig7_vs_fig8.rst"),
        pdf=f"{OUT}/figures/fig7_vs_fig8.pdf",
    log:
        f"{OUT}/logs/fig7_vs_fig8_figure.log",
    benchmark:
        f"{OUT}/benchmarks/fig7_vs_fig8_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        "../scripts/fig7_vs_fig8_figure.py"


rule matsuoka_floquet:
    output:
        summary=f"{OUT}/matsuoka/floquet.parquet",
        eigen=f"{OUT}/matsuoka/floquet_multipliers.parquet",
    log:
        f"{OUT}/logs/matsuoka_floquet.log",
    benchmark:
        f"{OUT}/benchmarks/matsuoka_floquet.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=stage_config("seed", *MATSUOKA_KEYS),
    script:
        "../scripts/matsuoka_floquet.py"


rule floquet_vs_monte_carlo:
    input:
        summary=rules.matsuoka_floquet.output.summary,
        region=rules.matsuoka_stability_merge.output.region,
    output:
        table=f"{OUT}/matsuoka/floquet_vs_monte_carlo.parquet",
    log:
        f"{OUT}/logs/floquet_vs_monte_carlo.log",
    benchmark:
        f"{OUT}/benchmarks/floquet_vs_monte_carlo.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        "../scripts/floquet_vs_monte_carlo.py"


rule floquet_figure:
    input:
        eigen=rules.matsuoka_floquet.output.eigen,
        summary=rules.matsuoka_floquet.output.summary,
    output:
        png=figure_report(f"{OUT}/figures/matsuoka_floquet.png", "matsuoka_floquet.rst"),
        pdf=f"{OUT}/figures/matsuoka_floquet.pdf",
    log:
        f"{OUT}/logs/floquet_figure.log",
    benchmark:
        f"{OUT}/benchmarks/floquet_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        "../scripts/floquet_figure.py"


rule matsuoka_trajectories:
    output:
        bounces=f"{OUT}/matsuoka/bounces.parquet",
        mcap=f"{OUT}/matsuoka/trajectories.mcap",
    log:
        f"{OUT}/logs/matsuoka_trajectories.log",
    benchmark:
        f"{OUT}/benchmarks/matsuoka_trajectories.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=stage_config(*MATSUOKA_KEYS),
    script:
        "../scripts/matsuoka_trajectories.py"
