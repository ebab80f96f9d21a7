"""Figures of the paper, drawn only from cached tables (one function per figure).

Each ``draw_*`` function takes DataFrames and returns a matplotlib Figure; saving (PNG
and PDF, atomically) is :func:`save_figure`. The Agg backend is forced so figures render
on machines without a display (CI, cluster nodes).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib as mpl

mpl.use("Agg")

import matplotlib.pyplot as plt

from bbstudy.io.atomic import atomic_output

#: the style sheet of every figure (matplotlibrc syntax), applied here, at import, so
#: that every part of every figure (created, drawn or saved) is in it
STYLE_SHEET = Path(__file__).with_name("bbstudy.mplstyle")
plt.style.use(STYLE_SHEET)

#: colours of the two stiffnesses, as in the paper (red high, blue low)
STIFFNESS_COLOURS = {"low": "tab:blue", "high": "tab:red"}


def new_figure(nrows=1, ncols=1, **kwargs):
    """A figure and axes (the style sheet is in force since import)."""
    return plt.subplots(nrows, ncols, **kwargs)


def outside_legend(ax, **kwargs):
    """The legend to the right of the axes, where it cannot hide data."""
    return ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, **kwargs)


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
        with atomic_output(path) as tmp:
            fig.savefig(tmp, format=fmt, metadata=meta)
    plt.close(fig)
