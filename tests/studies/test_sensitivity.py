"""The Optuna sensitivity studies (paper IV.A.2): objective, failed trials, storage,
workers, the trial budget, killed workers, reproducibility, independent studies,
importances, partial dependence, figures and the CLI.

The PostgreSQL tests (marked ``postgres``) start a real server (Debian's ``postgresql``
package, installed by the fixture if missing), run two worker processes against one
study and kill a worker in the middle of a trial.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import optuna
import pytest
from optuna.trial import TrialState

from bbstudy import stages as pipeline
from bbstudy.analysis.eigen import analyse, reduced_jacobian_fd
from bbstudy.analysis.fixed_point import solve_fixed_points
from bbstudy.cli import main
from bbstudy.config import ConfigError, config_hash, derived_seed, load_config
from bbstudy.io import progress
from bbstudy.io.provenance import mask_url_password
from bbstudy.io.tables import read_table, write_table
from bbstudy.model.ball import modal_forbidden_window
from bbstudy.model.parameters import control_parameters, impact_parameters
from bbstudy.stages.common import resolved
from bbstudy.studies import sensitivity as sens

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import watched  # tests/watched.py: subprocesses under a hang guard
from postgres import PostgresServer

# A small study: 10 random trials, then TPE.
SMALL = ["sensitivity.startup_trials=10"]
# The modal rule with a stiffness range straddling its forbidden window (k_r between
# w^2 m_r and w^2 (m_r + m_b), w = pi / T_c, about 15.8 to 16.6 kN/m here): trials in the
# window are invalid and must be recorded as FAIL with the reason.
MODAL = [
    "impact.ball_stiffness_rule=modal",
    "sensitivity.search_space.arm_stiffness={low: 15000.0, high: 17500.0}",
    "sensitivity.search_space.contact_time={low: 0.0249, high: 0.0251}",
    "sensitivity.search_space.ball_mass={low: 0.04, high: 0.06}",
    "sensitivity.startup_trials=30",
]


def config(*overrides):
    return load_config(overrides=list(overrides))


@pytest.fixture(scope="session")
def cache_dir(symbolic_map):
    return symbolic_map.path.parent


@pytest.fixture(scope="module")
def small_study(tmp_path_factory, cache_dir, symbolic_map):
    """One sequential 40-trial study in a journal file, exported (module-wide)."""
    cfg = config(*SMALL)
    out = tmp_path_factory.mktemp("small-study")
    spec = sens.parse_storage(None, out)
    report = sens.run_study(cfg, spec, 40, cache_dir=cache_dir)
    paths = sens.export_tables(
        cfg, sens.load_trials(cfg, spec), out, symbolic_map, spec=spec, points=9, samples=20, grid_points=9
    )
    return cfg, spec, report, paths


@pytest.fixture(scope="module")
def postgres():
    server = PostgresServer()
    try:
        yield server
    finally:
        server.stop()


def cli(args, cwd):
    return watched.run(
        [sys.executable, "-m", "bbstudy", "sensitivity", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        check=False,
    )


def progress_lines(stderr):
    return [line for line in stderr.splitlines() if line.startswith("sensitivity: ") and "/" in line]


# A worker that hangs in its n-th trial, to be killed there: its trial stays RUNNING. The
# storage (with the URL's password) comes on stdin, never on the command line.
HANGING_WORKER = r"""
import json, sys, time
from bbstudy.config import load_config
from bbstudy.studies import sensitivity as sens

args = json.loads(sys.stdin.readline())
cfg = load_config(overrides=args["overrides"])
real, calls = sens.evaluate_parameters, {"n": 0}

def hang(*a, **k):
    calls["n"] += 1
    if calls["n"] == args["hang_in"] + 1:  # call 1 is the warm-up
        print("hanging", flush=True)
        time.sleep(3600)
    return real(*a, **k)

