"""Every ``draw_*`` function of bbstudy.report.figures, from small synthetic tables with the
columns the stages write: labels and units, the series and legend entries, the data inside
the axes, and figures that render (mathtext included) and save reproducibly."""

from __future__ import annotations

import copy
import re

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import PathCollection, QuadMesh
from matplotlib.colors import to_rgba
from matplotlib.container import ErrorbarContainer
from matplotlib.contour import ContourSet
from matplotlib.patches import Rectangle

from bbstudy.config import load_config
from bbstudy.report.figures import STIFFNESS_COLOURS, new_figure, save_figure
from bbstudy.report.figures.fig3 import draw_fig3
from bbstudy.report.figures.fig4 import draw_fig4
from bbstudy.report.figures.fig5 import draw_fig5
from bbstudy.report.figures.fig6 import draw_fig6
from bbstudy.report.figures.fig7 import draw_comparison, draw_fig7, draw_floquet
from bbstudy.report.figures.fig8 import draw_stability_region
from bbstudy.report.figures.readings import VERDICT_COLOURS, draw_readings_matrix
from bbstudy.report.figures.sensitivity import (
    METHOD_STYLES,
    draw_contour,
    draw_importances,
    draw_partial_dependence,
    draw_slices,
)
from bbstudy.studies.region_summaries import compare_regions, highest_heights, success_fractions
from bbstudy.studies.sensitivity import (
    EVALUATORS,
    LABELS,
    PARAMETERS,
    PD_PARAMETERS,
    importance_ratio_table,
    search_space,
)

LEVELS = {"low": 25.0, "high": 1025.0}
UNIT = re.compile(r"\[[^\]]+\]")


# ----------------------------------------------------------------------- helpers


def rendered(fig):
    """Draw the figure (mathtext and layout errors only show when it is drawn)."""
    fig.canvas.draw()
    return fig


def data_lines(ax):
    """The lines drawn in data coordinates (not axhline/axvline)."""
    return [ln for ln in ax.get_lines() if ln.get_transform() is ax.transData]


def legend(ax_or_fig):
    """The entries of an axes' legend, or of a figure's legends."""
    legs = ax_or_fig.legends if hasattr(ax_or_fig, "legends") else [ax_or_fig.get_legend()]
    return [t.get_text() for leg in legs if leg is not None for t in leg.get_texts()]


def assert_units(*labels):
    for label in labels:
        assert UNIT.search(label), f"no unit in {label!r}"


def assert_inside(ax, lines=None):
    """Every finite point of ``lines`` (default: all data lines and scatters) lies within the limits."""
    x0, x1 = sorted(ax.get_xlim())
    y0, y1 = sorted(ax.get_ylim())
    if lines is None:
        pts = [ln.get_xydata() for ln in data_lines(ax)]
        pts += [c.get_offsets() for c in ax.collections if isinstance(c, PathCollection)]
    else:
        pts = [ln.get_xydata() for ln in lines]
    n = 0
    for xy in pts:
        p = np.asarray(xy, float).reshape(-1, 2)
        p = p[np.isfinite(p).all(axis=1)]
        n += len(p)
        assert ((p[:, 0] >= x0) & (p[:, 0] <= x1)).all(), (p[:, 0], (x0, x1))
        assert ((p[:, 1] >= y0) & (p[:, 1] <= y1)).all(), (p[:, 1], (y0, y1))
    assert n > 0


def colour(line):
    return to_rgba(line.get_color())


# ------------------------------------------------------------------------- Fig. 3


def _difference(engine, end, k):
    if engine == "map":
        return np.nan
    return 1e-15 * k if end == "fixed" else 1e-4 * (k + 1)  # 0 at k = 0: drawn at the floor


def fig3_bounces(gains=(0.05, 0.1), starts=(0, 1), bounces=6):
    """The Fig. 3 bounce table (fig3_tables): the map, and the continuous simulator with
    both contact ends; ``amplitude_difference`` is NaN on map rows."""
    rows = []
    for gain in gains:
        for start in starts:
            for engine, end in (("map", "fixed"), ("ode", "fixed"), ("ode", "separation")):
                for k in range(bounces):
                    amp = 0.05 + 0.01 * start - 0.002 * gain * k
                    diff = _difference(engine, end, k)
                    rows.append(
                        {
                            "run_id": f"g{gain}_s{start}_{engine}_{end}",
                            "engine": engine,
                            "contact_end": end,
                            "gain": gain,
                            "start": start,
                            "k": k,
                            "t": 0.6 * k,
                            "amplitude": amp + (0.0 if engine == "map" else diff),
                            "apex": 0.5,
                            "amplitude_difference": diff,
                            "apex_difference": diff,
                        }
                    )
    return pd.DataFrame(rows)


