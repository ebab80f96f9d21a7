"""The Markdown report of a run (bbstudy.report.markdown), from tiny tables written with
provenance: every figure and table is named, cells are escaped, the write is atomic."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import yaml

from bbstudy.config import config_hash
from bbstudy.io.paths import OUTPUTS
from bbstudy.io.tables import write_table
from bbstudy.report.markdown import SHORT_HASH, render_report, summarize_table, write_report

CFG = {"run": "tiny", "seed": 7, "ball": {"mass": 0.05}, "control": {"gain": 0.1, "target_height": 0.5}}


@pytest.fixture
def run(tmp_path):
    """A run folder with two tables: one computed with the run's config, one with another
    ball mass (a stage that does not depend on it, so it was not recomputed)."""
    out = tmp_path / "results" / "tiny"
    (out / "stability").mkdir(parents=True)
    (out / "eigen").mkdir()
    highest = out / OUTPUTS["stability_highest"]
    sweep = out / OUTPUTS["eigen_sweep"]
    write_table(
        pd.DataFrame(
            {
                "ball_mass": [0.02, 0.05, 0.1],
                "stiffness_level": ["low", "high", "low"],
                "highest_height": [0.6, 1.0, float("nan")],
            }
        ),
        highest,
        CFG,
        seed=11,
        extra={"stage": "stability_region"},
    )
    other = {**CFG, "ball": {"mass": 0.07}}
    write_table(pd.DataFrame({"gain": [0.1], "spectral_radius": [0.8]}), sweep, other, extra={"stage": "eigen|sweep"})
    figures = [
        (str(out / "figures" / "fig8.png"), "Fig. 8: stability region | simplified model"),
        (str(out / "figures" / "fig5.png"), "Fig. 5: largest eigenvalue modulus"),
    ]
    return out, figures, [highest, sweep]


def _section(text, title):
    """The lines of section ``## title`` (up to the next ``## ``)."""
    body = text.split(f"\n## {title}\n", 1)[1]
    return body.split("\n## ", 1)[0].strip("\n").split("\n")


def test_summarize_table_reads_the_provenance(run):
    _, _, (highest, sweep) = run
    s = summarize_table(highest)
    assert (s["rows"], s["columns"]) == (3, ["ball_mass", "stiffness_level", "highest_height"])
    assert (s["stage"], s["seed"]) == ("stability_region", "11")
    assert s["config"] == CFG and s["config_hash"] == config_hash(CFG)
    assert s["version"] != "none" and "numpy" in s["versions"]
    assert summarize_table(sweep)["seed"] == "none"  # a stage that draws no random numbers


def test_a_table_without_provenance_says_none(tmp_path):
    path = tmp_path / "plain.parquet"
    pd.DataFrame({"x": [1]}).to_parquet(path)
    s = summarize_table(path)
    assert (s["stage"], s["seed"], s["config_hash"], s["config"], s["versions"]) == ("none", "none", "none", {}, {})


def test_report_names_every_figure_and_table(run):
    out, figures, tables = run
    text = render_report(out / "report.md", figures, tables, "tiny", CFG)
    assert text.startswith("# bbstudy report: run `tiny`\n") and text.endswith("```\n")
    assert f"- Config hash: `{config_hash(CFG)}`" in text
    assert "- 2 figure(s), 2 table(s)" in text
    fig_lines = _section(text, "Figures")
    for name, (_, caption) in zip(("fig8", "fig5"), figures, strict=True):
        assert f"### {caption}" in fig_lines
        png, pdf = f"figures/{name}.png", f"figures/{name}.pdf"
        assert f"Files: [`{png}`]({png}), [`{pdf}`]({pdf})" in fig_lines
    # links are relative to the report's folder
    assert "![Fig. 5: largest eigenvalue modulus](figures/fig5.png)" in fig_lines
    computed = _section(text, "What was computed")
    rows = [ln for ln in computed if ln.startswith("| [`")]
    assert [r.split("`")[1] for r in rows] == ["stability/highest.parquet", "eigen/sweep.parquet"]
    assert "- `stability/highest.parquet`: `ball_mass`, `stiffness_level`, `highest_height`" in computed
    assert "- `eigen/sweep.parquet`: `gain`, `spectral_radius`" in computed


