"""The nearest model: the claims' margins, the cheap tables, the search and its answers.

The margin's sign agrees with the verdict on every claim (on the synthetic tables of
``tests/claims/test_claim_rules.py``); the fast margins equal the spec metrics' on the
cheap tables, and the cheap tables the pipeline's eigen sweep and boundary curves; the
search finds a constructed answer (a threshold the configured model misses along one
dimension); a search killed mid-trial resumes to the same trials.
"""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import optuna
import pandas as pd
import pytest

from bbstudy.analysis.fixed_point import solve_fixed_points
from bbstudy.claims import margins as mg
from bbstudy.claims import nearest as near
from bbstudy.claims.rules import REPRODUCED, judge
from bbstudy.claims.specs import BY_ID, CLAIMS, boundary_band
from bbstudy.config import ConfigError, merge_config, validate_config
from bbstudy.model.parameters import control_parameters, impact_parameters
from bbstudy.studies.nearest import cheap, readings, search, space
from bbstudy.studies.sensitivity.storage import StorageSpec, open_storage, optuna_quiet

ROOT = Path(__file__).resolve().parents[2]


def _rule_tables():
    """The synthetic tables of tests/claims/test_claim_rules.py (its table makers)."""
    spec = importlib.util.spec_from_file_location("claim_rule_tables", ROOT / "tests/claims/test_claim_rules.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


R = _rule_tables()


@pytest.fixture(scope="module")
def cfg(default_config):
    return validate_config(default_config)


@pytest.fixture(scope="module")
def th(cfg):
    return cfg["claims"]


def interval(values):
    return R.interval(values)


# ------------------------------------------------------------ margin <=> verdict


def _cases():
    """(claim, tables) of every synthetic case: both sides of every threshold, the
    passing tables, a NaN metric, a grid that did not converge, a sample too small."""
    out = []
    for (claim, _), (inside, outside, _, _) in R.FLIPS.items():
        out += [(claim, inside), (claim, outside)]
    out += list(R.PASSING.items())
    for claim, (name, column) in R.NAN_COLUMN.items():
        tables = {k: v.copy() for k, v in R.PASSING[claim].items()}
        tables[name][column] = np.nan
        out.append((claim, tables))
    for claim, make in R.GRID.items():
        out += [(claim, make(0.9)), (claim, make(0.05))]
    for claim, tables in R.PASSING.items():  # a missing table
        for name in tables:
            out.append((claim, {k: v for k, v in tables.items() if k != name}))
    return out


CASES = _cases()


@pytest.mark.parametrize("spec", CLAIMS, ids=lambda s: s.id)
def test_the_margin_is_positive_exactly_when_the_claim_is_reproduced(spec, th):
    cases = [t for c, t in CASES if c == spec.id]
    assert cases
    seen = set()
    for tables in cases:
        row = judge(spec, tables, th, interval)
        margin = mg.claim_margin(spec, tables, th, interval)
        assert (row["verdict"] == REPRODUCED) == (margin > 0), (row["verdict"], margin, row["reason"])
        seen.add(row["verdict"] == REPRODUCED)
    assert seen == {True, False}  # both sides of the sign, on every claim


@pytest.mark.parametrize("spec", CLAIMS, ids=lambda s: s.id)
def test_the_margin_follows_the_threshold_and_a_tight_sample_is_the_floor(spec, th):
    """Just inside a threshold the margin is positive and small, just outside not
    positive; a sample below min_grid_points leaves no margin."""
    for (claim, name), (inside, outside, want_in, want_out) in R.FLIPS.items():
        if claim != spec.id or REPRODUCED not in (want_in, want_out):
            continue
        m_in = mg.claim_margin(spec, inside, th, interval)
        m_out = mg.claim_margin(spec, outside, th, interval)
        assert 0 < m_in < 0.2 and m_out <= 0, (name, m_in, m_out)
    if spec.id in ("C2", "C3", "C5", "C6", "C8", "C9"):
        tight = {**th, "min_grid_points": 10**6}
        assert mg.claim_margin(spec, R.PASSING[spec.id], tight, interval) < 0


def test_every_deciding_threshold_has_a_margin_scale(th):
    for spec in CLAIMS:
        for check in spec.checks:
            for name in check.thresholds():
                assert mg.threshold_scale(name, th[name]) > 0, name


def test_the_cheap_claims_and_their_proxies():
    assert mg.cheap_claims() == ("C2", "C3", "C5", "C6", "C7")
    assert [s.id for s in CLAIMS if mg.is_proxy(s) and mg.cheap_checks(s)] == ["C7"]
    assert [c.name for c in mg.cheap_checks(BY_ID["C7"])] == ["band"]


def test_the_c7_margin_is_its_boundary_band(th):
    for band in (0.02, -0.01):
        tables = {"boundary_curves": R.boundary_curves(band)}
        margin = mg.claim_margin(BY_ID["C7"], tables, th, checks=mg.cheap_checks(BY_ID["C7"]))
        assert margin == pytest.approx(band / 0.01)


# -------------------------------------------------------------- the cheap tables

#: configs whose cheap tables are compared: the default, a lighter racket (C6 passes),
#: the anchored arm law (a positive boundary band), the deviation carried (six states)
VARIANTS = {
    "default": {},
    "light_racket": {"racket": {"mass": 0.3}},
    "anchored": {"arm": {"law": "anchored"}},
    "persist": {"racket": {"flight": "persist"}},
}


@pytest.fixture(scope="module")
def grids(cfg, symbolic_map):
    return {name: cheap.cheap_grid(validate_config(merge_config(cfg, o)), symbolic_map) for name, o in VARIANTS.items()}


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_the_fast_measurements_are_the_spec_metrics(name, grids, th):
    grid = grids[name]
    tables = grid.tables()
    for (claim, check_name), m in mg.fast_measurements(grid, th).items():
        check = next(c for c in BY_ID[claim].checks if c.name == check_name)
        ref = check.metric(tables, th, None)
        assert m.n == ref.n, (claim, check_name)
        assert np.isclose(m.value, ref.value, rtol=1e-12, atol=0, equal_nan=True), (claim, check_name, m, ref)
        assert np.isclose(m.coverage, ref.coverage, equal_nan=True), (claim, check_name)
    fast, slow = mg.fast_margins(grid, th), mg.claim_margins(tables, th)
    assert fast == pytest.approx(slow, rel=1e-12, abs=1e-15)


def test_the_cheap_eigen_sweep_is_the_pipelines(cfg, symbolic_map):
    """On a small grid (continuation's misses at a light racket included)."""
    from bbstudy.studies.sweeps import eigen_sweep_table

    small = {"eigen_sweep": {"ball_mass": {"start": 0.005, "stop": 0.3, "num": 9}, "gains": [0.05, 0.2]}}
    for over in ({}, {"racket": {"mass": 0.3}}, {"racket": {"flight": "persist"}}):
        c = validate_config(merge_config(cfg, merge_config(small, over)))
        mine = cheap.cheap_grid(c, symbolic_map, band=False).eigen_sweep()
        ref = eigen_sweep_table(c, jacobian=symbolic_map.jacobian)
        assert len(mine) == len(ref)
        for column in mine.columns:
            a, b = mine[column].to_numpy(), ref[column].to_numpy()
            if mine[column].dtype.kind == "f":
                np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12, err_msg=column)
            else:
                assert (a == b).all(), column


