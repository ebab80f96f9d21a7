"""Speed of the sensitivity study: the objective alone, and whole trials per second.

Run by hand: ``.venv/bin/python benchmarks/bench_sensitivity.py``. Prints

* the objective (one fixed point + one symbolic Jacobian) per parameter set, single and
  batched (:func:`bbstudy.studies.sensitivity.evaluate_batch`, the sweeps' path);
* a sequential study of the config's ``sensitivity.trials`` in a journal file: trials
  per second (sampler, storage and objective together) and the objective's share.

Pins numpy to one thread so the numbers are per core.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import tempfile
import time
from pathlib import Path

import numpy as np

from bbstudy.analysis.symbolic import generate
from bbstudy.config import load_config
from bbstudy.studies import sensitivity as sens

ROOT = Path(__file__).resolve().parents[1]


def main():
    cfg = load_config()
    cache = Path(tempfile.mkdtemp(prefix="bbstudy-bench-"))
    sym = generate(cache)
    space = sens.search_space(cfg)
    draws = sens.uniform_samples(cfg, space, 400, np.random.default_rng(0))
    sets = [{k: float(v[i]) for k, v in draws.items()} for i in range(400)]
    sens.evaluate_parameters(cfg, sets[0], sym)  # warm-up
    t0 = time.perf_counter()
    for values in sets:
        sens.evaluate_parameters(cfg, values, sym)
    single = (time.perf_counter() - t0) / len(sets)
    t0 = time.perf_counter()
    sens.evaluate_batch(cfg, draws, sym)
    batched = (time.perf_counter() - t0) / len(sets)
    print(f"objective, one parameter set at a time: {1e3 * single:.2f} ms ({1 / single:.0f} /s)")
    print(f"objective, batched (400 sets):          {1e3 * batched:.3f} ms per set ({1 / batched:.0f} /s)")
    n = int(cfg["sensitivity"]["trials"])
    with tempfile.TemporaryDirectory() as tmp:
        report = sens.run_study(cfg, sens.parse_storage(None, tmp), n, cache_dir=cache)
    print(
        f"sequential study, journal file, {n} trials: {report.seconds:.2f} s = {report.trials_per_second:.1f} "
        f"trials/s; objective {report.objective_ms:.2f} ms/trial "
        f"({100 * report.objective_seconds / report.seconds:.0f} % of the time; the rest is TPE and the storage)"
    )


if __name__ == "__main__":
    main()
