"""Fig. 4: phase plane (A_k, v_b(k)) of map trajectories at K_low and K_high."""

from __future__ import annotations

from bbstudy.report.figures import STIFFNESS_COLOURS, new_figure, outside_legend


def draw_fig4(trajectories, fixed_points):
    """Map trajectories converging to their fixed points, both stiffnesses.

    Parameters
    ----------
    trajectories, fixed_points : DataFrame
        From :func:`bbstudy.studies.sweeps.phase_plane_tables`.
    """
    fig, ax = new_figure()
    for (level, start), grp in trajectories.groupby(["stiffness_level", "start"]):
        col = STIFFNESS_COLOURS[level]
        k = grp.stiffness.iloc[0]
        ax.plot(
            grp.amplitude,
            grp.v_b,
            "-o",
            color=col,
            alpha=0.7,
            mfc="none",
            label=f"K = {k:g} N/m ({level})" if start == 0 else None,
        )
    for _, fp in fixed_points.iterrows():
        ax.plot(
            fp.A,
            fp.V,
            "*",
            ms=14,
            color=STIFFNESS_COLOURS[fp.stiffness_level],
            mec="k",
            label=f"fixed point, {fp.stiffness_level}: A = {fp.A:.5f} m",
        )
    ax.set_xlabel("racket amplitude $A_k$ [m]")
    ax.set_ylabel("ball velocity after contact $v_b(k)$ [m/s]")
    ax.set_title("Fig. 4: phase plane of the discretized map")
    outside_legend(ax)
    return fig
