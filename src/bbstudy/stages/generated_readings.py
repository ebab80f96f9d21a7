"""The nearest model's generated readings as the DAG reads them back (the checkpoint
nearest's ``nearest/readings.json``). Light: the Snakefile imports it at parse time."""

from __future__ import annotations

import json
from pathlib import Path

from bbstudy.stages.common import PathLike
from bbstudy.studies.nearest.readings import PREFIX

__all__ = ["read_nearest_readings"]


def read_nearest_readings(path: PathLike) -> dict[str, dict[str, object]]:
    """The readings file of :func:`bbstudy.stages.nearest` (``nearest_<target>`` ->
    dotted overrides).

    Raises ``ValueError`` for a file that is not such a mapping."""
    data = json.loads(Path(path).read_text(encoding="utf-8"))
    if not isinstance(data, dict) or not all(
        isinstance(k, str) and k.startswith(PREFIX) and isinstance(v, dict) for k, v in data.items()
    ):
        raise ValueError(f"{path}: not a mapping of {PREFIX}<target> readings to their overrides")
    return data
