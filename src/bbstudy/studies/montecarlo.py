"""Perturbations, success, and Monte Carlo stability regions (paper IV.A.2, IV.B; MODEL.md 7).

Design notes: ``docs/design.md``, section ``bbstudy.studies.montecarlo``.
"""

from __future__ import annotations

import logging
from dataclasses import replace
from functools import partial

import numpy as np
import pandas as pd

from bbstudy.analysis.eigen import analyse
from bbstudy.analysis.fixed_point import solve_along
from bbstudy.analysis.success import OUTCOMES, judge
from bbstudy.engines.fast import simulate_map_compiled
from bbstudy.engines.map import start_state
from bbstudy.model.matsuoka import matsuoka_impact, matsuoka_parameters
from bbstudy.model.parameters import (
    control_parameters,
    impact_parameters,
)
from bbstudy.model.restitution import simulate_closed_loop
from bbstudy.studies.calibration import batch_runs
from bbstudy.studies.grids import (
    linear_grid,
    nominal_velocity,
    random_phases,
    random_releases,
    stiffness_levels,
)
from bbstudy.studies.region_summaries import highest_heights, replicates

log = logging.getLogger(__name__)


def _replicate_phases(cfg, ball_mass, reps=None):
    """Start phases of every replicate (or of those in ``reps``), one batch:
    ``(phi, replicate)``, each (len(reps) * N,)."""
    reps = range(replicates(cfg)) if reps is None else reps
    phi = np.concatenate([random_phases(cfg, ball_mass, r) for r in reps])
    return phi, np.repeat(np.asarray(reps, np.int64), cfg["starts"]["count"])


def _starts_for_mass(cfg, ball_mass, heights, reps=None):
    """Every replicate's starts (or those of ``reps``) at every height: heights ``hh``,
    phases ``pp``, replicates ``rr``."""
    phi, rep = _replicate_phases(cfg, ball_mass, reps)
    H = heights.size
    return np.repeat(heights, phi.size), np.tile(phi, H), np.tile(rep, H)


def _map_runs(cfg, ball_mass, hh, pp, arm_stiffness):
    """The runs from the starts of target heights ``hh`` and phases ``pp`` of one ball mass
    and stiffness, as one batch, on the compiled map
    (:func:`bbstudy.engines.fast.simulate_map_compiled`: the numpy map's results, ~4x
    faster)."""
    A0 = np.full(hh.shape, cfg["starts"]["amplitude"])
    v0 = nominal_velocity(cfg, hh, A0, pp)
    A, xb, vb, xr = start_state(A0, pp, v0, cfg["ball"]["radius"])
    c = control_parameters(cfg, target_height=hh)
    p = impact_parameters(cfg, arm_stiffness=arm_stiffness, ball_mass=ball_mass)
    return simulate_map_compiled(A, xb, vb, xr, cfg["success"]["bounces"], p, c)


def first_successes(heights, reps, count, run_start):
    """The runs of a first-success search: each cell (height, replicate) runs its starts
    in their order until one succeeds; start ``j`` of every cell still without a success
    runs in one batch, ``run_start(j, height_index, replicate_index)`` -> outcomes.

    A run's outcome does not depend on the batch it runs in, so every run made has the
    full sweep's outcome and every cell the full sweep's ``success`` (some start
    succeeds): :func:`highest_heights` gives the full sweep's table, for fewer runs. The
    counts are those of the runs made (``starts`` below the start count where one
    succeeded), no success fractions. Returns ``(target_height, replicate, outcome)``.
    """
    pending = np.ones((heights.size, reps.size), bool)
    made = []
    for j in range(count):
        cells = np.argwhere(pending)  # height-major
        if not cells.size:
            break
        outcome = np.asarray(run_start(j, cells[:, 0], cells[:, 1]))
        pending[tuple(cells[outcome == "success"].T)] = False
        made.append((heights[cells[:, 0]], reps[cells[:, 1]], outcome))
    return tuple(np.concatenate(column) for column in zip(*made, strict=True))


