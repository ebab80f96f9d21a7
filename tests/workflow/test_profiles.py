"""The workflow profiles name every rule that runs a job (threads, memory, runtime)."""

import re
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
PROFILES = ("default", "slurm")


def job_rules(root=ROOT):
    """Every rule of the Snakefile and its rule files, but the target rule ``all``."""
    texts = [(root / "Snakefile").read_text()] + [
        p.read_text() for p in sorted((root / "workflow/rules").glob("*.smk"))
    ]
    names = {m for text in texts for m in re.findall(r"^rule (\w+):", text, re.MULTILINE)}
    return names - {"all"}


@pytest.mark.parametrize("profile", PROFILES)
def test_every_rule_has_threads_and_resources(profile):
    cfg = yaml.safe_load((ROOT / "workflow/profiles" / profile / "config.yaml").read_text())
    rules = job_rules()
    assert rules, "no rule found: the rule files moved?"
    assert rules - set(cfg["set-threads"]) == set(), "rules without threads"
    assert rules - set(cfg["set-resources"]) == set(), "rules without memory and runtime"
    for name in rules:
        res = cfg["set-resources"][name]
        assert res["mem_mb"] > 0 and res["runtime"] > 0, name


def test_a_rule_missing_from_a_profile_is_found(tmp_path):
    (tmp_path / "workflow/rules").mkdir(parents=True)
    (tmp_path / "Snakefile").write_text("rule all:\n    input: []\n")
    (tmp_path / "workflow/rules/x.smk").write_text("rule new_stage:\n    output: 'a'\n")
    assert job_rules(tmp_path) == {"new_stage"}
