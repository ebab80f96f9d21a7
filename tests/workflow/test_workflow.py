"""The Snakemake DAG end to end: smoke run, what-if planning, run names,
cluster-style execution, the SLURM profile, interrupted runs, lint and format.

Every test works in a copy of the repository's files (tracked and untracked-but-not-
ignored, as ``git ls-files`` lists them: on a fresh clone, the commit) in a temporary
folder, so nothing here touches the checkout's ``results/``. The copies of this module come
from one snapshot taken when the module starts, and Snakemake runs the snapshot's own
package (``PYTHONPATH=<copy>/src``, ahead of the editable install), so its runs ran the
same code even while the checkout is being edited; the shared smoke run is the
session's copy, taken when the session starts, so the two tests that compare a run of
this module with it (the cluster executor's and the interrupted run's fig3 stage) assume
the checkout was not edited between the two. A copy is not a git checkout: its
provenance records git commit and dirty as ``"none"``.

One smoke run (``tests/smoke.yaml`` on ``config.yaml``), the session's (tests/conftest.py),
is shared by the tests that only read or plan; the others run their own. Determinism
(two runs in two folders, each with its own numba cache, write the same bytes) is
tests/workflow/test_module.py's: the module run against the session's.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
import yaml

from bbstudy.claims.rules import VERDICTS
from bbstudy.config import config_hash, load_schema, merge_config, validate_config
from bbstudy.config.readings import apply_reading, included_readings, reading_overrides
from bbstudy.config.stages import READING_TABLES, recomputed_tables
from bbstudy.io.mcap_log import read_mcap_summary
from bbstudy.io.paths import OUTPUTS
from bbstudy.io.provenance import VERSIONED_PACKAGES
from bbstudy.io.tables import column_units, read_table
from bbstudy.io.units import is_physical, missing_units
from bbstudy.stages import COMPILED, LIGHT, STAGES
from bbstudy.stages.common import resolved
from bbstudy.stages.readings import RECOMPUTED_FILE, within_grid

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import watched  # tests/watched.py: subprocesses under a hang guard
from checkout import copy_repo_on_session_package, job_stage, numba_warm_ups, session_env  # tests/checkout.py

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
SNAKEMAKE = str(BIN / "snakemake")
SNAKEFMT = str(BIN / "snakefmt")

SMOKE = ["--configfile", "config.yaml", "tests/smoke.yaml"]
LOCAL = ["--workflow-profile", "workflow/profiles/default"]
# [s] a guard against a hung DAG, not a speed check: the smoke DAG with its four readings
# takes about 2 minutes alone on 2 cores, up to 6 beside the other worker's DAG tests

# Files of the fig3 stage and the report, which must be among the products of any run.
CORE_PRODUCTS = [
    "fig3/bounces.parquet",
    "fig3/differences.parquet",
    "fig3/trajectories.mcap",
    "figures/fig3.png",
    "figures/fig3.pdf",
    "report.md",
]

PROVENANCE_KEYS = {
    "bbstudy.config",
    "bbstudy.config_hash",
    "bbstudy.version",
    "bbstudy.git_commit",
    "bbstudy.git_dirty",
    "bbstudy.seed",
    "bbstudy.versions",
    "bbstudy.stage",
}

# What-if planning: the rules a dry run must plan after a completed smoke run when one
# config key changes (params of the rules, workflow/rules/*.smk), and their downstream
# rules. `report` depends on the whole config and `all` on everything. Extend these
# sets with each new stage (test_what_if_table_knows_every_rule says when).
FIG3 = {"fig3_data", "fig3_figure"}
EIGEN = {"eigen_sweep", "fig5_figure"}
BOUNDARIES = {"boundary_curves", "stability_boundaries_figure"}  # eigen_sweep masses, physics, perturbation grid
PHASE_PLANE = {"phase_plane", "fig4_figure"}
PERTURBATION = {"perturbation_study", "fig6_figure"}
STABILITY = {"stability_region_shard", "stability_region_merge", "theory_vs_simulation", "fig8_figure"}
SENSITIVITY = {
    "sensitivity_study",
    "sensitivity_importances",
    "sensitivity_partial_dependence",
    "sensitivity_importances_figure",
    "sensitivity_slices_figure",
    "sensitivity_contour_figure",
    "sensitivity_partial_dependence_figure",
}
# The Matsuoka loop: its stages (physics, success, simulation, matsuoka keys) and the
# comparison with the simplified model's region, downstream of both.
MATSUOKA = {
    "matsuoka_calibration",
    "matsuoka_calibration_check",
    "matsuoka_stability_shard",
    "matsuoka_stability_merge",
    "matsuoka_floquet",
    "matsuoka_trajectories",
    "fig7_figure",
    "floquet_figure",
    "floquet_vs_monte_carlo",
}
VERSUS = {"matsuoka_vs_simplified", "fig7_vs_fig8_figure"}
MATSUOKA_RANDOM = {
    "matsuoka_calibration",
    "matsuoka_calibration_check",
    "matsuoka_stability_shard",
    "matsuoka_stability_merge",
    "fig7_figure",
    "matsuoka_floquet",
    "floquet_figure",
    "floquet_vs_monte_carlo",
}
# the Matsuoka region and what reads it (not the calibration, Floquet orbits or logged runs)
MATSUOKA_REGION = {"matsuoka_stability_shard", "matsuoka_stability_merge", "fig7_figure", "floquet_vs_monte_carlo"}
CLAIMS = {"claims"}  # reads a table of every stage: downstream of each of them
# The readings study (issue 16): a reading computes the claim tables whose config it
# changes (the smoke run's persist_low and q_low read nearly every section) and
# judges its claims on those and the main run's; the matrix gathers them.
READING_VERDICTS = {"reading_claims", "readings_matrix", "readings_matrix_figure"}
READINGS = {"reading_tables"} | READING_VERDICTS
ALWAYS = {"report", "all"}
SIMPLIFIED = FIG3 | EIGEN | BOUNDARIES | PHASE_PLANE | PERTURBATION | STABILITY | SENSITIVITY  # every physics stage
NOT_PLANNED = {"symbolic_jacobian"}  # depends on no config value (shared by every run)
# The nearest model: its search reads the physics, the eigen grid, the boundaries, the
# perturbation, the claims' thresholds and the root seed; its findings also read the
# readings matrix, which judges its sets as generated readings.
NEAREST = {"nearest", "nearest_findings", "nearest_figure"}
NEAREST_SECTIONS = ("impact", "actuator", "racket", "eigen_sweep", "seed", "claims")
WHAT_IF = {
    # a physics constant: every stage, never the symbolic Jacobian
    "impact={contact_time: 0.02}": SIMPLIFIED | MATSUOKA | VERSUS | CLAIMS | ALWAYS,
    # the simplified model's actuator limit (MODEL 9 item 4): every simplified stage, not the Matsuoka loop's
    "actuator={limit: amplitude, max: 0.3}": SIMPLIFIED | VERSUS | CLAIMS | ALWAYS,
    # the racket in flight (MODEL 9 item 1): the simplified model's, not the Matsuoka loop's
    "racket={mass: 1.0, flight: persist, flight_stiffness: low}": SIMPLIFIED | VERSUS | CLAIMS | ALWAYS,
    "fig3={bounces: 7}": FIG3 | CLAIMS | ALWAYS,
    "simulation={rtol: 1.0e-11}": FIG3 | MATSUOKA | VERSUS | CLAIMS | ALWAYS,
    "eigen_sweep={gains: [0.05, 0.3]}": EIGEN | BOUNDARIES | CLAIMS | ALWAYS,
    "phase_plane={bounces: 9}": PHASE_PLANE | CLAIMS | ALWAYS,
    "restitution={coefficient: 0.7}": PERTURBATION | STABILITY | VERSUS | CLAIMS | ALWAYS,
    "stability_region={target_height: {num: 5}}": STABILITY | VERSUS | CLAIMS | ALWAYS,
    "matsuoka={laws: {gain: 0.25}}": MATSUOKA | VERSUS | CLAIMS | ALWAYS,
    "sensitivity={trials: 11}": SENSITIVITY | CLAIMS | ALWAYS,
    # the root seed: the stages that draw random numbers (the stability region's random
    # starts, bbstudy.studies.grids.random_phases; Optuna; the perturbation study's
    # replicates 1, 2, ...); the logged Matsuoka runs start from the nominal release
    "seed=7": PERTURBATION | STABILITY | SENSITIVITY | MATSUOKA_RANDOM | VERSUS | CLAIMS | ALWAYS,
    # the Monte Carlo replicates: exactly the stages with random starts and their downstream
    "uncertainty={replicates: 3}": PERTURBATION | STABILITY | MATSUOKA_REGION | VERSUS | CLAIMS | ALWAYS,
    # thresholds of the verdicts only
    "claims={c1_fixed_tolerance: 2.0e-7}": CLAIMS | READING_VERDICTS | ALWAYS,
    # one reading's overrides: that reading's jobs and the matrix, no stage of the main run
    "readings={perturb_down: {perturbation.factor: 0.8}}": READINGS | ALWAYS,
    # a reading the smoke run does not include (readings_stage.include): nothing but the report
    "readings={modal: {ball.quality_factor: 3.0}}": ALWAYS,
}
# the what-if checks (rule claims_what_ifs, issue 14) rerun on the sections they compute with,
# never on a verdict threshold
WHAT_IF_SECTIONS = ("impact", "actuator", "racket", "eigen_sweep", "restitution", "sensitivity", "seed")
WHAT_IF = {k: v | {"claims_what_ifs"} if k.split("=")[0] in WHAT_IF_SECTIONS else v for k, v in WHAT_IF.items()}
# every physics or Monte Carlo section is read by a reading's tables (the claims' thresholds
# and the readings' own overrides are above). The smoke run's configured readings compute
# no Matsuoka table, but the nearest model's generated one does (its set changes the arm's
# law, which reaches the loop): a Matsuoka-only change reruns its tables too.
WHAT_IF = {k: v | READINGS if k.split("=")[0] not in ("claims", "readings") else v for k, v in WHAT_IF.items()}
WHAT_IF = {k: v | NEAREST if k.split("=")[0] in NEAREST_SECTIONS else v for k, v in WHAT_IF.items()}
WHAT_IF = {k: v | {"nearest_findings"} if "readings_matrix" in v else v for k, v in WHAT_IF.items()}


# ------------------------------------------------------------------------- helpers


def repo_files() -> list[str]:
    """The repository's files: tracked and untracked-but-not-ignored (what a commit
    of the working tree would hold); on a fresh clone, exactly the committed ones."""
    out = subprocess.run(
        ["git", "-C", str(ROOT), "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        check=True,
        capture_output=True,
    ).stdout.decode()
    return sorted({f for f in out.split("\0") if f and (ROOT / f).is_file()})


def copy_files(source: Path, names: list[str], dest: Path) -> Path:
    """Copy files (with their modes: the submit scripts stay executable)."""
    for name in names:
        target = dest / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(source / name, target)
    return dest


@pytest.fixture(scope="module")
def snapshot(tmp_path_factory):
    """One copy of the repository's files, taken once: every run of this module starts
    from it, so runs compared with each other ran the same code and config even while
    the checkout is being edited. No results, no .snakemake, no .git."""
    names = repo_files()
    return copy_files(ROOT, names, tmp_path_factory.mktemp("snapshot")), names


@pytest.fixture
def fresh_copy(snapshot, tmp_path):
    """A new working folder holding the snapshot."""
    source, names = snapshot

    def make(name: str) -> Path:
        return copy_files(source, names, tmp_path / name)

    return make


def _env(workdir: Path | None = None) -> dict:
    env = dict(os.environ)
    env.pop("SNAKEMAKE_PROFILE", None)  # a user's default profile must not leak in
    if workdir is not None:
        # The copy's own package (ahead of the editable install from the checkout), so
        # code, config and schema of a run are one snapshot while the checkout is being
        # edited; outside a git checkout its provenance says git commit "none".
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(workdir / "src"), env.get("PYTHONPATH")]))
    return env


def snakemake(workdir: Path, *args: str, check: bool = True):
    """Run Snakemake in ``workdir``; on an unexpected exit code, fail with its output."""
    done = watched.run(
        [SNAKEMAKE, *args],
        watch=watched.watched_folders(workdir),
        cwd=workdir,
        capture_output=True,
        text=True,
        env=_env(workdir),
        check=False,
    )
    if check and done.returncode != 0:
        pytest.fail(
            f"snakemake {' '.join(args)} exited {done.returncode}\n"
            f"--- stdout (tail)\n{done.stdout[-4000:]}\n--- stderr (tail)\n{done.stderr[-6000:]}"
        )
    return done


def smoke_config(workdir: Path, run: str = "smoke") -> dict:
    """The resolved smoke config, as the package layers and validates it."""
    cfg = {}
    for name in ("config.yaml", "tests/smoke.yaml"):
        cfg = merge_config(cfg, yaml.safe_load((workdir / name).read_text()))
    cfg["run"] = run
    return validate_config(cfg, load_schema(workdir / "workflow" / "schemas" / "config.schema.yaml"))


def summary(workdir: Path, *args: str) -> list[dict]:
    """``snakemake --summary``: one row per output file of the DAG."""
    done = snakemake(workdir, *SMOKE, "--summary", *args)
    lines = [line for line in done.stdout.splitlines() if line.strip()]
    header = lines[0].split("\t")
    assert header[:6] == ["output_file", "date", "rule", "log-file(s)", "status", "plan"], header
    return [dict(zip(header, line.split("\t"), strict=False)) for line in lines[1:]]


def planned_rules(output: str) -> set[str]:
    """The rules of the job table a dry run prints ("Job stats:"); empty if nothing to do."""
    if "Nothing to be done" in output:
        return set()
    match = re.search(r"^Job stats:\njob +count\n[- ]+\n(.*?)^total +\d+$", output, re.MULTILINE | re.DOTALL)
    assert match, f"no job table in the dry run's output:\n{output[-3000:]}"
    return {line.split()[0] for line in match.group(1).splitlines() if line.strip()}


def finished_rules(output: str) -> list[str]:
    """The rules of the jobs a run finished, in the order Snakemake reported them."""
    return re.findall(r"^Finished jobid: \d+ \(Rule: (\w+)\)$", output, re.MULTILINE)


def file_digests(folder: Path, suffixes=(".parquet", ".mcap", ".md")) -> dict[str, str]:
    """SHA-256 of every non-hidden file with one of ``suffixes`` under ``folder``."""
    return {
        p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.suffix in suffixes and not p.name.startswith(".")
    }


def tree_state(folder: Path) -> dict[str, tuple[int, str]]:
    """(mtime_ns, sha256) of every file under ``folder``."""
    return {
        p.relative_to(folder).as_posix(): (p.stat().st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def check_fig3(out: Path, cfg: dict) -> None:
    """Contents of the fig3 stage: sizes from the config, finite values, map = fixed ODE."""
    f3 = cfg["fig3"]
    gains, starts, bounces = f3["gains"], f3["starts"], f3["bounces"]
    ends = sorted({"fixed", cfg["simulation"]["contact_end"]})
    engine_runs = 1 + len(ends)  # the map, and the simulator once per contact end

    df, _ = read_table(out / "fig3" / "bounces.parquet")
    assert len(df) == len(gains) * len(starts) * engine_runs * bounces
    groups = df.groupby(["engine", "contact_end"]).size().to_dict()
    assert set(groups) == {("map", "fixed"), *(("ode", end) for end in ends)}
    assert all(n == len(gains) * len(starts) * bounces for n in groups.values()), groups
    assert sorted(df.gain.unique()) == sorted(gains)
    assert sorted(df.start.unique()) == list(range(len(starts)))
    assert sorted(df.k.unique()) == list(range(bounces))
    ok = df[df.status == 0]
    assert len(ok) > 0
    for column in ("amplitude", "apex", "phase", "flight", "t"):
        assert np.isfinite(ok[column].to_numpy()).all(), column

    diff, _ = read_table(out / "fig3" / "differences.parquet")
    assert len(diff) == len(gains) * len(starts) * len(ends)
    fixed = diff[diff.contact_end == "fixed"]
    assert len(fixed) == len(gains) * len(starts)
    assert (fixed.failed_bounces == 0).all()  # so the maxima below are over every bounce
    assert fixed.max_amplitude_difference.max() < 1e-7
    assert fixed.max_apex_difference.max() < 1e-7


def grid_size(spec: dict) -> int:
    return int(spec["num"])


def check_region(
    region, highest, success, masses: int, section: dict, starts: int, models: set[str], replicates: int
) -> None:
    """A Monte Carlo stability region: every (mass, model, replicate, grid height) once;
    heights above the grid only where that replicate succeeded at the grid top, up to the
    ceiling, ending on a failure unless at the ceiling (``section["extension"]``); every
    start counted in exactly one outcome, the highest heights (paper definition)
    consistent with the rows, the success fractions pooled over the replicates."""
    grid = np.linspace(**{k: section["target_height"][k] for k in ("start", "stop", "num")})
    heights, top, ceiling = len(grid), grid.max(), section["extension"]["ceiling"]
    assert set(region.stiffness_level) == models
    assert sorted(region.replicate.unique()) == list(range(replicates))
    above = region.target_height > top + 1e-9
    assert len(region[~above]) == masses * heights * len(models) * replicates
    assert not region.duplicated(["ball_mass", "stiffness_level", "replicate", "target_height"]).any()
    assert (region.target_height <= ceiling + 1e-9).all()
    for _, rows in region.groupby(["ball_mass", "stiffness_level", "replicate"]):
        at_top = rows[np.isclose(rows.target_height, top)].success.any()
        extended = rows[rows.target_height > top + 1e-9].sort_values("target_height")
        assert at_top or extended.empty
        if len(extended):
            last = extended.iloc[-1]
            assert not last.success or last.target_height > ceiling - section["extension"]["step"] - 1e-9
    outcomes = region[[c for c in region.columns if c.startswith("n_")]].sum(axis=1)
    assert (region.starts == starts).all() and (outcomes == starts).all()
    assert (region.successes == region.n_success).all()
    assert len(highest) == masses * len(models) * 2 * replicates  # paper and robust
    for _, h in highest[highest.definition == "paper"].iterrows():
        rows = region[
            (region.ball_mass == h.ball_mass)
            & (region.stiffness_level == h.stiffness_level)
            & (region.replicate == h.replicate)
        ]
        ok = rows[rows.successes > 0]
        expected = ok.target_height.max() if len(ok) else np.nan
        assert (np.isnan(expected) and np.isnan(h.highest_height)) or h.highest_height == expected, h
        assert h.heights_succeeded == len(ok) and h.heights_tried == len(rows)
    on_grid = success[success.target_height <= top + 1e-9]
    assert len(on_grid) == masses * heights * len(models)
    assert (on_grid.starts == starts * replicates).all()
    assert (success.starts % starts == 0).all()  # above the grid: the replicates that went on
    assert (
        (success.success_fraction_low <= success.success_fraction)
        & (success.success_fraction <= success.success_fraction_high)
    ).all()


def check_stages(out: Path, cfg: dict) -> None:
    """Contents of the study stages: sizes from the config, finite values, residuals."""
    es = cfg["eigen_sweep"]
    sweep, _ = read_table(out / "eigen" / "sweep.parquet")
    assert len(sweep) == grid_size(es["ball_mass"]) * len(es["gains"]) * len(es["target_heights"]) * 2
    conv = sweep[sweep.converged]
    assert len(conv) > 0.9 * len(sweep)
    assert (conv.residual <= 1e-10).all()  # f(C) = C
    assert np.isfinite(conv.spectral_radius).all() and (conv.spectral_radius > 0).all()
    assert (sweep[~sweep.converged].reason != "").all()  # a failure carries its reason
    fp, _ = read_table(out / "phase_plane" / "fixed_points.parquet")
    assert len(fp) == 2 and (fp.residual <= 1e-10).all()

    pert = cfg["perturbation"]
    cases, _ = read_table(out / "perturbation" / "limit_cases.parquet")
    replicates = cfg["uncertainty"]["replicates"]
    assert len(cases) == len(pert["gains"]) * len(pert["target_heights"]) * grid_size(pert["ball_mass"]) * replicates

    sr = cfg["stability_region"]
    region, _ = read_table(out / "stability" / "region.parquet")
    highest, _ = read_table(out / "stability" / "highest.parquet")
    success, _ = read_table(out / "stability" / "success_fraction.parquet")
    check_region(
        region,
        highest,
        success,
        grid_size(sr["ball_mass"]),
        sr,
        cfg["starts"]["count"],
        set(region.stiffness_level),
        replicates,
    )
    assert {"low", "high"} <= set(region.stiffness_level)

    trials, _ = read_table(out / "sensitivity" / "trials.parquet")
    studies = cfg["sensitivity"]["studies"]
    assert len(trials) == cfg["sensitivity"]["trials"] * studies
    assert sorted(set(trials.study)) == list(range(studies)) and studies >= cfg["claims"]["c4_min_studies"]
    done = trials[trials.state == "COMPLETE"]
    assert len(done) > 0 and np.isfinite(done.spectral_radius).all()
    assert (trials[trials.state != "COMPLETE"].failure_reason.astype(str) != "").all()
    ratio, _ = read_table(out / "sensitivity" / "importance_ratio.parquet")
    assert set(ratio.evaluator) == {"fanova", "ped_anova"}

    ms = cfg["matsuoka"]
    region, _ = read_table(out / "matsuoka" / "stability_region.parquet")
    highest, _ = read_table(out / "matsuoka" / "highest.parquet")
    success, _ = read_table(out / "matsuoka" / "success_fraction.parquet")
    check_region(
        region,
        highest,
        success,
        grid_size(ms["stability_region"]["ball_mass"]),
        ms["stability_region"],
        ms["start"]["count"],
        {"low", "high"},
        replicates,
    )
    # the smoke config's calibration heights are not the default's: stale, so it searched too
    check, _ = read_table(out / "matsuoka" / "calibration_check.parquet")
    assert not check.physics_current.any()
    report, _ = read_table(out / "matsuoka" / "calibration_report.parquet")
    for table in (check, report):
        assert list(table.target_height) == ms["calibration"]["target_heights"]
        assert table.filter(like="success_rate").apply(lambda c: c.between(0, 1)).all().all()
    # both start from the same prototype on the same starts
    np.testing.assert_array_equal(check.success_rate_prototype, report.success_rate_before)
    floquet, _ = read_table(out / "matsuoka" / "floquet.parquet")
    heights = {cfg["control"]["target_height"], *ms["floquet"]["target_heights"]}
    assert len(floquet) == 2 * len(heights)
    found = floquet[floquet.found]
    assert (found.residual <= ms["floquet"]["newton_tol"]).all()
    assert (floquet[~floquet.found].reason != "").all()
    at_default = floquet[floquet.default_target]
    assert at_default.found.all() and at_default.stable.all()  # the calibrated orbit
    against, _ = read_table(out / "matsuoka" / "floquet_vs_monte_carlo.parquet")
    assert len(against) == len(floquet)
    bounces, _ = read_table(out / "matsuoka" / "bounces.parquet")
    assert set(bounces.arm_stiffness) == {cfg["study"]["stiffness_low"], cfg["study"]["stiffness_high"]}
    counts = read_mcap_summary(out / "matsuoka" / "trajectories.mcap")["message_counts"]
    kinds = {topic.rsplit("/", 1)[1] for topic in counts}
    assert kinds == {"ball", "racket", "events", "cpg", "scene"}, counts  # scene: foxglove.SceneUpdate (3D)
    for topic, n in counts.items():  # one CPG sample beside every ball sample; a 3D scene for every run
        if topic.endswith("/cpg"):
            assert n == counts[topic.replace("/cpg", "/ball")] > 0
        if topic.endswith("/ball"):
            assert counts[topic.replace("/ball", "/scene")] > 0

    claims, _ = read_table(out / "claims" / "claims.parquet")
    assert list(claims.claim) == [f"C{i}" for i in range(1, 10)]
    assert set(claims.verdict) <= {"reproduced", "partly", "not_reproduced", "inconclusive", "not_testable"}
    # every verdict other than reproduced says why (at the smoke run's size too)
    assert (claims[claims.verdict != "reproduced"].reason.str.len() > 20).all()


def check_provenance(prov: dict, cfg: dict, where: str) -> None:
    assert set(prov) >= PROVENANCE_KEYS, f"{where}: missing {PROVENANCE_KEYS - set(prov)}"
    # The hash is of the config stored beside it, and that is the run's resolved config.
    assert config_hash(prov["bbstudy.config"]) == prov["bbstudy.config_hash"], where
    assert prov["bbstudy.config"] == cfg, where
    assert prov["bbstudy.config_hash"] == config_hash(cfg), where
    assert prov["bbstudy.seed"] == "none" or prov["bbstudy.seed"].isdigit(), where
    assert {"python", *VERSIONED_PACKAGES} <= set(prov["bbstudy.versions"]), where


def check_outputs(workdir: Path, run: str = "smoke") -> list[dict]:
    """Every output of the DAG exists and is up to date; every Parquet and MCAP file is
    complete and carries the run's provenance; every stage's tables hold what the config
    asks for (sizes, finite values, residuals, verdicts) and the report what it should."""
    cfg = smoke_config(workdir, run)
    out = workdir / "results" / run
    # the nearest model's sets, judged as generated readings nearest_<target>
    generated = json.loads((out / "nearest" / "readings.json").read_text())
    assert generated, "the smoke run's nearest search reproduces C7's band: its set is a reading"
    with_generated = {**cfg, "readings": {**cfg["readings"], **generated}}
    rows = summary(workdir, "--config", f"run={run}")
    files = {r["output_file"] for r in rows}
    for rel in CORE_PRODUCTS:
        assert f"results/{run}/{rel}" in files, rel
    for r in rows:
        # a reading's tables are a folder (rule reading_tables), every other output a file
        kind = Path.is_dir if r["output_file"].endswith("/tables") else Path.is_file
        assert kind(workdir / r["output_file"]), r["output_file"]
        assert (r["status"], r["plan"]) == ("ok", "no update"), r
    files_in_folders = {
        str(f.relative_to(workdir))
        for r in rows
        if r["output_file"].endswith("/tables")
        for f in (workdir / r["output_file"]).rglob("*")
    }
    for name in sorted(files | files_in_folders):
        path = workdir / name
        # a reading's tables and claims carry the config under that reading
        reading = re.match(rf"results/{run}/readings/([a-z0-9_]+)/", name)
        expected = cfg
        if reading:  # a generated reading's overrides are the nearest model's, not the config's
            base = cfg if reading.group(1) in cfg["readings"] else with_generated
            expected = resolved(apply_reading(base, reading.group(1)), None)
        if reading and name.endswith("/highest.parquet"):
            # a reading's regions stop at the grid's top, and its Matsuoka loop runs on the
            # values it calibrated for its physics where it had to search them
            values = workdir / f"results/{run}/readings/{reading.group(1)}/tables/matsuoka/calibrated_values.yaml"
            if "/matsuoka/" in name and values.is_file():
                expected = merge_config(expected, yaml.safe_load(values.read_text()))
            expected = within_grid(expected)
        if path.suffix == ".parquet":
            _, prov = read_table(path)
            check_provenance(prov, expected, name)
        elif path.suffix == ".mcap":
            check_provenance(read_mcap_summary(path)["provenance"], expected, name)
    check_fig3(out, cfg)
    check_stages(out, cfg)
    check_readings(out, cfg)
    check_report(out, cfg, files)
    return rows


def check_readings(out: Path, cfg: dict) -> None:
    """The readings study (issue 16): every included reading computed exactly the claim
    tables whose config it changes and reused the others; the default reading's verdicts
    are the main claims' own; the matrix holds every (reading, claim) once."""
    names = included_readings(cfg)
    assert len(names) >= 4
    main_claims = read_table(out / "claims" / "claims.parquet")[0]
    for name in names:
        reading_cfg = resolved(apply_reading(cfg, name), None)
        folder = out / "readings" / name / "tables"
        info = json.loads((folder / "recomputed.json").read_text())
        assert info["recomputed"] == list(recomputed_tables(cfg, reading_cfg)), name
        for table in READING_TABLES:
            assert (folder / OUTPUTS[table]).is_file() == (table in info["recomputed"]), (name, table)
        claims = read_table(out / "readings" / name / "claims.parquet")[0]
        assert list(claims.claim) == list(main_claims.claim)
        if not info["recomputed"]:
            # the main run's tables, the main run's rules: the main run's verdicts
            same = ["claim", "verdict", "value", "interval_low", "interval_high", "reason"]
            pd.testing.assert_frame_equal(claims[same], main_claims[same])
    # the nearest model's sets, judged after the configured readings under their own names
    generated = json.loads((out / "nearest" / "readings.json").read_text())
    with_generated = {**cfg, "readings": {**cfg["readings"], **generated}}
    for name in generated:
        info = json.loads((out / "readings" / name / "tables" / RECOMPUTED_FILE).read_text())
        assert info["overrides"] == reading_overrides(with_generated, name), name
    judged = [*names, *generated]
    matrix = read_table(out / "readings" / "matrix.parquet")[0]
    assert list(dict.fromkeys(matrix.reading)) == judged
    assert len(matrix) == len(judged) * len(main_claims)
    assert set(matrix.verdict) <= set(VERDICTS)
    findings = (out / "readings" / "findings.md").read_text()
    assert f"under {len(judged)} readings" in findings
    nearest = (out / "nearest" / "findings.md").read_text()
    for name in generated:
        assert f"as the reading `{name}`" in nearest, name
    assert (out / "figures" / "readings_matrix.png").stat().st_size > 0
    assert "## Readings of the paper\n\n" + findings.strip() in (out / "report.md").read_text()


