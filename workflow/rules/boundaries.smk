# Stability boundaries by continuation: where, and how, the fixed point of the
# reduced map first loses stability along the gain.

FINAL_FIGURES.append(
    (
        fig("stability_boundaries"),
        "Stability boundaries: the critical gain lambda_c of the first loss of stability against ball mass, "
        "arm stiffness, contact time and Q, by continuation",
    )
)
FINAL_TABLES += [out("boundary_curves"), out("boundary_criticality")]


rule boundary_curves:
    input:
        pointer=POINTER,
    output:
        curves=out("boundary_curves"),
        criticality=out("boundary_criticality"),
    log:
        f"{OUT}/logs/boundary_curves.log",
    benchmark:
        f"{OUT}/benchmarks/boundary_curves.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=rule_config("boundary_curves"),
    script:
        STAGE_SCRIPT


rule stability_boundaries_figure:
    input:
        curves=out("boundary_curves"),
    output:
        png=figure_report(fig("stability_boundaries"), "stability_boundaries.rst"),
        pdf=fig("stability_boundaries", ".pdf"),
    log:
        f"{OUT}/logs/stability_boundaries_figure.log",
    benchmark:
        f"{OUT}/benchmarks/stability_boundaries_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        STAGE_SCRIPT
