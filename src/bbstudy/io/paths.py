"""Every output path of a run, once: the rules, the stages, the claims and the findings
take their paths from here (relative to the run folder ``results/<run>/``); and where the
caches go.

Caches (the symbolic Jacobian, numba's compiled kernels) never go into the source tree.
The DAG's symbolic Jacobian is its rule's output, ``results/symbolic/``. Every other
cache: ``$BBSTUDY_CACHE_DIR`` if set; else, in the Snakemake DAG, ``results/cache/``
(the Snakefile sets ``BBSTUDY_CACHE_DIR`` to it for its jobs); else, for the ``bbstudy``
command, the user's cache folder ``$XDG_CACHE_HOME/bbstudy`` or ``~/.cache/bbstudy``
(:func:`user_cache_dir`; ``--cache`` of a command names another). numba's own
``NUMBA_CACHE_DIR`` wins for the compiled kernels, which go into a subfolder per
fingerprint of their sources (:func:`numba_cache_dir`).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from bbstudy.io.kernel_sources import kernel_fingerprint

#: the results root (relative to where Snakemake or the CLI runs)
RESULTS = Path("results")
#: the symbolic Jacobian's cache of the DAG, shared by every run (it depends on no config value)
SYMBOLIC_DIR = RESULTS / "symbolic"
SYMBOLIC_POINTER = SYMBOLIC_DIR / "current.json"
#: the DAG's other caches, shared by every run: numba's (``numba/``, which the first job
#: that runs the compiled kernels fills: bbstudy.stages.compiled)
CACHE_DIR = RESULTS / "cache"


def user_cache_dir(kind: str | None = None) -> Path:
    """The cache folder outside any run: ``$BBSTUDY_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/bbstudy``, else ``~/.cache/bbstudy`` (absolute); ``kind`` names
    a subfolder (``"symbolic"``, ``"numba"``). Nothing is created here."""
    root = os.environ.get("BBSTUDY_CACHE_DIR")
    if root:
        base = Path(root).expanduser()
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = (Path(xdg).expanduser() if xdg else Path.home() / ".cache") / "bbstudy"
    base = base.absolute()
    return base if kind is None else base / kind


#: the name of numba's cache folder for one fingerprint of the kernels' sources
_KEYED = re.compile(r"kernels-[0-9a-f]{16}")


def numba_cache_base() -> Path:
    """The folder of numba's caches: ``$NUMBA_CACHE_DIR`` (numba's own setting), else
    ``numba/`` of :func:`user_cache_dir` (absolute). A ``NUMBA_CACHE_DIR`` that already
    names a fingerprint's folder (a process that imported :mod:`bbstudy.engines.fast`
    sets it so for numba, and its child processes inherit it) stands for its parent."""
    explicit = os.environ.get("NUMBA_CACHE_DIR")
    if not explicit:
        return user_cache_dir("numba")
    base = Path(explicit).expanduser().absolute()
    return base.parent if _KEYED.fullmatch(base.name) else base


def numba_cache_dir() -> Path:
    """Where numba caches the compiled kernels: the folder ``kernels-<hash>`` of
    :func:`numba_cache_base`, ``<hash>`` the first 16 hex digits of the
    :func:`~bbstudy.io.kernel_sources.kernel_fingerprint`. numba checks a cached kernel
    against its own file only; this folder changes with any module whose values a kernel
    can read, so an edit there never meets machine code compiled before it. Folders of
    earlier fingerprints stay until deleted (``make clean-cache``)."""
    return numba_cache_base() / f"kernels-{kernel_fingerprint()['sha256'][:16]}"


#: table or log name -> path relative to the run folder
OUTPUTS: dict[str, str] = {
    "fig3_bounces": "fig3/bounces.parquet",
    "fig3_differences": "fig3/differences.parquet",
    "fig3_trajectories": "fig3/trajectories.mcap",
    "phase_plane_trajectories": "phase_plane/trajectories.parquet",
    "phase_plane_fixed_points": "phase_plane/fixed_points.parquet",
    "eigen_sweep": "eigen/sweep.parquet",
    "eigen_attribution": "eigen/attribution.parquet",
    "boundary_curves": "boundaries/curves.parquet",
    "boundary_criticality": "boundaries/criticality.parquet",
    "limit_cases": "perturbation/limit_cases.parquet",
    "representative_runs": "perturbation/representative_runs.parquet",
    "stability_shard": "stability/shards/region_{shard}.parquet",
    "stability_region": "stability/region.parquet",
    "stability_highest": "stability/highest.parquet",
    "stability_success": "stability/success_fraction.parquet",
    "theory_vs_simulation": "stability/theory_vs_simulation.parquet",
    "theory_vs_simulation_summary": "stability/theory_vs_simulation_summary.parquet",
    "sensitivity_journal": "sensitivity/journal.log",
    "sensitivity_trials": "sensitivity/trials.parquet",
    "sensitivity_timing": "sensitivity/trials_timing.parquet",
    "sensitivity_importances": "sensitivity/importances.parquet",
    "sensitivity_ratio": "sensitivity/importance_ratio.parquet",
    "sensitivity_partial_dependence": "sensitivity/partial_dependence.parquet",
    "sensitivity_grid": "sensitivity/grid.parquet",
    "matsuoka_calibration_check": "matsuoka/calibration_check.parquet",
    "matsuoka_calibration_report": "matsuoka/calibration_report.parquet",
    "matsuoka_calibration_trials": "matsuoka/calibration_trials.parquet",
    "matsuoka_calibrated_values": "matsuoka/calibrated_values.yaml",
    "matsuoka_shard": "matsuoka/shards/region_{shard}.parquet",
    "matsuoka_region": "matsuoka/stability_region.parquet",
    "matsuoka_highest": "matsuoka/highest.parquet",
    "matsuoka_success": "matsuoka/success_fraction.parquet",
    "matsuoka_vs_simplified": "matsuoka/fig7_vs_fig8.parquet",
    "matsuoka_vs_simplified_summary": "matsuoka/fig7_vs_fig8_summary.parquet",
    "matsuoka_floquet": "matsuoka/floquet.parquet",
    "matsuoka_floquet_multipliers": "matsuoka/floquet_multipliers.parquet",
    "floquet_vs_monte_carlo": "matsuoka/floquet_vs_monte_carlo.parquet",
    "matsuoka_bounces": "matsuoka/bounces.parquet",
    "matsuoka_trajectories": "matsuoka/trajectories.mcap",
    "reading_tables": "readings/{reading}/tables",
    "reading_claims": "readings/{reading}/claims.parquet",
    "readings_matrix": "readings/matrix.parquet",
    "readings_findings": "readings/findings.md",
    "nearest_trials": "nearest/trials.parquet",
    "nearest_pareto": "nearest/pareto.parquet",
    "nearest_table": "nearest/nearest.parquet",
    "nearest_single": "nearest/single.parquet",
    "nearest_readings": "nearest/readings.json",
    "nearest_findings": "nearest/findings.md",
    "claims_what_ifs": "claims/what_ifs.parquet",
    "claims_table": "claims/claims.parquet",
    "claims_markdown": "claims/claims.md",
    "report": "report.md",
}

#: figure name -> PNG path relative to the run folder (the PDF sits beside it)
FIGURES: dict[str, str] = {
    name: f"figures/{name}.png"
    for name in (
        "fig3",
        "fig4",
        "fig5",
        "stability_boundaries",
        "fig6",
        "fig7",
        "fig8",
        "fig7_vs_fig8",
        "matsuoka_floquet",
        "sensitivity_importances",
        "sensitivity_slices",
        "sensitivity_contour",
        "sensitivity_partial_dependence",
        "readings_matrix",
        "nearest",
    )
}


def run_dir(run: str, results: str | Path = RESULTS) -> Path:
    """The folder of run ``run``."""
    return Path(results) / run


def output(name: str, run: str | None = None, results: str | Path = RESULTS, **wildcards) -> Path:
    """Path of output ``name`` (relative to the run folder, or under ``results/<run>/``).

    Raises ``KeyError`` naming the known outputs for an unknown ``name``.
    """
    if name not in OUTPUTS:
        raise KeyError(f"unknown output {name!r}; known: {', '.join(sorted(OUTPUTS))}")
    rel = Path(OUTPUTS[name].format(**wildcards))
    return rel if run is None else run_dir(run, results) / rel


def figure(name: str, run: str | None = None, results: str | Path = RESULTS, suffix: str = ".png") -> Path:
    """Path of figure ``name`` (``.png`` or ``.pdf``)."""
    rel = Path(FIGURES[name]).with_suffix(suffix)
    return rel if run is None else run_dir(run, results) / rel
