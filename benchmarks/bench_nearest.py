"""Speed of the nearest model's search: one margin evaluation, and whole trials.

Run by hand: ``.venv/bin/python benchmarks/bench_nearest.py``. Prints the wall and CPU
time of one evaluation of every cheap claim's margin (the eigen grid at both
stiffnesses, the default fixed points, the boundary band; the fast path of
:mod:`bbstudy.claims.margins`) at the configured model and at random points of the
search space, the eigen grid alone, the spec metrics' path on the same grid, and a
search of ``nearest.trials`` trials for C5 in a journal file.

Pins numpy to one thread so the numbers are per core.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import contextlib
import tempfile
import time
from pathlib import Path

import numpy as np

from bbstudy.analysis.symbolic import generate
from bbstudy.claims import margins
from bbstudy.claims.nearest import evaluator
from bbstudy.config import load_config
from bbstudy.studies.nearest import cheap, search, space


def _timed(f, points):
    wall, cpu = [], []
    for p in points:
        t, c = time.perf_counter(), time.process_time()
        with contextlib.suppress(ValueError):  # an invalid point: its time counts all the same
            f(p)
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return 1e3 * np.median(wall), 1e3 * np.median(cpu)


def main():
    cfg = load_config()
    cache = Path(tempfile.mkdtemp(prefix="bbstudy-bench-"))
    sym = generate(cache)
    dims = space.dimensions(cfg)
    reference = space.reference_values(cfg, dims)
    rng = np.random.default_rng(0)
    points = [
        {**reference, **{d.key: d.at(float(rng.uniform())) for d in dims if not d.categorical}} for _ in range(40)
    ]
    every = evaluator(cfg, sym)
    grid_only = evaluator(cfg, sym, claims=("C2", "C3", "C5", "C6"))
    every(reference)  # warm-up
    for name, f in (("every cheap margin", every), ("the eigen grid's claims", grid_only)):
        for label, pts in (("configured model", [reference] * 20), ("random points", points)):
            wall, cpu = _timed(f, pts)
            print(f"{name}, {label}: {wall:.1f} ms wall, {cpu:.1f} ms CPU (median)")
    grid = cheap.cheap_grid(cfg, sym)
    wall, cpu = _timed(lambda _: margins.claim_margins(grid.tables(), cfg["claims"]), [None] * 5)
    print(f"the spec metrics' path on one grid (tables and metrics): {wall:.1f} ms wall, {cpu:.1f} ms CPU")
    journal = cache / "journal.log"
    t = time.perf_counter()
    report = search.run_search(cfg, journal, "C5", every)
    print(
        f"search C5: {report.total} trials in {time.perf_counter() - t:.1f} s, "
        f"{report.evaluation_ms:.1f} ms per evaluation (wall)"
    )


if __name__ == "__main__":
    main()
