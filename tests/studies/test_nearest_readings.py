"""The nearest sets as generated readings: which targets make one, the file the DAG
passes on, and the findings' confirmation by the readings matrix."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from bbstudy import stages
from bbstudy.claims import nearest as near
from bbstudy.config import merge_config, validate_config
from bbstudy.studies.nearest import readings, search


def _row(target, claims, reproduced, distance, overrides, proxy=False):
    return {
        "target": target,
        "claims": claims,
        "reproduced": reproduced,
        "proxy": proxy,
        "model_distance": distance,
        "margin": 0.1 if reproduced else -0.2,
        "overrides": json.dumps(overrides),
        "changes": "; ".join(f"{k} -> {v}" for k, v in overrides.items()),
        "stated_changes": "",
        "limiting": "",
        "limiting_importance": float("nan"),
        "limiting_direction": "",
        "limiting_claim": "",
    }


@pytest.fixture
def table():
    return pd.DataFrame(
        [
            _row("C2", "C2", True, 0.0, {}),  # the configured model reproduces it
            _row("C5", "C5", True, 1.4, {"racket.mass": 0.4}),
            _row("C7", "C7", True, 1.0, {"arm.law": "anchored"}, proxy=True),
            _row("all", "C2+C5+C7", False, 2.0, {"racket.mass": 0.3}),  # the best margin, not an answer
        ]
    )


def test_only_sets_that_change_the_model_and_reproduce_make_readings(table):
    got = readings.nearest_readings(table)
    assert got == {"nearest_c5": {"racket.mass": 0.4}, "nearest_c7": {"arm.law": "anchored"}}
    assert readings.nearest_reading_name("C5+C6") == "nearest_c5_c6"


def test_the_readings_file_round_trips_and_a_wrong_one_is_refused(table, tmp_path):
    path = tmp_path / "readings.json"
    path.write_text(json.dumps(readings.nearest_readings(table)))
    assert stages.read_nearest_readings(path) == readings.nearest_readings(table)
    for bad in ([1, 2], {"persist_low": {"racket.flight": "persist"}}, {"nearest_c5": 0.4}):
        path.write_text(json.dumps(bad))
        with pytest.raises(ValueError, match="not a mapping of nearest_<target> readings"):
            stages.read_nearest_readings(path)


def _matrix(reading, verdicts):
    return pd.DataFrame(
        [{"reading": reading, "claim": c, "verdict": v, "reason": f"reason of {c}"} for c, v in verdicts.items()]
    )


def test_the_findings_say_whether_the_pipeline_confirms_each_set(table, default_config):
    cfg = validate_config(default_config)
    matrix = pd.concat(
        [
            _matrix("nearest_c5", {"C5": "reproduced", "C7": "not_reproduced", "C8": "partly", "C9": "reproduced"}),
            _matrix("nearest_c7", {"C5": "not_reproduced", "C7": "not_reproduced", "C8": "partly", "C9": "reproduced"}),
        ]
    )
    text = near.nearest_findings(table, None, cfg, matrix)
    lines = {line.split("**")[1]: line for line in text.splitlines() if line.startswith("- **")}
    assert "as the reading `nearest_c5`" in lines["C5"] and "confirmed, C5 reproduced" in lines["C5"]
    assert "2 of 4 claims are reproduced (C7 not reproduced, C8 partly, C9 reproduced)" in lines["C5"]
    # the boundary band reproduces C7, its Monte Carlo limit cases do not: not confirmed, with the reason
    assert "**not confirmed**: C7 not reproduced (reason of C7)" in lines["C7"]
    assert "reading" not in lines["C2"] and "Judged by the whole pipeline" not in lines["all the cheap claims together"]
    # a set the matrix lacks is said to be unjudged, not passed over
    text = near.nearest_findings(table, None, cfg, matrix[matrix.reading == "nearest_c5"])
    assert "did not judge it (no reading `nearest_c7` in its matrix)" in text
    # without a matrix, no confirmation at all
    assert "Judged by the whole pipeline" not in near.nearest_findings(table, None, cfg)


def test_one_claim_is_one_search(default_config):
    cfg = validate_config(default_config)
    assert search.targets(cfg) == (*cfg["nearest"]["claims"], search.ALL)
    one = validate_config(merge_config(cfg, {"nearest": {"claims": ["C5"]}}))
    assert search.targets(one) == ("C5",)
