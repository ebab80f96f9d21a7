"""The stability boundaries: lambda_c against ball mass and against the
other curves' parameters, for K_low and K_high."""

from __future__ import annotations

import numpy as np

from bbstudy.report.figures import STIFFNESS_COLOURS, new_figure, outside_legend

_TYPE_MARKERS = {"neimark_sacker": "o", "flip": "s", "fold": "^"}
_SIDE_LABELS = {
    "arm_stiffness": "arm stiffness $k_r$ [N/m]",
    "contact_time": "contact time $T_c$ [s]",
    "quality_factor": "ball quality factor $Q$ [-]",
}


def _points(ax, sub, colour, label):
    ok = sub[sub.reason == "ok"]
    ax.plot(ok.parameter_value, ok.gain_critical, "-", color=colour, lw=1.2, label=label)
    for kind, g in ok.groupby("type"):
        ax.plot(g.parameter_value, g.gain_critical, _TYPE_MARKERS.get(kind, "x"), color=colour, ms=3, mfc="none")
    sw = sub[sub.reason == "switch"]
    if len(sw):
        ax.plot(sw.parameter_value, sw.gain_critical, "*", color="k", ms=9, label="type switch")


def draw_stability_boundaries(curves, fig5_gains, perturbation):
    """lambda_c(m_b) for both stiffness levels (and each target height), with Fig. 5's
    gains (lines) and Fig. 6's perturbation grid (dots) on it, the difference K_high -
    K_low, then lambda_c against k_r, T_c and Q at the configured ball.

    Parameters
    ----------
    curves : DataFrame
        From :func:`bbstudy.studies.boundaries.boundary_curves`.
    fig5_gains : sequence of float
        ``eigen_sweep.gains``.
    perturbation : dict
        The config's ``perturbation`` section (its ``gains`` and ``ball_mass`` grid).
    """
    fig, axes = new_figure(5, 1, figsize=(7.0, 16.0), layout="constrained")
    ax = axes[0]
    mass = curves[curves.curve == "ball_mass"]
    for (level, h), sub in mass.groupby(["stiffness_level", "base_target_height"], sort=True):
        k = sub.stiffness.iloc[0]
        _points(ax, sub, STIFFNESS_COLOURS.get(level, "k"), f"K = {k:g} N/m, $h_p$ = {h:g} m")
    for g in fig5_gains:
        ax.axhline(g, color="grey", lw=0.6, ls=":")
    grid = perturbation["ball_mass"]
    pm = np.linspace(grid["start"], grid["stop"], grid["num"])
    M, G = np.meshgrid(pm, perturbation["gains"])
    ax.plot(M.ravel(), G.ravel(), ".", color="tab:green", ms=2, label="Fig. 6 perturbation grid")
    ax.set_xlabel("ball mass $m_b$ [kg]")
    ax.set_ylabel(r"critical gain $\lambda_c$ [-]")
    ax.set_title(r"first loss of stability along $\lambda$ (dotted: Fig. 5's gains)", fontsize=9)
    outside_legend(ax, fontsize=7)
    ax_d = axes[1]
    for h, sub in mass[mass.reason == "ok"].groupby("base_target_height", sort=True):
        lo = sub[sub.stiffness_level == "low"].set_index("parameter_value").gain_critical
        hi = sub[sub.stiffness_level == "high"].set_index("parameter_value").gain_critical
        diff = (hi - lo).dropna()
        ax_d.plot(diff.index, diff.to_numpy(), "-k", lw=1.2, label=f"$h_p$ = {h:g} m")
    ax_d.axhline(0.0, color="grey", lw=0.8)
    ax_d.set_xlabel("ball mass $m_b$ [kg]")
    ax_d.set_ylabel(r"$\lambda_c(K_{high}) - \lambda_c(K_{low})$ [-]")
    ax_d.set_title("where a limit case of C7 could exist: above 0", fontsize=9)
    outside_legend(ax_d, fontsize=7)
    for ax_s, name in zip(axes[2:], ("arm_stiffness", "contact_time", "quality_factor"), strict=True):
        side = curves[curves.curve == name]
        for level, sub in side.groupby("stiffness_level", sort=True):
            colour = STIFFNESS_COLOURS.get(level, "k")
            _points(ax_s, sub, colour, f"K_{level}" if level else "configured ball")
        ax_s.set_xlabel(_SIDE_LABELS[name])
        ax_s.set_ylabel(r"$\lambda_c$ [-]")
        outside_legend(ax_s, fontsize=7)
    return fig