sens.objective.evaluate_parameters = sens.workers.evaluate_parameters = hang
sens.run_worker(cfg, sens.StorageSpec(**args["spec"]), args["n"], cache_dir=args["cache"])
"""


def kill_in_trial(spec, overrides, n, hang_in, cache_dir):
    """Run a worker that hangs in trial ``hang_in`` (1-based) and kill it (SIGKILL) there."""
    proc = subprocess.Popen(
        [sys.executable, "-c", HANGING_WORKER],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    args = {"overrides": list(overrides), "spec": dataclasses.asdict(spec), "n": n, "hang_in": hang_in}
    proc.stdin.write(json.dumps({**args, "cache": str(cache_dir)}) + "\n")
    proc.stdin.flush()
    try:
        line = proc.stdout.readline()
        assert line.strip() == "hanging", proc.stderr.read()
    finally:
        proc.kill()
        proc.communicate(timeout=30)


def retried_trial_number(trial):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.storages.RetryHeartbeatStaleTrialCallback.retried_trial_number(trial)


# ------------------------------------------------------------------- config slices


def test_search_space_comes_from_the_config():
    cfg = config()
    space = sens.search_space(cfg)
    assert tuple(space) == sens.PARAMETERS
    for name, d in space.items():
        spec = cfg["sensitivity"]["search_space"][name]
        assert (d.low, d.high, d.log) == (spec["low"], spec["high"], bool(spec.get("log", False)))


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("sensitivity.search_space.gain={low: 0.3, high: 0.1}", "sensitivity.search_space.gain.low"),
        ("sensitivity.search_space.ball_mass.low=0.0", "sensitivity.search_space.ball_mass.low"),
        (
            "sensitivity.search_space.arm_damping={low: 0.0, high: 5.0, log: true}",
            "sensitivity.search_space.arm_damping.low",
        ),
    ],
)
def test_bad_search_space_is_a_config_error(override, key):
    with pytest.raises(ConfigError) as err:  # from load_config or, for what it cannot say, search_space
        sens.search_space(config(override))
    assert err.value.key == key
    assert "\n" not in str(err.value)


def test_study_name_follows_the_relevant_config_slice():
    base = sens.study_name(config())
    # readable: what, which run, and the hash of what the trials depend on
    assert base == f"bbstudy-sensitivity default {config_hash(sens.study_slice(config()))[:16]}"
    other_run = sens.study_name(config("run=tc20"))
    assert other_run != base and other_run.split()[-1] == base.split()[-1]
    # the budget, the number of studies and the defaults of searched parameters do not change the trials
    assert sens.study_name(config("sensitivity.trials=50")) == base
    assert sens.study_name(config("sensitivity.studies=9")) == base == sens.study_name(config(), 0)
    # every study its own name, beside study 0's
    assert sens.study_name(config(), 3) == f"{base} study 3"
    assert sens.study_name(config("control.gain=0.2", "arm.stiffness=30.0")) == base
    # everything the trials depend on does
    for change in (
        "seed=7",
        "ball.radius=0.03",
        "racket.mass=1.5",
        "sensitivity.startup_trials=5",
        "sensitivity.search_space.gain.high=0.2",
        "impact.ball_stiffness_rule=modal",
    ):
        assert sens.study_name(config(change)) != base, change


def test_worker_seeds_derive_from_the_config():
    cfg = config()
    assert sens.sampler_seed(cfg) == derived_seed(cfg, "sensitivity")
    seeds = {sens.sampler_seed(cfg, i) for i in range(4)}
    assert len(seeds) == 4


def test_every_study_has_its_own_seeds_and_study_0_keeps_the_one_study_seeds():
    cfg = config()
    # study 0: the seeds of the one study there was before sensitivity.studies
    assert sens.sampler_seed(cfg, 0, 0) == derived_seed(cfg, "sensitivity")
    assert sens.sampler_seed(cfg, 2, 0) == derived_seed(cfg, "sensitivity", "worker", 2)
    assert sens.fanova_seed(cfg, 0) == sens.fanova_seed(cfg) == derived_seed(cfg, "sensitivity", "fanova")
    # study s > 0: the study's index among the labels
    assert sens.sampler_seed(cfg, 0, 3) == derived_seed(cfg, "sensitivity", "study", 3)
    assert sens.sampler_seed(cfg, 1, 3) == derived_seed(cfg, "sensitivity", "study", 3, "worker", 1)
    assert sens.fanova_seed(cfg, 3) == derived_seed(cfg, "sensitivity", "study", 3, "fanova")
    samplers = {sens.sampler_seed(cfg, w, s) for w in range(3) for s in range(5)}
    forests = {sens.fanova_seed(cfg, s) for s in range(5)}
    assert len(samplers) == 15 and len(forests) == 5 and not samplers & forests
    # recorded: every study's fANOVA seed
    assert sens.evaluator_settings(cfg)["fanova"]["seeds"] == [sens.fanova_seed(cfg, s) for s in range(5)]
    assert sens.n_studies(cfg) == cfg["sensitivity"]["studies"] == 5


def test_the_smoke_run_has_enough_studies_for_claim_c4():
    root = Path(__file__).resolve().parents[2]
    smoke = load_config([root / "config.yaml", root / "tests" / "smoke.yaml"])
    assert smoke["sensitivity"]["studies"] >= smoke["claims"]["c4_min_studies"]
    assert load_config()["sensitivity"]["studies"] >= load_config()["claims"]["c4_min_studies"]


# ---------------------------------------------------------------------- objective


def test_objective_matches_the_batched_solver_and_finite_differences(symbolic_map):
    cfg = config()
    space = sens.search_space(cfg)
    draws = sens.uniform_samples(cfg, space, 25, np.random.default_rng(3))
    batch = sens.evaluate_batch(cfg, draws, symbolic_map)
    assert (batch.reason == "ok").all()
    for i in range(25):
        values = {k: float(v[i]) for k, v in draws.items()}
        one = sens.evaluate_parameters(cfg, values, symbolic_map)
        assert one["residual"] <= 1e-12
        assert one["spectral_radius"] == pytest.approx(batch.spectral_radius[i], abs=1e-12)
        p, c = sens.physical_parameters(cfg, values)
        fd = analyse(reduced_jacobian_fd(one["state"][None], p, c))["spectral_radius"][0]
        assert one["spectral_radius"] == pytest.approx(fd, abs=1e-5)


def test_objective_at_the_defaults_is_the_fixed_point_commands(symbolic_map):
    cfg = config()
    p, c = impact_parameters(cfg), control_parameters(cfg)
    fp = solve_fixed_points(p, c)
    expected = analyse(symbolic_map.jacobian(fp.state, p, c))["spectral_radius"][0]
    got = sens.evaluate_parameters(cfg, sens.default_values(cfg), symbolic_map)
    assert got["spectral_radius"] == pytest.approx(expected, abs=1e-13)
    np.testing.assert_allclose(got["state"], fp.state[0], atol=1e-12)


def test_invalid_parameters_and_missing_fixed_points_fail_with_a_reason(symbolic_map):
    cfg = config(*MODAL)
    low, high = modal_forbidden_window(0.05, 1.0, 0.025)
    inside = {**sens.default_values(cfg), "arm_stiffness": 0.5 * (low + high), "ball_mass": 0.05, "contact_time": 0.025}
    with pytest.raises(sens.TrialFailed, match=r"^invalid_parameters: arm_stiffness .* forbidden window"):
        sens.evaluate_parameters(cfg, inside, symbolic_map)
    # a target below the ball's radius: no fixed point exists
    below = {**sens.default_values(cfg), "target_height": 0.01}
    with pytest.raises(sens.TrialFailed, match=r"^no_fixed_point: "):
        sens.evaluate_parameters(config(), below, symbolic_map)
    batch = sens.evaluate_batch(config(), {"target_height": np.array([0.01, 0.5])}, symbolic_map)
    assert batch.reason[0].startswith("no_fixed_point: ") and math.isnan(batch.spectral_radius[0])
    assert batch.reason[1] == "ok" and np.isfinite(batch.spectral_radius[1])


def test_failed_trials_are_recorded_as_fail_never_with_a_value(tmp_path, cache_dir, symbolic_map):
    cfg = config(*MODAL)
    spec = sens.parse_storage(None, tmp_path)
    report = sens.run_study(cfg, spec, 30, cache_dir=cache_dir)
    trials = sens.load_trials(cfg, spec)
    assert report.total == 30 and report.complete + report.failed == 30
    failed = [t for t in trials if t.state == TrialState.FAIL]
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    assert failed and complete  # seeded: the same trials every run
    reasons = [t.user_attrs[sens.FAILURE_ATTR] for t in failed]
    assert all(t.value is None for t in failed)
    # in the window: invalid; just above it k_b grows without bound and the map fails
    assert all(r.startswith(("invalid_parameters: ", "no_fixed_point: ")) for r in reasons), reasons
    assert any(r.startswith("invalid_parameters: arm_stiffness") for r in reasons), reasons
    for t in complete:
        assert math.isfinite(t.value) and sens.FAILURE_ATTR not in t.user_attrs
    table, _ = sens.trials_tables(trials)
    assert table.loc[table.state == "FAIL", "spectral_radius"].isna().all()
    assert table.loc[table.state == "FAIL", "failure_reason"].tolist() == reasons
    assert table.loc[table.state == "COMPLETE", "failure_reason"].isna().all()
    # the importances skip the failed trials
    imp = sens.importance_table(table, cfg)
    assert (imp.n_complete == len(complete)).all()


def test_objective_works_with_study_optimize_and_catch(symbolic_map):
    cfg = config(*MODAL)
    study = optuna.create_study(sampler=sens.make_sampler(cfg))
    study.optimize(sens.make_objective(cfg, symbolic_map), n_trials=30, catch=(sens.TrialFailed,))
    states = {t.state for t in study.trials}
    assert states == {TrialState.COMPLETE, TrialState.FAIL}
    assert all(t.user_attrs[sens.FAILURE_ATTR] for t in study.trials if t.state == TrialState.FAIL)


# ------------------------------------------------------------------ reproducibility


def test_sequential_runs_are_reproducible(tmp_path, cache_dir, small_study):
    cfg, _, _, paths = small_study
    runs = []
    for name in ("a", "b"):
        spec = sens.parse_storage(None, tmp_path / name)
        sens.run_worker(cfg, spec, 40, cache_dir=cache_dir)
        trials = sens.load_trials(cfg, spec)
        assert [t.number for t in trials] == list(range(40))
        runs.append(trials)
        table, _ = sens.trials_tables(trials)
        write_table(table, tmp_path / f"{name}.parquet", cfg, seed=sens.sampler_seed(cfg), extra={"stage": "test"})
    a, b = runs
    assert [t.params for t in a] == [t.params for t in b]
    assert [t.value for t in a] == [t.value for t in b]
    assert [t.state for t in a] == [t.state for t in b]
    assert (tmp_path / "a.parquet").read_bytes() == (tmp_path / "b.parquet").read_bytes()
    # the exported table of the module's study (same config, same 40 trials) too
    exported = read_table(paths["trials"])[0]
    assert exported.spectral_radius.tolist() == [t.value for t in a]
    # another seed, other trials
    other = config(*SMALL, "seed=7")
    spec = sens.parse_storage(None, tmp_path / "c")
    sens.run_worker(other, spec, 12, cache_dir=cache_dir)
    assert [t.params for t in sens.load_trials(other, spec)] != [t.params for t in a[:12]]


def test_the_study_names_its_metric_for_optuna_users(small_study):
    cfg, spec, report, _ = small_study
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(spec.location))
    (summary,) = optuna.get_all_study_summaries(storage)
    assert summary.study_name == report.study_name == sens.study_name(cfg)
    study = optuna.load_study(study_name=summary.study_name, storage=storage)
    # optuna-dashboard and trials_dataframe show "spectral_radius", not "Objective 0"
    assert study.metric_names == [sens.METRIC_NAME] == ["spectral_radius"]
    assert "value_spectral_radius" in study.trials_dataframe().columns
    attrs = study.user_attrs
    assert attrs["bbstudy_run"] == "default" and attrs["bbstudy_study_slice"] == sens.study_slice(cfg)
    assert attrs["bbstudy_metric"].startswith("spectral_radius: largest eigenvalue modulus [-]")
    # the exported table is unaffected by the metric name
    assert "spectral_radius" in sens.trials_tables(study)[0].columns


def test_the_budget_counts_retries_instead_of_lost_trials():
    dists = {"x": optuna.distributions.FloatDistribution(0.0, 1.0)}
    done = [optuna.trial.create_trial(params={"x": 0.1 * i}, distributions=dists, value=float(i)) for i in range(3)]
    lost = optuna.trial.create_trial(params={"x": 0.5}, distributions=dists, state=TrialState.FAIL)
    retry = optuna.trial.create_trial(
        params={"x": 0.5},
        distributions=dists,
        state=TrialState.WAITING,
        system_attrs={"failed_trial": 3, "retry_history": [3]},
    )
    study = optuna.create_study()
    study.add_trials([*done, lost, retry])
    trials = study.get_trials()
    b = sens.budget(trials, 4)
    assert [t.number for t in b.first] == [0, 1, 2, 4] and b.retried == 1
    assert b.open_work and not b.finished and b.done == 3  # the queued retry is still to run
    assert sens.budget(trials, 3).first == b.first[:3] and sens.budget(trials, 3).finished
    assert sens.budget(trials, 5).open_work  # one trial short
    # a failed trial nobody retried counts, with the reason that says why it has no value
    table, _ = sens.trials_tables([*done, lost])
    assert table.failure_reason.isna().tolist() == [True, True, True, False]
    assert table.failure_reason.iloc[-1] == sens.LOST_REASON


def test_a_finished_study_runs_no_more_trials(small_study, cache_dir):
    cfg, spec, report, _ = small_study
    assert report.finished and report.total == 40
    again = sens.run_study(cfg, spec, 40, cache_dir=cache_dir)
    assert again.evaluated == 0 and again.total == 40
    # a larger budget extends the same study
    assert sens.study_name(config(*SMALL, "sensitivity.trials=50")) == report.study_name


# -------------------------------------------------------------- importances, figures


def test_importances_both_evaluators(small_study):
    cfg, _, _, paths = small_study
    imp, prov = read_table(paths["importances"])
    assert set(imp.evaluator) == set(sens.EVALUATORS)
    for _name, grp in imp.groupby("evaluator"):
        assert sorted(grp.parameter) == sorted(sens.PARAMETERS)
        assert grp.importance.sum() == pytest.approx(1.0)
        assert (grp.importance >= 0).all()
        assert sorted(grp["rank"]) == list(range(1, 8))
    settings = prov["bbstudy.evaluators"]
    assert "FanovaImportanceEvaluator" in settings and "PedAnovaImportanceEvaluator" in settings
    assert prov["bbstudy.seed"] == str(sens.fanova_seed(cfg))
    # seeded: the same importances again, from the cached trials alone
    again = sens.importance_table(read_table(paths["trials"])[0], cfg)
    assert again.importance.tolist() == imp.importance.tolist()
    ratio = read_table(paths["ratio"])[0]
    assert list(ratio.evaluator) == list(sens.EVALUATORS)
    for r in ratio.itertuples():
        sub = imp[imp.evaluator == r.evaluator].set_index("parameter").importance
        assert r.ratio == pytest.approx(sub["gain"] / sub["arm_stiffness"])


def test_partial_dependence_and_grid(small_study, symbolic_map):
    cfg, _, _, paths = small_study
    pd_table = read_table(paths["partial_dependence"])[0]
    assert set(pd_table.method) == {"sweep_at_defaults", "uniform_average", "trial_bins"}
    assert set(pd_table.parameter) == set(sens.PD_PARAMETERS)
    sweep = pd_table[(pd_table.method == "sweep_at_defaults") & (pd_table.parameter == "gain")]
    # the sweep at the defaults passes through the objective at the defaults
    d = sens.default_values(cfg)
    at = sens.evaluate_batch(cfg, {"gain": sweep.x.to_numpy()}, symbolic_map).spectral_radius.to_numpy()
    np.testing.assert_allclose(sweep.spectral_radius, at, rtol=0, atol=0)
    assert sens.search_space(cfg)["gain"].low <= d["gain"] <= sens.search_space(cfg)["gain"].high
    uniform = pd_table[pd_table.method == "uniform_average"]
    assert (uniform["count"] + uniform.failed == 20).all()
    bins = pd_table[pd_table.method == "trial_bins"]
    assert bins.groupby("parameter")["count"].sum().eq(40).all()
    grid = read_table(paths["grid"])[0]
    assert len(grid) == 81 and (grid.reason == "ok").all()
    ranges = sens.dependence_ranges(pd_table)
    assert set(ranges.method) == set(pd_table.method)


@pytest.mark.slow
def test_figures_from_the_cached_tables(small_study, tmp_path):
    _, _, _, paths = small_study
    figs = {
        "importances": lambda png, pdf: pipeline.sensitivity_importances_figure(
            paths["importances"], paths["ratio"], png, pdf
        ),
        "slices": lambda png, pdf: pipeline.sensitivity_slices_figure(paths["trials"], png, pdf),
        "contour": lambda png, pdf: pipeline.sensitivity_contour_figure(paths["trials"], paths["grid"], png, pdf),
        "dependence": lambda png, pdf: pipeline.sensitivity_partial_dependence_figure(
            paths["partial_dependence"], png, pdf
        ),
    }
    for name, draw in figs.items():
        png, pdf = tmp_path / f"{name}.png", tmp_path / f"{name}.pdf"
        draw(png, pdf)
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert pdf.read_bytes()[:5] == b"%PDF-", name


def test_pipeline_stages_write_reproducible_tables(tmp_path, symbolic_map, monkeypatch):
    """Two independent studies in one journal: each its own derived seeds and trials, a
    ``study`` column in every table, the same bytes on a rerun."""
    full = config()
    stage = {
        "seed": full["seed"],
        "sensitivity": {**full["sensitivity"], "trials": 15, "startup_trials": 5, "studies": 2},
    }
    pointer = tmp_path / "pointer.json"
    pipeline.symbolic_jacobian(symbolic_map.path.parent, pointer)
    outs = []
    for name in ("a", "b"):
        d = tmp_path / name
        d.mkdir()
        monkeypatch.chdir(d)  # relative paths, as Snakemake gives them (the journal's is in the provenance)
        pipeline.sensitivity_study(stage, full, pointer, "journal.log", "trials.parquet")
        pipeline.sensitivity_importances(stage, full, "trials.parquet", "importances.parquet", "ratio.parquet")
        outs.append(d)
    for f in ("trials.parquet", "importances.parquet", "ratio.parquet"):
        assert (outs[0] / f).read_bytes() == (outs[1] / f).read_bytes(), f
    trials, prov = read_table(outs[0] / "trials.parquet")
    assert len(trials) == 2 * 15 and prov["bbstudy.stage"] == "sensitivity_study"
    assert not {"datetime_start", "datetime_complete", "duration"} & set(trials.columns)
    assert all(isinstance(c, str) for c in trials.columns)
    # the study column: 15 trials each, numbered from 0 in each study
    assert trials.columns[0] == "study" and trials.study.dtype == np.int64
    assert trials.study.tolist() == [0] * 15 + [1] * 15
    assert trials.number.tolist() == [*range(15), *range(15)]
    # other derived seeds, other trials
    zero, one = (trials[trials.study == s].reset_index(drop=True) for s in (0, 1))
    assert not np.allclose(zero[list(sens.PARAMETERS)], one[list(sens.PARAMETERS)])
    cfg = resolved(full, stage)
    assert json.loads(prov["bbstudy.sampler_seeds"]) == [sens.sampler_seed(cfg, 0, s) for s in (0, 1)]
    assert json.loads(prov["bbstudy.study_names"]) == [sens.study_name(cfg, s) for s in (0, 1)]
    # study 0 is the one study there was before: the same trials as a one-study stage
    single = tmp_path / "single"
    single.mkdir()
    monkeypatch.chdir(single)
    one_study = {**stage, "sensitivity": {**stage["sensitivity"], "studies": 1}}
    pipeline.sensitivity_study(one_study, full, pointer, "journal.log", "trials.parquet")
    alone = read_table(single / "trials.parquet")[0]
    assert alone.drop(columns="study").equals(zero.drop(columns="study"))
    # the journal holds both studies, each under its own name
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(outs[0] / "journal.log")))
    names = sorted(s.study_name for s in optuna.get_all_study_summaries(storage))
    assert names == sorted(sens.study_name(cfg, s) for s in (0, 1))
    # the importances and the ratio per study, each study's fANOVA its own seed
    imp, imp_prov = read_table(outs[0] / "importances.parquet")
    ratio = read_table(outs[0] / "ratio.parquet")[0]
    assert imp.columns[0] == "study" and sorted(set(imp.study)) == [0, 1]
    assert (imp.groupby(["study", "evaluator"]).size() == len(sens.PARAMETERS)).all()
    assert list(zip(ratio.study, ratio.evaluator, strict=True)) == [(s, e) for s in (0, 1) for e in sens.EVALUATORS]
    assert json.loads(imp_prov["bbstudy.evaluators"])["fanova"]["seeds"] == [sens.fanova_seed(cfg, s) for s in (0, 1)]
    again = sens.importance_table(zero, cfg)
    assert again.importance.tolist() == imp[imp.study == 0].importance.tolist()


# ------------------------------------------------------------------ CLI and workers


@pytest.mark.cli
@pytest.mark.slow  # two worker processes, each importing the package and the symbolic map
def test_cli_two_workers_on_the_journal(tmp_path, cache_dir):
    out = tmp_path / "out"
    args = ["--trials", "40", "--workers", "2", "--out-dir", str(out), "--cache", str(cache_dir)]
    done = cli([*args, "--set", SMALL[0], "--set", "sensitivity.studies=2"], cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    # stderr is not a terminal: the first and the last progress line (with the ETA), a few between;
    # the count is over both studies
    lines = progress_lines(done.stderr)
    assert 2 <= len(lines) <= 10, lines
    assert lines[0].startswith("sensitivity: 0/80 (0%) [00:00<") and lines[-1].startswith("sensitivity: 80/80 (100%) [")
    assert "trials/s" in done.stdout and "importance(gain) / importance(arm_stiffness)" in done.stdout
    # exactly the budget in the tables: the first 40 trials by number of each study
    trials = read_table(out / "trials.parquet")[0]
    assert trials.groupby("study").number.apply(sorted).tolist() == [list(range(40))] * 2
    assert set(trials.state) <= {"COMPLETE", "FAIL"}
    assert set(trials.worker) <= {0, 1}  # which worker ran which trial is the scheduler's business
    timing = read_table(out / "trials_timing.parquet")[0]
    assert len(timing) == 80 and timing.datetime_start.notna().all() and set(timing.study) == {0, 1}
    for name in sens.TABLE_FILES.values():
        assert (out / name).is_file(), name
    # both workers shared each study; a worker that had started a trial as the other
    # filled the budget finished it (at most workers - 1 = 1 past the budget)
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(out / "journal.log")))
    studies = optuna.get_all_study_summaries(storage)
    assert len(studies) == 2 and all(40 <= study.n_trials <= 41 for study in studies)
    assert "study 0: bbstudy-sensitivity default " in done.stdout and "study 1: " in done.stdout


@pytest.mark.postgres
@pytest.mark.slow
def test_postgres_two_worker_processes_one_study(postgres, tmp_path, cache_dir):
    n = 60
    url = postgres.url
    overrides = ["--set", SMALL[0], "--set", "run=pgtest", "--set", "sensitivity.studies=2"]
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "bbstudy",
                "sensitivity",
                "--storage",
                url,
                "--trials",
                str(n),
                "--worker-index",
                str(i),
                "--out-dir",
                str(tmp_path / f"worker{i}"),
                "--cache",
                str(cache_dir),
                *overrides,
            ],
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in (0, 1)
    ]
    outputs = watched.communicate(*procs)
    for p, (_stdout, stderr) in zip(procs, outputs, strict=True):
        assert p.returncode == 0, stderr
    cfg = config(SMALL[0], "run=pgtest", "sensitivity.studies=2")
    for index in (0, 1):  # both machines ran both studies, one after the other
        one = optuna.load_study(study_name=sens.study_name(cfg, index), storage=url)
        trials = one.get_trials(deepcopy=False)
        numbers = [t.number for t in trials]
        assert sorted(numbers) == list(range(len(numbers)))  # every trial once
        assert n <= len(numbers) <= n + 1  # the budget, and at most workers - 1 more
        assert {t.state for t in trials} <= {TrialState.COMPLETE, TrialState.FAIL}  # the study completed
        assert {t.user_attrs[sens.WORKER_ATTR] for t in trials} <= {0, 1}
        assert one.metric_names == ["spectral_radius"]
    study = optuna.load_study(study_name=sens.study_name(cfg), storage=url)
    # the tables were exported by the worker that finished last (or by both)
    exported = [tmp_path / f"worker{i}" / "trials.parquet" for i in (0, 1)]
    assert any(p.is_file() for p in exported)
    for path in filter(Path.is_file, exported):
        table, prov = read_table(path)
        assert table.groupby("study").number.apply(sorted).tolist() == [list(range(n))] * 2
        assert prov["bbstudy.storage"] == mask_url_password(url)
    # the password is in no output file, no captured stdout or stderr
    secret = postgres.password
    for stdout, stderr in outputs:
        assert secret not in stdout and secret not in stderr
        assert "***@127.0.0.1" in stdout  # the masked storage is what is printed
        assert f"study 0: {study.study_name}\n" in stdout  # both workers on the same studies
    for path in tmp_path.rglob("*"):
        if path.is_file():
            assert secret.encode() not in path.read_bytes(), path


def _sensitivity_command(url, trials, out_dir, cache_dir, *overrides):
    return [
        *(sys.executable, "-m", "bbstudy", "sensitivity", "--storage", url, "--trials", str(trials)),
        *("--out-dir", str(out_dir), "--cache", str(cache_dir)),
        *(item for o in overrides for item in ("--set", o)),
    ]


def _complete_trials(server) -> int:
    import psycopg2

    with contextlib.closing(psycopg2.connect(server.url)) as conn, conn.cursor() as cur:
        cur.execute("SELECT count(*) FROM trials WHERE state = 'COMPLETE'")
        return int(cur.fetchone()[0])


@pytest.mark.postgres
@pytest.mark.slow
def test_postgres_stopped_mid_study_is_one_line_and_the_rerun_goes_on(tmp_path, cache_dir):
    """The database lost while the study runs (an immediate shutdown of the server after
    some trials): ``bbstudy sensitivity`` says so in one line naming the storage and what
    to do, exit 2, no traceback, the password nowhere; once the server is back, the same
    command (with --fail-running: the trial cut off runs again at once, not after its
    heartbeat's grace period) goes on from the completed trials and exports the tables."""
    server = PostgresServer()
    try:
        overrides = (SMALL[0], "run=pgdown")
        out = tmp_path / "out"
        command = _sensitivity_command(server.url, 100_000, out, cache_dir, *overrides)
        log, err = tmp_path / "stdout.log", tmp_path / "stderr.log"
        with log.open("w") as stdout, err.open("w") as stderr_file:  # files: a full pipe would stall it
            proc = subprocess.Popen(command, cwd=tmp_path, stdout=stdout, stderr=stderr_file, text=True)
        try:
            ready = lambda: _table_ready(server) and _complete_trials(server) >= 12  # noqa: E731
            watched.wait_until(ready, proc, watch=[log, err, server.root], what="the first trials")
            done_before = _complete_trials(server)
            server.halt()
            proc.wait(timeout=120)
        finally:
            if proc.poll() is None:
                proc.kill()
        stderr = err.read_text()
        assert proc.returncode == 2, stderr
        said = [line for line in stderr.splitlines() if not line.startswith("sensitivity: ")]  # not progress
        assert len(said) == 1 and "Traceback" not in stderr, stderr
        assert said[0].startswith("bbstudy: error: --storage: the database was lost ("), stderr
        assert "rerun the same command once it is back" in stderr and "--fail-running" in stderr
        assert server.password not in stderr
        server.restart()
        budget = done_before + 8
        rerun = watched.run(  # its one process: the trial cut off is failed and run again at once
            [*_sensitivity_command(server.url, budget, out, cache_dir, *overrides), "--fail-running"],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            check=False,
        )
        assert rerun.returncode == 0, rerun.stderr
        assert (out / "trials.parquet").is_file(), rerun.stdout + rerun.stderr
        table, _ = read_table(out / "trials.parquet")
        assert len(table) >= budget and (table.state == "COMPLETE").sum() >= done_before
    finally:
        server.stop()


def _table_ready(server) -> bool:
    """Whether Optuna has made its tables (the study's first moments)."""
    import psycopg2

    try:
        with contextlib.closing(psycopg2.connect(server.url)) as conn, conn.cursor() as cur:
            cur.execute("SELECT to_regclass('trials') IS NOT NULL")
            return bool(cur.fetchone()[0])
    except psycopg2.Error:
        return False


@pytest.mark.postgres
@pytest.mark.slow
def test_postgres_a_killed_workers_trial_fails_by_heartbeat_and_runs_again(postgres, tmp_path, cache_dir):
    n, overrides = 12, [SMALL[0], "run=pgkill"]
    cfg = config(*overrides)
    spec = dataclasses.replace(sens.parse_storage(postgres.url, tmp_path), heartbeat_interval=1, grace_period=2)
    kill_in_trial(spec, overrides, n, hang_in=3, cache_dir=cache_dir)
    study = optuna.load_study(study_name=sens.study_name(cfg), storage=postgres.url)
    assert [t.state for t in study.get_trials()] == [TrialState.COMPLETE] * 2 + [TrialState.RUNNING]
    time.sleep(spec.grace_period + 1)  # no heartbeat since the kill: stale
    report = sens.run_study(cfg, spec, n, cache_dir=cache_dir)
    assert report.finished and report.total == n and report.retried == 1 and report.evaluated == n - 2
    trials = study.get_trials()
    lost, retry = trials[2], trials[3]
    assert lost.state == TrialState.FAIL  # failed by the heartbeat check, not left RUNNING
    assert retried_trial_number(retry) == 2 and retry.params == lost.params and retry.state == TrialState.COMPLETE
    assert len(trials) == n + 1
    # the tables hold the budget: the lost trial's retry stands in for it
    table, _ = sens.trials_tables(sens.load_trials(cfg, spec, n))
    assert table.number.tolist() == [0, 1, *range(3, n + 1)]
    assert set(table.state) == {"COMPLETE"}


def test_journal_rerun_fails_a_killed_workers_trial_and_completes(tmp_path, cache_dir, symbolic_map, capsys):
    """The journal has no heartbeat: the trial of a killed worker stays RUNNING. Once no
    other process holds the journal, a plain rerun of the CLI, and of the stage, fails
    it, runs its parameters again and exports the budget."""
    n, overrides = 15, ["sensitivity.trials=15", "sensitivity.startup_trials=5", "sensitivity.studies=2"]
    full = config()
    stage = {
        "seed": full["seed"],
        "sensitivity": {**full["sensitivity"], "trials": n, "startup_trials": 5, "studies": 2},
    }
    cfg = config(*overrides)
    # the CLI, without --fail-running
    cli_dir = tmp_path / "cli"
    spec = sens.parse_storage(None, cli_dir)
    kill_in_trial(spec, overrides, n, hang_in=3, cache_dir=cache_dir)
    args = ["sensitivity", "--out-dir", str(cli_dir), "--cache", str(cache_dir), *(f"--set={o}" for o in overrides)]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert out.count(f"trials: {n} of {n} ({n} complete, 0 failed, 0 running)") == 2  # both studies
    assert "failed and queued again (left running by a killed worker): trials [2]" in out
    table = read_table(cli_dir / "trials.parquet")[0]
    assert set(table.state) == {"COMPLETE"}
    assert table[table.study == 0].number.tolist() == [0, 1, *range(3, n + 1)]  # the killed worker's study
    assert table[table.study == 1].number.tolist() == list(range(n))
    # the retry, queued before any new trial, is the next one
    assert [retried_trial_number(t) for t in sens.load_trials(cfg, spec, n)][2:4] == [2, None]
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(spec.location))
    everything = optuna.load_study(study_name=sens.study_name(cfg), storage=storage).get_trials()
    assert everything[2].state == TrialState.FAIL and everything[3].params == everything[2].params
    assert len(everything) == n + 1
    # the stage
    spec = sens.parse_storage(None, tmp_path)
    kill_in_trial(spec, overrides, n, hang_in=3, cache_dir=cache_dir)
    pointer = tmp_path / "pointer.json"
    pipeline.symbolic_jacobian(symbolic_map.path.parent, pointer)
    pipeline.sensitivity_study(stage, full, pointer, spec.location, tmp_path / "trials.parquet")
    assert read_table(tmp_path / "trials.parquet")[0].equals(read_table(cli_dir / "trials.parquet")[0])
    # a rerun of the stage finds the study complete: no trial, the same table
    before = (tmp_path / "trials.parquet").read_bytes()
    pipeline.sensitivity_study(stage, full, pointer, spec.location, tmp_path / "trials.parquet")
    assert (tmp_path / "trials.parquet").read_bytes() == before


