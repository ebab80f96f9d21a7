"""The claims report: verdicts are computed from the tables and the config's thresholds."""

import os
import sys
from pathlib import Path

import pandas as pd
import pytest

import bbstudy
from bbstudy.claims.evaluate import evaluate_claims
from bbstudy.claims.verdicts import (
    NOT_REPRODUCED,
    NOT_TESTABLE,
    PARTLY,
    README_END,
    README_START,
    REPRODUCED,
    claims_markdown,
    update_readme,
)
from bbstudy.config import merge_config
from bbstudy.studies.sweeps import eigen_sweep_table


@pytest.fixture(scope="module")
def small_cfg(default_config):
    return merge_config(
        default_config, {"eigen_sweep": {"ball_mass": {"start": 0.01, "stop": 0.1, "num": 4}, "gains": [0.05, 0.1]}}
    )


@pytest.fixture(scope="module")
def sweep(small_cfg, symbolic_map):
    return eigen_sweep_table(small_cfg, jacobian=symbolic_map.jacobian)


def _verdict(table, claim):
    return table.set_index("claim").loc[claim, "verdict"]


def test_missing_stages_make_their_claims_not_testable(default_config):
    table = evaluate_claims({}, default_config)
    assert list(table.claim) == [f"C{i}" for i in range(1, 10)]
    assert (table.verdict == NOT_TESTABLE).all()
    assert (table.reason != "").all()


def test_c5_verdict_crosses_its_threshold_when_the_table_does(small_cfg, sweep):
    before = _verdict(evaluate_claims({"eigen_sweep": sweep}, small_cfg), "C5")
    assert before != REPRODUCED
    # make K_high's spectral radius 10 % smaller everywhere: inside the paper's band
    edited = sweep.copy()
    high = edited.stiffness_level == "high"
    low = edited[~high].set_index(["ball_mass", "gain", "target_height"]).spectral_radius
    keys = list(
        zip(edited.loc[high, "ball_mass"], edited.loc[high, "gain"], edited.loc[high, "target_height"], strict=True)
    )
    edited.loc[high, "spectral_radius"] = 0.9 * low.loc[keys].to_numpy()
    assert _verdict(evaluate_claims({"eigen_sweep": edited}, small_cfg), "C5") == REPRODUCED
    # 2 % smaller: high stiffness helps, but less than the paper says
    edited.loc[high, "spectral_radius"] = 0.98 * low.loc[keys].to_numpy()
    assert _verdict(evaluate_claims({"eigen_sweep": edited}, small_cfg), "C5") == PARTLY


def test_c4_decides_on_the_configured_evaluator(default_config):
    one = pd.DataFrame(
        {
            "evaluator": ["fanova", "fanova", "ped_anova", "ped_anova"],
            "parameter": ["gain", "arm_stiffness"] * 2,
            "importance": [0.5, 0.1, 0.4, 0.01],
        }
    )
    studies = default_config["sensitivity"]["studies"]
    imp = pd.concat([one.assign(study=s) for s in range(studies)], ignore_index=True)
    assert _verdict(evaluate_claims({"sensitivity_importances": imp}, default_config), "C4") == PARTLY
    ped = merge_config(default_config, {"claims": {"c4_evaluator": "ped_anova"}})
    assert _verdict(evaluate_claims({"sensitivity_importances": imp}, ped), "C4") == REPRODUCED


def test_thresholds_come_from_the_config(default_config):
    diffs = pd.DataFrame(
        {
            "contact_end": ["fixed", "separation"],
            "max_amplitude_difference": [1e-13, 3e-3],
            "max_apex_difference": [1e-13, 0.012],
        }
    )
    assert _verdict(evaluate_claims({"fig3_differences": diffs}, default_config), "C1") == REPRODUCED
    strict = merge_config(default_config, {"claims": {"c1_separation_apex_tolerance": 0.01}})
    # the fixed-contact check passing alone earns nothing: it verifies the code
    assert _verdict(evaluate_claims({"fig3_differences": diffs}, strict), "C1") == NOT_REPRODUCED