def check_report(out: Path, cfg: dict, files: set[str]) -> None:
    text = (out / "report.md").read_text()
    run = cfg["run"]
    assert text.startswith(f"# bbstudy report: run `{run}`\n")
    assert f"Config hash: `{config_hash(cfg)}`" in text
    assert "(differs)" not in text  # every table is from the run's config
    pngs = sorted(f for f in files if f.startswith(f"results/{run}/figures/") and f.endswith(".png"))
    assert pngs, "no figures"
    for png in pngs:
        rel = png.removeprefix(f"results/{run}/")
        # a caption heading, then the image
        assert re.search(rf"^### \S.*\n\n!\[[^\]]+\]\({re.escape(rel)}\)$", text, re.MULTILINE), rel
        assert f"[`{rel[:-4]}.pdf`]({rel[:-4]}.pdf)" in text
    assert text.count("\n### ") == len(pngs)
    # every table it lists exists and was made by a known stage
    listed = re.findall(r"^\| \[`([^`]+\.parquet)`\]\(\1\) \| (\w+) \| (\d+) \|", text, re.MULTILINE)
    assert listed
    for rel, stage, nrows in listed:
        df, prov = read_table(out / rel)
        assert prov["bbstudy.stage"] == stage
        assert len(df) == int(nrows)


