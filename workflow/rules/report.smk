# The run's Markdown report: every figure with its caption and, read back from the
# provenance of the tables, what was computed with which config. Depends on the whole
# config (its hash is the run's), so any what-if change rewrites it; it takes a second.
# Its inputs and captions are read by functions once every stage file is included.


localrules:
    all,
    report,


rule report:
    input:
        figures=lambda wildcards: [png for png, _ in FINAL_FIGURES],
        tables=lambda wildcards: FINAL_TABLES,
        claims=out("claims_markdown"),
        readings=lambda wildcards: READINGS_FINDINGS,
        nearest=lambda wildcards: NEAREST_FINDINGS,
    output:
        markdown=report(
            out("report"), caption="../report/report_md.rst", category="Summary"
        ),
    log:
        f"{OUT}/logs/report.log",
    benchmark:
        f"{OUT}/benchmarks/report.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        stage=config,
        captions=lambda wildcards: FINAL_FIGURES,
    script:
        STAGE_SCRIPT
