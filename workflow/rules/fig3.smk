# Fig. 3: the discretized map against the continuous DOP853 simulator.

FIGURES.append(
    (
        f"{OUT}/figures/fig3.png",
        "Fig. 3: racket amplitude A_k, continuous DOP853 simulation against the discretized map",
    )
)
TABLES += [f"{OUT}/fig3/bounces.parquet", f"{OUT}/fig3/differences.parquet"]


rule fig3_data:
    output:
        bounces=f"{OUT}/fig3/bounces.parquet",
        differences=f"{OUT}/fig3/differences.parquet",
        mcap=f"{OUT}/fig3/trajectories.mcap",
    log:
        f"{OUT}/logs/fig3_data.log",
    benchmark:
        f"{OUT}/benchmarks/fig3_data.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=stage_config(*PHYSICS_KEYS, "simulation", "fig3"),
    script:
        "../scripts/fig3_data.py"


rule fig3_figure:
    input:
        bounces=rules.fig3_data.output.bounces,
    output:
        png=figure_report(f"{OUT}/figures/fig3.png", "fig3.rst"),
        pdf=f"{OUT}/figures/fig3.pdf",
    log:
        f"{OUT}/logs/fig3_figure.log",
    benchmark:
        f"{OUT}/benchmarks/fig3_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        "../scripts/fig3_figure.py"