@pytest.fixture(scope="module")
def smoke_run(smoke_session):
    """The session's completed smoke run (tests/conftest.py): folder, Snakemake's output
    and wall time, for the tests that only read or plan."""
    workdir, done, seconds = smoke_session
    print(f"smoke DAG: {seconds:.1f} s wall time")  # noqa: T201  # the DAG's wall time in the test output (-s)
    return workdir, done, seconds


# --------------------------------------------------------------------------- tests


@pytest.mark.dag
def test_every_physical_column_of_the_smoke_run_has_a_unit(smoke_run):
    """Every table the smoke DAG writes has a unit on each physical column: the registry
    (bbstudy.io.units) knows every column the stages write, and the field metadata holds it."""
    workdir, _, _ = smoke_run
    tables = sorted((workdir / "results" / "smoke").glob("**/*.parquet"))
    assert tables
    for path in tables:
        schema = pq.read_schema(path)
        assert missing_units(schema) == [], f"{path}: add these columns to bbstudy.io.units"
        units = column_units(schema)
        missing = [f.name for f in schema if is_physical(f.name, f.type) and f.name not in units]
        assert missing == [], f"{path}: no unit in the field metadata of {missing}"


@pytest.mark.dag
def test_smoke_run_end_to_end(smoke_run):
    workdir, done, _ = smoke_run
    check_outputs(workdir)
    # No wall-time bound here: a timed test fails on a loaded machine without a defect
    # (it did, at 210 s beside other work). The smoke run's time is measured by hand and
    # reported in the README (`make smoke`); the fixture prints it (-s).
    # Snakemake's own progress is printed, job by job
    log = done.stdout + done.stderr
    steps = re.findall(r"^(\d+) of (\d+) steps \(\d+%\) done$", log, re.MULTILINE)
    assert steps and steps[-1][0] == steps[-1][1], log[-2000:]
    assert len(steps) == int(steps[-1][1])
    # the report lists every final figure and table (the inputs of `rule all`)
    final = re.search(r"^localrule all:\n    input: (.*)$", log, re.MULTILINE).group(1).split(", ")
    text = (workdir / "results" / "smoke" / "report.md").read_text()
    figures = re.findall(r"^!\[[^\]]+\]\(([^)]+)\)$", text, re.MULTILINE)
    tables = re.findall(r"^\| \[`([^`]+\.parquet)`\]", text, re.MULTILINE)
    assert sorted(f"results/smoke/{f}" for f in figures) == sorted(f for f in final if f.endswith(".png"))
    assert sorted(f"results/smoke/{t}" for t in tables) == sorted(f for f in final if f.endswith(".parquet"))
    assert {f[: -len(".png")] for f in final if f.endswith(".png")} == {
        f[: -len(".pdf")] for f in final if f.endswith(".pdf")
    }
    # atomic writes leave no temporaries behind
    assert not list((workdir / "results").rglob(".*tmp-*"))
    # and a second invocation has nothing to do
    again = snakemake(workdir, *SMOKE, *LOCAL, "-n")
    assert planned_rules(again.stdout + again.stderr) == set()