def test_the_cheap_boundary_band_is_the_boundary_curves(cfg, symbolic_map):
    from bbstudy.studies.boundaries import boundary_curves

    small = {
        "eigen_sweep": {"ball_mass": {"start": 0.02, "stop": 0.3, "num": 4}},
        "boundaries": {
            "gain": {"low": 0.001, "high": 2.0, "scan": 100},
            "arm_stiffness": {"start": 25.0, "stop": 2000.0, "num": 2},
            "contact_time": {"start": 0.02, "stop": 0.03, "num": 2},
            "quality_factor": {"start": 2.0, "stop": 20.0, "num": 2},
        },
    }
    for over in ({}, {"arm": {"law": "anchored"}}):
        c = validate_config(merge_config(cfg, merge_config(small, over)))
        mine = cheap.cheap_grid(c, symbolic_map).boundary_curves()
        ref = boundary_curves(c, jacobian=symbolic_map.jacobian)
        ref = ref[(ref.curve == "ball_mass") & (ref.reason != "switch")]
        both = mine.merge(ref, on=["stiffness_level", "parameter_value"], suffixes=("", "_ref"))
        assert len(both) == len(mine)
        assert (both.reason == both.reason_ref).all()
        np.testing.assert_allclose(both.gain_critical, both.gain_critical_ref, rtol=1e-9, atol=1e-10)
        assert boundary_band(mine).band.max() == pytest.approx(boundary_band(ref).band.max(), abs=1e-9)