def test_fig3_lines_points_and_differences():
    fig = rendered(draw_fig3(fig3_bounces(), contact_end="separation"))
    ax, ax_d = fig.axes
    # per gain and start: the continuous line and the map's points; two contact ends below
    assert len(data_lines(ax)) == 2 * 2 * 2 and len(data_lines(ax_d)) == 2 * 2 * 2
    assert all(len(ln.get_xdata()) == 6 for ln in data_lines(ax) + data_lines(ax_d))
    assert sorted(legend(ax)) == [
        "continuous, $\\lambda$ = 0.05",
        "continuous, $\\lambda$ = 0.1",
        "map, start 0",
        "map, start 1",
    ]
    assert legend(ax_d) == ["fixed contact end", "separation contact end"]
    assert ax_d.get_yscale() == "log"
    # a zero difference (the fixed contact end at k = 0) is drawn at the floor, not dropped
    assert min(ln.get_ydata().min() for ln in data_lines(ax_d)) == pytest.approx(1e-17)
    # one colour per gain
    by_gain = {ln.get_label(): colour(ln) for ln in data_lines(ax) if ln.get_label().startswith("continuous")}
    assert len(set(by_gain.values())) == 2
    assert_units(ax.get_ylabel(), ax_d.get_xlabel(), ax_d.get_ylabel())
    assert_inside(ax)
    assert_inside(ax_d)


# ------------------------------------------------------------------------- Fig. 4


def phase_plane(starts=3, bounces=10):
    """The tables of phase_plane_tables: trajectories converging to the fixed points."""
    traj, fixed = [], []
    for level, k in LEVELS.items():
        A, V = (0.012, 2.9) if level == "low" else (0.010, 3.1)
        for s in range(starts):
            decay = 0.5 ** np.arange(bounces)
            traj.append(
                pd.DataFrame(
                    {
                        "stiffness_level": level,
                        "stiffness": k,
                        "start": s,
                        "k": np.arange(bounces),
                        "amplitude": A + 0.004 * (s - 1) * decay,
                        "v_b": V + 0.2 * (1 - s) * decay,
                        "apex": 0.5,
                        "status": np.zeros(bounces, np.int16),
                    }
                )
            )
        fixed.append(
            {
                "stiffness_level": level,
                "stiffness": k,
                "A": A,
                "phi": 0.3,
                "dt": 0.6,
                "V": V,
                "residual": 1e-14,
                "reason": "ok",
            }
        )
    return pd.concat(traj, ignore_index=True), pd.DataFrame(fixed)


def test_fig4_trajectories_and_fixed_points():
    traj, fixed = phase_plane()
    fig = rendered(draw_fig4(traj, fixed))
    ax = fig.axes[0]
    lines = data_lines(ax)
    assert len(lines) == 2 * 3 + 2
    assert sorted(legend(ax)) == [
        "K = 1025 N/m (high)",
        "K = 25 N/m (low)",
        "fixed point, high: A = 0.01000 m",
        "fixed point, low: A = 0.01200 m",
    ]
    stars = [ln for ln in lines if ln.get_marker() == "*"]
    assert [(float(ln.get_xdata()[0]), float(ln.get_ydata()[0])) for ln in stars] == [(0.012, 2.9), (0.010, 3.1)]
    assert [colour(ln) for ln in stars] == [to_rgba(STIFFNESS_COLOURS["low"]), to_rgba(STIFFNESS_COLOURS["high"])]
    assert_units(ax.get_xlabel(), ax.get_ylabel())
    assert_inside(ax)


# ------------------------------------------------------------------------- Fig. 5


def eigen_sweep(heights=(0.5, 0.8), gains=(0.05, 0.1), masses=(0.01, 0.03, 0.05, 0.08, 0.1)):
    """The columns of eigen_sweep_table that Fig. 5 reads."""
    rows = []
    for h in heights:
        for gain in gains:
            for level, k in LEVELS.items():
                for m in masses:
                    radius = 0.5 + 2 * gain + m + (0.1 if level == "high" else 0.0) + 0.1 * h
                    rows.append(
                        {
                            "target_height": h,
                            "gain": gain,
                            "stiffness_level": level,
                            "stiffness": k,
                            "ball_mass": m,
                            "spectral_radius": radius,
                            "converged": True,
                        }
                    )
    return pd.DataFrame(rows)


@pytest.mark.parametrize("height", [None, 0.8])
def test_fig5_radius_per_gain_and_stiffness_and_their_difference(height):
    sweep = eigen_sweep()
    fig = rendered(draw_fig5(sweep, target_height=height))
    ax, ax_r = fig.axes
    h = 0.5 if height is None else height  # the first of the grid by default
    assert f"$h_p$ = {h:g} m" in ax.get_title()
    data = sweep[sweep.target_height == h]
    lines = data_lines(ax)
    assert len(lines) == 2 * 2 and all(len(ln.get_xdata()) == 5 for ln in lines)
    assert legend(ax) == [
        "$\\lambda$ = 0.05, K = 25 N/m",
        "$\\lambda$ = 0.05, K = 1025 N/m",
        "$\\lambda$ = 0.1, K = 25 N/m",
        "$\\lambda$ = 0.1, K = 1025 N/m",
    ]
    first = data[(data.gain == 0.05) & (data.stiffness_level == "low")]
    np.testing.assert_array_equal(lines[0].get_ydata(), first.spectral_radius)
    # below: high against low in per cent
    for ln, gain in zip(data_lines(ax_r), (0.05, 0.1), strict=True):
        lo = data[(data.gain == gain) & (data.stiffness_level == "low")].spectral_radius.to_numpy()
        hi = data[(data.gain == gain) & (data.stiffness_level == "high")].spectral_radius.to_numpy()
        np.testing.assert_allclose(ln.get_ydata(), 100 * (hi - lo) / lo)
    assert legend(ax_r) == ["$\\lambda$ = 0.05", "$\\lambda$ = 0.1"]
    assert_units(ax.get_ylabel(), ax_r.get_xlabel(), ax_r.get_ylabel())
    assert_inside(ax)
    assert_inside(ax_r)