def test_report_table_rows_hold_stage_rows_seed_and_hash(run):
    out, figures, tables = run
    text = render_report(out / "report.md", figures, tables, "tiny", CFG)
    computed = _section(text, "What was computed")
    short = config_hash(CFG)[:SHORT_HASH]
    assert (
        f"| [`stability/highest.parquet`](stability/highest.parquet) | stability_region | 3 | 3 | 11 | `{short}` |"
    ) in computed
    # the other table: computed with another ball mass, marked and explained
    sweep_row = next(ln for ln in computed if "eigen/sweep.parquet" in ln and ln.startswith("|"))
    assert sweep_row.endswith(" (differs) |") and "| 1 | 2 | none |" in sweep_row
    assert "- `eigen/sweep.parquet`: differs in `ball.mass`" in computed
    assert not any("stability/highest.parquet`: differs" in ln for ln in computed)


def test_report_escapes_markdown_in_table_cells_and_alt_text(run):
    out, figures, tables = run
    text = render_report(out / "report.md", figures, tables, "tiny", CFG)
    # a pipe would end the table cell (stage) or the alt text's cell
    assert "| eigen\\|sweep |" in text
    assert "![Fig. 8: stability region \\| simplified model](figures/fig8.png)" in text
    # every row of the table has the header's 6 cells
    computed = _section(text, "What was computed")
    table = [ln for ln in computed if ln.startswith("|")]
    assert len(table) == 4
    for ln in table:
        assert ln.replace("\\|", "").count("|") == 7, ln


def test_a_caption_with_a_line_break_stays_one_heading(run):
    out, _, _ = run
    text = render_report(
        out / "report.md", [(str(out / "figures" / "fig3.png"), "Fig. 3:\nsecond line")], [], "tiny", CFG
    )
    headings = [ln for ln in text.split("\n") if ln.startswith("### ")]
    assert headings == ["### Fig. 3: second line"]


def test_report_has_the_config_claims_and_findings(run, tmp_path):
    out, figures, tables = run
    claims = tmp_path / "claims.md"
    claims.write_text("| claim | verdict |\n|---|---|\n| C1 | reproduced |\n", encoding="utf-8")
    text = render_report(out / "report.md", figures, tables, "tiny", CFG, claims_markdown=claims)
    assert _section(text, "Claims of the paper") == ["| claim | verdict |", "|---|---|", "| C1 | reproduced |"]
    assert _section(text, "Beyond the claims") == ["No findings tables in this run."]
    config = _section(text, "Configuration")
    assert config[0] == "```yaml" and config[-1] == "```"
    assert yaml.safe_load("\n".join(config[1:-1])) == CFG
    # the section order of the report
    heads = [ln for ln in text.split("\n") if ln.startswith("## ")]
    assert heads == [
        "## Claims of the paper",
        "## Beyond the claims",
        "## Figures",
        "## What was computed",
        "## Configuration",
    ]


def test_report_has_the_readings_findings_after_the_claims(run, tmp_path):
    out, figures, tables = run
    readings = tmp_path / "findings.md"
    readings.write_text("| claim | reproduced under |\n|---|---|\n| C1 | `default` |\n", encoding="utf-8")
    text = render_report(out / "report.md", figures, tables, "tiny", CFG, readings_markdown=readings)
    section = _section(text, "Readings of the paper")
    assert section == ["| claim | reproduced under |", "|---|---|", "| C1 | `default` |"]
    heads = [ln for ln in text.split("\n") if ln.startswith("## ")]
    assert heads[:2] == ["## Readings of the paper", "## Beyond the claims"]