def test_what_if_checks_run_in_their_own_table(small_cfg, sweep, symbolic_map):
    from bbstudy.studies.whatifs import what_if_checks

    text = what_if_checks(small_cfg, symbolic_map.jacobian)("C5")
    assert "modal" in text and "arm.damping" in text
    what_ifs = pd.DataFrame({"claim": ["C5"], "what_if": [text]})
    table = evaluate_claims({"eigen_sweep": sweep}, small_cfg, what_ifs=what_ifs)
    c5 = table.set_index("claim").loc["C5"]
    assert c5.verdict != REPRODUCED and c5.what_if == text
    md = claims_markdown(table, "test", "0" * 64, "none")
    assert "| C5 " in md and "what-if" in md


def test_readme_section_is_replaced_between_markers():
    text = f"intro\n{README_START}\nold\n{README_END}\nrest\n"
    new = update_readme(text, "new table\n")
    assert new == f"intro\n{README_START}\nnew table\n{README_END}\nrest\n"
    with pytest.raises(ValueError, match="no markers"):
        update_readme("no markers", "x")


def test_findings_are_generated_from_the_run_tables(tmp_path, default_config):
    from bbstudy.claims.findings import FINDINGS_END, FINDINGS_START, findings_markdown, replace_block
    from bbstudy.io.tables import write_table

    run = tmp_path / "run"
    (run / "sensitivity").mkdir(parents=True)
    (run / "matsuoka").mkdir()
    imp = pd.DataFrame(
        {
            "evaluator": ["fanova"] * 2 + ["ped_anova"] * 2,
            "parameter": ["gain", "arm_stiffness"] * 2,
            "importance": [0.9, 0.1, 0.3, 0.7],
            "importance_raw": [0.9, 0.1, 0.3, 0.7],
            "rank": [1, 2, 2, 1],
            "n_complete": [40] * 4,
        }
    )
    ratio = pd.DataFrame(
        {
            "evaluator": ["fanova", "ped_anova"],
            "importance_gain": [0.9, 0.3],
            "importance_arm_stiffness": [0.1, 0.7],
            "ratio": [9.0, 0.3 / 0.7],
            "rank_gain": [1, 2],
            "rank_arm_stiffness": [2, 1],
            "n_complete": [40, 40],
        }
    )
    cal = pd.DataFrame(
        {
            "target_height": [0.3, 0.5],
            "starts": [4, 4],
            "success_rate_before": [0.5, 0.25],
            "success_rate_after": [1.0, 0.75],
            "validation_success_rate_before": [0.5, 0.5],
            "validation_success_rate_after": [0.75, 0.75],
        }
    )
    write_table(imp, run / "sensitivity" / "importances.parquet", default_config)
    write_table(ratio, run / "sensitivity" / "importance_ratio.parquet", default_config)
    write_table(cal, run / "matsuoka" / "calibration_report.parquet", default_config)
    text = findings_markdown(run)
    assert "| gain | 0.900 (1) | 0.300 (2) |" in text
    assert "fanova 9, ped_anova 0.429" in text
    assert "lambda outranks the arm stiffness in fanova (" in text  # not in ped_anova
    assert "Over all heights: 0.375 -> 0.875 (validation 0.500 -> 0.750)" in text
    assert "Floquet" not in text  # no such table in this run: its part is left out
    readme = f"head\n{FINDINGS_START}\nold\n{FINDINGS_END}\ntail\n"
    assert (
        replace_block(readme, FINDINGS_START, FINDINGS_END, text)
        == f"head\n{FINDINGS_START}\n{text}{FINDINGS_END}\ntail\n"
    )


