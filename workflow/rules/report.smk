# The run's Markdown report: every figure with its caption and, read back from the
# provenance of the tables, what was computed with which config. Depends on the whole
# config (its hash is the run's), so any what-if change rewrites it; it takes a second.
REPORT = f"{OUT}/report.md"


localrules:
    all,
    report,


rule report:
    input:
        figures=[png for png, _ in FIGURES],
        tables=TABLES,
        claims=CLAIMS_MD,
    output:
        report(REPORT, caption="../report/report_md.rst", category="Summary"),
    log:
        f"{OUT}/logs/report.log",
    benchmark:
        f"{OUT}/benchmarks/report.tsv"
    conda:
        "../envs/bbstudy.yaml"
    params:
        figures=FIGURES,
        run=RUN,
        config=config,
    script:
        "../scripts/report.py"