def test_the_schur_cohn_test_is_the_spectral_radius():
    rng = np.random.default_rng(0)
    for n in (4, 6):
        A = rng.normal(size=(4000, n, n)) * 0.4
        stable = np.abs(np.linalg.eigvals(A)).max(axis=-1) < 1
        assert 0.1 < stable.mean() < 0.9
        assert (cheap.schur_stable(cheap._charpoly(A)) == stable).all()


# ------------------------------------------------------------------ the space


def test_the_search_space_is_declared_with_sources(cfg):
    dims = space.dimensions(cfg)
    keys = [d.key for d in dims]
    for key in ("racket.mass", "impact.contact_time", "study.stiffness_low", "study.stiffness_high", "arm.damping"):
        assert key in keys
    assert {d.status for d in dims} == {"stated", "assumed", "reading"}
    for d in dims:
        assert d.source
        if d.categorical:
            assert space.get_key(cfg, d.key) in d.choices
        else:
            assert d.low <= space.get_key(cfg, d.key) <= d.high and d.source.startswith("[")
    factor = next(d for d in dims if d.key == "perturbation.factor")
    assert set(factor.choices) == {1.25, 0.75}


@pytest.mark.parametrize(
    ("dimension", "key"),
    [
        ({"key": "racket.mass", "status": "stated", "low": 2.0, "high": 3.0, "source": "x"}, "nearest.dimensions.0"),
        (
            {"key": "racket.mass", "status": "stated", "low": 0.0, "high": 3.0, "scale": "log", "source": "x"},
            "nearest.dimensions.0.low",
        ),
        (
            {"key": "racket.nothing", "status": "stated", "low": 0.1, "high": 3.0, "source": "x"},
            "nearest.dimensions.0.key",
        ),
        (
            {"key": "arm.law", "status": "reading", "values": ["impedance", "wobbly"], "source": "x"},
            "nearest.dimensions.0.values",
        ),
        (
            {"key": "ball.radius", "status": "reading", "values": [0.02, 0.03], "source": "x"},
            "nearest.dimensions.0.key",
        ),
        (
            {"key": "racket.mass", "status": "stated", "low": -1.0, "high": 3.0, "source": "x"},
            "nearest.dimensions.0.low",
        ),
    ],
)
def test_a_bad_dimension_is_a_config_error(cfg, dimension, key):
    bad = merge_config(cfg, {"nearest": {"dimensions": [dimension]}})
    with pytest.raises(ConfigError) as error:
        space.dimensions(validate_config(bad))
    assert error.value.key == key


def test_the_distance_and_the_grids_that_follow(cfg):
    dims = space.dimensions(cfg)
    ref = space.reference_values(cfg, dims)
    w = cfg["nearest"]["weights"]
    assert space.distance(ref, ref, dims, w) == 0.0
    lighter = {**ref, "racket.mass": 0.3}  # the low end of a stated dimension on a log scale
    mass = next(d for d in dims if d.key == "racket.mass")
    assert space.distance(lighter, ref, dims, w) == pytest.approx(w["stated"] * mass.position(1.0))
    anchored = {**ref, "arm.law": "anchored"}
    assert space.distance(anchored, ref, dims, w) == w["reading"]
    higher = {**ref, "control.gain": 0.1}
    over = space.overrides(cfg, higher, dims)
    assert over == {"control.gain": 0.1, "eigen_sweep.gains": pytest.approx([0.04, 0.1, 0.2, 0.4])}
    applied = space.apply_values(cfg, higher, dims)
    assert applied["eigen_sweep"]["gains"] == pytest.approx([0.04, 0.1, 0.2, 0.4])
    assert cfg["eigen_sweep"]["gains"] == [0.02, 0.05, 0.1, 0.2]  # untouched


# ------------------------------------------------------------------ the search


def _small(cfg, dimensions, trials=30, startup=10, **more):
    return validate_config(
        merge_config(cfg, {"nearest": {"trials": trials, "startup_trials": startup, "dimensions": dimensions, **more}})
    )


def _dims(cfg, *keys):
    return [d for d in cfg["nearest"]["dimensions"] if d["key"] in keys]


