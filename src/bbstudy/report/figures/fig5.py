"""Fig. 5: largest eigenvalue modulus against ball mass, K_low against K_high."""

from __future__ import annotations

from bbstudy.report.figures import STIFFNESS_COLOURS, new_figure, outside_legend


def draw_fig5(sweep, target_height=None):
    """Spectral radius of the reduced map's Jacobian at its fixed point.

    Parameters
    ----------
    sweep : DataFrame
        From :func:`bbstudy.studies.sweeps.eigen_sweep_table`.
    target_height : float, optional
        Which ``h_p`` to draw (the first of the grid by default).
    """
    h = sweep.target_height.iloc[0] if target_height is None else target_height
    data = sweep[sweep.target_height == h]
    fig, (ax, ax_r) = new_figure(2, 1, figsize=(6.4, 6.0), sharex=True, height_ratios=[2, 1])
    markers = ["o", "s", "^", "D", "v", "P"]
    for i, (gain, grp) in enumerate(data.groupby("gain")):
        for level in ("low", "high"):
            sub = grp[grp.stiffness_level == level]
            ax.plot(
                sub.ball_mass,
                sub.spectral_radius,
                "-" + markers[i % 6],
                color=STIFFNESS_COLOURS[level],
                mfc="none",
                label=f"$\\lambda$ = {gain:g}, K = {sub.stiffness.iloc[0]:g} N/m",
            )
        lo = grp[grp.stiffness_level == "low"].set_index("ball_mass").spectral_radius
        hi = grp[grp.stiffness_level == "high"].set_index("ball_mass").spectral_radius
        ax_r.plot(
            lo.index, 100 * (hi - lo) / lo, "-" + markers[i % 6], color="k", mfc="none", label=f"$\\lambda$ = {gain:g}"
        )
    ax.axhline(1.0, color="grey", lw=0.8, ls="--")
    ax.set_ylabel("largest eigenvalue modulus [-]")
    ax.set_title(f"Fig. 5: stability of the fixed point ($h_p$ = {h:g} m)")
    outside_legend(ax, fontsize=7)
    ax_r.axhline(0.0, color="grey", lw=0.8)
    ax_r.set_xlabel("ball mass $m_b$ [kg]")
    ax_r.set_ylabel("high vs low [%]")
    outside_legend(ax_r, fontsize=7)
    return fig
