# Fig. 3: the discretized map against the continuous DOP853 simulator.

FINAL_FIGURES.append(
    (
        fig("fig3"),
        "Fig. 3: racket amplitude A_k, continuous DOP853 simulation against the discretized map",
    )
)
FINAL_TABLES += [out("fig3_bounces"), out("fig3_differences")]


rule fig3_data:
    output:
        bounces=out("fig3_bounces"),
        differences=out("fig3_differences"),
        mcap=out("fig3_trajectories"),
    log:
        f"{OUT}/logs/fig3_data.log",
    benchmark:
        f"{OUT}/benchmarks/fig3_data.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=rule_config("fig3_data"),
    script:
        STAGE_SCRIPT


rule fig3_figure:
    input:
        bounces=rules.fig3_data.output.bounces,
    output:
        png=figure_report(fig("fig3"), "fig3.rst"),
        pdf=fig("fig3", ".pdf"),
    log:
        f"{OUT}/logs/fig3_figure.log",
    benchmark:
        f"{OUT}/benchmarks/fig3_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        STAGE_SCRIPT