@pytest.mark.dag
def test_the_smoke_run_compiled_the_kernels_once(smoke_run):
    """Every job of a stage that runs the compiled kernels (bbstudy.stages.COMPILED) warmed
    numba's cache up before its stage, each kernel group it runs under that group's lock
    in the run's numba cache, and no other job did. The session's run started on an empty
    cache: of each group one job compiled the kernels, every other loaded them, those
    that started beside it after waiting; the DOP853 kernels, which the exact engine's
    DAG never runs, were never compiled."""
    workdir, _, _ = smoke_run
    logs = workdir / "results" / "smoke" / "logs"
    warm_ups = numba_warm_ups(logs)
    assert {log for log, _ in warm_ups} == {
        log.name for log in logs.glob("*.log") if job_stage(log, STAGES) in COMPILED
    }
    assert len(warm_ups) >= len(COMPILED)  # the shards and readings are several jobs
    groups = {group for _, group in warm_ups}
    assert groups == {"map", "exact"}
    for group in groups:
        kinds = sorted(kind for (_, g), (kind, _) in warm_ups.items() if g == group)
        assert kinds == ["compiled"] + ["loaded"] * (len(kinds) - 1), group
        (lock,) = {lock for (_, g), (_, lock) in warm_ups.items() if g == group}
        assert Path(lock).is_relative_to(workdir / "results" / "cache" / "numba")
        assert Path(lock).name == f".warmup-{group}.lock"