# ------------------------------------------------------------------------- Fig. 6


def representative_runs(impact=25, n=40, h=0.5):
    """perturbed_runs with the case columns perturbation_study adds: K_high returns to the
    target after the heavier ball, K_low diverges (to far above the target)."""
    k = np.arange(n)
    after = np.clip(k - impact + 1, 0, None)
    frames = [
        pd.DataFrame({"stiffness_level": "low", "stiffness": LEVELS["low"], "k": k, "apex": h + 0.05 * after**1.5}),
        pd.DataFrame(
            {
                "stiffness_level": "high",
                "stiffness": LEVELS["high"],
                "k": k,
                "apex": h + 0.03 * (after > 0) * 0.7**after,
            }
        ),
    ]
    runs = pd.concat(frames, ignore_index=True)
    for key, value in {
        "gain": 0.1,
        "target_height": h,
        "ball_mass": 0.05,
        "case": "high_returns_low_diverges",
        "is_limit_case": True,
        "limit_cases_in_grid": 3,
    }.items():
        runs[key] = value
    return runs


@pytest.mark.parametrize("limit_case", [True, False])
def test_fig6_apex_band_and_perturbation(limit_case):
    runs = representative_runs()
    case = runs.iloc[0][["gain", "target_height", "ball_mass", "case", "is_limit_case"]].to_dict()
    case["is_limit_case"] = limit_case
    fig = rendered(draw_fig6(runs, case, 0.02, 25))
    ax = fig.axes[0]
    assert sorted(legend(ax)) == ["K = 1025 N/m (high)", "K = 25 N/m (low)", "mass perturbation", "target $\\pm$ 2 cm"]
    title = ax.get_title()
    assert ("NO limit case" in title) is (not limit_case)
    assert "$m_b$ = 50 g" in title and "(high returns low diverges)" in title
    vertical = [ln for ln in ax.get_lines() if ln not in data_lines(ax)]
    assert [float(ln.get_xdata()[0]) for ln in vertical] == [24.5]  # between the last light and first heavy ball
    band = ax.patches[0].get_extents().transformed(ax.transData.inverted())
    assert (band.y0, band.y1) == pytest.approx((0.48, 0.52))
    # every apex in view, the diverging run's included (issue 12: impacts 1-4 were cut), and the band
    lo, hi = ax.get_ylim()
    assert lo <= 0.5 - 0.04 and hi >= max(0.5 + 0.04, runs.apex.max())
    assert_inside(ax)
    assert_units(ax.get_xlabel(), ax.get_ylabel())


# ---------------------------------------------------------------- Figs. 7 and 8


def region(
    levels=(("low", 25.0), ("high", 1025.0), ("restitution", np.nan)),
    heights=(0.2, 0.6, 1.0),
    masses=(0.02, 0.05, 0.1),
    replicates=2,
):
    """A region table (stability_region): success up to a height per model; none for the
    heaviest ball at K_low; K_high reaches the top of the grid; replicate 1 of K_low at the
    lightest ball reaches one height less."""
    reach = {"low": 0.6, "high": 1.0, "restitution": 0.2}
    rows = []
    for m in masses:
        for level, k in levels:
            for r in range(replicates):
                for h in heights:
                    top = reach[level] - (0.4 if (r == 1 and level == "low" and m == 0.02) else 0.0)
                    ok = h <= top + 1e-9 and not (level == "low" and m == 0.1)
                    rows.append(
                        {
                            "ball_mass": m,
                            "stiffness_level": level,
                            "stiffness": k,
                            "replicate": r,
                            "target_height": h,
                            "n_success": 3 * ok,
                            "starts": 3,
                            "successes": 3 * ok,
                            "success": ok,
                        }
                    )
    return pd.DataFrame(rows)


def stability_tables(**kwargs):
    """``(highest, success)`` of :func:`region`."""
    reg = region(**kwargs)
    return highest_heights(reg), success_fractions(reg)


def test_fig8_success_fraction_under_the_highest_heights_with_intervals():
    highest, success = stability_tables()
    fig = rendered(
        draw_stability_region(highest, success, "Fig. 8: stability region of the simplified (sinusoidal) model")
    )
    assert fig.get_suptitle().startswith("Fig. 8")
    low_ax, high_ax = (ax for ax in fig.axes if ax.get_title().endswith("stiffness"))
    assert sorted(legend(high_ax)) == sorted(
        [
            "K = 25 N/m (low), mean of 2 replicates",
            "instantaneous restitution",
            "K = 1025 N/m (high), mean of 2 replicates",
            "a replicate succeeded at the highest height tried (limit is higher)",
        ]
    )
    lines = {ln.get_label(): ln for ln in data_lines(low_ax)}
    low = next(
        ln for ln in data_lines(low_ax) if colour(ln) == to_rgba(STIFFNESS_COLOURS["low"]) and ln.get_marker() == "o"
    )
    # mean of the replicates (0.6 and 0.2 at the lightest ball); no success: not drawn
    np.testing.assert_allclose(low.get_ydata(), [0.4, 0.6, np.nan])
    assert "instantaneous restitution" in lines
    # the heat map: one cell per (height, mass), the pooled success fraction
    (mesh,) = [c for c in low_ax.collections if isinstance(c, QuadMesh)]
    cells = np.asarray(mesh.get_array(), float).reshape(3, 3)
    np.testing.assert_allclose(cells[:, 0], [1.0, 0.5, 0.0])  # lightest ball, K_low: replicate 1 stops at 0.2 m
    np.testing.assert_allclose(cells[:, 2], [0.0, 0.0, 0.0])
    assert_units(low_ax.get_xlabel(), low_ax.get_ylabel())
    for ax in (low_ax, high_ax):
        assert_inside(ax)