def stability_region(cfg, ball_masses, include_baseline=True, progress=None, first_success=False):
    """Monte Carlo stability region for some ball masses (one shard).

    Every replicate ``r`` of ``uncertainty.replicates`` draws its own N starts per ball
    mass (:func:`bbstudy.studies.grids.random_phases`, seed
    :func:`bbstudy.studies.grids.replicate_seed`: replicate 0 has the seed of the
    one-replicate pipeline); all replicates run in one batch. Where a region still
    succeeds at the top of ``stability_region.target_height``, the heights go on above it
    (``stability_region.extension``, :func:`region_tables`).

    Parameters
    ----------
    cfg : dict
    ball_masses : sequence of float
        The shard's masses [kg]; any split of the grid gives the same rows.
    include_baseline : bool
        Also run the instantaneous-restitution baseline (stiffness level ``restitution``).
    progress : callable, optional
        ``progress(done, total)`` before the first mass and after each stiffness level
        of each mass (:func:`region_tables`).
    first_success : bool
        Run each cell's starts only until one succeeds (:func:`first_successes`): the same
        ``highest`` table, the counts of the runs made.

    Returns
    -------
    region : DataFrame
        Per (ball_mass, stiffness_level, replicate, target_height): ``starts``,
        ``successes``, a count per outcome ``n_<outcome>``, and ``success`` (at least one
        start of the replicate succeeded).
    highest : DataFrame
        :func:`highest_heights` of ``region``.
    """
    section = cfg["stability_region"]
    succ = cfg["success"]
    levels = list(stiffness_levels(cfg).items()) + ([("restitution", np.nan)] if include_baseline else [])

    def simulate(m, level, k, heights, reps=None):
        if first_success:
            reps = np.asarray(range(replicates(cfg)) if reps is None else reps, np.int64)
            phases = np.array([random_phases(cfg, m, r) for r in reps])  # (replicate, start)

            def run_start(j, h, r):
                return outcomes(m, level, k, heights[h], phases[r, j])

            return first_successes(heights, reps, int(cfg["starts"]["count"]), run_start)
        hh, pp, rr = _starts_for_mass(cfg, m, heights, reps)
        return hh, rr, outcomes(m, level, k, hh, pp)

    def outcomes(m, level, k, hh, pp):
        """The outcome of each start (target height ``hh``, phase ``pp``)."""
        if level != "restitution":
            run = _map_runs(cfg, m, hh, pp, k)
            return judge(run.apex, run.status, hh, succ["judged"], succ["tolerance"])[0]
        A0 = np.full(hh.shape, cfg["starts"]["amplitude"])
        c = control_parameters(cfg, target_height=hh)
        apex, status = simulate_closed_loop(
            A0,
            pp,
            nominal_velocity(cfg, hh, A0, pp),
            succ["bounces"],
            cfg["restitution"]["coefficient"],
            c,
            cfg["gravity"],
            cfg["ball"]["radius"],
        )
        return judge(apex, status, hh, succ["judged"], succ["tolerance"])[0]

    heights = linear_grid(section["target_height"])
    # the map runs a batch of heights as fast as one: scan the extension 16 heights at a time
    return region_tables(ball_masses, simulate, levels, heights, section["extension"], progress, chunk=16)


def extension_heights(heights, extension):
    """The coarse heights above the grid top: ``top + i * step`` up to ``ceiling`` [m]."""
    top, step, ceiling = float(heights.max()), float(extension["step"]), float(extension["ceiling"])
    n = int(np.floor((ceiling - top) / step + 1e-9))
    return np.round(top + step * np.arange(1, max(n, 0) + 1), 12)


def _refinement(low, high, spacing):
    """The grid's own spacing strictly between a successful and a failed coarse height."""
    n = int(np.ceil((high - low) / spacing - 1e-9)) - 1
    return np.round(low + spacing * np.arange(1, max(n, 0) + 1), 12)