@pytest.mark.dag
def test_deleting_the_cache_reruns_only_what_else_was_deleted(smoke_run, tmp_path):
    """In a copy of the session's complete smoke run, with the numba cache (results/cache)
    deleted: deleting Fig. 7 too plans and runs Fig. 7's stage and the report that shows
    it, nothing else, and then there is nothing to do; deleting the Floquet stage's table
    plans that numba stage and the light jobs downstream of it, no other numba stage.
    (When a stamp of the warm-up stood for the cache, the second reran every numba stage.)"""
    workdir = tmp_path / "copy"
    shutil.copytree(smoke_run[0], workdir, symlinks=True)  # mtimes kept: the run is up to date
    shutil.rmtree(workdir / "results" / "cache")
    figure = workdir / "results" / "smoke" / "figures" / "fig7.png"
    figure.unlink()
    plan = snakemake(workdir, *SMOKE, *LOCAL, "-n")
    assert planned_rules(plan.stdout + plan.stderr) == {"fig7_figure", "report", "all"}
    done = snakemake(workdir, *SMOKE, *LOCAL)
    assert finished_rules(done.stdout + done.stderr) == ["fig7_figure", "report", "all"]
    assert figure.is_file()
    again = snakemake(workdir, *SMOKE, *LOCAL, "-n")
    assert planned_rules(again.stdout + again.stderr) == set()
    # a dry run only: the real one would compile the kernels again in that stage's job
    (workdir / "results" / "smoke" / OUTPUTS["matsuoka_floquet"]).unlink()
    floquet = snakemake(workdir, *SMOKE, *LOCAL, "-n")
    plan = planned_rules(floquet.stdout + floquet.stderr)
    assert plan & COMPILED == {"matsuoka_floquet"}
    assert "floquet_figure" in plan and plan - {"matsuoka_floquet", "all"} <= LIGHT, plan


