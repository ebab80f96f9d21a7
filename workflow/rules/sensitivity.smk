# Optuna sensitivity study (paper IV.A.2): which parameters move the largest eigenvalue.
# One sequential, seeded study (reproducible); the journal is Optuna's file storage. The
# trials' timing (not reproducible) stays in the journal, so every Parquet file here is
# the same bytes on every rerun.

FIGURES += [
    (
        f"{OUT}/figures/sensitivity_importances.png",
        "Sensitivity: importance of each parameter for the spectral radius at the fixed point, fANOVA and PED-ANOVA",
    ),
    (
        f"{OUT}/figures/sensitivity_slices.png",
        "Sensitivity: spectral radius of every Optuna trial against each searched parameter",
    ),
    (
        f"{OUT}/figures/sensitivity_contour.png",
        "Sensitivity: spectral radius over lambda and arm stiffness, from the trials and on a grid at the defaults",
    ),
    (
        f"{OUT}/figures/sensitivity_partial_dependence.png",
        "Sensitivity: dependence of the spectral radius on lambda and on the arm stiffness",
    ),
]
TABLES += [
    f"{OUT}/sensitivity/trials.parquet",
    f"{OUT}/sensitivity/importances.parquet",
    f"{OUT}/sensitivity/importance_ratio.parquet",
    f"{OUT}/sensitivity/partial_dependence.parquet",
    f"{OUT}/sensitivity/grid.parquet",
]

# The trials depend on the root seed, the physics and the sensitivity section.
SENSITIVITY_KEYS = ("seed", *PHYSICS_KEYS, "sensitivity")


rule sensitivity_study:
    input:
        pointer=rules.symbolic_jacobian.output.pointer,
    output:
        journal=f"{OUT}/sensitivity/journal.log",
        trials=f"{OUT}/sensitivity/trials.parquet",
    log:
        f"{OUT}/logs/sensitivity_study.log",
    benchmark:
        f"{OUT}/benchmarks/sensitivity_study.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=stage_config(*SENSITIVITY_KEYS),
    script:
        "../scripts/sensitivity_study.py"


rule sensitivity_importances:
    input:
        trials=rules.sensitivity_study.output.trials,
    output:
        importances=f"{OUT}/sensitivity/importances.parquet",
        ratio=f"{OUT}/sensitivity/importance_ratio.parquet",
    log:
        f"{OUT}/logs/sensitivity_importances.log",
    benchmark:
        f"{OUT}/benchmarks/sensitivity_importances.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=stage_config(*SENSITIVITY_KEYS),
    script:
        "../scripts/sensitivity_importances.py"


rule sensitivity_partial_dependence:
    input:
        pointer=rules.symbolic_jacobian.output.pointer,
        trials=rules.sensitivity_study.output.trials,
    output:
        dependence=f"{OUT}/sensitivity/partial_dependence.parquet",
        grid=f"{OUT}/sensitivity/grid.parquet",
    log:
        f"{OUT}/logs/sensitivity_partial_dependence.log",
    benchmark:
        f"{OUT}/benchmarks/sensitivity_partial_dependence.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=stage_config(*SENSITIVITY_KEYS),
    script:
        "../scripts/sensitivity_partial_dependence.py"


rule sensitivity_importances_figure:
    input:
        importances=rules.sensitivity_importances.output.importances,
        ratio=rules.sensitivity_importances.output.ratio,
    output:
        png=figure_report(
            f"{OUT}/figures/sensitivity_importances.png", "sensitivity_importances.rst"
        ),
        pdf=f"{OUT}/figures/sensitivity_importances.pdf",
    log:
        f"{OUT}/logs/sensitivity_importances_figure.log",
    benchmark:
        f"{OUT}/benchmarks/sensitivity_importances_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        "../scripts/sensitivity_importances_figure.py"


rule sensitivity_slices_figure:
    input:
        trials=rules.sensitivity_study.output.trials,
    output:
        png=figure_report(
            f"{OUT}/figures/sensitivity_slices.png", "sensitivity_slices.rst"
        ),
        pdf=f"{OUT}/figures/sensitivity_slices.pdf",
    log:
        f"{OUT}/logs/sensitivity_slices_figure.log",
    benchmark:
        f"{OUT}/benchmarks/sensitivity_slices_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        "../scripts/sensitivity_slices_figure.py"


rule sensitivity_contour_figure:
    input:
        trials=rules.sensitivity_study.output.trials,
        grid=rules.sensitivity_partial_dependence.output.grid,
    output:
        png=figure_report(
            f"{OUT}/figures/sensitivity_contour.png", "sensitivity_contour.rst"
        ),
        pdf=f"{OUT}/figures/sensitivity_contour.pdf",
    log:
        f"{OUT}/logs/sensitivity_contour_figure.log",
    benchmark:
        f"{OUT}/benchmarks/sensitivity_contour_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        "../scripts/sensitivity_contour_figure.py"


rule sensitivity_partial_dependence_figure:
    input:
        dependence=rules.sensitivity_partial_dependence.output.dependence,
    output:
        png=figure_report(
            f"{OUT}/figures/sensitivity_partial_dependence.png",
            "sensitivity_partial_dependence.rst",
        ),
        pdf=f"{OUT}/figures/sensitivity_partial_dependence.pdf",
    log:
        f"{OUT}/logs/sensitivity_partial_dependence_figure.log",
    benchmark:
        f"{OUT}/benchmarks/sensitivity_partial_dependence_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        "../scripts/sensitivity_partial_dependence_figure.py"