def region_tables(ball_masses, simulate, levels, heights, extension=None, progress=None, chunk=1):
    """The region and highest-height tables of a stability-region sweep.

    Shared by the simplified model (:func:`stability_region`) and the Matsuoka loop
    (:func:`matsuoka_stability_region`), which differ only in how they simulate.

    Where a replicate of a (ball mass, stiffness level) still succeeds at the top of
    ``heights``, its limit lies above the grid. With an ``extension`` that replicate's
    sweep then goes on, on its own starts: the coarse heights :func:`extension_heights`
    (``step`` apart, up to ``ceiling``) until the first one where it fails, then the
    grid's own spacing between the last successful coarse height and that one. Heights above the first failed
    coarse height are never kept, so ``chunk`` (how many coarse heights run per batch)
    changes the speed, not the rows. A region that succeeds up to the ceiling stays
    censored (:func:`highest_heights`).

    Parameters
    ----------
    ball_masses : sequence of float
        [kg].
    simulate : callable
        ``simulate(ball_mass, level, stiffness, heights, reps=None)`` -> ``(target_height,
        replicate, outcome)`` of every run: the starts of every replicate (or of those in
        ``reps``) at every height.
    levels : sequence of (str, float)
        The stiffness levels and their arm stiffness [N/m] (NaN for the baseline).
    heights : ndarray
        The height grid [m], sorted.
    extension : mapping, optional
        ``{"ceiling": [m], "step": [m]}``; None or a ceiling at or below the grid top: no
        extension.
    progress : callable, optional
        ``progress(done, total)``: ``(0, total)`` first, then after each stiffness level
        of each mass (``total`` = masses x levels).
    chunk : int
        Coarse heights per batch.

    Returns
    -------
    region, highest : DataFrame
        As :func:`stability_region` returns them.
    """
    rows, done = [], 0
    total = len(ball_masses) * len(levels)
    if progress:
        progress(0, total)
    coarse, spacing = np.empty(0), 0.0
    if extension:
        coarse = extension_heights(heights, extension)
        # the refinement's spacing: the grid's own (a one-height grid: the coarse step)
        spacing = float(np.min(np.diff(heights))) if heights.size > 1 else float(extension["step"])
    for m in ball_masses:
        for level, k in levels:
            counts = _count(m, level, k, *simulate(m, level, k, heights))
            rows.append(counts)
            if coarse.size:
                # each replicate searches its own limit: its rows never depend on another's
                for r in _succeeding_at(counts, heights.max()):
                    rows.extend(
                        _extend(partial(simulate, reps=[r]), m, level, k, float(heights.max()), coarse, spacing, chunk)
                    )
            done += 1
            if progress:
                progress(done, total)
    region = pd.concat(rows, ignore_index=True)
    region = region.sort_values(["ball_mass", "stiffness_level", "replicate", "target_height"], kind="stable")
    region = region.reset_index(drop=True)
    return region, highest_heights(region, float(heights.max()))


def _succeeding_at(counts, height):
    """The replicates with a success at ``height``."""
    at = counts[np.isclose(counts.target_height, height, rtol=0, atol=1e-9) & counts.success]
    return sorted(int(r) for r in at.replicate.unique())


def _extend(simulate, m, level, k, top, coarse, spacing, chunk):
    """The rows above the grid top of one (ball mass, level): coarse scan, then refinement."""
    out, last_ok = [], top
    for i in range(0, coarse.size, max(int(chunk), 1)):
        block = _count(m, level, k, *simulate(m, level, k, coarse[i : i + chunk]))
        ok = block.groupby("target_height").success.any()
        failed = ok.index[~ok.to_numpy(bool)]
        if len(failed):
            first = float(failed.min())
            out.append(block[block.target_height <= first])
            if (passed := ok.index[ok.index < first]).size:
                last_ok = float(passed.max())
            fine = _refinement(last_ok, first, spacing)
            if fine.size:
                out.append(_count(m, level, k, *simulate(m, level, k, fine)))
            return out
        out.append(block)
        last_ok = float(ok.index.max())
    return out