@pytest.mark.dag
def test_html_report(smoke_run, tmp_path):
    """`snakemake --report` (as `make paper` runs it) after a completed run; the file
    outside the shared run's results, which are read, never written."""
    workdir, _, _ = smoke_run
    snakemake(workdir, *SMOKE, "--report", str(tmp_path / "report.html"))
    html = (tmp_path / "report.html").read_text(errors="replace")
    assert "bbstudy" in html and "report.md" in html


@pytest.mark.dag
@pytest.mark.parametrize("change", sorted(WHAT_IF))
def test_what_if_plans_exactly_the_dependent_stages(smoke_run, change):
    workdir, _, _ = smoke_run
    done = snakemake(workdir, *SMOKE, *LOCAL, "-n", "--config", change)
    planned = planned_rules(done.stdout + done.stderr)
    assert planned == WHAT_IF[change]
    assert not planned & NOT_PLANNED


@pytest.mark.dag
def test_what_if_table_knows_every_rule(smoke_run):
    """A new stage must be added to the expected sets of WHAT_IF."""
    workdir, _, _ = smoke_run
    rules = set(snakemake(workdir, *SMOKE, "--list-rules").stdout.split())
    known = set().union(*WHAT_IF.values()) | NOT_PLANNED
    assert rules == known, f"unknown: {sorted(rules - known)}, gone: {sorted(known - rules)}"


@pytest.mark.dag
def test_run_name_selects_the_output_folder(smoke_run, fresh_copy):
    """`--config run=NAME`: every output of the run goes under results/NAME (only the
    config-free symbolic Jacobian and the compiled kernels are shared), and another
    run's results are left as they were."""
    workdir, _, _ = smoke_run
    before = tree_state(workdir / "results" / "smoke")
    plan = snakemake(workdir, *SMOKE, *LOCAL, "-n", "--config", "run=other")
    log = plan.stdout + plan.stderr
    outputs = {f for line in re.findall(r"^    output: (.*)$", log, re.MULTILINE) for f in line.split(", ")}
    assert outputs and planned_rules(log) == set().union(*WHAT_IF.values())
    assert all(f.startswith("results/other/") for f in outputs), sorted(outputs)
    assert tree_state(workdir / "results" / "smoke") == before
    # the fig3 stage for real (the whole DAG is test_smoke_run_end_to_end's), in a copy:
    # the session's smoke run is read, never written
    copy = fresh_copy("run_name")
    tracked = {p.name for p in (copy / "results").iterdir()}  # results/README.md
    targets = [f"results/other/{rel}" for rel in CORE_PRODUCTS if not rel.endswith(".md")]
    snakemake(copy, *targets, *SMOKE, *LOCAL, "--config", "run=other")
    assert {p.name for p in (copy / "results").iterdir()} - tracked <= {"other", "symbolic", "cache"}
    cfg = smoke_config(copy, run="other")
    check_fig3(copy / "results" / "other", cfg)
    _, prov = read_table(copy / "results" / "other" / "fig3" / "bounces.parquet")
    check_provenance(prov, cfg, "results/other/fig3/bounces.parquet")