def test_cli_quiet_silences_progress_only(tmp_path, cache_dir, capsys, monkeypatch):
    monkeypatch.setattr(progress._sink, "enabled", True)  # restored after the test
    args = ["sensitivity", "--trials", "4", "--out-dir", str(tmp_path), "--cache", str(cache_dir), "--set", SMALL[0]]
    assert main([*args, "--quiet"]) == 0
    quiet = capsys.readouterr()
    assert quiet.err == "" and quiet.out.count("trials: 4 of 4") == 5  # sensitivity.studies
    assert main(args) == 0  # the finished studies: no trial runs, the progress says so and the tables are exported
    loud = capsys.readouterr()
    lines = progress_lines(loud.err)
    assert len(lines) == 1 and lines[0].startswith("sensitivity: 20/20 (100%) [00:00<"), loud.err
    assert "sensitivity: exporting the tables" in loud.err and loud.out.count("\n") == quiet.out.count("\n")


@pytest.mark.postgres
@pytest.mark.slow
def test_postgres_bad_password_is_one_line_without_the_password(postgres, tmp_path, capsys):
    bad = postgres.url.replace(postgres.password, "wrong" + postgres.password[::-1])
    out = tmp_path / "out"
    assert main(["sensitivity", "--storage", bad, "--trials", "3", "--out-dir", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("bbstudy: error: --storage = 'postgresql://bbstudy:***@")
    assert postgres.password[::-1] not in err and not out.exists()


@pytest.mark.parametrize(
    ("args", "key"),
    [
        (["--trials", "0"], "--trials"),
        (["--workers", "x"], "--workers"),
        (["--storage", "mysql://u:s3cretpw@db/optuna"], "--storage"),
        (["--storage", "postgresql://u:s3cretpw@127.0.0.1:1/optuna"], "--storage"),
        (["--set", "sensitivity.search_space.gain.low=0.5"], "sensitivity.search_space.gain.low"),
        (["--set", "sensitivity.search_space.ball_mass.low=0.0"], "sensitivity.search_space.ball_mass.low"),
    ],
)
def test_cli_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, args, key):
    out = tmp_path / "out"
    assert main(["sensitivity", "--out-dir", str(out), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"bbstudy: error: {key} = ")
    assert "s3cretpw" not in err
    assert not out.exists()


def test_storage_spec_never_shows_the_password():
    spec = sens.parse_storage("postgresql://u:s3cretpw@host:5432/db", ".")
    assert "s3cretpw" not in repr(spec) and "s3cretpw" not in str(spec)
    assert str(spec) == "postgresql://u:***@host:5432/db"


def test_an_error_in_a_trial_fails_it_and_stops_the_worker(tmp_path, cache_dir, monkeypatch):
    cfg = config(*SMALL)
    calls = {"n": 0}
    real = sens.evaluate_parameters

    def flaky(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 4:  # the warm-up is call 1: the third trial
            raise RuntimeError("boom")
        return real(*args, **kwargs)

    # the worker's warm-up and the objective each call it from their own module
    monkeypatch.setattr(sens.workers, "evaluate_parameters", flaky)
    monkeypatch.setattr(sens.objective, "evaluate_parameters", flaky)
    spec = sens.parse_storage(None, tmp_path)
    with pytest.raises(RuntimeError, match="boom"):
        sens.run_worker(cfg, spec, 10, cache_dir=cache_dir)
    trials = sens.load_trials(cfg, spec)
    assert [t.state for t in trials] == [TrialState.COMPLETE, TrialState.COMPLETE, TrialState.FAIL]
    assert trials[-1].user_attrs[sens.FAILURE_ATTR] == "worker_error: RuntimeError"
