"""Fig. 3: racket amplitude A_k, continuous simulator (lines) against the map (points)."""

from __future__ import annotations

import numpy as np

from bbstudy.report.figures import new_figure, outside_legend


def draw_fig3(bounces, contact_end="separation"):
    """Draw Fig. 3 from the Fig. 3 bounce table (:func:`bbstudy.studies.experiments.fig3_tables`).

    Top: ``A_k`` [m] against ``k`` for each gain (colour) and start (marker), continuous
    simulator with ``contact_end`` as lines, map as points. Bottom: the absolute
    difference to the map for both contact ends (log scale).
    """
    fig, (ax, ax_d) = new_figure(2, 1, figsize=(6.4, 6.4), sharex=True, height_ratios=[2, 1])
    gains = sorted(bounces.gain.unique())
    colours = dict(
        zip(gains, ["tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink"] * 3, strict=False)
    )
    markers = ["o", "s", "^", "D", "v", "P"]
    for (gain, start), grp in bounces.groupby(["gain", "start"]):
        col, mk = colours[gain], markers[int(start) % len(markers)]
        mp = grp[grp.engine == "map"]
        ode = grp[(grp.engine == "ode") & (grp.contact_end == contact_end)]
        ax.plot(
            ode.k, ode.amplitude, "-", color=col, label=f"continuous, $\\lambda$ = {gain:g}" if start == 0 else None
        )
        ax.plot(
            mp.k, mp.amplitude, mk, color=col, mfc="none", label=f"map, start {start}" if gain == gains[0] else None
        )
        # the fixed contact end (dotted) for comparison, unless it is the run's own end
        ends = [("fixed", ":")] * (contact_end != "fixed") + [(contact_end, "-")]
        for end, ls in ends:
            sub = grp[(grp.engine == "ode") & (grp.contact_end == end)]
            if len(sub):
                diff = np.abs(sub.amplitude_difference.to_numpy())
                ax_d.semilogy(
                    sub.k,
                    np.maximum(diff, 1e-17),
                    ls,
                    color=col,
                    label=f"{end} contact end" if (gain == gains[0] and start == 0) else None,
                )
    ax.set_ylabel("racket amplitude $A_k$ [m]")
    ax.set_title("Fig. 3: map (points) against continuous DOP853 simulation (lines)")
    outside_legend(ax)
    ax_d.set_xlabel("bounce $k$ [-]")
    ax_d.set_ylabel("$|A_k^{cont} - A_k^{map}|$ [m]")
    outside_legend(ax_d)
    return fig
