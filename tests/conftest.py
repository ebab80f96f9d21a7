"""Shared fixtures: the default config and its parameters."""

from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def default_config():
    with (ROOT / "config.yaml").open() as fh:
        return yaml.safe_load(fh)


@pytest.fixture(scope="session")
def symbolic_map(tmp_path_factory):
    """The generated symbolic map, once per test session (a fresh cache)."""
    from bbstudy.analysis.symbolic import generate

    return generate(tmp_path_factory.mktemp("symbolic-cache"))
