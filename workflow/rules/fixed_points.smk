# Symbolic Jacobian, fixed points and eigen-analysis (paper Fig. 4 and 5, Section IV.A.1).

FIGURES.append(
    (
        f"{OUT}/figures/fig4.png",
        "Fig. 4: phase plane (A_k, v_b(k)) of map trajectories at K_low and K_high, fixed points marked",
    )
)
FIGURES.append(
    (
        f"{OUT}/figures/fig5.png",
        "Fig. 5: largest eigenvalue modulus of the reduced map's Jacobian against ball mass",
    )
)
TABLES += [
    f"{OUT}/eigen/sweep.parquet",
    f"{OUT}/eigen/attribution.parquet",
    f"{OUT}/phase_plane/fixed_points.parquet",
]


# Depends on no config value: one artifact, keyed by the model structure, serves every run.
rule symbolic_jacobian:
    output:
        pointer="results/symbolic/current.json",
    log:
        "results/symbolic/symbolic_jacobian.log",
    benchmark:
        "results/symbolic/symbolic_jacobian.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        cache=output_folder("pointer"),
    script:
        "../scripts/symbolic_jacobian.py"


rule eigen_sweep:
    input:
        pointer=rules.symbolic_jacobian.output.pointer,
    output:
        sweep=f"{OUT}/eigen/sweep.parquet",
        attribution=f"{OUT}/eigen/attribution.parquet",
    log:
        f"{OUT}/logs/eigen_sweep.log",
    benchmark:
        f"{OUT}/benchmarks/eigen_sweep.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=stage_config(*PHYSICS_KEYS, "eigen_sweep"),
    script:
        "../scripts/eigen_sweep.py"


rule phase_plane:
    output:
        trajectories=f"{OUT}/phase_plane/trajectories.parquet",
        fixed_points=f"{OUT}/phase_plane/fixed_points.parquet",
    log:
        f"{OUT}/logs/phase_plane.log",
    benchmark:
        f"{OUT}/benchmarks/phase_plane.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=stage_config(*PHYSICS_KEYS, "phase_plane"),
    script:
        "../scripts/phase_plane.py"


rule fig4_figure:
    input:
        trajectories=rules.phase_plane.output.trajectories,
        fixed_points=rules.phase_plane.output.fixed_points,
    output:
        png=figure_report(f"{OUT}/figures/fig4.png", "fig4.rst"),
        pdf=f"{OUT}/figures/fig4.pdf",
    log:
        f"{OUT}/logs/fig4_figure.log",
    benchmark:
        f"{OUT}/benchmarks/fig4_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        "../scripts/fig4_figure.py"


rule fig5_figure:
    input:
        sweep=rules.eigen_sweep.output.sweep,
    output:
        png=figure_report(f"{OUT}/figures/fig5.png", "fig5.rst"),
        pdf=f"{OUT}/figures/fig5.pdf",
    log:
        f"{OUT}/logs/fig5_figure.log",
    benchmark:
        f"{OUT}/benchmarks/fig5_figure.tsv"
    conda:
        "../envs/bbstudy.yaml"
    script:
        "../scripts/fig5_figure.py"