@pytest.mark.parametrize("keep", [0.0, 0.02])
def test_a_synthetic_threshold_along_one_dimension_is_found(cfg, tmp_path, keep):
    """The margin needs a racket below 0.6 kg and nothing else: the search and its
    polish find 0.6 kg, less what keeps the margin at ``nearest.keep_margin``, every
    other dimension at its configured value."""
    dims = _dims(cfg, "racket.mass", "arm.damping", "ball.quality_factor", "arm.law")
    small = _small(cfg, dims, trials=40, keep_margin=keep)

    def evaluate(values):
        m = (0.6 - values["racket.mass"]) / 0.6
        return dict.fromkeys(small["nearest"]["claims"], m)

    report = search.run_search(small, tmp_path / "journal.log", "C5", evaluate)
    assert report.finished and report.complete == 40
    trials = search.load_trials(small, tmp_path / "journal.log", "C5")
    table = search.trials_table(small, {"C5": trials})
    assert table.number.tolist() == list(range(40)) and table.model_distance.iloc[0] == 0.0  # trial 0: the model
    found = table[table.margin > 0].sort_values("model_distance").iloc[0]
    values, margins = near.polish(small, near.row_values(small, found), ("C5",), evaluate)
    assert values["racket.mass"] == pytest.approx(0.6 * (1 - keep), rel=2e-3)
    assert margins["C5"] > 0 and margins["C5"] >= keep
    for key in ("arm.damping", "ball.quality_factor", "arm.law"):
        assert values[key] == space.get_key(small, key)


def _independent_drop(cfg, racket_mass):
    """A*(K_low) - A*(K_high) at the configured ball and target, from the fixed points."""
    c = merge_config(cfg, {"racket": {"mass": racket_mass}})
    A = []
    for k in (c["study"]["stiffness_low"], c["study"]["stiffness_high"]):
        fp = solve_fixed_points(impact_parameters(c, arm_stiffness=k), control_parameters(c))
        A.append(float(fp.state[0, 0]))
    return A[0] - A[1]


def test_a_physical_threshold_the_configured_model_misses_is_found(cfg, tmp_path, symbolic_map):
    """C2 asking for a 2 mm drop of A*: only the racket's mass, of the searched
    dimensions, moves it; the search finds the mass at which the drop is 2 mm (by an
    independent bisection on the fixed points), the other dimensions unchanged."""
    dims = _dims(cfg, "racket.mass", "perturbation.factor", "eigen_sweep.ball_mass.stop")
    # keep_margin 0: the answer on the threshold itself, as the bisection finds it
    small = _small(cfg, dims, trials=30, claims=["C2"], keep_margin=0.0)
    small = validate_config(merge_config(small, {"claims": {"c2_min_amplitude_drop": 0.002}}))
    assert _independent_drop(small, 1.0) < 0.002  # the configured model misses it
    lo, hi = 0.3, 1.0
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if _independent_drop(small, mid) > 0.002 else (lo, mid)
    answer = lo
    evaluate = near.evaluator(small, symbolic_map)
    search.run_search(small, tmp_path / "journal.log", "C2", evaluate)
    trials = {"C2": search.load_trials(small, tmp_path / "journal.log", "C2")}
    row = near.nearest_table(small, trials, symbolic_map, evaluate=evaluate).iloc[0]
    assert row.reproduced and row.verdict_C2 == REPRODUCED
    assert row["racket.mass"] == pytest.approx(answer, rel=5e-3)
    assert row["racket.mass"] <= answer * (1 + 1e-9)  # on the reproducing side
    assert row["perturbation.factor"] == 1.25 and row["eigen_sweep.ball_mass.stop"] == 0.3
    assert json.loads(row.overrides) == {"racket.mass": pytest.approx(row["racket.mass"])}
    assert "racket.mass 1 -> " in row.stated_changes


def _kill_mid_trial(cfg, journal, target):
    """A trial left RUNNING, as a process killed inside it leaves it."""
    with open_storage(StorageSpec("journal", str(journal))) as storage, optuna_quiet(optuna.logging.ERROR):
        study = optuna.load_study(study_name=search.study_name(cfg, target), storage=storage)
        k = len(search._counted(study))
        study.sampler = search.make_sampler(cfg, target, k)
        study.ask(search.distributions(space.dimensions(cfg)))


def test_a_killed_search_resumes_to_the_same_trials(cfg, tmp_path):
    small = _small(cfg, _dims(cfg, "racket.mass", "arm.damping", "arm.law"), trials=14, startup=4)

    def evaluate(values):
        m = (0.6 - values["racket.mass"]) - 0.01 * values["arm.damping"]
        return dict.fromkeys(small["nearest"]["claims"], m)

    search.run_search(small, tmp_path / "whole.log", "C6", evaluate)
    search.run_search(small, tmp_path / "cut.log", "C6", evaluate, 6)
    _kill_mid_trial(small, tmp_path / "cut.log", "C6")
    report = search.run_search(small, tmp_path / "cut.log", "C6", evaluate)
    assert report.lost == [6] and report.total == 14
    whole = search.trials_table(small, {"C6": search.load_trials(small, tmp_path / "whole.log", "C6")})
    cut = search.trials_table(small, {"C6": search.load_trials(small, tmp_path / "cut.log", "C6")})
    assert cut.number.tolist() == [*range(6), *range(7, 15)]  # the killed trial 6 left out, drawn again
    columns = ["model_distance", "margin", "racket.mass", "arm.damping", "arm.law"]
    pd.testing.assert_frame_equal(whole[columns], cut[columns])
    # a finished search runs no trial
    assert search.run_search(small, tmp_path / "cut.log", "C6", evaluate).evaluated == 0


