"""Fig. 6: apex against impact number, both stiffnesses, with the mass perturbation."""

from __future__ import annotations

import numpy as np

from bbstudy.report.figures import STIFFNESS_COLOURS, new_figure, outside_legend


def draw_fig6(runs, case, tolerance, perturbed_impact):
    """Apex sequences of the representative (or closest) limit case.

    Parameters
    ----------
    runs : DataFrame
        ``stiffness_level, stiffness, k, apex`` (:func:`bbstudy.studies.perturbation.perturbed_runs`).
    case : mapping
        The grid point: ``gain``, ``target_height``, ``ball_mass``, ``case``, ``is_limit_case``.
    tolerance : float
        Success band half-width [m].
    perturbed_impact : int
        First impact with the heavier ball.
    """
    fig, ax = new_figure()
    markers = {"low": "o", "high": "D"}
    for level, grp in runs.groupby("stiffness_level"):
        ax.plot(
            grp.k,
            grp.apex,
            markers[level],
            color=STIFFNESS_COLOURS[level],
            mfc="none",
            label=f"K = {grp.stiffness.iloc[0]:g} N/m ({level})",
        )
    h = case["target_height"]
    ax.axhspan(h - tolerance, h + tolerance, color="grey", alpha=0.2, label=f"target $\\pm$ {tolerance * 100:g} cm")
    ax.axvline(perturbed_impact - 0.5, color="k", ls="--", lw=0.8, label="mass perturbation")
    title = "Fig. 6: limit case" if case["is_limit_case"] else "Fig. 6: NO limit case in the grid; closest case shown"
    ax.set_title(
        f"{title}\n$\\lambda$ = {case['gain']:g}, $h_p$ = {h:g} m, $m_b$ = {case['ball_mass'] * 1000:.0f} g "
        f"({case['case'].replace('_', ' ')})",
        fontsize=9,
    )
    ax.set_xlabel("impact number $k$ [-]")
    ax.set_ylabel("ball apex $h_a(k)$ [m]")
    # every finite apex in view (a diverging run included), and the target band
    finite = runs.apex[np.isfinite(runs.apex)]
    lo = min([h - 2 * tolerance, *finite.nsmallest(1)])
    hi = max([h + 2 * tolerance, *finite.nlargest(1)])
    pad = 0.05 * (hi - lo)
    ax.set_ylim(lo - pad, hi + pad)
    outside_legend(ax)
    return fig
