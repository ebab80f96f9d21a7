# Optuna sensitivity studies (paper IV.A.2): which parameters move the largest eigenvalue.
# sensitivity.studies independent, sequential, seeded studies (reproducible; claim C4 is
# decided over them), all in one journal (Optuna's file storage, a study per name). The
# trials' timing (not reproducible) stays in the journal, so every Parquet file here is
# the same bytes on every rerun.

FINAL_FIGURES += [
    (
        fig("sensitivity_importances"),
        "Sensitivity: importance of each parameter for the spectral radius at the fixed point, fANOVA and "
        "PED-ANOVA, mean over the independent studies (whiskers: smallest and largest study)",
    ),
    (
        fig("sensitivity_slices"),
        "Sensitivity: spectral radius of every Optuna trial of study 0 against each searched parameter",
    ),
    (
        fig("sensitivity_contour"),
        "Sensitivity: spectral radius over lambda and arm stiffness, from study 0's trials and on a grid at the "
        "defaults",
    ),
    (
        fig("sensitivity_partial_dependence"),
        "Sensitivity: dependence of the spectral radius on lambda and on the arm stiffness (trial bins over "
        "every study)",
    ),
]
FINAL_TABLES += [
    out("sensitivity_trials"),
    out("sensitivity_importances"),
    out("sensitivity_ratio"),
    out("sensitivity_partial_dependence"),
    out("sensitivity_grid"),
]


rule sensitivity_study:
    input:
        pointer=POINTER,
    output:
        journal=out("sensitivity_journal"),
        trials=out("sensitivity_trials"),
    log:
        f"{OUT}/logs/sensitivity_study.log",
    benchmark:
        f"{OUT}/benchmarks/sensitivity_study.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=rule_config("sensitivity_study"),
    script:
        STAGE_SCRIPT


rule sensitivity_importances:
    input:
        trials=rules.sensitivity_study.output.trials,
    output:
        importances=out("sensitivity_importances"),
        ratio=out("sensitivity_ratio"),
    log:
        f"{OUT}/logs/sensitivity_importances.log",
    benchmark:
        f"{OUT}/benchmarks/sensitivity_importances.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=rule_config("sensitivity_importances"),
    script:
        STAGE_SCRIPT


rule sensitivity_partial_dependence:
    input:
        pointer=POINTER,
        trials=rules.sensitivity_study.output.trials,
    output:
        dependence=out("sensitivity_partial_dependence"),
        grid=out("sensitivity_grid"),
    log:
        f"{OUT}/logs/sensitivity_partial_dependence.log",
    benchmark:
        f"{OUT}/benchmarks/sensitivity_partial_dependence.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=rule_config("sensitivity_partial_dependence"),
    script:
        STAGE_SCRIPT


rule sensitivity_importances_figure:
    input:
        importances=rules.sensitivity_importances.output.importances,
        ratio=rules.sensitivity_importances.output.ratio,
    output:
        png=figure_report(fig("sensitivity_importances"), "sensitivity_importances.rst"),
        pdf=fig("sensitivity_importances", ".pdf"),
    log:
        f"{OUT}/logs/sensitivity_importances_figure.log",
    benchmark:
        f"{OUT}/benchmarks/sensitivity_importances_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        STAGE_SCRIPT


rule sensitivity_slices_figure:
    input:
        trials=rules.sensitivity_study.output.trials,
    output:
        png=figure_report(fig("sensitivity_slices"), "sensitivity_slices.rst"),
        pdf=fig("sensitivity_slices", ".pdf"),
    log:
        f"{OUT}/logs/sensitivity_slices_figure.log",
    benchmark:
        f"{OUT}/benchmarks/sensitivity_slices_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        STAGE_SCRIPT


rule sensitivity_contour_figure:
    input:
        trials=rules.sensitivity_study.output.trials,
        grid=rules.sensitivity_partial_dependence.output.grid,
    output:
        png=figure_report(fig("sensitivity_contour"), "sensitivity_contour.rst"),
        pdf=fig("sensitivity_contour", ".pdf"),
    log:
        f"{OUT}/logs/sensitivity_contour_figure.log",
    benchmark:
        f"{OUT}/benchmarks/sensitivity_contour_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        STAGE_SCRIPT


rule sensitivity_partial_dependence_figure:
    input:
        dependence=rules.sensitivity_partial_dependence.output.dependence,
    output:
        png=figure_report(
            fig("sensitivity_partial_dependence"), "sensitivity_partial_dependence.rst"
        ),
        pdf=fig("sensitivity_partial_dependence", ".pdf"),
    log:
        f"{OUT}/logs/sensitivity_partial_dependence_figure.log",
    benchmark:
        f"{OUT}/benchmarks/sensitivity_partial_dependence_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        STAGE_SCRIPT
