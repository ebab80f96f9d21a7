"""Figures of the paper, drawn only from cached tables (one function per figure).

Each ``draw_*`` function takes DataFrames and returns a matplotlib Figure; saving (PNG
and PDF, atomically) is :func:`save_figure`. The Agg backend is forced so figures render
on machines without a display (CI, cluster nodes).
"""

from __future__ import annotations

import matplotlib as mpl

mpl.use("Agg")

import matplotlib.pyplot as plt

from bbstudy.io.atomic import atomic_output

#: one consistent style for every figure
STYLE = {
    "figure.figsize": (6.4, 4.2),
    "figure.dpi": 100,
    "savefig.dpi": 150,
    "font.size": 10,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "legend.frameon": False,
    "lines.linewidth": 1.4,
    "lines.markersize": 4,
    # fixed metadata so PDF/PNG bytes do not depend on the date
    "pdf.compression": 6,
}

#: colours of the two stiffnesses, as in the paper (red high, blue low)
STIFFNESS_COLOURS = {"low": "tab:blue", "high": "tab:red"}


def new_figure(nrows=1, ncols=1, **kwargs):
    """A figure and axes in the project's style."""
    with plt.style.context(STYLE):
        return plt.subplots(nrows, ncols, **kwargs)


def save_figure(fig, stem_or_paths):
    """Save ``fig`` as PNG and PDF (atomic writes, no creation date in the metadata).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    stem_or_paths : str or list of str
        ``"results/x/fig3"`` (writes ``.png`` and ``.pdf``) or explicit paths.
    """

    paths = [f"{stem_or_paths}.png", f"{stem_or_paths}.pdf"] if isinstance(stem_or_paths, str) else list(stem_or_paths)
    for path in paths:
        fmt = str(path).rsplit(".", 1)[-1]
        meta = {"CreationDate": None} if fmt == "pdf" else {"Software": None}
        with atomic_output(path) as tmp, plt.style.context(STYLE):
            fig.savefig(tmp, format=fmt, metadata=meta, bbox_inches="tight")
    plt.close(fig)