def test_findings_average_the_independent_sensitivity_studies():
    from bbstudy.claims.findings import sensitivity_section
    from bbstudy.studies.sensitivity import importance_ratio_table

    rows = []
    for study, (gain, stiffness) in enumerate([(0.8, 0.1), (0.6, 0.3)]):
        for ev in ("fanova", "ped_anova"):
            rows += [
                {"study": study, "evaluator": ev, "parameter": "gain", "importance": gain},
                {"study": study, "evaluator": ev, "parameter": "arm_stiffness", "importance": stiffness},
                {"study": study, "evaluator": ev, "parameter": "ball_mass", "importance": 1 - gain - stiffness},
            ]
    imp = pd.DataFrame(rows).assign(importance_raw=lambda d: d.importance, n_complete=30)
    imp["rank"] = imp.groupby(["study", "evaluator"]).importance.rank(ascending=False).astype(int)
    text = "\n".join(sensitivity_section(imp, importance_ratio_table(imp)))
    assert "(Optuna, 2 independent studies of 30 complete trials at most;" in text
    assert "| gain | 0.700 (1) | 0.700 (1) |" in text  # the mean over the studies, ranked by it
    assert "fanova 5 (per study 8, 2)" in text and "(means over the 2 studies)" in text


def _check_table(current, fingerprint="aaaaaaaaaaaa", calibrated_for="bbbbbbbbbbbb"):
    return pd.DataFrame(
        {
            "target_height": [0.5],
            "starts": [4],
            "success_rate_prototype": [0.25],
            "success_rate_configured": [0.75],
            "validation_success_rate_prototype": [0.5],
            "validation_success_rate_configured": [1.0],
            "fingerprint": [fingerprint],
            "calibrated_for": [fingerprint if current else calibrated_for],
            "physics_current": [current],
        }
    )


def test_findings_show_the_calibration_check_and_only_a_search_for_this_physics(tmp_path, default_config):
    from bbstudy.claims.findings import findings_markdown
    from bbstudy.config.calibration import calibration_fingerprint
    from bbstudy.io.tables import write_table

    run = tmp_path / "run"
    (run / "matsuoka").mkdir(parents=True)
    write_table(_check_table(True), run / "matsuoka" / "calibration_check.parquet", default_config)
    text = findings_markdown(run)
    assert "calibrated for this physics (fingerprint `aaaaaaaaaaaa`)" in text
    assert "Over all heights: 0.250 -> 0.750 (validation 0.500 -> 1.000)" in text
    assert "Calibration search" not in text
    # a stale check says so; a search of the same physics is shown, one of other physics not
    ours = calibration_fingerprint(default_config)
    write_table(_check_table(False, ours), run / "matsuoka" / "calibration_check.parquet", default_config)
    report = pd.DataFrame(
        {
            "target_height": [0.5],
            "starts": [4],
            "success_rate_before": [0.25],
            "success_rate_after": [1.0],
            "validation_success_rate_before": [0.5],
            "validation_success_rate_after": [0.75],
        }
    )
    write_table(report, run / "matsuoka" / "calibration_report.parquet", default_config)
    text = findings_markdown(run)
    assert "**not** calibrated for this physics" in text and "`bbbbbbbbbbbb`" in text
    assert "Calibration search" in text and "0.250 -> 1.000" in text
    other = merge_config(default_config, {"impact": {"contact_time": 0.02}})
    write_table(report, run / "matsuoka" / "calibration_report.parquet", other)
    assert "Calibration search" not in findings_markdown(run)


def test_c4_what_if_reruns_the_study_with_q_pinned(default_config, symbolic_map):
    from bbstudy.studies.whatifs import what_if_checks

    cfg = merge_config(default_config, {"sensitivity": {"trials": 24, "startup_trials": 8}})
    cache = symbolic_map.path.parent
    text = what_if_checks(cfg, symbolic_map.jacobian, cache)("c4")
    assert "24-trial study with Q pinned to 5.48 +- 1%" in text
    assert "fanova" in text and "ped_anova" in text
    assert text == what_if_checks(cfg, symbolic_map.jacobian, cache)("c4")  # seeded: the same study