@pytest.mark.dag
def test_a_reading_of_the_matsuoka_loop_runs_its_own_jobs(smoke_run, tmp_path):
    """Issue 16: a reading that recomputes the Matsuoka loop (``matsuoka_per_stiffness``:
    the per-stiffness calibration), added to the smoke run's list (`make smoke SET=...`),
    runs its two jobs and the matrix's, nothing of the main run nor of the other
    readings. Its tables are Fig. 7's highest heights alone (the first-success search):
    K_low's rows are those of the main run's merge stage, the reading changing only
    K_high's calibration, and K_high's are not. Its claims judge that table.

    It runs in a copy of the session's smoke run (results, Snakemake's records, the
    numba cache) on the session's package, so the reading's job loads the kernels the
    session's run compiled (numba keys its cache on the source file's path)."""
    session, _, _ = smoke_run
    workdir = copy_repo_on_session_package(tmp_path / "copy")
    (workdir / ".venv").symlink_to(ROOT / ".venv")  # the tests' environment, not a new one
    for folder in ("results", ".snakemake"):
        shutil.copytree(session / folder, workdir / folder, symlinks=True, dirs_exist_ok=True)
    out = workdir / "results" / "smoke"
    names = [*included_readings(smoke_config(session)), "matsuoka_per_stiffness"]
    others = {name: tree_state(out / "readings" / name) for name in names[:-1]}
    main_tables = tree_state(out / "matsuoka")
    include = "'readings_stage={include: [" + ", ".join(names) + "]}'"
    done = watched.run(
        ["make", "-o", ".venv/.installed", "smoke", f"SET={include}"],
        watch=watched.watched_folders(workdir),
        cwd=workdir,
        capture_output=True,
        text=True,
        env=session_env(session),
        check=False,
    )
    log = done.stdout + done.stderr
    assert done.returncode == 0, log[-6000:]
    ran = finished_rules(log)
    reading = ["reading_tables", "reading_claims", "readings_matrix", "readings_matrix_figure", "report", "all"]
    # and the nearest model's findings, which say what the new matrix says of its sets
    assert sorted(ran) == sorted([*reading, "nearest_findings"]), log[-6000:]
    warmed = [
        kind
        for (log, _), (kind, _) in numba_warm_ups(out / "logs").items()
        if log == "reading_tables_matsuoka_per_stiffness.log"
    ]
    assert warmed and set(warmed) == {"loaded"}
    assert {name: tree_state(out / "readings" / name) for name in names[:-1]} == others
    assert tree_state(out / "matsuoka") == main_tables

    cfg = validate_config(merge_config(smoke_config(workdir), {"readings_stage": {"include": names}}))
    check_readings(out, cfg)
    folder = out / "readings" / "matsuoka_per_stiffness"
    assert json.loads((folder / "tables" / "recomputed.json").read_text())["recomputed"] == ["matsuoka_highest"]
    written = sorted(p.relative_to(folder / "tables").as_posix() for p in (folder / "tables").rglob("*.parquet"))
    # the smoke config's calibration is not its physics': the reading searched its own
    assert written == sorted([OUTPUTS["matsuoka_highest"], OUTPUTS["matsuoka_calibration_report"]])
    table, meta = read_table(folder / "tables" / OUTPUTS["matsuoka_highest"])
    assert "first_success" in json.dumps(meta)
    main = read_table(out / OUTPUTS["matsuoka_highest"])[0]
    assert len(table) == len(main)

    # its own calibration (both levels) and no extension: not the main run's table
    high = table.stiffness_level == "high"
    assert not table[high].reset_index(drop=True).equals(main[main.stiffness_level == "high"].reset_index(drop=True))
    claims = read_table(folder / "claims.parquet")[0]
    assert (claims.recomputed == "matsuoka_highest").all()


@pytest.mark.dag
def test_cluster_generic_executor(smoke_run, fresh_copy):
    """The fig3 stage through --executor cluster-generic with the local submit script."""
    workdir = fresh_copy("cluster")
    targets = [f"results/smoke/{rel}" for rel in CORE_PRODUCTS if not rel.endswith(".md")]
    done = snakemake(workdir, *SMOKE, "--profile", "workflow/profiles/cluster-generic", *targets)
    log = done.stdout + done.stderr
    ids = re.findall(r"Submitted job \d+ with external jobid '([^']+)'", log)
    assert len(ids) == 2, log[-3000:]  # fig3_data and fig3_figure
    jobs = workdir / ".snakemake" / "local-jobs"
    for job in ids:
        assert (jobs / job / "exitcode").read_text().strip() == "0"
        status = subprocess.run(
            [str(workdir / "workflow/profiles/cluster-generic/status.sh"), job],
            cwd=workdir,
            capture_output=True,
            text=True,
            check=True,
        )
        assert status.stdout == "success\n"
    cfg = smoke_config(workdir)
    check_fig3(workdir / "results" / "smoke", cfg)
    _, prov = read_table(workdir / "results" / "smoke" / "fig3" / "bounces.parquet")
    check_provenance(prov, cfg, "bounces.parquet")
    # the same bytes as the local run
    reference = file_digests(smoke_run[0] / "results" / "smoke" / "fig3")
    assert file_digests(workdir / "results" / "smoke" / "fig3") == reference


def test_cluster_generic_scripts_failed_and_cancelled_jobs(tmp_path):
    """status.sh says running while a job runs and failed when it exits non-zero or is
    cancelled (cancel.sh)."""
    scripts = ROOT / "workflow" / "profiles" / "cluster-generic"
    env = {**_env(), "BBSTUDY_JOBS_DIR": str(tmp_path / "jobs")}
    gate = tmp_path / "gate"

    def call(script, *args):
        done = watched.run([str(scripts / script), *args], env=env, capture_output=True, text=True, check=True)
        return done.stdout.strip()

    def wait_while_running(job):  # its exit code is written as it ends: a hang if it never is
        watched.wait_for(lambda: call("status.sh", job) != "running", watch=[], what=f"job {job} to end", idle=120)
        return call("status.sh", job)

    failing, endless = tmp_path / "failing.sh", tmp_path / "endless.sh"
    failing.write_text(f"while [ ! -e {gate} ]; do sleep 0.05; done\nexit 3\n")
    endless.write_text("sleep 600\n")
    try:
        job = call("submit.sh", str(failing))
        assert call("status.sh", job) == "running"
        gate.touch()
        assert wait_while_running(job) == "failed"
        assert (tmp_path / "jobs" / job / "exitcode").read_text().strip() == "3"

        job = call("submit.sh", str(endless))
        assert call("status.sh", job) == "running"
        call("cancel.sh", job)
        assert wait_while_running(job) == "failed"
        assert not (tmp_path / "jobs" / job / "exitcode").exists()
    finally:
        gate.touch()
        for pid_file in (tmp_path / "jobs").glob("*/pid"):  # our own jobs, if still running
            if call("status.sh", pid_file.parent.name) == "running":
                os.killpg(int(pid_file.read_text()), signal.SIGKILL)
    assert call("status.sh", "job.nosuchjob") == "failed"


