# Shared definitions: the package the rules run, the run folder, its output paths
# (bbstudy.io.paths, the one registry the claims and findings use too), the caches, the
# config slices each stage depends on, the lists of final products that `rule all` and
# the reports take, and the one script of every rule.
import json
import os
import sys

# The rules run the package of this workflow's own source tree (src/ beside workflow/),
# wherever it lives: a checkout, or a module used from another folder. It goes first on
# the path of Snakemake (which imports it just below) and of every job (PYTHONPATH, also
# inside a conda environment, which then needs only the pinned dependencies). A workflow
# read from a remote source has no such folder and needs bbstudy installed.
_BASE = workflow.current_basedir.get_path_or_uri(secret_free=True)  # workflow/rules
SOURCE = os.path.normpath(os.path.join(_BASE, "..", "..", "src"))
if os.path.isfile(os.path.join(SOURCE, "bbstudy", "__init__.py")):
    if SOURCE not in sys.path:
        sys.path.insert(0, SOURCE)
    _paths = os.environ.get("PYTHONPATH", "").split(os.pathsep)
    if SOURCE not in _paths:
        os.environ.update(PYTHONPATH=os.pathsep.join(filter(None, [SOURCE, *_paths])))

from bbstudy.config import ConfigError
from bbstudy.config.calibration import calibration_current
from bbstudy.config.stages import PHYSICS_KEYS, stage_slice
from bbstudy.workflow.entry import (
    check_workflow_config,
    discard_damaged_pointer,
    typed_command_line_config,
)
from bbstudy.io.paths import (
    CACHE_DIR,
    FIGURES,
    OUTPUTS,
    SYMBOLIC_DIR,
    SYMBOLIC_POINTER,
    run_dir,
)

# The CLI's full validation (schema and cross-field rules) before anything is planned,
# with nested `--config key='{a: 0.1}'` values read as YAML first (Snakemake reads them
# as strings). A bad value stops here: one line naming its source, key, value and what
# is allowed, exit code 2. The config files are read again as the CLI reads them (a key
# twice, which Snakemake's reader takes). (A missing, binary or non-YAML `--configfile`, or
# a list, Snakemake refuses itself, before this file, in its own words; `make` checks
# those first.)
_CLI_FILES = [str(f) for f in workflow.config_settings.configfiles]
_CONFIG_FILES = [f for f in map(str, workflow.configfiles) if f not in _CLI_FILES]
try:
    typed_command_line_config(workflow.config_settings.config, config)
    check_workflow_config(
        config, workflow.config_settings.config, [*_CONFIG_FILES, *_CLI_FILES]
    )
except ConfigError as _error:
    print(_error, file=sys.stderr)
    sys.exit(2)

RUN = config["run"]
OUT = run_dir(RUN).as_posix()
SYMBOLIC = SYMBOLIC_DIR.as_posix()  # the symbolic Jacobian's cache, shared by every run
POINTER = (
    SYMBOLIC_POINTER.as_posix()
)  # its pointer file, output of rule symbolic_jacobian
discard_damaged_pointer(POINTER)  # a damaged stamp is stale, not done

# Caches of the jobs (bbstudy.io.paths): $BBSTUDY_CACHE_DIR if set, else results/cache/
# (shared by every run). numba compiles the fast engine's kernels into numba/ there (the
# jobs' NUMBA_CACHE_DIR): a job that runs them warms the cache up first, under a file lock
# in it (bbstudy.stages.compiled, for the stages of bbstudy.stages.COMPILED), so jobs
# starting together compile them once and then load the machine code. No rule and no
# stamp file: the cache is no input of any rule, so neither a new kernel nor a deleted
# cache folder reruns anything.
CACHE = os.path.abspath(os.environ.get("BBSTUDY_CACHE_DIR") or CACHE_DIR)
# set for the jobs, not read from them (so no `envvars:`)
os.environ.update(BBSTUDY_CACHE_DIR=CACHE, NUMBA_CACHE_DIR=os.path.join(CACHE, "numba"))

# The one script of every rule. It calls bbstudy.stages.<rule name> with the named
# params, inputs, outputs and wildcards of the rule (workflow/scripts/stage.py).
STAGE_SCRIPT = "../scripts/stage.py"


# Every stage file appends its final products here; `rule all` and the report take them
# (the report through input functions, so that no file depends on the include order).
FINAL_FIGURES = []  # (path, caption) of each PNG figure; the PDF sits beside it
FINAL_TABLES = []  # Parquet tables that are final products
READINGS_FINDINGS = []  # the readings study's findings (Markdown), when it runs


