# The Matsuoka closed loop (paper Fig. 1, 7; MODEL 8): calibration report, stability
# region (Fig. 7) and its comparison with Fig. 8, Floquet multipliers, MCAP trajectories.

MATSUOKA_SHARDS = range(config["matsuoka"]["stability_region"]["shards"])

FINAL_FIGURES.append(
    (
        fig("fig7"),
        "Fig. 7: success fraction and highest target height reached by at least one random start, Matsuoka loop",
    )
)
FINAL_FIGURES.append(
    (
        fig("fig7_vs_fig8"),
        "Fig. 7 against Fig. 8: Matsuoka loop and simplified model",
    )
)
FINAL_FIGURES.append(
    (
        fig("matsuoka_floquet"),
        "Floquet multipliers of the Matsuoka loop and the simplified map's eigenvalues",
    )
)
# The configured values are checked in every rebuild (rule matsuoka_calibration_check);
# the search (rule matsuoka_calibration, `make calibrate`) joins the default target only
# when the config's physics is not the one they were calibrated for
# (matsuoka.calibration.calibrated_for; bbstudy.config.calibration).
CALIBRATION_CURRENT = calibration_current(config)
if not CALIBRATION_CURRENT:
    FINAL_TABLES.append(out("matsuoka_calibration_report"))
FINAL_TABLES += [
    out("matsuoka_calibration_check"),
    out("matsuoka_region"),
    out("matsuoka_highest"),
    out("matsuoka_success"),
    out("matsuoka_vs_simplified"),
    out("matsuoka_vs_simplified_summary"),
    out("matsuoka_floquet"),
    out("matsuoka_floquet_multipliers"),
    out("floquet_vs_monte_carlo"),
    out("matsuoka_bounces"),
]


rule matsuoka_calibration:
    output:
        report=out("matsuoka_calibration_report"),
        trials=out("matsuoka_calibration_trials"),
        values=out("matsuoka_calibrated_values"),
    log:
        f"{OUT}/logs/matsuoka_calibration.log",
    benchmark:
        f"{OUT}/benchmarks/matsuoka_calibration.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=rule_config("matsuoka_calibration"),
    script:
        STAGE_SCRIPT


rule matsuoka_calibration_check:
    output:
        check=out("matsuoka_calibration_check"),
    log:
        f"{OUT}/logs/matsuoka_calibration_check.log",
    benchmark:
        f"{OUT}/benchmarks/matsuoka_calibration_check.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=rule_config("matsuoka_calibration_check"),
    script:
        STAGE_SCRIPT


rule matsuoka_stability_shard:
    output:
        region=out("matsuoka_shard"),
    log:
        f"{OUT}/logs/matsuoka_stability_shard_{{shard}}.log",
    benchmark:
        f"{OUT}/benchmarks/matsuoka_stability_shard_{{shard}}.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=rule_config("matsuoka_stability_shard"),
        shards=config["matsuoka"]["stability_region"]["shards"],
    script:
        STAGE_SCRIPT


rule matsuoka_stability_merge:
    input:
        shards=expand(out("matsuoka_shard"), shard=MATSUOKA_SHARDS),
    output:
        region=out("matsuoka_region"),
        highest=out("matsuoka_highest"),
        success=out("matsuoka_success"),
    log:
        f"{OUT}/logs/matsuoka_stability_merge.log",
    benchmark:
        f"{OUT}/benchmarks/matsuoka_stability_merge.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=rule_config("matsuoka_stability_merge"),
    script:
        STAGE_SCRIPT


rule matsuoka_vs_simplified:
    input:
        highest=rules.matsuoka_stability_merge.output.highest,
        simplified=out("stability_highest"),
    output:
        comparison=out("matsuoka_vs_simplified"),
        summary=out("matsuoka_vs_simplified_summary"),
    log:
        f"{OUT}/logs/matsuoka_vs_simplified.log",
    benchmark:
        f"{OUT}/benchmarks/matsuoka_vs_simplified.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        STAGE_SCRIPT


rule fig7_figure:
    input:
        highest=rules.matsuoka_stability_merge.output.highest,
        success=rules.matsuoka_stability_merge.output.success,
    output:
        png=figure_report(fig("fig7"), "fig7.rst"),
        pdf=fig("fig7", ".pdf"),
    log:
        f"{OUT}/logs/fig7_figure.log",
    benchmark:
        f"{OUT}/benchmarks/fig7_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        STAGE_SCRIPT


rule fig7_vs_fig8_figure:
    input:
        comparison=rules.matsuoka_vs_simplified.output.comparison,
    output:
        png=figure_report(fig("fig7_vs_fig8"), "fig7_vs_fig8.rst"),
        pdf=fig("fig7_vs_fig8", ".pdf"),
    log:
        f"{OUT}/logs/fig7_vs_fig8_figure.log",
    benchmark:
        f"{OUT}/benchmarks/fig7_vs_fig8_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        STAGE_SCRIPT


rule matsuoka_floquet:
    output:
        summary=out("matsuoka_floquet"),
        eigen=out("matsuoka_floquet_multipliers"),
    log:
        f"{OUT}/logs/matsuoka_floquet.log",
    benchmark:
        f"{OUT}/benchmarks/matsuoka_floquet.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=rule_config("matsuoka_floquet"),
    script:
        STAGE_SCRIPT


rule floquet_vs_monte_carlo:
    input:
        summary=rules.matsuoka_floquet.output.summary,
        region=rules.matsuoka_stability_merge.output.region,
    output:
        table=out("floquet_vs_monte_carlo"),
    log:
        f"{OUT}/logs/floquet_vs_monte_carlo.log",
    benchmark:
        f"{OUT}/benchmarks/floquet_vs_monte_carlo.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        STAGE_SCRIPT


rule floquet_figure:
    input:
        eigen=rules.matsuoka_floquet.output.eigen,
        summary=rules.matsuoka_floquet.output.summary,
    output:
        png=figure_report(fig("matsuoka_floquet"), "matsuoka_floquet.rst"),
        pdf=fig("matsuoka_floquet", ".pdf"),
    log:
        f"{OUT}/logs/floquet_figure.log",
    benchmark:
        f"{OUT}/benchmarks/floquet_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        STAGE_SCRIPT


rule matsuoka_trajectories:
    output:
        bounces=out("matsuoka_bounces"),
        mcap=out("matsuoka_trajectories"),
    log:
        f"{OUT}/logs/matsuoka_trajectories.log",
    benchmark:
        f"{OUT}/benchmarks/matsuoka_trajectories.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=rule_config("matsuoka_trajectories"),
    script:
        STAGE_SCRIPT