def test_fig8_draws_limits_above_the_grid_on_a_log_axis():
    highest, success = stability_tables()
    assert draw_stability_region(highest, success, "Fig. 8").axes[0].get_yscale() == "linear"
    # the lightest ball at K_low was run on above the grid (the extension) and succeeds at 40 m
    reg = region()
    far = reg[(reg.ball_mass == 0.02) & (reg.stiffness_level == "low") & (reg.target_height == 0.2)]
    reg = pd.concat([reg, far.assign(target_height=40.0, success=True, successes=3, n_success=3)], ignore_index=True)
    fig = rendered(draw_stability_region(highest_heights(reg), success_fractions(reg), "Fig. 8"))
    low_ax = next(ax for ax in fig.axes if ax.get_title() == "low stiffness")
    assert low_ax.get_yscale() == "log" and low_ax.get_ylim()[1] > 40.0
    low = next(ln for ln in data_lines(low_ax) if ln.get_marker() == "o")
    assert low.get_ydata()[0] == 40.0
    # the heat map keeps the heights every mass tried: 40 m is a marker, not a cell row
    (mesh,) = [c for c in low_ax.collections if isinstance(c, QuadMesh)]
    assert np.asarray(mesh.get_array()).size == 9


def test_fig8_heat_map_stops_at_the_grid_top_when_every_mass_went_on():
    # every mass and level tried 2.0 m above the 1.0 m grid top: a fraction of the
    # replicates that went on, not a grid row
    reg = region()
    top = reg[reg.target_height == 1.0]
    reg = pd.concat([reg, top.assign(target_height=2.0, success=False, successes=0, n_success=0)], ignore_index=True)
    highest, success = highest_heights(reg), success_fractions(reg)
    for grid_top, cells in ((None, 12), (1.0, 9)):
        fig = rendered(draw_stability_region(highest, success, "Fig. 8", grid_top=grid_top))
        low_ax = next(ax for ax in fig.axes if ax.get_title() == "low stiffness")
        (mesh,) = [c for c in low_ax.collections if isinstance(c, QuadMesh)]
        assert np.asarray(mesh.get_array()).size == cells


def test_fig8_draws_the_robust_definition_on_request():
    reg = region()
    # K_high at the middle ball: an isolated success above a failed height
    reg.loc[(reg.ball_mass == 0.05) & (reg.stiffness_level == "high") & (reg.target_height == 0.6), "success"] = False
    fig = rendered(draw_stability_region(highest_heights(reg), success_fractions(reg), "Fig. 8", definition="robust"))
    high_ax = next(ax for ax in fig.axes if ax.get_title() == "high stiffness")
    high = next(ln for ln in data_lines(high_ax) if ln.get_marker() == "D")
    np.testing.assert_allclose(high.get_ydata(), [1.0, 0.2, 1.0])
    assert "(robust)" in fig.axes[0].get_ylabel()


def test_fig7_has_no_baseline():
    highest, success = stability_tables(levels=(("low", 25.0), ("high", 1025.0)))
    fig = rendered(draw_fig7(highest, success))
    assert fig.get_suptitle() == "Fig. 7: stability region of the Matsuoka loop"
    panels = [ax for ax in fig.axes if ax.get_title().endswith("stiffness")]
    assert len(panels) == 2
    for ax in panels:
        assert "instantaneous restitution" not in legend(ax)
        assert_inside(ax)


def test_fig7_against_fig8_both_models_both_stiffnesses():
    matsuoka = highest_heights(region(levels=(("low", 25.0), ("high", 1025.0)), heights=(0.2, 0.4, 0.6)))
    simplified = highest_heights(region())
    joined, _ = compare_regions(matsuoka, simplified)
    ax = rendered(draw_comparison(joined)).axes[0]
    assert legend(ax) == [
        "Matsuoka, low stiffness",
        "simplified, low stiffness",
        "Matsuoka, high stiffness",
        "simplified, high stiffness",
    ]
    styles = {ln.get_label(): ln.get_linestyle() for ln in data_lines(ax)}
    assert styles["simplified, low stiffness"] == "-" and styles["simplified, high stiffness"] == "--"
    assert ax.get_ylim()[0] == 0
    assert_units(ax.get_xlabel(), ax.get_ylabel())
    assert_inside(ax)


