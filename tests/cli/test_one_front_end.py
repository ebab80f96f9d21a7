"""One front end: a command calls the stage its rule calls, with the same names.

The model, engine and contact-end names come from one registry (bbstudy.model.registry);
``bbstudy stability-region`` writes the rows (and records the seed) of the pipeline's
shard stage for the same ball mass, for either racket model.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from bbstudy import stages
from bbstudy.cli import build_parser
from bbstudy.config import load_config, load_schema
from bbstudy.engines import ode
from bbstudy.io.tables import read_table
from bbstudy.model import registry
from bbstudy.studies.grids import linear_grid


def test_the_schema_names_the_registry_contact_ends():
    schema = load_schema()["properties"]["simulation"]["properties"]["contact_end"]
    assert tuple(schema["enum"]) == registry.CONTACT_ENDS
    assert ode.CONTACT_ENDS is registry.CONTACT_ENDS


def test_every_engine_of_the_registry_is_an_engine_of_the_cli(tmp_path):
    parser = build_parser()
    out = str(tmp_path / "t.parquet")
    for model in registry.MODELS:
        for engine in registry.engines_of(model):
            for end in registry.CONTACT_ENDS:
                args = parser.parse_args(
                    [
                        "simulate",
                        "--model",
                        model,
                        "--engine",
                        engine,
                        "--bounces",
                        "1",
                        "--contact-end",
                        end,
                        "--out",
                        out,
                    ]
                )
                assert (args.model, args.engine, args.contact_end) == (model, engine, end)
    assert registry.ALL_ENGINES == ("map", "ode", "fast", "exact")


def test_every_stage_is_exported_by_name():
    for name in stages.__all__:
        assert callable(getattr(stages, name)), name
    with pytest.raises(AttributeError, match="no stage"):
        stages.no_such_stage  # noqa: B018


SMALL = {
    "sinus": ["stability_region.ball_mass.num=3", "stability_region.target_height.num=4", "starts.count=3"],
    "matsuoka": [
        "matsuoka.stability_region.ball_mass.num=3",
        "matsuoka.stability_region.target_height.num=2",
        "matsuoka.start.count=2",
    ],
}


@pytest.mark.cli
@pytest.mark.parametrize(
    ("model", "shard_stage", "section"),
    [
        pytest.param("sinus", "stability_region_shard", ("stability_region",), marks=pytest.mark.numba),
        pytest.param("matsuoka", "matsuoka_stability_shard", ("matsuoka", "stability_region"), marks=pytest.mark.numba),
    ],
)
def test_stability_region_command_is_the_shard_stage(tmp_path, model, shard_stage, section):
    sets = [a for s in SMALL[model] for a in ("--set", s)]
    cfg = load_config(overrides=SMALL[model])
    grid = cfg
    for key in section:
        grid = grid[key]
    masses = linear_grid(grid["ball_mass"])
    cli_out, shard_out = tmp_path / "cli.parquet", tmp_path / "shard.parquet"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "bbstudy",
            "stability-region",
            "--model",
            model,
            "--ball-mass",
            repr(float(masses[1])),
            "--out",
            str(cli_out),
            *sets,
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    # shard 1 of as many shards as masses: the second mass alone
    getattr(stages, shard_stage)(stage={}, config=cfg, shards=len(masses), shard="1", region=shard_out)
    cli, cli_prov = read_table(cli_out)
    shard, shard_prov = read_table(shard_out)
    assert cli.equals(shard)
    assert cli_prov["bbstudy.seed"] == shard_prov["bbstudy.seed"] == str(cfg["seed"])  # the root seed, both
    assert cli_prov["bbstudy.stage"] == shard_prov["bbstudy.stage"]
    assert cli_prov["bbstudy.command"] == "stability-region" and cli_prov["bbstudy.model"] == model
