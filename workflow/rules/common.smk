# Shared definitions: the run folder, the config slices each stage depends on and the
# lists of final products that `rule all` and the reports take.
RUN = config["run"]
OUT = f"results/{RUN}"

# Config sections every physics stage depends on.
PHYSICS_KEYS = ("gravity", "ball", "racket", "arm", "impact", "control", "study")

# Every stage file appends its final products here; `rule all` and the report take them.
FIGURES = []  # (path, caption) of each PNG figure; the PDF sits beside it
TABLES = []  # Parquet tables that are final products


def stage_config(*keys):
    """The config values a stage depends on, passed through `params:` so that changing
    one of them (and only those) reruns the stage."""
    return {key: config[key] for key in keys}


def figure_report(path, caption_file, category="Figures"):
    """Mark a figure output for the HTML report (`snakemake --report ...`).

    `caption_file` is the name of a reStructuredText caption in workflow/report/; the
    path is relative to workflow/rules/, where every stage file lives."""
    return report(path, caption=f"../report/{caption_file}", category=category)