def floquet_tables(heights=(0.5, 1.0, 1.5), default=0.5):
    """floquet_table's summary and eigen tables: K_high's orbit is not found at 1.5 m."""
    summary, eigen = [], []
    for level, k in LEVELS.items():
        for h in heights:
            found = not (level == "high" and h == 1.5)
            radius = 0.6 + 0.2 * h if found else np.nan
            summary.append(
                {
                    "stiffness_level": level,
                    "stiffness": k,
                    "ball_mass": 0.05,
                    "target_height": h,
                    "default_target": h == default,
                    "found": found,
                    "reason": "ok" if found else "no periodic orbit (all 4 releases)",
                    "releases_tried": 1,
                    "residual": 1e-12 if found else np.nan,
                    "newton_iterations": 4 if found else -1,
                    "spectral_radius": radius,
                    "stable": bool(found and radius < 1),
                    "fd_step": 1e-6,
                    "step_halving_difference": 1e-9,
                    "simplified_spectral_radius": 0.5 + 0.1 * h,
                    "apex": h,
                    "tonic": 0.7,
                }
            )
            multipliers = [radius * np.exp(0.7j), radius * np.exp(-0.7j), 0.3 * radius] if found else []
            simplified = [0.5 * np.exp(0.4j), 0.5 * np.exp(-0.4j), 0.2, 0.0]
            for model, values in (("matsuoka", multipliers), ("simplified", simplified)):
                for j, e in enumerate(values):
                    eigen.append(
                        {
                            "model": model,
                            "stiffness_level": level,
                            "stiffness": k,
                            "target_height": h,
                            "index": j,
                            "re": e.real,
                            "im": e.imag,
                            "abs": abs(e),
                        }
                    )
    return pd.DataFrame(summary), pd.DataFrame(eigen)


def test_floquet_multipliers_and_spectral_radius():
    summary, eigen = floquet_tables()
    fig = rendered(draw_floquet(eigen, summary))
    ax, ax_r = fig.axes
    assert ax.get_title() == "multipliers at $h_p$ = 0.5 m"
    assert ax.get_aspect() == 1.0
    assert legend(ax) == [
        "unit circle",
        "matsuoka, high stiffness",
        "matsuoka, low stiffness",
        "simplified, high stiffness",
        "simplified, low stiffness",
    ]
    points = {ln.get_label(): ln for ln in data_lines(ax)}
    assert len(points["matsuoka, low stiffness"].get_xdata()) == 3
    assert len(points["simplified, high stiffness"].get_xdata()) == 4
    # right: orbits that were not found are not drawn
    right = {ln.get_label(): ln for ln in data_lines(ax_r)}
    assert len(right) == 4
    np.testing.assert_array_equal(right["Matsuoka (Floquet), high"].get_xdata(), [0.5, 1.0])
    np.testing.assert_array_equal(right["simplified map, high"].get_xdata(), [0.5, 1.0, 1.5])
    assert fig.get_suptitle()
    assert_units(ax.get_xlabel(), ax.get_ylabel(), ax_r.get_xlabel(), ax_r.get_ylabel())
    assert_inside(ax)
    assert_inside(ax_r)


# ------------------------------------------------------------------- sensitivity


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def importances(n_complete=40):
    """importance_table: normalised importances and ranks per evaluator."""
    raw = {
        "fanova": dict(zip(PARAMETERS, [0.5, 0.2, 0.1, 0.08, 0.06, 0.04, 0.02], strict=True)),
        "ped_anova": dict(zip(PARAMETERS, [0.3, 0.35, 0.1, 0.1, 0.05, 0.05, 0.05], strict=True)),
    }
    rows = []
    for name in EVALUATORS:
        order = sorted(PARAMETERS, key=lambda p: -raw[name][p])
        rows += [
            {
                "evaluator": name,
                "parameter": p,
                "importance": raw[name][p],
                "importance_raw": 3 * raw[name][p],
                "rank": order.index(p) + 1,
                "n_complete": n_complete,
            }
            for p in PARAMETERS
        ]
    return pd.DataFrame(rows)


def test_importances_bars_per_evaluator_in_order_of_importance():
    imp = importances()
    fig = rendered(draw_importances(imp, importance_ratio_table(imp)))
    ax = fig.axes[0]
    assert len(ax.patches) == len(EVALUATORS) * len(PARAMETERS)
    assert legend(ax) == ["fANOVA", "PED-ANOVA"]
    fanova = imp[imp.evaluator == "fanova"].sort_values("importance", ascending=False)
    assert [t.get_text() for t in ax.get_yticklabels()] == [LABELS[p] for p in fanova.parameter]
    widths = sorted((p.get_width() for p in ax.patches[: len(PARAMETERS)]), reverse=True)
    np.testing.assert_allclose(widths, fanova.importance)
    text = " ".join(t.get_text() for t in ax.texts)
    assert "fANOVA: 2.5" in text and "PED-ANOVA: 0.857" in text
    assert "(40 completed trials)" in ax.get_title()
    assert_units(ax.get_xlabel())


def test_importances_without_completed_trials_says_so():
    empty = importances().iloc[0:0]
    ax = rendered(draw_importances(empty, importance_ratio_table(empty))).axes[0]
    assert not ax.axison
    assert "fewer than 2 completed trials" in ax.texts[0].get_text()


