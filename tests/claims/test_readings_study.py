"""The readings study: which tables a reading computes, what it reruns on, which it
inherits, the matrix and its findings, the stage's all-or-none output."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from bbstudy.claims.readings import (
    MATRIX_COLUMNS,
    inherited_tables,
    primary_measurement,
    reading_claims_table,
    readings_findings,
    readings_matrix,
)
from bbstudy.claims.rules import Check, ClaimSpec, Measurement, above
from bbstudy.claims.specs import CLAIMS, SOURCE_TABLES
from bbstudy.config import load_config, merge_config, validate_config
from bbstudy.config.readings import apply_reading, included_readings
from bbstudy.config.stages import (
    READING_TABLES,
    STAGE_KEYS,
    reading_dependencies,
    reading_slice,
    recomputed_tables,
    stage_slice,
)
from bbstudy.model.readings import CONTRADICTS, contradicted_sentences

ROOT = Path(__file__).resolve().parents[2]
SIMPLIFIED = tuple(t for t in READING_TABLES if t != "matsuoka_highest")
TH = load_config()["claims"]


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def with_reading(cfg, **overrides):
    """``cfg`` with one more reading ``extra`` of these overrides, and that reading applied."""
    both = validate_config(merge_config(cfg, {"readings": {"extra": overrides}}))
    return both, apply_reading(both, "extra")


# ------------------------------------------------------------ what a reading recomputes


def test_the_reading_tables_are_the_claims_tables():
    assert set(READING_TABLES) == set(SOURCE_TABLES)
    assert all(rule in STAGE_KEYS for rules in READING_TABLES.values() for rule in rules)


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        ({}, ()),
        # an arm option: every table, the Matsuoka loop's too (its arm in contact is the same arm)
        ({"arm.damping_rule": "damping_ratio"}, tuple(READING_TABLES)),
        ({"arm.law": "anchored"}, tuple(READING_TABLES)),
        # the simplified model's racket in flight: every table but the Matsuoka loop's
        ({"racket.flight": "persist", "racket.flight_stiffness": "low"}, SIMPLIFIED),
        # and its Matsuoka counterpart, the loop's stiffness in flight
        ({"matsuoka.arm.stiffness_schedule": "always"}, ("matsuoka_highest",)),
        # a ball property both models read
        ({"ball.quality_factor": 2.0}, tuple(READING_TABLES)),
        # the perturbation: Fig. 6's limit cases and the boundaries' perturbed masses only
        ({"perturbation.factor": 0.75}, ("limit_cases", "boundary_curves")),
        ({"matsuoka.laws.gain": 0.25}, ("matsuoka_highest",)),
        ({"fig3.bounces": 7}, ("fig3_differences",)),
        # a verdict threshold recomputes no table (the claims rule reads it)
        ({"claims.c1_fixed_tolerance": 1e-6}, ()),
    ],
)
def test_a_reading_recomputes_the_tables_whose_config_it_changes(cfg, overrides, expected):
    main, reading = with_reading(cfg, **overrides)
    assert recomputed_tables(main, reading) == expected


def test_the_matsuoka_slices_leave_out_what_the_loop_does_not_read(cfg):
    """Mutation check of the ignored keys (the options registry's NOT_MATSUOKA): the
    racket's flight and the actuator cap are in the Matsuoka rules' sections but not in
    their slice, while the arm's options are."""
    sliced = stage_slice(cfg, "matsuoka_stability_shard")
    assert "flight" not in sliced["racket"] and "flight_stiffness" not in sliced["racket"]
    assert sliced["actuator"] == {}
    assert sliced["arm"]["damping_rule"] == cfg["arm"]["damping_rule"] and sliced["arm"]["law"] == cfg["arm"]["law"]
    assert "flight" in stage_slice(cfg, "stability_region_shard")["racket"]
    _, reading = with_reading(cfg, **{"arm.damping": 4.0})
    assert reading_slice(reading, "matsuoka_highest") != reading_slice(cfg, "matsuoka_highest")


def test_an_unknown_rule_has_no_slice(cfg):
    with pytest.raises(KeyError, match="no config slice for rule 'figure9'; known: "):
        stage_slice(cfg, "figure9")


def test_a_reading_depends_on_its_overrides_and_its_tables_config_only(cfg):
    main, _ = with_reading(cfg, **{"perturbation.factor": 0.75})
    base = reading_dependencies(main, "extra")
    assert base["readings"] == {"extra": {"perturbation.factor": 0.75}}
    # its own overrides, and a section its tables read: a new slice
    mine, _ = with_reading(cfg, **{"perturbation.factor": 0.7})
    assert reading_dependencies(mine, "extra") != base
    moved = validate_config(merge_config(main, {"boundaries": {"gain": {"scan": 50}}}))
    assert reading_dependencies(moved, "extra") != base
    # another reading's overrides, a section none of its tables reads: the same slice
    other = validate_config(merge_config(main, {"readings": {"q_low": {"ball.quality_factor": 3.0}}}))
    assert reading_dependencies(other, "extra") == base
    fig3 = validate_config(merge_config(main, {"fig3": {"bounces": 7}}))
    assert reading_dependencies(fig3, "extra") == base


def test_every_rule_passes_the_slice_of_its_own_stage():
    """A rule's ``rule_config("name")`` names the rule it sits in (the one list of
    bbstudy.config.stages is what reruns each stage, and what the readings reuse by)."""
    found = 0
    for path in sorted((ROOT / "workflow" / "rules").glob("*.smk")):
        rule = None
        for line in path.read_text().splitlines():
            if m := re.match(r"(?:rule|checkpoint) (\w+):", line):
                rule = m.group(1)
            if m := re.search(r'rule_config\("(\w+)"\)', line):
                assert m.group(1) == rule, f"{path.name}: rule {rule} passes the slice of {m.group(1)}"
                found += 1
    assert found == len(STAGE_KEYS)


def test_the_stage_includes_the_configured_readings_in_order(cfg):
    assert included_readings(cfg) == tuple(cfg["readings"])
    some = validate_config(merge_config(cfg, {"readings_stage": {"include": ["q_low", "default"]}}))
    assert included_readings(some) == ("q_low", "default")


# --------------------------------------------------------------- the matrix, findings


def _measured(value, low=math.nan, high=math.nan):
    return lambda t, th, interval: Measurement(value, low, high, n=3)


def test_the_cell_shows_the_check_with_an_interval():
    spec = ClaimSpec(
        "CX",
        "s",
        "statement",
        (
            Check("plain", "d", _measured(1.0), above("t"), ("a",)),
            Check("monte_carlo", "d", _measured(2.0, 1.5, 2.5), above("t"), ("a",)),
        ),
    )
    name, m = primary_measurement(spec, {"a": pd.DataFrame()}, {"t": 0.0}, None)
    assert (name, m.value) == ("monte_carlo", 2.0)
    # without its table: the first check, unmeasured
    assert primary_measurement(spec, {}, {"t": 0.0}, None) == ("plain", None)
    # a check that does not pass is the cell's number: what keeps the claim from passing
    assert primary_measurement(spec, {"a": pd.DataFrame()}, {"t": 1.0}, None)[0] == "plain"
    assert primary_measurement(spec, {"a": pd.DataFrame()}, {"t": 3.0}, None)[0] == "monte_carlo"


def _claims(reading, verdicts, recomputed="", inherited=False):
    return pd.DataFrame(
        {
            "reading": reading,
            "claim": [f"C{i + 1}" for i in range(len(verdicts))],
            "check": "main",
            "metric": "a metric",
            "metric_value": np.arange(len(verdicts), dtype=float),
            "interval_low": math.nan,
            "interval_high": math.nan,
            "verdict": verdicts,
            "reason": "why",
            "value": "text",
            "recomputed": recomputed,
            "inherited": inherited,
        }
    )


def test_the_findings_name_the_readings_of_each_claim_and_the_best_reading():
    tables = [
        _claims("default", ["reproduced", "not_reproduced", "not_reproduced"]),
        _claims("damping_ratio", ["reproduced", "reproduced", "partly"], "eigen_sweep"),
        _claims("q_low", ["not_testable", "not_reproduced", "inconclusive"], "eigen_sweep"),
    ]
    overrides = {"default": {}, "damping_ratio": {"arm.damping_rule": "damping_ratio"}, "q_low": {"q": 2}}
    matrix = readings_matrix(tables, overrides)
    assert list(matrix.columns) == list(MATRIX_COLUMNS)
    assert len(matrix) == 9 and list(dict.fromkeys(matrix.reading)) == ["default", "damping_ratio", "q_low"]
    text = readings_findings(matrix, TH)
    assert "| C1 | `default`, `damping_ratio` | none | 0 of 3 | `q_low` |" in text
    assert "| C2 | `damping_ratio` | none | 2 of 3 | none |" in text
    assert "| C3 | none | `damping_ratio` | 1 of 3 | `q_low` |" in text
    assert "- Claims no listed reading reproduces: `C3` (1 of 3)." in text
    # why, in one sentence with its number (the cells' values are 0, 1, 2 per claim)
    assert "  - C3: its main check measures 2 to 2 over 3 reading(s), 2 under `default`." in text
    assert "- The most claims reproduced (inherited cells not counted): `damping_ratio`, each the same 2 of 3" in text
    assert f"  - `damping_ratio` go(es) against {CONTRADICTS['arm.damping_rule']['damping_ratio']}." in text
    assert "no sentence" not in text
    assert '| `damping_ratio` | `{"arm.damping_rule": "damping_ratio"}` | 2 | 1 | 0 | 0 | 0 | 0 | eigen_sweep |' in text


def test_inherited_cells_are_marked_and_never_count_as_reproducing():
    """A verdict resting on the main run's tables alone is the main run's: marked, and
    not a reading that reproduces the claim (a mutation: counting it would make
    ``cap`` the best reading and C2 reproduced by a reading)."""
    tables = [
        _claims("default", ["reproduced", "not_reproduced"]),
        _claims("cap", ["reproduced", "reproduced"], "eigen_sweep", inherited=[False, True]),
    ]
    text = readings_findings(readings_matrix(tables, {"default": {}, "cap": {"actuator.limit": "velocity"}}), TH)
    assert "| C2 | `cap` † | none | 1 of 2 | none |" in text
    assert "- Claims no listed reading reproduces: `C2` (1 of 2)." in text
    assert "`default`, `cap`, each the same 1 of 2: `C1`." in text
    assert "- `cap`: C1 reproduced (main 0); C2 reproduced † (main 1)." in text


def test_a_reading_inherits_the_tables_it_does_not_change(cfg):
    cap = {"actuator.limit": "velocity", "actuator.max": 1.2}
    inherited = inherited_tables(cap, SIMPLIFIED)
    assert list(inherited) == ["matsuoka_highest"]
    assert "actuator.limit: the Matsuoka loop commands the tonic input c" in inherited["matsuoka_highest"]
    assert inherited_tables({}, ()) == {}  # the default reading's tables are its own
    assert set(inherited_tables({"fig3.bounces": 7}, ("fig3_differences",))) == set(READING_TABLES) - {
        "fig3_differences"
    }


def test_tied_readings_are_all_named():
    tables = [_claims("a", ["reproduced", "not_reproduced"]), _claims("b", ["not_reproduced", "reproduced"])]
    text = readings_findings(readings_matrix(tables, {"a": {}, "b": {}}), TH)
    assert "- The most claims reproduced (inherited cells not counted): `a` (`C1`); `b` (`C2`), 1 of 2 each." in text
    assert "  - `a`, `b` go(es) against no sentence of the paper (MODEL 9)." in text
    # the same claims: named once
    same = [_claims("a", ["reproduced", "partly"]), _claims("b", ["reproduced", "not_reproduced"])]
    assert "`a`, `b`, each the same 1 of 2: `C1`." in readings_findings(readings_matrix(same, {"a": {}, "b": {}}), TH)


def test_contradicted_sentences():
    assert contradicted_sentences({"arm.damping_rule": "proportional", "ball.quality_factor": 2.0}) == [
        CONTRADICTS["arm.damping_rule"]["proportional"]
    ]
    assert contradicted_sentences({"arm.damping_rule": "fixed"}) == []
    assert contradicted_sentences({"eigen_sweep.gains": [0.1]}) == []  # an unhashable value


def test_reading_claims_on_missing_tables_are_not_testable(cfg):
    table = reading_claims_table({}, cfg, "default", ())
    assert list(table.claim) == [spec.id for spec in CLAIMS]
    assert set(table.verdict) == {"not_testable"}
    assert table.metric_value.isna().all() and (table.recomputed == "").all()


# --------------------------------------------------------------------- the stage


@pytest.fixture
def small(tmp_path):
    """The smoke config with a reading that changes only Fig. 3's bounces (a cheap table)."""
    cfg = load_config([ROOT / "config.yaml", ROOT / "tests" / "smoke.yaml"])
    return validate_config(merge_config(cfg, {"readings": {"short": {"fig3.bounces": 5}}})), tmp_path


def test_a_reading_computes_its_tables_with_the_main_stages(small):
    """The reading's Fig. 3 table is the one the main stage writes under the reading's
    config, byte for byte; its claims read it and the main run's tables for the others."""
    from bbstudy.stages import fig3_data, reading_claims, reading_tables

    cfg, tmp = small
    reading_tables(None, cfg, "short", None, tables=tmp / "tables")
    assert json.loads((tmp / "tables" / "recomputed.json").read_text())["recomputed"] == ["fig3_differences"]
    fig3_data(None, apply_reading(cfg, "short"), tmp / "b.parquet", tmp / "d.parquet", tmp / "t.mcap")
    assert (tmp / "tables" / "fig3" / "differences.parquet").read_bytes() == (tmp / "d.parquet").read_bytes()
    claims = reading_claims(None, cfg, "short", tables=tmp / "tables", claims=tmp / "claims.parquet")
    c1 = claims.set_index("claim").loc["C1"]
    assert c1.verdict != "not_testable" and c1.recomputed == "fig3_differences"
    assert (claims.set_index("claim").drop("C1").verdict == "not_testable").all()  # no main tables given


@pytest.mark.numba
def test_a_reading_of_the_matsuoka_loop_has_the_main_stages_highest_heights(small):
    """A reading that changes the Matsuoka loop recomputes Fig. 7's highest heights alone,
    by the first-success search (region_highest): the table the main run's shard and
    merge stages write under the reading's config, row for row (the provenance says
    which search made it); its claims read it."""
    from bbstudy.io.tables import read_table
    from bbstudy.stages import (
        matsuoka_stability_merge,
        matsuoka_stability_shard,
        reading_claims,
        reading_tables,
        shard_masses,
    )
    from bbstudy.stages.readings import within_grid
    from bbstudy.studies.montecarlo import matsuoka_stability_region

    cfg, tmp = small
    cfg = validate_config(merge_config(cfg, {"readings": {"per_k": {"matsuoka.calibration.per_stiffness": True}}}))
    reading_tables(None, cfg, "per_k", None, tables=tmp / "tables")
    assert json.loads((tmp / "tables" / "recomputed.json").read_text())["recomputed"] == ["matsuoka_highest"]
    written = sorted(p.relative_to(tmp / "tables").as_posix() for p in (tmp / "tables").rglob("*.parquet"))
    # no region or success table of partial counts; the smoke config's calibration is not
    # the default physics', so the reading searched its own (its report beside the table)
    assert written == ["matsuoka/calibration_report.parquet", "matsuoka/highest.parquet"]
    record = json.loads((tmp / "tables" / "recomputed.json").read_text())
    assert record["matsuoka_calibration"] == "searched for this reading's physics"
    reading, meta = read_table(tmp / "tables" / "matsuoka" / "highest.parquet")
    assert "first_success" in json.dumps(meta)
    # the main stages on the reading's config with the values it calibrated, within the
    # grid (a reading runs no extension)
    values = yaml.safe_load((tmp / "tables" / "matsuoka" / "calibrated_values.yaml").read_text())
    rcfg = within_grid(merge_config(apply_reading(cfg, "per_k"), values))
    matsuoka_stability_shard(None, rcfg, shards=1, shard=0, region=tmp / "shard.parquet")
    matsuoka_stability_merge(
        None, rcfg, shards=[tmp / "shard.parquet"], region=tmp / "r.parquet", highest=tmp / "h.parquet"
    )
    pd.testing.assert_frame_equal(reading, read_table(tmp / "h.parquet")[0])
    # and the reading changed the table: it is not the main config's
    _, main = matsuoka_stability_region(within_grid(cfg), shard_masses(cfg, 0, 1, "matsuoka"), first_success=True)
    assert not reading.equals(main)
    claims = reading_claims(None, cfg, "per_k", tables=tmp / "tables", claims=tmp / "claims.parquet")
    assert (claims.recomputed.str.contains("matsuoka_highest")).any()


def test_a_failed_reading_leaves_no_folder(small, monkeypatch):
    import bbstudy.stages.readings as stage

    cfg, tmp = small
    real = stage._producers

    def failing(*args):
        producers = real(*args)
        return producers | {"fig3_differences": lambda: (_ for _ in ()).throw(RuntimeError("diverged"))}

    monkeypatch.setattr(stage, "_producers", failing)
    with pytest.raises(RuntimeError, match="diverged"):
        stage.reading_tables(None, cfg, "short", None, tables=tmp / "tables")
    assert list(tmp.iterdir()) == []


def test_claims_refuse_tables_of_another_config(small):
    from bbstudy.stages import reading_claims

    cfg, tmp = small
    (tmp / "tables").mkdir()
    with pytest.raises(RuntimeError, match=r"reading short: .* is incomplete \(no recomputed.json\): rerun it"):
        reading_claims(None, cfg, "short", tables=tmp / "tables", claims=tmp / "claims.parquet")
    (tmp / "tables" / "recomputed.json").write_text(json.dumps({"recomputed": []}))
    with pytest.raises(RuntimeError, match=r"reading short: .* holds \[\], the config asks for \['fig3_differences'\]"):
        reading_claims(None, cfg, "short", tables=tmp / "tables", claims=tmp / "claims.parquet")
    assert not (tmp / "claims.parquet").exists()


def _run_with_findings(tmp_path, findings):
    """A run folder whose readings stage wrote ``findings``, a claims Markdown beside it,
    and the path of the README to regenerate."""
    run = tmp_path / "run"
    (run / "readings").mkdir(parents=True)
    (run / "readings" / "findings.md").write_text(findings)
    (tmp_path / "claims.md").write_text("claims\n")
    return run, tmp_path / "README.md"


def test_the_readme_block_takes_the_run_s_readings_findings(tmp_path):
    from bbstudy.claims.readings import READINGS_END, READINGS_START
    from bbstudy.claims.verdicts import README_END, README_START
    from bbstudy.stages import claims_readme

    run, readme = _run_with_findings(tmp_path, "the matrix says\n")
    readme.write_text(f"a\n{README_START}\nx\n{README_END}\nb\n{READINGS_START}\nold\n{READINGS_END}\nc\n")
    claims_readme(tmp_path / "claims.md", run, readme)
    assert readme.read_text() == (
        f"a\n{README_START}\nclaims\n{README_END}\nb\n{READINGS_START}\nthe matrix says\n{READINGS_END}\nc\n"
    )
    # a run without the readings stage leaves the block as it was
    (run / "readings" / "findings.md").unlink()
    (tmp_path / "claims.md").write_text("claims 2\n")
    claims_readme(tmp_path / "claims.md", run, readme)
    assert f"{READINGS_START}\nthe matrix says\n{READINGS_END}" in readme.read_text()


def test_no_cell_is_barred_a_reading_s_inherited_tables_decide(cfg):
    """A reading whose options leave the Matsuoka loop alone still has C9 decided, on the
    main run's Matsuoka table beside its own simplified one; a claim on tables it did not
    recompute at all is the main run's verdict, marked inherited."""
    from tests.claims.test_claim_rules import c5, c9

    cap = validate_config(merge_config(cfg, {"readings": {"cap": {"actuator.limit": "velocity", "actuator.max": 1.2}}}))
    table = reading_claims_table(c9(), cap, "cap", SIMPLIFIED).set_index("claim")
    assert table.loc["C9", "verdict"] == "reproduced" and not table.loc["C9", "inherited"]
    fig3 = validate_config(merge_config(cfg, {"readings": {"fig3": {"fig3.bounces": 7}}}))
    table = reading_claims_table(c5([-0.1] * 1000), fig3, "fig3", ("fig3_differences",)).set_index("claim")
    assert table.loc["C5", "verdict"] == "reproduced" and table.loc["C5", "inherited"]
    assert not table.loc["C1", "inherited"]


def test_the_readme_summary_is_the_head_of_the_findings(tmp_path):
    """The README's readings block is the findings' claims table and the claims no reading
    reproduces, up to the most-claims line."""
    from bbstudy.claims.readings import SUMMARY_END, SUMMARY_START, readings_summary
    from bbstudy.claims.verdicts import README_END, README_START
    from bbstudy.stages import claims_readme

    findings = (
        "intro\n\n| claim | x |\n\n- Claims no listed reading reproduces: `C3`.\n- The most claims reproduced: `a`.\n"
    )
    assert readings_summary(findings) == "intro\n\n| claim | x |\n\n- Claims no listed reading reproduces: `C3`.\n"
    run, readme = _run_with_findings(tmp_path, findings)
    readme.write_text(f"{README_START}\nx\n{README_END}\n{SUMMARY_START}\nold\n{SUMMARY_END}\n")
    claims_readme(tmp_path / "claims.md", run, readme)
    assert readme.read_text() == (
        f"{README_START}\nclaims\n{README_END}\n{SUMMARY_START}\n{readings_summary(findings)}{SUMMARY_END}\n"
    )