@pytest.mark.dag
def test_slurm_profile_dry_run(fresh_copy):
    """The SLURM profile plans the whole DAG with its resources (no sbatch needed for -n:
    the dry run does not call the scheduler)."""
    workdir = fresh_copy("slurm")
    done = snakemake(workdir, *SMOKE, "-n", "--profile", "workflow/profiles/slurm")
    log = done.stdout + done.stderr
    rules = set(snakemake(workdir, *SMOKE, "--list-rules").stdout.split())
    assert planned_rules(log) == rules
    assert "slurm_partition=standard" in log
    # per-rule resources of the profile reach the jobs (values differing from the defaults)
    profile = yaml.safe_load((workdir / "workflow" / "profiles" / "slurm" / "config.yaml").read_text())
    want = profile["set-resources"]["matsuoka_calibration"]
    assert (want["mem_mb"], want["runtime"]) != (
        profile["default-resources"]["mem_mb"],
        profile["default-resources"]["runtime"],
    )
    block = re.search(r"^rule matsuoka_calibration:\n(?:    .*\n)*", log, re.MULTILINE)
    assert block, log[-3000:]
    assert f"mem_mb={want['mem_mb']}," in block.group(0) and f"runtime={want['runtime']}" in block.group(0)


@pytest.mark.dag
def test_the_rebuild_searches_for_calibrated_values_only_for_new_physics(fresh_copy):
    """The default config's Matsuoka values were calibrated for its physics: `make paper`
    checks them (matsuoka_calibration_check) and runs no search; a config with other
    physics (the README's contact-time what-if) plans the search too. The smoke config
    (other calibration heights) is such a config: every smoke run searches."""
    workdir = fresh_copy("calibration")

    def plan(*args):
        done = snakemake(workdir, "-n", *LOCAL, *args)
        return planned_rules(done.stdout + done.stderr)

    default = plan()
    assert "matsuoka_calibration_check" in default and "matsuoka_calibration" not in default
    assert {"matsuoka_calibration_check", "matsuoka_calibration"} <= plan("--config", "impact={contact_time: 0.02}")
    # `make calibrate`'s target: the search alone
    assert plan("matsuoka_calibration") == {"matsuoka_calibration"}


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.dag
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_interrupted_run_resumes(smoke_run, fresh_copy, sig):
    """Kill the smoke DAG while fig3_data runs: no half-written target, and a rerun
    with --rerun-incomplete completes it, with the bytes of an uninterrupted run.

    SIGTERM to the process group (a scheduler's or a shell's kill): Snakemake stops its
    jobs and releases its lock. SIGKILL (power loss): nothing can clean up, so the lock
    stays and must be released with --unlock, as Snakemake's own message says. Only the
    fig3 stage's targets are built (time: a killed whole DAG is
    tests/faults/test_killed_runs.py's); the mechanics (incomplete markers, atomic
    outputs, the lock) are those of any job."""
    workdir = fresh_copy("interrupted")
    out = workdir / "results" / "smoke"
    targets = [f"results/smoke/{rel}" for rel in CORE_PRODUCTS if not rel.endswith(".md")]
    proc = subprocess.Popen(
        [SNAKEMAKE, *SMOKE, *LOCAL, *targets],
        cwd=workdir,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=_env(workdir),
        start_new_session=True,
    )
    try:
        # wait until fig3_data computes (its script has opened its log), then kill
        progress = watched.watched_folders(workdir)
        watched.wait_until((out / "logs" / "fig3_data.log").exists, proc, watch=progress, what="fig3_data")
        os.killpg(proc.pid, sig)
        watched.wait(proc, watch=progress, what="the killed Snakemake run")
        # jobs of the run still writing? (a hang: nothing changes, and they do not end)
        watched.wait_for(lambda: not _group_alive(proc.pid), watch=progress, what="the killed run's jobs to end")
    finally:
        if _group_alive(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()

    # fig3_data writes its MCAP log last: killed mid-stage
    assert not (out / "fig3" / "trajectories.mcap").exists(), "fig3_data was not interrupted"
    written = [p for p in out.rglob("*.parquet") if not p.name.startswith(".")]
    for path in written:  # hidden ".<name>.tmp-<pid>" files are atomic writers' temporaries
        read_table(path)  # complete: a truncated Parquet file fails here

    if sig == signal.SIGKILL:
        assert (workdir / ".snakemake" / "locks").is_dir() and any((workdir / ".snakemake" / "locks").iterdir())
        assert snakemake(workdir, *SMOKE, *LOCAL, check=False).returncode != 0  # locked
        snakemake(workdir, *SMOKE, "--unlock")
    done = snakemake(workdir, *SMOKE, *LOCAL, "--rerun-incomplete", *targets)
    assert "fig3_data" in planned_rules(done.stdout + done.stderr)
    assert not list(out.rglob(".*tmp-*"))  # the next writers removed stale temporaries
    cfg = smoke_config(workdir)
    check_fig3(out, cfg)
    for rel in targets:
        assert (workdir / rel).is_file(), rel
    _, prov = read_table(out / "fig3" / "bounces.parquet")
    check_provenance(prov, cfg, "bounces.parquet")
    # the resumed run has the bytes of the uninterrupted one
    assert file_digests(out / "fig3") == file_digests(smoke_run[0] / "results" / "smoke" / "fig3")
    again = snakemake(workdir, *SMOKE, *LOCAL, "-n", *targets)
    assert planned_rules(again.stdout + again.stderr) == set()


# ------------------------------------------------------------------- lint, format

WORKFLOW_FILES = [
    "Snakefile",
    *sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "workflow" / "rules").glob("*.smk")),
]


@pytest.fixture(scope="module")
def lint_output(snapshot, tmp_path_factory):
    workdir = copy_files(*snapshot, tmp_path_factory.mktemp("lint"))
    done = snakemake(workdir, *SMOKE, "--lint", check=False)
    return workdir, done


def _lints_by_file(workdir: Path, text: str) -> dict[str, list[str]]:
    found: dict[str, list[str]] = {}
    for match in re.finditer(r"^Lints for (?:rule (\S+) \(line \d+, (.+?)\)|snakefile (.+?)):$", text, re.MULTILINE):
        path = Path(match.group(2) or match.group(3))
        rel = path.relative_to(workdir).as_posix() if path.is_absolute() else path.as_posix()
        found.setdefault(rel, []).append(match.group(0))
    return found


@pytest.mark.dag
@pytest.mark.parametrize("name", WORKFLOW_FILES)
def test_lint(lint_output, name):
    """`snakemake --lint` has nothing to say about this file."""
    workdir, done = lint_output
    text = done.stdout + done.stderr
    assert "Lints for" in text or done.returncode == 0, text[-3000:]
    lints = _lints_by_file(workdir, text)
    assert name not in lints, "\n".join(lints[name]) + "\n\n" + text[-3000:]


@pytest.mark.dag
def test_lint_exit_code(lint_output):
    _workdir, done = lint_output
    text = done.stdout + done.stderr
    assert done.returncode == 0, text[-5000:]
    assert "Lints for" not in text


@pytest.mark.parametrize("name", WORKFLOW_FILES)
def test_snakefmt(name):
    done = subprocess.run([SNAKEFMT, "--check", name], cwd=ROOT, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
