"""Figures of the sensitivity study (paper IV.A.2), drawn from its cached tables only.

``draw_importances`` (bar chart, both evaluators: the mean over the studies, whiskers
from the smallest to the largest study's), ``draw_slices`` (spectral radius against each
searched parameter, study 0's trials), ``draw_contour`` (lambda against stiffness: study
0's trials and a grid at the config defaults) and ``draw_partial_dependence`` (the
spectral radius along lambda and along the stiffness; its trial bins average every
study's trials). A table without a ``study`` column is one study.
"""

from __future__ import annotations

import numpy as np

from bbstudy.report.figures import new_figure, outside_legend
from bbstudy.studies.sensitivity import (
    EVALUATORS,
    LABELS,
    PARAMETERS,
    PD_PARAMETERS,
    search_space,
)

EVALUATOR_LABELS = {"fanova": "fANOVA", "ped_anova": "PED-ANOVA"}
EVALUATOR_COLOURS = {"fanova": "tab:purple", "ped_anova": "tab:orange"}
METHOD_STYLES = {
    "uniform_average": {"color": "k", "ls": "-", "label": "mean over uniform draws of the other parameters"},
    "sweep_at_defaults": {"color": "tab:green", "ls": "--", "label": "sweep, other parameters at the config defaults"},
    "trial_bins": {"color": "tab:blue", "ls": "none", "marker": "o", "label": "binned means of the completed trials"},
}


def _fmt_ratio(r):
    return "inf" if np.isinf(r) else f"{r:.3g}"


def _with_study(table):
    """``table`` with a ``study`` column (0 where it has none)."""
    return table if "study" in table.columns else table.assign(study=0)


def _first_study(trials):
    """Study 0's trials, and the words the title adds when there are several studies."""
    trials = _with_study(trials)
    n = trials.study.nunique()
    return trials[trials.study == 0], (f", study 0 of {n}" if n > 1 else "")


def draw_importances(importances, ratio):
    """Normalised importances per parameter, fANOVA and PED-ANOVA side by side: with
    several studies the mean over them, whiskers from the smallest to the largest
    study's importance, and the ratio's mean and range.

    Parameters
    ----------
    importances : DataFrame
        :func:`bbstudy.studies.sensitivity.importance_table`.
    ratio : DataFrame
        :func:`bbstudy.studies.sensitivity.importance_ratio_table`.
    """
    fig, ax = new_figure(figsize=(6.4, 4.4))
    importances, ratio = _with_study(importances), _with_study(ratio)
    if importances.empty or importances.importance.isna().all():
        ax.text(
            0.5, 0.5, "no importances: fewer than 2 completed trials", ha="center", va="center", transform=ax.transAxes
        )
        ax.set_axis_off()
        return fig
    n_studies = importances.study.nunique()
    stats = importances.groupby(["evaluator", "parameter"]).importance.agg(["mean", "min", "max"])
    first = stats.loc[EVALUATORS[0], "mean"] if EVALUATORS[0] in stats.index else {}
    order = sorted(PARAMETERS, key=lambda p: -float(first.get(p, 0.0)))
    y = np.arange(len(order))
    h = 0.8 / len(EVALUATORS)
    for i, name in enumerate(EVALUATORS):
        if name not in stats.index:
            continue
        sub = stats.loc[name].reindex(order)
        vals = sub["mean"].to_numpy(float)
        spread = None
        if n_studies > 1:  # whiskers: the smallest and the largest study's importance
            spread = np.vstack([vals - sub["min"].to_numpy(float), sub["max"].to_numpy(float) - vals])
        ax.barh(
            y + (i - (len(EVALUATORS) - 1) / 2) * h,
            vals,
            height=h,
            xerr=spread,
            error_kw={"ecolor": "0.25", "elinewidth": 0.8, "capsize": 2},
            color=EVALUATOR_COLOURS[name],
            label=EVALUATOR_LABELS[name],
        )
    ax.set_yticks(y, [LABELS[p] for p in order])
    ax.invert_yaxis()
    ax.set_xlabel("importance for the spectral radius (normalised per evaluator) [-]")
    lo, hi = int(importances.n_complete.min()), int(importances.n_complete.max())
    if n_studies > 1:
        trials = f"{lo}" if lo == hi else f"{lo} to {hi}"
        ax.set_title(
            f"Which parameters move the largest eigenvalue\n({n_studies} studies of {trials} completed trials)"
        )
    else:
        ax.set_title(f"Which parameters move the largest eigenvalue ({hi} completed trials)")
    if len(ratio):
        lines = []
        for name in EVALUATORS:
            r = ratio[ratio.evaluator == name].ratio.to_numpy(float)
            if not r.size:
                continue
            text = f"{EVALUATOR_LABELS[name]}: {_fmt_ratio(float(np.mean(r)))}"
            if r.size > 1:
                text += f" ({_fmt_ratio(float(np.min(r)))} to {_fmt_ratio(float(np.max(r)))})"
            lines.append(text)
        head = "importance($\\lambda$) / importance($k_r$)" + (
            f",\nmean (range) over {n_studies} studies:" if n_studies > 1 else ":"
        )
        text = head + "\n" + "\n".join(lines)
        ax.text(
            1.02,
            0.0,
            text,
            transform=ax.transAxes,
            ha="left",
            va="bottom",
            fontsize=8,
            bbox={"boxstyle": "round", "fc": "white", "ec": "0.7"},
        )
    outside_legend(ax)
    return fig


