"""What a rule's job imports before its stage runs, in a fresh interpreter: Snakemake's
script preamble, then what ``workflow/scripts/stage.py`` imports before it calls the
stage (``bbstudy.stages``, ``bbstudy.workflow.rule_log`` and the stage's module). The modules
(tests/workflow/test_job_imports.py) and the seconds (benchmarks/rebuild.py)."""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Mapping
from pathlib import Path

import watched  # beside this file: subprocesses under a hang guard

#: the job's imports, ``argv[1]`` the rule. First those of Snakemake's preamble (it
#: unpickles a ``snakemake.iocontainers.Snakemake`` and imports Snakemake's logger),
#: timed apart; then those of workflow/scripts/stage.py, in its order. Prints JSON.
PROBE = """
import json, sys, time
t0 = time.perf_counter()
from snakemake.logging import logger
from snakemake.iocontainers import Snakemake
t1 = time.perf_counter()
import bbstudy.stages
from bbstudy.workflow.rule_log import logged, stage_arguments, stage_name, use_threads
getattr(bbstudy.stages, stage_name(sys.argv[1], bbstudy.stages.__all__))
t2 = time.perf_counter()
print(json.dumps({"preamble": t1 - t0, "stage": t2 - t1, "modules": sorted(sys.modules)}))
"""


def job_imports(
    rule: str, src: os.PathLike | str, python: os.PathLike | str = sys.executable, env: Mapping | None = None
) -> dict:
    """The imports of a job of ``rule`` on the package in ``src`` (ahead of any installed
    one): ``preamble`` and ``stage`` [s] (Snakemake's part and the stage script's) and
    ``modules`` (every module loaded then)."""
    env = {**(os.environ if env is None else env), "PYTHONPATH": str(Path(src))}
    done = watched.run([str(python), "-c", PROBE, rule], env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.splitlines()[-1])
