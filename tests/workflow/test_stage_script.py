"""The one script of every rule (workflow/scripts/stage.py): the keyword arguments it
passes to ``bbstudy.stages.<rule name>`` (bbstudy.workflow.rule_log.stage_arguments), and that
every rule of the DAG has its stage."""

from __future__ import annotations

import inspect
import re
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
from snakemake.iocontainers import InputFiles, OutputFiles, Params, Wildcards

from bbstudy import stages
from bbstudy.workflow.rule_log import stage_arguments, stage_name

ROOT = Path(__file__).resolve().parents[2]


def namedlist(cls, items, names):
    """A Snakemake Namedlist as a rule's job gets it: ``names`` maps a name to an index or
    to an (start, end) range."""
    nl = cls(items)
    for name, index in names.items():
        start, end = index if isinstance(index, tuple) else (index, None)
        nl._set_name(name, start, end)
    return nl


def job(rule, params=(), inputs=(), outputs=(), wildcards=(), config=None):
    def split(pairs):
        items, names = [], {}
        for name, value in pairs:
            if isinstance(value, list):
                names[name] = (len(items), len(items) + len(value))
                items += value
            else:
                names[name] = len(items)
                items.append(value)
        return items, names

    return SimpleNamespace(
        rule=rule,
        config=config or {"run": "x"},
        params=namedlist(Params, *split(params)),
        input=namedlist(InputFiles, *split(inputs)),
        output=namedlist(OutputFiles, *split(outputs)),
        wildcards=namedlist(Wildcards, *split(wildcards)),
    )


def test_named_params_inputs_outputs_wildcards_and_the_config():
    smk = job(
        "stability_region_merge",
        params=[("stage", {"seed": 1}), ("levels", 2)],
        inputs=[("shards", ["a.parquet", "b.parquet"])],
        outputs=[("region", "r.parquet"), ("highest", "h.parquet")],
        wildcards=[("shard", "0")],
        config={"run": "x", "seed": 1},
    )
    kwargs = stage_arguments(smk)
    assert kwargs == {
        "stage": {"seed": 1},
        "levels": 2,
        "shards": ["a.parquet", "b.parquet"],
        "region": "r.parquet",
        "highest": "h.parquet",
        "shard": "0",
        "config": {"run": "x", "seed": 1},
    }
    assert type(kwargs["region"]) is str and type(kwargs["shards"]) is list


def test_the_config_only_with_a_stage_slice():
    kwargs = stage_arguments(
        job(
            "fig8_figure",
            inputs=[("highest", "h.parquet"), ("success", "s.parquet")],
            outputs=[("png", "f.png"), ("pdf", "f.pdf")],
        )
    )
    assert kwargs == {"highest": "h.parquet", "success": "s.parquet", "png": "f.png", "pdf": "f.pdf"}
    inspect.signature(stages.fig8_figure).bind(**kwargs)


@pytest.mark.parametrize(
    ("rule", "stage"),
    [
        ("fig3_figure", "fig3_figure"),
        ("bbstudy_fig3_figure", "fig3_figure"),
        ("bbstudy_sensitivity_importances_figure", "sensitivity_importances_figure"),
        ("bb_claims", "claims"),
        ("xmatsuoka_stability_merge", "matsuoka_stability_merge"),
    ],
)
def test_a_rule_under_a_module_prefix_finds_its_stage(rule, stage):
    assert stage_name(rule, stages.__all__) == stage


def test_a_rule_without_a_stage_is_refused():
    with pytest.raises(LookupError, match="no stage"):
        stage_name("bbstudy_all", stages.__all__)


def test_a_name_twice_is_refused():
    with pytest.raises(TypeError, match="named like another argument"):
        stage_arguments(job("x", inputs=[("table", "a")], outputs=[("table", "b")]))


def test_an_unnamed_entry_is_refused():
    smk = job("x", outputs=[("table", "b")])
    smk.input = namedlist(InputFiles, ["a.parquet"], {})
    with pytest.raises(TypeError, match="needs a name"):
        stage_arguments(smk)


@pytest.mark.dag  # snakemake --list-rules
def test_every_rule_has_its_stage_and_the_one_script():
    rules = subprocess.run(
        [str(Path(sys.executable).with_name("snakemake")), "--list-rules"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    assert "all" in rules
    for rule in set(rules) - {"all"}:
        assert callable(getattr(stages, rule)), rule
    scripts = {
        m
        for f in (ROOT / "workflow" / "rules").glob("*.smk")
        for m in re.findall(r"script:\s*\n\s*(\S+)", f.read_text())
    }
    assert scripts == {"STAGE_SCRIPT"}
    assert sorted(p.name for p in (ROOT / "workflow" / "scripts").iterdir() if p.suffix == ".py") == ["stage.py"]