def _count(mass, level, stiffness, heights, replicate, outcome):
    df = pd.DataFrame({"replicate": np.asarray(replicate, np.int64), "target_height": heights, "outcome": outcome})
    counts = pd.crosstab([df.replicate, df.target_height], df.outcome).reindex(columns=list(OUTCOMES), fill_value=0)
    counts.columns = [f"n_{c}" for c in counts.columns]
    counts = counts.reset_index()
    counts.insert(0, "stiffness", stiffness)
    counts.insert(0, "stiffness_level", level)
    counts.insert(0, "ball_mass", float(mass))
    counts["starts"] = counts[[c for c in counts.columns if c.startswith("n_")]].sum(axis=1)
    counts["successes"] = counts["n_success"]
    counts["success"] = counts["successes"] > 0
    return counts


def theory_against_simulation(cfg, region, eigen_table):
    """Fixed-point spectral radius next to the Monte Carlo verdict, on the same grid.

    Parameters
    ----------
    region : DataFrame
        From :func:`stability_region` (compliant models only are compared, on the
        heights of ``eigen_table``); the replicates are pooled (``successes``, ``starts``
        summed; ``success``: any start).
    eigen_table : DataFrame
        Columns ``ball_mass, stiffness_level, target_height, spectral_radius, converged``
        on the same grid (:func:`theory_grid`).

    Returns
    -------
    DataFrame
        Per grid point: both verdicts and ``agreement`` in {``both_stable``,
        ``both_unstable``, ``stable_but_basin_missed``, ``unstable_but_succeeded``,
        ``no_fixed_point_but_succeeded``, ``no_fixed_point_and_failed``}.
    """
    keys = ["ball_mass", "stiffness_level", "target_height"]
    mc = (
        region[region.stiffness_level != "restitution"]
        .groupby(keys, sort=True)
        .agg(stiffness=("stiffness", "first"), successes=("successes", "sum"), starts=("starts", "sum"))
        .reset_index()
    )
    mc["success"] = mc.successes > 0
    theory = eigen_table[[*keys, "spectral_radius", "converged", "reason"]].copy()
    for df in (mc, theory):
        df["ball_mass"] = df["ball_mass"].round(12)
        df["target_height"] = df["target_height"].round(12)
    # the heights above the grid (stability_region.extension) have no fixed point computed:
    # compared on the theory grid only
    on_grid = mc.merge(theory[keys], on=keys, how="left", indicator=True)["_merge"].eq("both").to_numpy()
    within = (mc.target_height <= theory.target_height.max() + 1e-9).to_numpy()
    if (unmatched := int((within & ~on_grid).sum())) > 0:
        # a grid point without its fixed point: the two grids disagree (never skipped)
        raise ValueError(f"{unmatched} Monte Carlo grid point(s) have no fixed point in the theory grid")
    joined = mc[on_grid].merge(theory, on=keys, how="left", validate="one_to_one")
    stable = joined.converged & (joined.spectral_radius < 1.0)
    succ = joined.success
    joined["theory_stable"] = stable
    joined["agreement"] = np.select(
        [
            joined.converged & stable & succ,
            joined.converged & ~stable & ~succ,
            joined.converged & stable & ~succ,
            joined.converged & ~stable & succ,
            ~joined.converged & succ,
        ],
        [
            "both_stable",
            "both_unstable",
            "stable_but_basin_missed",
            "unstable_but_succeeded",
            "no_fixed_point_but_succeeded",
        ],
        default="no_fixed_point_and_failed",
    )
    return joined[
        [
            *keys,
            "stiffness",
            "spectral_radius",
            "converged",
            "reason",
            "theory_stable",
            "successes",
            "starts",
            "success",
            "agreement",
        ]
    ]