def test_importances_of_several_studies_are_their_means_with_the_range():
    one, two = importances(), importances(n_complete=38)
    two["importance"] = two.importance * np.where(two.parameter == "gain", 0.5, 1.0)
    imp = pd.concat([one.assign(study=0), two.assign(study=1)], ignore_index=True)
    ax = rendered(draw_importances(imp, importance_ratio_table(imp))).axes[0]
    assert len(ax.patches) == len(EVALUATORS) * len(PARAMETERS)  # one bar per evaluator and parameter
    means = imp[imp.evaluator == "fanova"].groupby("parameter").importance.mean().sort_values(ascending=False)
    widths = sorted((p.get_width() for p in ax.patches[: len(PARAMETERS)]), reverse=True)
    np.testing.assert_allclose(widths, means)
    # whiskers, one set per evaluator: the smallest to the largest study's importance
    whiskers = [c for c in ax.containers if isinstance(c, ErrorbarContainer)]
    assert len(whiskers) == len(EVALUATORS)
    (segments,) = whiskers[0].lines[2]
    lows, highs = (imp[imp.evaluator == "fanova"].groupby("parameter").importance.agg(a) for a in ("min", "max"))
    ends = sorted(tuple(np.round(seg[:, 0], 12)) for seg in segments.get_segments())
    assert ends == sorted((round(lows[p], 12), round(highs[p], 12)) for p in PARAMETERS)
    text = " ".join(t.get_text() for t in ax.texts)
    assert "mean (range) over 2 studies" in text and "fANOVA: 1.88 (1.25 to 2.5)" in text
    assert "(2 studies of 38 to 40 completed trials)" in ax.get_title()


@pytest.mark.parametrize("draw", ["slices", "contour"])
def test_slices_and_contour_show_study_0_of_several(cfg, draw):
    tr = pd.concat([trials(cfg).assign(study=0), trials(cfg, n=12, seed=1).assign(study=1)], ignore_index=True)
    if draw == "slices":
        fig = rendered(draw_slices(tr, cfg))
        assert "27 completed, 3 failed trials, study 0 of 2" in fig.get_suptitle()
        (scatter,) = [c for c in fig.axes[0].collections if isinstance(c, PathCollection)]
        assert len(scatter.get_offsets()) == 27
    else:
        fig = rendered(draw_contour(tr, grid(cfg), cfg))
        assert fig.axes[0].get_title().startswith("27 completed trials, study 0 of 2")


def trials(cfg, n=30, failed=(3, 11, 17), seed=0):
    """trials_tables' first table: parameters inside the search space, some FAIL trials."""
    rng = np.random.default_rng(seed)
    space = search_space(cfg)
    df = pd.DataFrame({"number": np.arange(n), "state": ["FAIL" if i in failed else "COMPLETE" for i in range(n)]})
    for name in PARAMETERS:
        d = space[name]
        u = rng.random(n)
        df[name] = np.exp(np.log(d.low) + u * np.log(d.high / d.low)) if d.log else d.low + u * (d.high - d.low)
    g = (df.gain - space["gain"].low) / (space["gain"].high - space["gain"].low)
    df["spectral_radius"] = np.where(df.state == "COMPLETE", 0.6 + 0.8 * g, np.nan)
    df["stable"] = (df.state == "COMPLETE") & (df.spectral_radius < 1)
    df["failure_reason"] = [("no fixed point: x" if s == "FAIL" else None) for s in df.state]
    df["worker"] = pd.array([0] * n, dtype="Int64")
    return df


@pytest.mark.parametrize("log_stiffness", [False, True])
def test_slices_one_panel_per_parameter_within_its_range(cfg, log_stiffness):
    cfg = copy.deepcopy(cfg)
    cfg["sensitivity"]["search_space"]["arm_stiffness"]["log"] = log_stiffness
    space = search_space(cfg)
    tr = trials(cfg)
    fig = rendered(draw_slices(tr, cfg))
    panels = fig.axes[:8]
    assert len(fig.axes) == 8 + 1  # and the colour bar
    assert fig.axes[-1].get_ylabel() == "trial number"
    for ax, name in zip(panels[:-1], PARAMETERS, strict=True):
        assert ax.get_xlabel() == LABELS[name]
        assert ax.get_xlim() == pytest.approx((space[name].low, space[name].high))
        assert ax.get_xscale() == ("log" if space[name].log else "linear")
        (scatter,) = [c for c in ax.collections if isinstance(c, PathCollection)]
        assert len(scatter.get_offsets()) == 27
        (fails,) = data_lines(ax)
        assert len(fails.get_xdata()) == 3
        assert_inside(ax)
        assert_units(ax.get_xlabel())
    assert legend(fig) == ["failed (3)"]  # a figure legend, beside the panels
    assert panels[0].get_ylabel() == "spectral radius [-]"
    assert panels[-1].get_xlabel() == "completed trials" and len(panels[-1].patches) == 30
    assert "27 completed, 3 failed trials" in fig.get_suptitle()


def grid(cfg, n_gain=5, n_stiffness=6):
    """grid_table: the lambda x stiffness grid (ij order), radius rising with lambda through 1."""
    space = search_space(cfg)
    g = np.linspace(space["gain"].low, space["gain"].high, n_gain)
    k = np.linspace(space["arm_stiffness"].low, space["arm_stiffness"].high, n_stiffness)
    G, K = np.meshgrid(g, k, indexing="ij")
    radius = 0.6 + 0.8 * (G - g[0]) / (g[-1] - g[0]) + 1e-5 * K
    return pd.DataFrame(
        {"gain": G.ravel(), "arm_stiffness": K.ravel(), "spectral_radius": radius.ravel(), "reason": "ok"}
    )