def out(name):
    """Path of output `name` of this run (bbstudy.io.paths.OUTPUTS); wildcards such as
    {shard} stay in it."""
    return f"{OUT}/{OUTPUTS[name]}"


def fig(name, suffix=".png"):
    """Path of figure `name` of this run (bbstudy.io.paths.FIGURES), PNG or PDF."""
    return f"{OUT}/{FIGURES[name][: -len('.png')]}{suffix}"


def rule_config(rule):
    """The config the stage of `rule` reads (bbstudy.config.stages.STAGE_KEYS, the one
    list, which the readings stage uses too), passed through `params:` so that changing
    one of its values (and only those) reruns the stage."""
    return stage_slice(config, rule)


def stage_config(*keys):
    """The config values a stage depends on, passed through `params:` so that changing
    one of them (and only those) reruns the stage. A stage that draws random numbers
    names "seed" (the root seed its seeds derive from)."""
    return {key: config[key] for key in keys}


def figure_report(path, caption_file, category="Figures"):
    """Mark a figure output for the HTML report (`snakemake --report ...`).

    `caption_file` is the name of a reStructuredText caption in workflow/report/; the
    path is relative to workflow/rules/, where every stage file lives."""
    return report(path, caption=f"../report/{caption_file}", category=category)


def produced_tables(relative_paths):
    """An input function: of `{name: path relative to the run folder}`, the tables this
    DAG produces (in FINAL_TABLES once every stage file is included), as named inputs;
    for a stage that reads whatever the other stages made
    (`unpack(produced_tables(...))`)."""

    def inputs(wildcards):
        paths = {name: f"{OUT}/{rel}" for name, rel in relative_paths.items()}
        return {name: path for name, path in paths.items() if path in FINAL_TABLES}

    return inputs


def output_folder(name):
    """A params function: the folder of the output `name` (a cache next to it)."""
    return lambda wildcards, output: os.path.dirname(output[name])


# The readings stage's per-reading inputs and params (readings.smk). A generated reading
# (the nearest model's set, nearest_<target>) takes its overrides from the checkpoint
# nearest's readings file; a configured one from the config.
from bbstudy.config.readings import apply_reading
from bbstudy.config.stages import (
    READING_TABLES,
    reading_dependencies,
    recomputed_tables,
)
from bbstudy.stages import read_nearest_readings


def generated_readings():
    """The nearest sets' readings (nearest_<target> -> overrides), once the checkpoint
    nearest has written them; none without readings_stage.nearest."""
    if not CONFIRM_NEAREST:
        return {}
    return read_nearest_readings(checkpoints.nearest.get().output.readings)


def generated_input(wildcards):
    """The checkpoint's readings file, as an input of a generated reading's jobs (their
    params read it). Ancient: the search rewrites it whenever it reruns, and a reading
    reruns only when its own overrides (its params) change, as a configured one does."""
    if wildcards.reading in READINGS:
        return {}
    return {"generated": ancient(checkpoints.nearest.get().output.readings)}


def reading_config(name):
    """The config whose section readings holds the reading `name` (a generated one's
    overrides added to it)."""
    if name in READINGS:
        return config
    return {**config, "readings": {**config["readings"], **generated_readings()}}


_READING_PLANS = {}


def reading_plan(name):
    """The reading's config slice (bbstudy.config.stages.reading_dependencies) and the
    claim tables it leaves to the main run, worked out once per reading and overrides
    (its jobs' input and params functions ask for them several times)."""
    cfg = reading_config(name)
    key = (name, json.dumps(cfg["readings"][name], sort_keys=True))
    if key not in _READING_PLANS:
        computed = recomputed_tables(cfg, apply_reading(cfg, name))
        reused = [t for t in READING_TABLES if t not in computed]
        _READING_PLANS[key] = (reading_dependencies(cfg, name), reused)
    return _READING_PLANS[key]


def reading_stage(wildcards):
    """The config slice a reading depends on (its params: stage)."""
    return reading_plan(wildcards.reading)[0]


def reused_tables(wildcards):
    """The main run's claim tables the reading leaves alone (those this DAG makes)."""
    kept = {t: OUTPUTS[t] for t in reading_plan(wildcards.reading)[1]}
    return produced_tables(kept)(wildcards)