def test_findings_come_from_the_run_folder(run):
    out, figures, tables = run
    summary = pd.DataFrame(
        {"stiffness_level": ["low", "low"], "agreement": ["both_stable", "stable_but_basin_missed"], "points": [5, 2]}
    )
    write_table(summary, out / OUTPUTS["theory_vs_simulation_summary"], CFG)
    findings = " ".join(_section(render_report(out / "report.md", figures, tables, "tiny", CFG), "Beyond the claims"))
    assert "Theory against simulation" in findings
    assert "low stiffness: both_stable 5, stable_but_basin_missed 2 of 7 (2 where no start found the basin)" in findings


def test_report_without_tables_or_figures(tmp_path):
    text = render_report(tmp_path / "report.md", [], [], "empty", CFG)
    assert "- 0 figure(s), 0 table(s)" in text
    assert _section(text, "What was computed") == ["No tables."]
    assert not any(ln.startswith(("### ", "![")) for ln in text.split("\n"))
    assert "- Code:" not in text  # no table, so no provenance to take the version from


def test_the_same_inputs_give_the_same_bytes(run):
    out, figures, tables = run
    a = render_report(out / "report.md", figures, tables, "tiny", CFG)
    b = render_report(out / "report.md", figures, tables, "tiny", dict(reversed(list(CFG.items()))))
    assert a.split("\n## Configuration\n")[0] == b.split("\n## Configuration\n")[0]  # the hash ignores key order
    assert a == render_report(out / "report.md", figures, tables, "tiny", CFG)


def test_write_report_writes_what_render_report_renders(run):
    out, figures, tables = run
    path = out / "report.md"
    write_report(path, figures, tables, "tiny", CFG)
    assert path.read_text(encoding="utf-8") == render_report(path, figures, tables, "tiny", CFG)
    assert sorted(p.name for p in out.iterdir()) == ["eigen", "report.md", "stability"]  # no temporary left


def test_write_report_is_atomic(run, monkeypatch):
    out, figures, tables = run
    path = out / "report.md"
    path.write_text("old report\n", encoding="utf-8")
    # a table that cannot be read: nothing is written
    with pytest.raises(FileNotFoundError):
        write_report(path, figures, [*tables, out / "missing.parquet"], "tiny", CFG)
    assert path.read_text(encoding="utf-8") == "old report\n"

    # the write fails half-way: the old report stays, and no temporary file is left
    real = Path.write_text

    def half(self, text, *args, **kwargs):
        real(self, text[: len(text) // 2], *args, **kwargs)
        raise OSError("disk full")

    monkeypatch.setattr(Path, "write_text", half)
    with pytest.raises(OSError, match="disk full"):
        write_report(path, figures, tables, "tiny", CFG)
    monkeypatch.undo()
    assert path.read_text(encoding="utf-8") == "old report\n"
    assert sorted(p.name for p in out.iterdir()) == ["eigen", "report.md", "stability"]


def test_write_report_needs_the_folder(tmp_path):
    with pytest.raises(FileNotFoundError):
        write_report(tmp_path / "no" / "report.md", [], [], "tiny", CFG)
    assert not (tmp_path / "no").exists()


def test_report_claims_section_renders_the_specs(run, tmp_path, default_config):
    """The report's claims are the claims table rendered from the specs: every claim with
    its metric, interval, verdict and reason."""
    from bbstudy.claims.evaluate import evaluate_claims
    from bbstudy.claims.specs import CLAIMS
    from bbstudy.claims.verdicts import claims_markdown

    out, figures, tables = run
    table = evaluate_claims({}, default_config)
    claims = tmp_path / "claims.md"
    claims.write_text(claims_markdown(table, "tiny", "0" * 64, "none"), encoding="utf-8")
    section = " ".join(
        _section(render_report(out / "report.md", figures, tables, "tiny", CFG, claims), "Claims of the paper")
    )
    for spec in CLAIMS:
        assert f"| {spec.id} ({spec.section}) |" in section
        assert f"- **{spec.id}** (not_testable): " in section
    assert "value [interval] (n)" in section and "inconclusive" in section
