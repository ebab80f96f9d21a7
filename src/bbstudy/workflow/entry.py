"""The Snakemake entry's config check: the CLI's full validation, and where a value came from.

Snakemake merges ``config.yaml``, every ``--configfile`` and ``--config`` before the
Snakefile runs; :func:`check_workflow_config` validates the result with
:func:`bbstudy.config.validate_config` (schema and cross-field rules, as the CLI does)
and names in the error the source of the offending value.
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from bbstudy.config import _NUMBER_RE, validate_config
from bbstudy.config.errors import ConfigError
from bbstudy.config.yaml_input import load_yaml_file, load_yaml_text

__all__ = ["check_workflow_config", "typed_command_line_config"]


def _typed(value: Any, key: str) -> Any:
    if isinstance(value, dict):
        return {k: _typed(v, f"{key}.{k}") for k, v in value.items()}
    if isinstance(value, list):
        return [_typed(v, f"{key}.{i}") for i, v in enumerate(value)]
    if isinstance(value, str):
        parsed = load_yaml_text(value, key, value)
        if isinstance(parsed, str) and _NUMBER_RE.match(parsed.strip()):
            return float(parsed)  # 1e-3: a string to YAML 1.1, a number to anyone
        return parsed
    return value


def typed_command_line_config(command_line: Mapping, config: dict) -> None:
    """Re-read nested ``--config`` values as YAML, in place in ``config``.

    Snakemake reads ``--config impact='{contact_time: 0.02}'`` with YAML's BaseLoader,
    so nested values arrive as strings (``'0.02'``); top-level plain values it types
    itself. The values go through the bounded loader of :mod:`.yaml_input`.
    """

    def retype(cli: Mapping, cfg: dict, prefix: str) -> None:
        for key, value in cli.items():
            dotted = f"{prefix}{key}"
            if isinstance(value, dict) and isinstance(cfg.get(key), dict):
                retype(value, cfg[key], f"{dotted}.")
            else:
                cfg[key] = _typed(value, dotted)

    retype({k: v for k, v in command_line.items() if isinstance(v, (dict, list))}, config, "")


def _has_key(node: Any, dotted: str) -> bool:
    for part in dotted.split("."):
        if isinstance(node, Mapping) and part in node:
            node = node[part]
        elif isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        else:
            return False
    return True


def _source_of(key: str, command_line: Mapping, configfiles: Sequence[str]) -> str:
    # Snakemake's precedence, highest first: --config, then the --configfile files in
    # reverse order, then the Snakefile's own configfile (last in the list given).
    if _has_key(command_line, key):
        return "--config"
    for path in reversed(list(configfiles)):
        try:
            if _has_key(load_yaml_file(path), key):
                relative = os.path.relpath(path)
                return str(path) if relative.startswith("..") else relative
        except ConfigError:
            continue
    return "the merged config"


def check_workflow_config(
    config: Mapping, command_line: Mapping, configfiles: Sequence[str], schema: dict | None = None
) -> None:
    """Validate the Snakemake config as the CLI does, naming the source in the error.

    Parameters
    ----------
    config : mapping
        Snakemake's merged ``config``.
    command_line : mapping
        The ``--config`` values (``workflow.config_settings.config``).
    configfiles : sequence of str
        Every config file in increasing precedence: the Snakefile's ``configfile:``
        first, then each ``--configfile``.
    schema : dict, optional
        Default: the package's schema.

    Raises
    ------
    ConfigError
        A config file the CLI would refuse (a key twice in a mapping, which Snakemake's
        YAML reader takes; a missing, binary or non-YAML file, a list at the top, which
        Snakemake refuses itself before the Snakefile runs); then as
        :func:`bbstudy.config.validate_config` and
        :func:`bbstudy.config.stages.check_claims_replicates`, with its ``source``.
    """
    from bbstudy.config import _read_yaml_mapping
    from bbstudy.config.stages import check_claims_replicates  # the DAG always judges the claims

    for path in configfiles:  # as the CLI reads them: a key twice, say, which Snakemake takes
        _read_yaml_mapping(Path(path))
    try:
        validate_config(config, schema)
        check_claims_replicates(config)
    except ConfigError as error:
        source = _source_of(error.key, command_line, configfiles)
        raise ConfigError(error.key, error.value, error.allowed, source=source) from None


def discard_damaged_pointer(path: str | os.PathLike) -> bool:
    """Remove the symbolic Jacobian's pointer file (the output of rule
    ``symbolic_jacobian``, a JSON stamp naming the artifact) when it is not what the rule
    writes: unreadable, not JSON, or without the artifact's ``path`` and
    ``structure_hash``. Snakemake would take a damaged one for done ("Nothing to be
    done") and every rule that reads it would fail; removed, the rule writes it again.
    Says so in one line on stderr. Returns whether it removed the file."""
    pointer = Path(path)
    if not pointer.is_file():
        return False
    try:
        data = json.loads(pointer.read_text())
        whole = (
            isinstance(data, dict) and isinstance(data.get("path"), str) and isinstance(data.get("structure_hash"), str)
        )
    except (OSError, UnicodeDecodeError, ValueError):
        whole = False
    if whole:
        return False
    pointer.unlink()
    sys.stderr.write(f"bbstudy: {pointer} was damaged; removed, rule symbolic_jacobian writes it again\n")
    return True