@pytest.mark.parametrize("n_trials", [30, 2])
def test_contour_trials_and_grid_with_the_stability_boundary(cfg, n_trials):
    space = search_space(cfg)
    tr = trials(cfg, n=n_trials, failed=())
    fig = rendered(draw_contour(tr, grid(cfg), cfg))
    ax_t, ax_g = fig.axes[:2]
    assert fig.axes[-1].get_ylabel() == "spectral radius [-] (white line: 1)"
    for ax in (ax_t, ax_g):
        assert ax.get_xlabel() == LABELS["arm_stiffness"]
        assert ax.get_xlim() == pytest.approx((space["arm_stiffness"].low, space["arm_stiffness"].high))
        assert ax.get_ylim() == pytest.approx((space["gain"].low, space["gain"].high))
    assert ax_t.get_ylabel() == LABELS["gain"]
    # the grid straddles radius 1: its boundary is drawn
    assert any(isinstance(c, ContourSet) and list(c.levels) == [1.0] for c in ax_g.collections)
    # the trials: a projection when there are enough of them to triangulate, dots always
    assert any(isinstance(c, ContourSet) for c in ax_t.collections) is (n_trials >= 3)
    (dots,) = data_lines(ax_t)
    assert len(dots.get_xdata()) == n_trials
    assert_inside(ax_t)


def dependence(cfg, parameters=PD_PARAMETERS, points=5):
    """partial_dependence_table: three methods along each parameter."""
    space = search_space(cfg)
    rows = []
    for param in parameters:
        d = space[param]
        for i, x in enumerate(np.linspace(d.low, d.high, points)):
            r = 0.7 + 0.05 * i
            rows.append(
                {
                    "method": "sweep_at_defaults",
                    "parameter": param,
                    "x": x,
                    "spectral_radius": r,
                    "std": np.nan,
                    "q10": r,
                    "q90": r,
                    "count": 1,
                    "failed": 0,
                }
            )
            rows.append(
                {
                    "method": "uniform_average",
                    "parameter": param,
                    "x": x,
                    "spectral_radius": r + 0.02,
                    "std": 0.1,
                    "q10": r - 0.1,
                    "q90": r + 0.15,
                    "count": 200,
                    "failed": 0,
                }
            )
            rows.append(
                {
                    "method": "trial_bins",
                    "parameter": param,
                    "x": x,
                    "spectral_radius": r - 0.02,
                    "std": 0.03,
                    "q10": r - 0.05,
                    "q90": r + 0.05,
                    "count": 4,
                    "failed": 0,
                }
            )
    return pd.DataFrame(rows)


@pytest.mark.parametrize("parameters", [PD_PARAMETERS, ("gain",)])
def test_partial_dependence_one_panel_per_parameter(cfg, parameters):
    space = search_space(cfg)
    fig = rendered(draw_partial_dependence(dependence(cfg, parameters), cfg))
    assert len(fig.axes) == len(parameters)
    for ax, param in zip(fig.axes, parameters, strict=True):
        assert ax.get_xlabel() == LABELS[param]
        assert ax.get_xlim() == pytest.approx((space[param].low, space[param].high))
        assert_inside(ax)
    first = fig.axes[0]
    assert sorted(legend(fig)) == sorted(  # a figure legend, beside the panels
        [s["label"] for s in METHOD_STYLES.values()] + ["10-90 % of the uniform draws"]
    )
    assert first.get_ylabel() == "spectral radius at the fixed point [-]"


# -------------------------------------------------------------------------- saving


def test_readings_matrix_colours_each_cell_by_its_verdict_and_shows_its_value():
    verdicts = list(VERDICT_COLOURS)
    matrix = pd.DataFrame(
        {
            "reading": ["default"] * 5 + ["q_low"] * 5,
            "claim": [f"C{i}" for i in range(1, 6)] * 2,
            "check": "main",
            "metric_value": np.arange(10, dtype=float) + 0.5,
            "verdict": verdicts + verdicts[::-1],
            "inherited": [False] * 9 + [True],
        }
    )
    fig = rendered(draw_readings_matrix(matrix))
    ax = fig.axes[0]
    image = ax.get_images()[0]
    colours = image.cmap(image.norm(np.asarray(image.get_array())))
    expected = np.array([[to_rgba(VERDICT_COLOURS[v]) for v in row] for row in (verdicts, verdicts[::-1])])
    np.testing.assert_allclose(colours, expected)
    assert [t.get_text() for t in ax.get_yticklabels()] == ["default", "q_low"]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["C1", "C2", "C3", "C4", "C5"]
    cells = sorted(t.get_text() for t in ax.texts)
    assert cells == sorted(f"main\n{v + 0.5:g}" + (" †" if v == 9 else "") for v in range(10))
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [*verdicts, "† the main run's tables (inherited)"]