def draw_slices(trials, cfg):
    """Spectral radius against each searched parameter, one panel each (Optuna's slice
    plot), of study 0's trials.

    Parameters
    ----------
    trials : DataFrame
        :func:`bbstudy.studies.sensitivity.trials_tables` (the first table).
    cfg : dict
        The config of the study (the table's provenance), for the search ranges.
    """
    trials, of_study = _first_study(trials)
    space = search_space(cfg)
    fig, axes = new_figure(2, 4, figsize=(12.0, 6.0), sharey=True, layout="constrained")
    done = trials[trials.state == "COMPLETE"]
    failed = trials[trials.state == "FAIL"]
    sc = None
    for ax, name in zip(axes.flat, PARAMETERS, strict=False):  # 8 axes, 7 parameters: the last is the histogram
        sc = ax.scatter(done[name], done.spectral_radius, c=done.number, cmap="viridis", s=9, lw=0)
        if len(failed):
            ax.plot(failed[name], np.zeros(len(failed)), "|", color="tab:red", ms=8, label=f"failed ({len(failed)})")
        ax.axhline(1.0, color="grey", lw=0.8, ls="--")
        d = space[name]
        if d.log:
            ax.set_xscale("log")
        ax.set_xlim(d.low, d.high)
        ax.set_xlabel(LABELS[name])
    for ax in axes[:, 0]:
        ax.set_ylabel("spectral radius [-]")
    last = axes.flat[len(PARAMETERS)]
    if len(done):
        last.hist(done.spectral_radius, bins=30, orientation="horizontal", color="0.6")
    last.axhline(1.0, color="grey", lw=0.8, ls="--")
    last.set_xlabel("completed trials")
    if sc is not None and len(done):
        fig.colorbar(sc, ax=axes, label="trial number", shrink=0.8)
    if len(failed):
        fig.legend(*axes.flat[0].get_legend_handles_labels(), loc="outside right upper", fontsize=7)
    fig.suptitle(
        f"Spectral radius at the fixed point against each parameter ({len(done)} completed, "
        f"{len(failed)} failed trials{of_study})"
    )
    return fig


