# Symbolic Jacobian, fixed points and eigen-analysis (paper Fig. 4 and 5, Section IV.A.1).

FINAL_FIGURES.append(
    (
        fig("fig4"),
        "Fig. 4: phase plane (A_k, v_b(k)) of map trajectories at K_low and K_high, fixed points marked",
    )
)
FINAL_FIGURES.append(
    (
        fig("fig5"),
        "Fig. 5: largest eigenvalue modulus of the reduced map's Jacobian against ball mass",
    )
)
FINAL_TABLES += [
    out("eigen_sweep"),
    out("eigen_attribution"),
    out("phase_plane_fixed_points"),
]


# Depends on no config value: one artifact, keyed by the model structure, serves every run.
rule symbolic_jacobian:
    output:
        pointer=POINTER,
    log:
        f"{SYMBOLIC}/symbolic_jacobian.log",
    benchmark:
        f"{SYMBOLIC}/symbolic_jacobian.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        cache=output_folder("pointer"),
    script:
        STAGE_SCRIPT


rule eigen_sweep:
    input:
        pointer=rules.symbolic_jacobian.output.pointer,
    output:
        sweep=out("eigen_sweep"),
        attribution=out("eigen_attribution"),
    log:
        f"{OUT}/logs/eigen_sweep.log",
    benchmark:
        f"{OUT}/benchmarks/eigen_sweep.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=rule_config("eigen_sweep"),
    script:
        STAGE_SCRIPT


rule phase_plane:
    output:
        trajectories=out("phase_plane_trajectories"),
        fixed_points=out("phase_plane_fixed_points"),
    log:
        f"{OUT}/logs/phase_plane.log",
    benchmark:
        f"{OUT}/benchmarks/phase_plane.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=rule_config("phase_plane"),
    script:
        STAGE_SCRIPT


rule fig4_figure:
    input:
        trajectories=rules.phase_plane.output.trajectories,
        fixed_points=rules.phase_plane.output.fixed_points,
    output:
        png=figure_report(fig("fig4"), "fig4.rst"),
        pdf=fig("fig4", ".pdf"),
    log:
        f"{OUT}/logs/fig4_figure.log",
    benchmark:
        f"{OUT}/benchmarks/fig4_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        STAGE_SCRIPT


rule fig5_figure:
    input:
        sweep=rules.eigen_sweep.output.sweep,
    output:
        png=figure_report(fig("fig5"), "fig5.rst"),
        pdf=fig("fig5", ".pdf"),
    log:
        f"{OUT}/logs/fig5_figure.log",
    benchmark:
        f"{OUT}/benchmarks/fig5_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        STAGE_SCRIPT