def test_save_figure_writes_png_and_pdf_reproducibly(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    for folder in ("a", "b"):
        traj, fixed = phase_plane()
        save_figure(draw_fig4(traj, fixed), str(tmp_path / folder / "fig4"))
    for folder in ("a", "b"):
        names = sorted(p.name for p in (tmp_path / folder).iterdir())
        assert names == ["fig4.pdf", "fig4.png"]  # no temporary left
    assert (tmp_path / "a" / "fig4.png").read_bytes().startswith(b"\x89PNG")
    assert (tmp_path / "a" / "fig4.pdf").read_bytes().startswith(b"%PDF")
    for name in ("fig4.png", "fig4.pdf"):  # no date in the metadata: the same bytes
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_save_figure_closes_the_figure(tmp_path):
    import matplotlib.pyplot as plt

    traj, fixed = phase_plane()
    fig = draw_fig4(traj, fixed)
    save_figure(fig, [tmp_path / "x.png"])
    assert not plt.fignum_exists(fig.number)
    assert [p.name for p in tmp_path.iterdir()] == ["x.png"]


def test_fig3_with_the_fixed_contact_end_draws_each_difference_once():
    bounces = fig3_bounces()
    ax_d = rendered(draw_fig3(bounces[bounces.contact_end == "fixed"], contact_end="fixed")).axes[1]
    assert legend(ax_d) == ["fixed contact end"]
    assert len(data_lines(ax_d)) == 2 * 2


# ----------------------------------------------- every figure: data in view, legends clear


def _all_figures():
    """Every draw_* function on the synthetic tables above, by name."""
    cfg = load_config()
    summary, eigen = floquet_tables()
    imp = importances()
    tr = trials(cfg)
    runs = representative_runs()
    case = runs.iloc[0][["gain", "target_height", "ball_mass", "case", "is_limit_case"]].to_dict()
    matsuoka = highest_heights(region(levels=(("low", 25.0), ("high", 1025.0)), heights=(0.2, 0.4, 0.6)))
    joined, _ = compare_regions(matsuoka, highest_heights(region()))
    m_highest, m_success = stability_tables(levels=(("low", 25.0), ("high", 1025.0)), heights=(0.2, 0.4, 0.6))
    return {
        "fig3": lambda: draw_fig3(fig3_bounces()),
        "fig4": lambda: draw_fig4(*phase_plane()),
        "fig5": lambda: draw_fig5(eigen_sweep()),
        "fig6": lambda: draw_fig6(runs, case, 0.02, 25),
        "fig7": lambda: draw_fig7(m_highest, m_success),
        "fig7_vs_fig8": lambda: draw_comparison(joined),
        "fig8": lambda: draw_stability_region(*stability_tables(), "Fig. 8"),
        "floquet": lambda: draw_floquet(eigen, summary),
        "importances": lambda: draw_importances(imp, importance_ratio_table(imp)),
        "slices": lambda: draw_slices(tr, cfg),
        "contour": lambda: draw_contour(tr, grid(cfg), cfg),
        "partial_dependence": lambda: draw_partial_dependence(dependence(cfg, PD_PARAMETERS), cfg),
    }


FIGURE_NAMES = list(_all_figures())


def _data_points(ax):
    """Display coordinates of every finite data point of the axes (lines and scatters)."""
    pts = [ln.get_xydata() for ln in data_lines(ax)]
    pts += [c.get_offsets() for c in ax.collections if isinstance(c, PathCollection)]
    xy = np.concatenate([np.asarray(p, float).reshape(-1, 2) for p in pts]) if pts else np.empty((0, 2))
    xy = xy[np.isfinite(xy).all(axis=1)]
    return ax.transData.transform(xy) if len(xy) else xy


@pytest.mark.parametrize("name", FIGURE_NAMES)
def test_no_data_point_falls_outside_its_axes(name):
    fig = rendered(_all_figures()[name]())
    drawn = [ax for ax in fig.axes if data_lines(ax) or any(isinstance(c, PathCollection) for c in ax.collections)]
    bars = [ax for ax in fig.axes if any(isinstance(b, Rectangle) for b in ax.patches)]
    assert drawn or bars, "a figure without data"
    for ax in drawn:
        assert_inside(ax)
    for ax in bars:  # every bar's corners within the limits
        (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
        for b in (b for b in ax.patches if isinstance(b, Rectangle)):
            bx, by = b.get_x(), b.get_y()
            for x, y in ((bx, by), (bx + b.get_width(), by + b.get_height())):
                assert x0 - 1e-12 <= x <= x1 + 1e-12 and y0 - 1e-12 <= y <= y1 + 1e-12, (name, x, y)


@pytest.mark.parametrize("name", FIGURE_NAMES)
def test_no_legend_hides_a_data_point(name):
    fig = rendered(_all_figures()[name]())
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None] + list(fig.legends)
    renderer = fig.canvas.get_renderer()
    for leg in legends:
        box = leg.get_window_extent(renderer)
        for ax in fig.axes:
            pts = _data_points(ax)
            inside = (pts[:, 0] > box.x0) & (pts[:, 0] < box.x1) & (pts[:, 1] > box.y0) & (pts[:, 1] < box.y1)
            assert not inside.any(), f"{name}: the legend covers {int(inside.sum())} point(s) of {ax.get_title()!r}"


def test_a_legend_on_the_data_is_caught():
    # the check of the test above fails where it should: a legend drawn over the points
    fig, ax = new_figure()
    ax.plot(np.linspace(0, 1, 50), np.linspace(0, 1, 50), "o", label="data")
    leg = ax.legend(loc="center")
    rendered(fig)
    box = leg.get_window_extent(fig.canvas.get_renderer())
    pts = _data_points(ax)
    assert ((pts[:, 0] > box.x0) & (pts[:, 0] < box.x1) & (pts[:, 1] > box.y0) & (pts[:, 1] < box.y1)).any()


def test_the_style_sheet_is_in_force_at_import():
    import matplotlib as mpl

    from bbstudy.report.figures import STYLE_SHEET

    assert STYLE_SHEET.is_file()
    assert mpl.rcParams["axes.spines.top"] is False and mpl.rcParams["savefig.bbox"] == "tight"
    _, ax = plt.subplots()  # also for a figure made without new_figure
    assert not ax.spines["top"].get_visible()
