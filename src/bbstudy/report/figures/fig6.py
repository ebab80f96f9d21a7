"""Fig. 6: apex against impact number, both stiffnesses, with the mass perturbation."""

from __future__ import annotations

from bbstudy.report.figures import STIFFNESS_COLOURS, new_figure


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
    finite = runs.apex.dropna()
    if len(finite):
        lo, hi = max(finite.min(), h - 0.5), min(finite.max(), h + 0.5)
        ax.set_ylim(min(lo, h - 2 * tolerance) - 0.02, max(hi, h + 2 * tolerance) + 0.02)
    ax.legend(fontsize=8)
    return fig