def test_a_changed_config_is_another_search(cfg):
    other = merge_config(cfg, {"claims": {"c5_min_share": 0.4}})
    assert search.study_name(cfg, "C5") != search.study_name(other, "C5")
    more = merge_config(cfg, {"nearest": {"trials": 5}})
    assert search.study_name(cfg, "C5") == search.study_name(more, "C5")  # the budget extends it
    assert search.target_name(cfg, ["C6", "C5"]) == "C5+C6"
    assert search.target_name(cfg, cfg["nearest"]["claims"]) == search.ALL
    assert search.target_claims(cfg, "C5+C6") == ("C5", "C6")


# ------------------------------------------------------------ answers and words


def test_the_tables_the_reading_and_the_findings(cfg, tmp_path, symbolic_map):
    small = _small(
        cfg, _dims(cfg, "racket.mass", "ball.quality_factor", "arm.law"), trials=16, startup=6, claims=["C6", "C7"]
    )
    evaluate = near.evaluator(small, symbolic_map)
    trials = {}
    for target in search.targets(small):
        search.run_search(small, tmp_path / "journal.log", target, evaluate)
        trials[target] = search.load_trials(small, tmp_path / "journal.log", target)
    table = near.nearest_table(small, trials, symbolic_map, evaluate=evaluate)
    assert table.target.tolist() == ["C6", "C7", "all"]
    pareto = near.pareto_table(small, trials)
    assert set(pareto.target) == {"C6", "C7", "all"} and (pareto.model_distance >= 0).all()
    assert (pareto[pareto.model_distance == 0].number == 0).all()
    for row in table[table.reproduced].to_dict("records"):
        overrides = readings.nearest_reading(row)
        reading = validate_config(merge_config(small, _nested(overrides)))
        grid = cheap.cheap_grid(reading, symbolic_map)
        claims = search.target_claims(small, row["target"])
        assert min(mg.fast_margins(grid, reading["claims"], claims).values()) > 0
        assert readings.nearest_reading_name(row["target"]) in ("nearest_c6", "nearest_c7", "nearest_all")
    single = near.single_table(small, symbolic_map, evaluate=evaluate)
    assert set(single.key) == {"racket.mass", "ball.quality_factor", "arm.law"}
    text = near.nearest_findings(table, single, small)
    assert "**C6**" in text and "**C7**" in text and "all the cheap claims together" in text
    assert "necessary condition" in text


def _nested(overrides):
    out = {}
    for key, value in overrides.items():
        node = out
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    return out


def test_the_stage_writes_its_tables_with_units_and_the_figure(cfg, tmp_path, symbolic_map):
    """The stage and the figure's, on a small search (every column has its unit: a
    missing one is a warning, an error here)."""
    from bbstudy import stages
    from bbstudy.io.tables import read_table

    small = _small(cfg, _dims(cfg, "racket.mass", "arm.law"), trials=5, startup=3, claims=["C6", "C7"])
    pointer = tmp_path / "pointer.json"
    stages.symbolic_jacobian(symbolic_map.path.parent, pointer)
    out = {n: tmp_path / f"{n}.parquet" for n in ("trials", "pareto", "table", "single")}
    stages.nearest(None, small, pointer, tmp_path / "journal.log", **out, readings=tmp_path / "readings.json")
    table, prov = read_table(out["table"])
    assert table.target.tolist() == ["C6", "C7", "all"] and prov["bbstudy.stage"] == "nearest"
    assert len(read_table(out["trials"])[0]) == 15  # three searches of 5
    generated = stages.read_nearest_readings(tmp_path / "readings.json")
    assert generated == readings.nearest_readings(table)
    stages.nearest_findings(None, small, out["table"], out["single"], tmp_path / "findings.md")
    assert "**C6**" in (tmp_path / "findings.md").read_text()
    stages.nearest_figure(out["pareto"], out["table"], tmp_path / "nearest.png", tmp_path / "nearest.pdf")
    assert (tmp_path / "nearest.png").stat().st_size > 0