def theory_grid(cfg, jacobian):
    """Spectral radius at the fixed point on the stability-region grid (config gain)."""

    masses = linear_grid(cfg["stability_region"]["ball_mass"])
    heights = linear_grid(cfg["stability_region"]["target_height"])
    frames = []
    for level, k in stiffness_levels(cfg).items():
        ps = [impact_parameters(cfg, arm_stiffness=k, ball_mass=np.full(heights.shape, m)) for m in masses]
        cs = [control_parameters(cfg, target_height=heights) for _ in masses]
        for m, p, c, fp in zip(masses, ps, cs, solve_along(ps, cs), strict=True):
            radius = analyse(jacobian(fp.state, p, c))["spectral_radius"]
            frames.append(
                pd.DataFrame(
                    {
                        "ball_mass": m,
                        "stiffness_level": level,
                        "target_height": heights,
                        "spectral_radius": np.where(fp.converged, radius, np.nan),
                        "converged": fp.converged,
                        "reason": fp.reason.astype(str),
                    }
                )
            )
    return pd.concat(frames, ignore_index=True)


def matsuoka_stability_region(cfg, ball_masses, progress=None, first_success=False):
    """Monte Carlo stability region of the Matsuoka loop for some ball masses (one shard).

    Mirrors :func:`stability_region`: per ball mass, stiffness level and replicate, every
    target height of ``matsuoka.stability_region.target_height`` is tried from the same
    ``matsuoka.start.count`` random releases ``(x_b0, v_b0)``, drawn from
    ``replicate_seed(cfg, 'matsuoka_starts', mass, replicate)`` (replicate 0:
    ``derived_seed(cfg, 'matsuoka_starts', mass)``, as before replicates) -- so any split of
    the masses into shards gives the same rows. The CPG parameters are the calibrated ones
    of the config; only ``h_p`` (and with it ``tau_0``), ``m_b`` (``k_b``, ``c_b`` follow)
    and ``k_r`` change. All replicates of a mass and level run in one batch; above the
    grid, ``matsuoka.stability_region.extension`` (:func:`region_tables`).

    ``first_success``: each cell's starts run only until one succeeds
    (:func:`first_successes`): the same ``highest`` table
    (tests/studies/test_matsuoka_studies.py), the counts of the runs made.

    Returns ``(region, highest)`` with the columns of the simplified model's tables.
    """

    section = cfg["matsuoka"]["stability_region"]
    count = int(cfg["matsuoka"]["start"]["count"])
    R = replicates(cfg)
    succ = cfg["success"]
    base = {level: matsuoka_parameters(cfg, level=level) for level in stiffness_levels(cfg)}

    def outcomes(cases, targets):
        runs, idx = batch_runs(cfg, cases, settle=section["stop_settled"])
        return idx, judge(runs.apex, runs.status, targets[idx], succ["judged"], succ["tolerance"], runs.settled)[0]

    def simulate(m, level, k, heights, reps=None):
        reps = np.asarray(range(R) if reps is None else reps, np.int64)
        draws = [random_releases(cfg, "matsuoka_starts", m, count, r) for r in reps]
        impact = matsuoka_impact(cfg, arm_stiffness=k, ball_mass=float(m))
        params = [replace(base[level], target_height=float(h)) for h in heights]
        if not first_success:
            x0, v0 = np.concatenate([d[0] for d in draws]), np.concatenate([d[1] for d in draws])
            idx, outcome = outcomes([(p, impact, x0, v0) for p in params], heights)
            # batch_runs keeps each case's starts in order: the replicates repeat per height
            return heights[idx], np.tile(np.repeat(reps, count), heights.size), outcome
        x0, v0 = np.array([d[0] for d in draws]), np.array([d[1] for d in draws])  # (replicate, start)

        def run_start(j, h, r):
            at = np.unique(h)  # one case per height, its pending replicates' start j
            cases = [(params[i], impact, x0[r[h == i], j], v0[r[h == i], j]) for i in at]
            return outcomes(cases, heights[at])[1]

        return first_successes(heights, reps, count, run_start)

    heights = linear_grid(section["target_height"])
    levels = list(stiffness_levels(cfg).items())
    # one coarse height per batch: a Matsuoka run costs far more than the batch overhead
    return region_tables(ball_masses, simulate, levels, heights, section["extension"], progress, chunk=1)