def draw_contour(trials, grid, cfg):
    """lambda against stiffness: study 0's completed trials (left), a grid at the defaults
    (right).

    The trials vary every other parameter too, so the left panel is a projection
    (as Optuna's contour plot); the right one holds the others at the config values.
    The bold line is the stability boundary, spectral radius 1.
    """
    trials, of_study = _first_study(trials)
    space = search_space(cfg)
    fig, (ax_t, ax_g) = new_figure(1, 2, figsize=(11.0, 4.8), sharey=True, layout="constrained")
    done = trials[trials.state == "COMPLETE"]
    values = np.concatenate([done.spectral_radius.to_numpy(float), grid.spectral_radius.to_numpy(float)])
    values = values[np.isfinite(values)]
    lo, hi = (float(values.min()), float(values.max())) if values.size else (0.0, 1.0)
    levels = np.linspace(lo, hi if hi > lo else lo + 1e-9, 21)
    cs = None
    if len(done) >= 3:
        try:
            cs = ax_t.tricontourf(done.arm_stiffness, done.gain, done.spectral_radius, levels=levels, cmap="viridis")
            if lo < 1.0 < hi:
                ax_t.tricontour(
                    done.arm_stiffness, done.gain, done.spectral_radius, levels=[1.0], colors="w", linewidths=1.6
                )
        except (ValueError, RuntimeError):  # degenerate triangulation (few or collinear trials)
            cs = None
    ax_t.plot(done.arm_stiffness, done.gain, ".", color="k", ms=2, alpha=0.5)
    ax_t.set_title(f"{len(done)} completed trials{of_study} (other parameters vary)", fontsize=9)
    g = np.unique(grid.gain.to_numpy(float))
    k = np.unique(grid.arm_stiffness.to_numpy(float))
    Z = grid.sort_values(["gain", "arm_stiffness"]).spectral_radius.to_numpy(float).reshape(len(g), len(k))
    cg = ax_g.contourf(k, g, Z, levels=levels, cmap="viridis")
    if np.nanmin(Z) < 1.0 < np.nanmax(Z):
        ax_g.contour(k, g, Z, levels=[1.0], colors="w", linewidths=1.6)
    ax_g.set_title("grid, other parameters at the config defaults", fontsize=9)
    for ax in (ax_t, ax_g):
        ax.set_xlabel(LABELS["arm_stiffness"])
        if space["arm_stiffness"].log:
            ax.set_xscale("log")
        ax.set_xlim(space["arm_stiffness"].low, space["arm_stiffness"].high)
        ax.grid(False)
    ax_t.set_ylabel(LABELS["gain"])
    ax_t.set_ylim(space["gain"].low, space["gain"].high)
    fig.colorbar(
        cs if cs is not None else cg, ax=(ax_t, ax_g), label="spectral radius [-] (white line: 1)", format="%.2f"
    )
    fig.suptitle("Spectral radius at the fixed point over $\\lambda$ and the arm stiffness")
    return fig


def draw_partial_dependence(pd_table, cfg):
    """Spectral radius along lambda and along the stiffness, three estimates each (the
    trial bins average the trials of every study).

    Parameters
    ----------
    pd_table : DataFrame
        :func:`bbstudy.studies.sensitivity.partial_dependence_table`.
    cfg : dict
        The study's config, for the search ranges.
    """
    space = search_space(cfg)
    params = [p for p in PD_PARAMETERS if (pd_table.parameter == p).any()]
    fig, axes = new_figure(
        1, max(len(params), 1), figsize=(11.0, 4.6), sharey=True, squeeze=False, layout="constrained"
    )
    for ax, param in zip(axes.flat, params, strict=False):  # one empty axis when there is no parameter
        sub = pd_table[pd_table.parameter == param]
        for method, style in METHOD_STYLES.items():
            m = sub[sub.method == method].sort_values("x")
            if m.empty:
                continue
            if method == "trial_bins":
                ax.errorbar(
                    m.x,
                    m.spectral_radius,
                    yerr=m["std"],
                    color=style["color"],
                    ls="none",
                    marker=style["marker"],
                    ms=4,
                    capsize=2,
                    label=style["label"],
                )
            else:
                ax.plot(m.x, m.spectral_radius, color=style["color"], ls=style["ls"], label=style["label"])
            if method == "uniform_average":
                ax.fill_between(m.x, m.q10, m.q90, color="k", alpha=0.12, lw=0, label="10-90 % of the uniform draws")
        ax.axhline(1.0, color="grey", lw=0.8, ls="--")
        d = space[param]
        if d.log:
            ax.set_xscale("log")
        ax.set_xlim(d.low, d.high)
        ax.set_xlabel(LABELS[param])
    axes.flat[0].set_ylabel("spectral radius at the fixed point [-]")
    fig.legend(*axes.flat[0].get_legend_handles_labels(), loc="outside right upper", fontsize=7)
    fig.suptitle("Dependence of the largest eigenvalue on $\\lambda$ and on the arm stiffness")
    return fig