def test_compare_runs_side_by_side(tmp_path, default_config):
    from bbstudy.claims.evaluate import evaluate_claims
    from bbstudy.claims.findings import compare_runs
    from bbstudy.io.tables import write_table

    base = evaluate_claims({}, default_config)  # every claim not testable, each with its reason
    variant_cfg = merge_config(default_config, {"run": "tc20", "impact": {"contact_time": 0.02}})
    variant = base.copy()
    variant.loc[variant.claim == "C5", ["value", "verdict"]] = ["0.07; 0.6; 0.9", "reproduced"]
    for name, table, cfg in (("default", base, default_config), ("tc20", variant, variant_cfg)):
        (tmp_path / name / "claims").mkdir(parents=True)
        write_table(table, tmp_path / name / "claims" / "claims.parquet", cfg)
    text = compare_runs({"default": tmp_path / "default", "tc20": tmp_path / "tc20"})
    assert "- `tc20` differs from `default` in `impact.contact_time`\n" in text
    c5 = next(line for line in text.splitlines() if line.startswith("| C5 "))
    assert c5.endswith("(**not_testable**) | 0.07; 0.6; 0.9 (**reproduced**) |"), c5
    assert sum(line.startswith("| C") for line in text.splitlines()) == 9


def test_what_if_table_is_empty_when_switched_off(default_config):
    from bbstudy.studies.whatifs import what_if_table

    off = merge_config(default_config, {"claims": {"what_if": False}})
    table = what_if_table(off, jacobian=None)
    assert list(table.columns) == ["claim", "what_if"] and not len(table)


def test_claims_stage_reads_tables_only_and_writes_every_column(tmp_path, default_config):
    from bbstudy.claims.evaluate import COLUMNS
    from bbstudy.io.tables import read_table, write_table
    from bbstudy.stages import claims

    diffs = pd.DataFrame(
        {
            "contact_end": ["fixed", "separation"],
            "max_amplitude_difference": [1e-13, 3e-3],
            "max_apex_difference": [0.0, 0.01],
        }
    )
    what_ifs = pd.DataFrame({"claim": ["C4"], "what_if": ["what-if: nothing"]})
    write_table(diffs, tmp_path / "differences.parquet", default_config)
    write_table(what_ifs, tmp_path / "what_ifs.parquet", default_config)
    package = Path(bbstudy.__file__).parent
    physics = tuple(f"{package / layer}{os.sep}" for layer in ("engines", "analysis", "studies", "model"))
    ran = set()  # what "reads tables only" rules out: a function of the physics layers called

    def record(frame, event, _arg):
        if event == "call" and frame.f_code.co_filename.startswith(physics):
            ran.add(f"{frame.f_code.co_filename}:{frame.f_code.co_name}")

    sys.setprofile(record)
    try:
        _, text = claims(
            None,
            default_config,
            tmp_path / "claims.parquet",
            tmp_path / "claims.md",
            fig3_differences=tmp_path / "differences.parquet",
            claims_what_ifs=tmp_path / "what_ifs.parquet",
        )
    finally:
        sys.setprofile(None)
    assert not ran, sorted(ran)
    written, _ = read_table(tmp_path / "claims.parquet")
    assert tuple(written.columns) == COLUMNS
    row = written.set_index("claim")
    assert row.loc["C1", "verdict"] == REPRODUCED and row.loc["C4", "what_if"] == "what-if: nothing"
    assert "| C1 (III.A.2, Fig. 3) |" in text and (tmp_path / "claims.md").read_text() == text


def test_the_dag_refuses_claims_on_one_replicate(default_config):
    """The Snakemake entry's check (the DAG always judges the claims) names the key, the
    value and where it came from; two replicates pass."""
    from bbstudy.config import ConfigError
    from bbstudy.workflow.entry import check_workflow_config

    one = merge_config(default_config, {"uncertainty": {"replicates": 1}})
    with pytest.raises(ConfigError) as info:
        check_workflow_config(one, {"uncertainty": {"replicates": 1}}, [])
    assert (info.value.key, info.value.value, info.value.source) == ("uncertainty.replicates", 1, "--config")
    assert "at least 2 for the claims" in info.value.allowed
    check_workflow_config(merge_config(default_config, {"uncertainty": {"replicates": 2}}), {}, [])
