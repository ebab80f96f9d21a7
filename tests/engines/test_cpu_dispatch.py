"""Another CPU's arithmetic on this one: the tests that compare the numpy engines with the
compiled and symbolic ones, and the claims' verdicts, rerun with numpy's SIMD dispatch
limited (``NPY_DISABLE_CPU_FEATURES``).

numpy picks its loops by the CPU at import (AVX-512, AVX2 and FMA3, or the baseline), and
the loops round differently in the last bit; the numba kernels do not change with it. So a
comparison that holds on this CPU only because numpy happened to run the kernels'
arithmetic would fail here, with the dispatch of a CPU that lacks those features.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
from numpy._core._multiarray_umath import __cpu_dispatch__

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import watched  # tests/watched.py: subprocesses under a hang guard

ROOT = Path(__file__).resolve().parents[2]

pytestmark = [pytest.mark.numba, pytest.mark.slow]

#: numpy's dispatch targets (its names: numpy >= 2.4 groups them by x86-64 level, older
#: releases name each feature), from the highest down to where each limit stops
AVX512 = ("AVX512", "X86_V4")  # the AVX-512 families (Skylake-X and newer)
AVX2_FMA3 = (*AVX512, "X86_V3", "AVX2", "FMA3", "F16C")  # and x86-64-v3: AVX2 and FMA3


def disabled(prefixes: tuple[str, ...]) -> list[str]:
    return [name for name in __cpu_dispatch__ if name.startswith(prefixes)]


LIMITS = {"avx512_off": disabled(AVX512), "avx2_fma3_off": disabled(AVX2_FMA3)}

#: the cross-implementation comparisons (numpy map against the compiled and symbolic ones,
#: values to a stated tolerance, statuses exactly) and the claims' rules and verdicts
TESTS = [
    "tests/engines/test_map_compiled.py",
    "tests/model/test_racket_flight.py",
    "tests/analysis/test_symbolic.py",
    "tests/claims/test_claim_rules.py",
    "tests/claims/test_claims.py",
]

# run first in the child: numpy must report the features off, or the test proves nothing
CHECK = """
import os, sys
from numpy._core._multiarray_umath import __cpu_features__
names = os.environ["NPY_DISABLE_CPU_FEATURES"].split()
on = [n for n in names if __cpu_features__.get(n)]
sys.exit(f"still dispatched: {on}" if on else 0)
"""


@pytest.mark.parametrize("limit", list(LIMITS))
def test_the_comparisons_hold_with_numpy_s_dispatch_limited(limit, compiled_kernels, tmp_path):
    names = LIMITS[limit]
    assert names, f"numpy {__cpu_dispatch__} dispatches none of the features to turn off"
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": " ".join(names)}
    check = watched.run([sys.executable, "-c", CHECK], env=env, capture_output=True, text=True)
    assert check.returncode == 0, check.stderr
    done = watched.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-m", "not dag", *TESTS],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
    )
    summary = done.stdout.strip().splitlines()[-1] if done.stdout.strip() else ""
    assert done.returncode == 0, f"{limit} ({' '.join(names)}): {summary}\n{done.stdout[-6000:]}\n{done.stderr[-2000:]}"
    assert " passed" in summary and "failed" not in summary and "error" not in summary, summary
