"""The ``bbstudy`` command line.

Subcommands are small functions registered in :data:`COMMANDS`: each has an
``add_arguments(parser)`` and a ``run(args) -> int``. To add one (``fixed-point``,
``eigen-sweep``, ``perturb``, ``stability-region``, ``sensitivity``, ``claims``), write
those two functions, call :func:`add_config_options` in the first if it computes, and
add a :class:`Command` to :data:`COMMANDS`.

Bad input never produces a traceback: every problem with the command line, the
configuration files or the ``--set`` overrides is reported as ONE line on stderr,

    bbstudy: error: <key or option> = <value>: <what is allowed>

with exit code 2, before anything is computed, so no output file is created (outputs
are also written atomically). Internal errors (a numerical failure) are not bad input
and raise as usual.
"""

from __future__ import annotations

import argparse
import copy
import os
import re
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import yaml

from bbstudy import __version__
from bbstudy.config import DEFAULT_CONFIG_PATH, MISSING, ConfigError, load_config, load_schema, validate_config

__all__ = ["Command", "COMMANDS", "UsageError", "build_parser", "main", "add_config_options", "parse_starts"]

PROG = "bbstudy"
#: Racket reference models: the sinusoid of the simplified model and the Matsuoka loop.
MODELS = ("sinus", "matsuoka")
ENGINES = ("map", "ode")
CONTACT_ENDS = ("separation", "fixed")
START_FIELDS = ("amplitude", "phase", "ball_velocity")


class UsageError(ConfigError):
    """Bad command-line input: the same three parts as a :class:`ConfigError`."""


def _one_line(text: str) -> str:
    return text.replace("\r", "\\r").replace("\n", "\\n")


def _report(error: ConfigError) -> None:
    from bbstudy.io.provenance import mask_url_password

    # a storage URL typed in the wrong place must not print its password
    print(mask_url_password(_one_line(f"{PROG}: error: {error.detail()}")), file=sys.stderr)


# ------------------------------------------------------------- argparse's own errors

_RE_ARGUMENT = re.compile(r"^argument (?P<name>[^:]+): (?P<rest>.*)$", re.S)
_RE_CHOICE = re.compile(r"^invalid choice: (?P<value>.*?) \(choose from (?P<choices>.*)\)$", re.S)
_RE_BADVALUE = re.compile(r"^invalid (?P<type>\S+) value: (?P<value>.*)$", re.S)
_RE_UNKNOWN_PARSER = re.compile(r"^unknown parser (?P<value>.*?) \(choices: (?P<choices>.*)\)$", re.S)


class _Raw(str):
    """A value already in printable form (argparse quotes it itself)."""

    def __repr__(self) -> str:
        return str(self)


def usage_error_from_argparse(message: str) -> UsageError:
    """Turn one of argparse's error messages into ``key = value: allowed``.

    Parameters
    ----------
    message : str
        What argparse passes to ``ArgumentParser.error``.

    Returns
    -------
    error : UsageError
    """
    message = " ".join(message.split())
    if message.startswith("the following arguments are required: "):
        names = [n.strip() for n in message.split(": ", 1)[1].split(",")]
        also = f" (missing: {', '.join(names)})" if len(names) > 1 else ""
        return UsageError(names[0], MISSING, f"required{also}; see '{PROG} --help'")
    if message.startswith("unrecognized arguments: "):
        rest = message.split(": ", 1)[1]
        return UsageError(rest.split()[0], _Raw(repr(rest)), f"unrecognized argument; see '{PROG} --help'")
    m = re.match(r"^ambiguous option: (?P<opt>\S+?) could match (?P<matches>.*)$", message)
    if m:
        return UsageError(m["opt"], _Raw(repr(m["opt"])), f"ambiguous; could match {m['matches']}")
    m = _RE_ARGUMENT.match(message)
    if m:
        name, rest = m["name"], m["rest"]
        if name in ("command", "COMMAND"):
            name = "COMMAND"
        c = _RE_CHOICE.match(rest) or _RE_UNKNOWN_PARSER.match(rest)
        if c:
            return UsageError(name, _Raw(c["value"]), f"must be one of {c['choices']}")
        b = _RE_BADVALUE.match(rest)
        if b:
            return UsageError(name, _Raw(b["value"]), f"must be a valid {b['type']}")
        if rest.startswith("expected"):
            return UsageError(name, MISSING, rest.replace("argument", "value"))
        return UsageError(name, _Raw("?"), rest)
    return UsageError("arguments", _Raw("?"), message)


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line: ``bbstudy: error: key = value: allowed``."""

    def error(self, message: str) -> NoReturn:  # noqa: D102 - argparse's hook
        _report(usage_error_from_argparse(message))
        self.exit(2)


# ------------------------------------------------------------------ shared options


def add_config_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--config`` and ``--set`` (every subcommand that computes has them).

    Parameters
    ----------
    parser : argparse.ArgumentParser
    """
    parser.add_argument(
        "--config",
        action="append",
        metavar="PATH",
        default=None,
        help=f"configuration YAML (default {DEFAULT_CONFIG_PATH}); repeat to layer partial files in order",
    )
    parser.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        default=[],
        dest="overrides",
        help="override a configuration value, e.g. --set ball.mass=0.1 (repeatable)",
    )


def resolve_config(args: argparse.Namespace) -> dict:
    """The validated configuration from ``--config`` and ``--set``.

    Parameters
    ----------
    args : argparse.Namespace
        With ``config`` (list of paths or None) and ``overrides`` (list of str).

    Returns
    -------
    cfg : dict

    Raises
    ------
    ConfigError
        A missing file or any invalid value.
    """
    paths = [Path(p) for p in (args.config or [DEFAULT_CONFIG_PATH])]
    for p in paths:
        if not p.is_file():
            raise UsageError("--config", str(p), "no such file" if not p.exists() else "not a file")
    return load_config(paths, args.overrides)


def _choice(option: str, value: str, allowed: Sequence[str], note: str = "") -> str:
    if value not in allowed:
        raise UsageError(option, value, "must be one of " + ", ".join(map(repr, allowed)) + note)
    return value


def _int_option(option: str, text: str, minimum: int, maximum: int | None = None) -> int:
    bound = f">= {minimum}" + ("" if maximum is None else f" and <= {maximum}")
    try:
        value = int(text.strip(), 10)
    except ValueError:
        raise UsageError(option, text, f"must be an integer {bound}") from None
    if value < minimum or (maximum is not None and value > maximum):
        raise UsageError(option, value, f"must be an integer {bound}")
    return value


def output_path(option: str, text: str, suffix: str) -> Path:
    """Check an output path before anything is computed.

    Parameters
    ----------
    option : str
        Option name, for the error.
    text : str
        The path as given.
    suffix : str
        Required suffix (``.parquet``, ``.mcap``).

    Returns
    -------
    path : Path

    Raises
    ------
    UsageError
        Wrong suffix, missing or unwritable directory, or a directory at the path.
    """
    path = Path(text)
    if path.suffix != suffix or path.name == suffix:
        raise UsageError(option, text, f"must be a file name ending in {suffix}")
    parent = path.parent
    if not parent.is_dir():
        raise UsageError(option, text, f"directory {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(option, text, f"directory {str(parent)!r} is not writable")
    if path.is_dir():
        raise UsageError(option, text, "is a directory")
    return path


def parse_starts(text: str, cfg: Mapping, option: str = "--starts") -> list[dict[str, float]]:
    """Parse ``"A,phi,vb;A,phi,vb"`` into starting states.

    Parameters
    ----------
    text : str
        Semicolon-separated starts, each ``amplitude,phase,ball_velocity`` (m, rad,
        m/s).
    cfg : mapping
        Valid configuration; the starts are checked against the same schema as
        ``fig3.starts`` (amplitude > 0, ``|phase| <= pi/2``, ball velocity > 0,
        finite).
    option : str
        Option name, for errors.

    Returns
    -------
    starts : list of dict
        ``{"amplitude", "phase", "ball_velocity"}`` each.

    Raises
    ------
    UsageError
        Named ``--starts[i]`` or ``--starts[i].<field>`` (0-based ``i``).
    """
    entries = text.split(";")
    starts: list[dict[str, float]] = []
    for i, entry in enumerate(entries):
        fields = entry.split(",")
        if not entry.strip() or len(fields) != len(START_FIELDS):
            raise UsageError(f"{option}[{i}]", entry, "must be three comma-separated numbers amplitude,phase,ball_velocity")
        start: dict[str, float] = {}
        for name, raw in zip(START_FIELDS, fields):
            try:
                start[name] = float(raw)
            except ValueError:
                raise UsageError(f"{option}[{i}].{name}", raw.strip(), "must be a number") from None
        starts.append(start)
    # Same bounds and wording as fig3.starts in the schema: one source of truth.
    trial = copy.deepcopy(dict(cfg))
    trial["fig3"]["starts"] = starts
    try:
        validate_config(trial)
    except ConfigError as exc:
        m = re.match(r"^fig3\.starts\.(\d+)(\.(\w+))?$", exc.key)
        if not m:
            raise
        key = f"{option}[{m[1]}]" + (f".{m[3]}" if m[3] else "")
        raise UsageError(key, exc.value, exc.allowed) from None
    return starts


# ----------------------------------------------------------------------- simulate


def _add_simulate(p: argparse.ArgumentParser) -> None:
    add_config_options(p)
    p.add_argument("--model", required=True, metavar="{" + ",".join(MODELS) + "}", help="racket reference model")
    p.add_argument("--engine", required=True, metavar="{" + ",".join(ENGINES) + "}",
                   help="sinus: map (MODEL 5) or ode (DOP853); matsuoka: ode (DOP853 reference) or fast (numba)")
    p.add_argument("--bounces", required=True, metavar="N", help="bounces per run (>= 1)")
    p.add_argument("--starts", metavar="A,PHI,VB;...", default=None,
                   help="starting states amplitude [m], phase [rad], ball velocity [m/s]; default fig3.starts")
    p.add_argument("--contact-end", metavar="{" + ",".join(CONTACT_ENDS) + "}", default=None,
                   help="end of contact in the ode engine; default simulation.contact_end")
    p.add_argument("--out", required=True, metavar="FILE.parquet", help="result table")
    p.add_argument("--mcap", metavar="FILE.mcap", default=None, help="also log the trajectories to MCAP")


def _run_simulate(args: argparse.Namespace) -> int:
    # Every input is checked here, before anything is computed or written.
    cfg = resolve_config(args)
    model = _choice("--model", args.model, MODELS)
    if model == "matsuoka":  # its own engines (ode, fast) and starts (x_b0,v_b0)
        return _run_simulate_matsuoka(args, cfg)
    engine = _choice("--engine", args.engine, ENGINES)
    bounces_max = load_schema()["properties"]["fig3"]["properties"]["bounces"].get("maximum")
    bounces = _int_option("--bounces", args.bounces, 1, bounces_max)
    cfg = _with_contact_end(args, cfg)
    contact_end = cfg["simulation"]["contact_end"]
    starts = copy.deepcopy(cfg["fig3"]["starts"]) if args.starts is None else parse_starts(args.starts, cfg)
    out, mcap = _simulation_outputs(args)

    from bbstudy.studies.experiments import simulate  # lazy: the CLI works before the physics does

    result = simulate(cfg, model=model, engine=engine, bounces=bounces, starts=starts,
                      contact_end=contact_end, log=mcap is not None)
    extra = {"command": "simulate", "model": model, "engine": engine, "bounces": bounces,
             "starts": starts, "contact_end": contact_end}
    _write_simulation(out, mcap, result.table, result.trajectories, cfg, extra)
    return 0


def _with_contact_end(args: argparse.Namespace, cfg: dict) -> dict:
    """The config with ``--contact-end`` applied (recorded in the provenance)."""
    if args.contact_end is None:
        return cfg
    _choice("--contact-end", args.contact_end, CONTACT_ENDS)
    cfg = copy.deepcopy(cfg)
    cfg["simulation"]["contact_end"] = args.contact_end
    return cfg


def _simulation_outputs(args: argparse.Namespace) -> tuple[Path, Path | None]:
    out = output_path("--out", args.out, ".parquet")
    mcap = None if args.mcap is None else output_path("--mcap", args.mcap, ".mcap")
    _distinct_outputs([("--out", out), ("--mcap", mcap)])
    return out, mcap


def _write_simulation(out: Path, mcap: Path | None, table, trajectories, cfg: dict, extra: dict) -> None:
    """The table and the optional MCAP log: both files or neither (each is written to its
    temp and renamed only when both are complete)."""
    from bbstudy.io.atomic import atomic_output
    from bbstudy.io.tables import write_table

    with atomic_output(out) as out_tmp:
        write_table(table, out_tmp, cfg, seed=None, extra=extra)
        if mcap is not None:
            from bbstudy.io.mcap_log import write_trajectories_mcap

            with atomic_output(mcap) as mcap_tmp:
                write_trajectories_mcap(mcap_tmp, trajectories, cfg, seed=None, extra=extra)


# ------------------------------------------------------------------------ inspect


def _add_inspect(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE", help="a .parquet table or .mcap log written by bbstudy")


def _print_provenance(prov: Mapping[str, Any]) -> None:
    if not prov:
        print("provenance: none")
        return
    standard = ("config_hash", "version", "git_commit", "git_dirty", "seed")
    for key in standard:
        print(f"{key}: {prov.get('bbstudy.' + key, 'none')}")
    versions = prov.get("bbstudy.versions") or {}
    print("versions: " + " ".join(f"{k}={v}" for k, v in sorted(versions.items())))
    for key in sorted(prov):
        name = key[len("bbstudy."):]
        if name not in (*standard, "config", "versions"):
            print(f"{name}: {prov[key]}")
    config = prov.get("bbstudy.config")
    if config is not None:
        print("config:")
        text = yaml.safe_dump(config, sort_keys=True, default_flow_style=False, allow_unicode=False)
        for line in text.splitlines():
            print("  " + line)


def _run_inspect(args: argparse.Namespace) -> int:
    path = Path(args.file)
    if not path.exists():
        raise UsageError("FILE", args.file, "no such file")
    if not path.is_file():
        raise UsageError("FILE", args.file, "not a file")
    if path.suffix not in (".parquet", ".mcap"):
        raise UsageError("FILE", args.file, "must be a .parquet or .mcap file")
    if path.suffix == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        from bbstudy.io.provenance import decode_provenance

        try:
            pf = pq.ParquetFile(str(path))
            rows, names = pf.metadata.num_rows, pf.schema_arrow.names
            prov = decode_provenance(pf.schema_arrow.metadata or {})
        except (pa.ArrowException, OSError, ValueError) as exc:
            raise UsageError("FILE", args.file, f"not a readable Parquet file ({type(exc).__name__})") from None
        print(f"file: {path}")
        print("format: parquet")
        print(f"rows: {rows}")
        print(f"columns: {', '.join(names)}")
    else:
        import struct

        from mcap.exceptions import McapError

        from bbstudy.io.mcap_log import read_mcap_summary

        try:
            summary = read_mcap_summary(path)
        except (McapError, OSError, ValueError, struct.error, KeyError, EOFError) as exc:
            raise UsageError("FILE", args.file, f"not a readable MCAP file ({type(exc).__name__})") from None
        prov = summary["provenance"]
        print(f"file: {path}")
        print("format: mcap")
        print(f"messages: {summary['message_count']}")
        print("topics:")
        for topic, count in summary["message_counts"].items():
            print(f"  {topic}: {count}")
    _print_provenance(prov)
    return 0


# ------------------------------------------------------------ fixed-point, eigen-sweep

#: where the symbolic Jacobian is cached by default (shared by every run)
SYMBOLIC_CACHE = Path("results") / "symbolic"


def _add_cache_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--cache", metavar="DIR", default=str(SYMBOLIC_CACHE),
                   help=f"symbolic Jacobian cache directory (default {SYMBOLIC_CACHE})")


def _add_fixed_point(p: argparse.ArgumentParser) -> None:
    add_config_options(p)
    _add_cache_option(p)
    p.add_argument("--json", action="store_true", help="print one JSON object (the only format for now)")


def _run_fixed_point(args: argparse.Namespace) -> int:
    import json

    import numpy as np

    cfg = resolve_config(args)
    from bbstudy.analysis.eigen import analyse
    from bbstudy.analysis.fixed_point import solve_fixed_points
    from bbstudy.model.parameters import control_parameters, impact_parameters
    from bbstudy.analysis.symbolic import generate

    p, c = impact_parameters(cfg), control_parameters(cfg)
    fp = solve_fixed_points(p, c)
    out = {
        "arm_stiffness": cfg["arm"]["stiffness"], "ball_mass": cfg["ball"]["mass"],
        "gain": cfg["control"]["gain"], "target_height": cfg["control"]["target_height"],
        "found": bool(fp.converged[0]), "reason": str(fp.reason[0]),
        "residual": None if not np.isfinite(fp.residual[0]) else float(fp.residual[0]),
    }
    if fp.converged[0]:
        A, phi, dt, V = (float(x) for x in fp.state[0])
        a = analyse(generate(args.cache).jacobian(fp.state, p, c))
        out.update({
            "A": A, "phi": phi, "dt": dt, "v_b": V,
            "eigenvalues": [{"re": float(e.real), "im": float(e.imag), "abs": float(abs(e)), "label": str(lab),
                             "dominant_state": str(d)}
                            for e, lab, d in zip(a["eigenvalues"][0], a["labels"][0], a["dominant_state"][0])],
            "spectral_radius": float(a["spectral_radius"][0]), "stable": bool(a["stable"][0]),
        })
    print(json.dumps(out, sort_keys=True))
    return 0 if fp.converged[0] else 1


def _add_eigen_sweep(p: argparse.ArgumentParser) -> None:
    add_config_options(p)
    _add_cache_option(p)
    p.add_argument("--out", required=True, metavar="FILE.parquet", help="sweep table (grid of config eigen_sweep)")


def _run_eigen_sweep(args: argparse.Namespace) -> int:
    cfg = resolve_config(args)
    out = output_path("--out", args.out, ".parquet")
    from bbstudy.io.tables import write_table
    from bbstudy.studies.sweeps import eigen_sweep_table
    from bbstudy.analysis.symbolic import generate

    sym = generate(args.cache)
    table = eigen_sweep_table(cfg, jacobian=sym.jacobian)
    write_table(table, out, cfg, extra={"command": "eigen-sweep", "jacobian": "symbolic",
                                        "symbolic_structure_hash": sym.structure_hash})
    n_ok = int(table.converged.sum())
    print(f"{len(table)} grid points, {n_ok} fixed points found, {len(table) - n_ok} without (reasons in the table)",
          file=sys.stderr)
    return 0


# ------------------------------------------------------------ perturb, stability-region


def _float_option(option: str, text: str, minimum: float, exclusive: bool = True) -> float:
    import math

    allowed = f"must be a finite number {'>' if exclusive else '>='} {minimum:g}"
    try:
        value = float(text)
    except ValueError:
        raise UsageError(option, text, allowed) from None
    if not math.isfinite(value) or value < minimum or (exclusive and value == minimum):
        raise UsageError(option, text, allowed)
    return value


def _add_perturb(p: argparse.ArgumentParser) -> None:
    add_config_options(p)
    p.add_argument("--out", required=True, metavar="FILE.parquet",
                   help="limit-case table over the config's perturbation grid (lambda, h_p, m_b)")


def _run_perturb(args: argparse.Namespace) -> int:
    cfg = resolve_config(args)
    out = output_path("--out", args.out, ".parquet")
    from bbstudy.io.tables import write_table
    from bbstudy.studies.perturbation import limit_cases

    cases = limit_cases(cfg)
    n = int((cases.case == "high_returns_low_diverges").sum())
    write_table(cases, out, cfg, extra={"command": "perturb", "limit_cases": n})
    counts = ", ".join(f"{k}: {v}" for k, v in cases.case.value_counts().sort_index().items())
    print(f"{len(cases)} grid points; {n} limit cases (K_high returns, K_low diverges); {counts}", file=sys.stderr)
    return 0


def _add_stability_region(p: argparse.ArgumentParser) -> None:
    add_config_options(p)
    p.add_argument("--model", default="sinus", metavar="{" + ",".join(MODELS) + "}",
                   help="sinus: the simplified model (MODEL 7); matsuoka: the closed loop (MODEL 8)")
    p.add_argument("--ball-mass", required=True, metavar="M", help="ball mass [kg] (> 0)")
    p.add_argument("--out", required=True, metavar="FILE.parquet", help="region table (per height and model)")


def _run_stability_region(args: argparse.Namespace) -> int:
    cfg = resolve_config(args)
    model = _choice("--model", args.model, MODELS)
    mass = _float_option("--ball-mass", args.ball_mass, 0.0)
    if cfg["impact"]["ball_stiffness_rule"] == "modal":
        validate_config({**cfg, "ball": {**cfg["ball"], "mass": mass}})  # the modal window moves with m_b
    out = output_path("--out", args.out, ".parquet")
    if model == "matsuoka":
        return _run_stability_region_matsuoka(args, cfg, mass, out)
    from bbstudy.io.tables import write_table
    from bbstudy.studies.montecarlo import stability_region

    region, highest = stability_region(cfg, [mass], progress=_progress("stability region (ball masses)"))
    write_table(region, out, cfg, extra={"command": "stability-region", "ball_mass": mass})
    for _, row in highest.iterrows():
        top = " (top of the height grid)" if row.reached_grid_top else ""
        print(f"{row.stiffness_level}: highest target height {row.highest_height:g} m{top}", file=sys.stderr)
    return 0


# ------------------------------------------------------------------------- claims


def _add_claims(p: argparse.ArgumentParser) -> None:
    add_config_options(p)  # the thresholds (section claims) and what-if base config
    p.add_argument("--run", required=True, metavar="NAME", help="run whose tables are read (results/NAME/)")
    p.add_argument("--results", metavar="DIR", default="results", help="results folder (default results)")
    p.add_argument("--readme", metavar="README.md", default=None,
                   help="also regenerate the README's claims section (between its markers)")


def _run_name(option: str, name: str) -> str:
    """A run name (the folder under results/), as the schema's ``run`` allows."""
    if not re.fullmatch(load_schema()["properties"]["run"]["pattern"], name):
        raise UsageError(option, name, "must be a run name (letters, digits, _ . -)")
    return name


def _run_claims(args: argparse.Namespace) -> int:
    from bbstudy.claims.verdicts import README_END, README_START, TABLE_PATHS, update_readme

    _run_name("--run", args.run)
    run_dir = Path(args.results) / args.run
    if not run_dir.is_dir():
        raise UsageError("--run", args.run, f"no run folder {run_dir}")
    readme = None
    if args.readme is not None:
        readme = Path(args.readme)
        if not readme.is_file():
            raise UsageError("--readme", args.readme, "no such file")
        text = readme.read_text()
        if README_START not in text or README_END not in text:
            raise UsageError("--readme", args.readme, "has no claims markers")
    paths = {name: run_dir / rel for name, rel in TABLE_PATHS.items() if (run_dir / rel).is_file()}
    if not paths:
        raise UsageError("--run", args.run, f"no tables under {run_dir}")
    cfg = resolve_config(args)
    cfg = {**cfg, "run": args.run}
    pointer = Path(args.results) / "symbolic" / "current.json"
    from bbstudy.stages import claims

    _, markdown = claims({}, cfg, paths, str(pointer) if pointer.is_file() else None,
                         run_dir / "claims" / "claims.parquet", run_dir / "claims" / "claims.md")
    print(markdown)
    if readme is not None:
        from bbstudy.io.atomic import atomic_output

        from bbstudy.claims.findings import FINDINGS_END, FINDINGS_START, findings_markdown, replace_block

        new_text = update_readme(text, markdown)
        if FINDINGS_START in new_text and FINDINGS_END in new_text:
            new_text = replace_block(new_text, FINDINGS_START, FINDINGS_END, findings_markdown(run_dir))
        with atomic_output(readme) as tmp:
            tmp.write_text(new_text)
    return 0


def _add_compare(p: argparse.ArgumentParser) -> None:
    p.add_argument("runs", nargs="+", metavar="RUN", help="run names (results/RUN/), at least two; the first is the base")
    p.add_argument("--results", metavar="DIR", default="results", help="results folder (default results)")


def _run_compare(args: argparse.Namespace) -> int:
    if len(args.runs) < 2:
        raise UsageError("RUN", " ".join(args.runs), "give at least two run names to compare")
    for name in args.runs:
        _run_name("RUN", name)
    run_dirs = {}
    for name in args.runs:
        table = Path(args.results) / name / "claims" / "claims.parquet"
        if not table.is_file():
            raise UsageError("RUN", name, f"has no claims table {table} (run its DAG first)")
        run_dirs[name] = Path(args.results) / name
    from bbstudy.claims.findings import compare_runs

    print(compare_runs(run_dirs), end="")
    return 0


# ------------------------------------------------------------------------ sensitivity


def _add_sensitivity(p: argparse.ArgumentParser) -> None:
    add_config_options(p)
    _add_cache_option(p)
    p.add_argument("--trials", metavar="N", default=None,
                   help="the study's total number of trials (default sensitivity.trials); workers stop creating "
                        "trials once the study has N, so rerunning a finished study runs none and only exports")
    p.add_argument("--storage", metavar="URL", default=None,
                   help="RDB storage postgresql://user:password@host[:port]/database shared by workers on several "
                        "machines (default: Optuna's journal file DIR/journal.log); the password is masked wherever "
                        "the URL is printed or recorded")
    p.add_argument("--workers", metavar="K", default="1",
                   help="worker processes on this machine, all on the same storage (default 1: sequential, "
                        "reproducible; K > 1 is not bitwise reproducible)")
    p.add_argument("--worker-index", metavar="I", default="0",
                   help="index of this machine's first worker, which seeds its sampler (default 0; on several "
                        "machines give each its own range, e.g. 0 and 2 with --workers 2)")
    p.add_argument("--out-dir", metavar="DIR", default=None,
                   help="the tables, and the default journal, go here (default results/<run>/sensitivity)")


def _run_sensitivity(args: argparse.Namespace) -> int:
    # Every input is checked here, before anything is computed or written.
    cfg = resolve_config(args)
    from bbstudy.studies import sensitivity as sens
    from bbstudy.io.provenance import mask_url_password

    sens.search_space(cfg)  # ConfigError for a range the schema cannot reject
    trials_max = load_schema()["properties"]["sensitivity"]["properties"]["trials"].get("maximum")
    n_trials = int(cfg["sensitivity"]["trials"]) if args.trials is None else _int_option("--trials", args.trials, 1,
                                                                                          trials_max)
    workers = _int_option("--workers", args.workers, 1, 256)
    worker_index = _int_option("--worker-index", args.worker_index, 0, 2**31 - 1)
    out_dir = Path(args.out_dir) if args.out_dir is not None else Path("results") / cfg["run"] / "sensitivity"
    if out_dir.exists() and not out_dir.is_dir():
        raise UsageError("--out-dir", str(out_dir), "is not a directory")
    existing = out_dir.absolute()
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise UsageError("--out-dir", str(out_dir), f"directory {str(existing)!r} is not writable")
    try:
        spec = sens.parse_storage(args.storage, out_dir)
        if spec.kind == "rdb":  # connect (and create Optuna's tables) before computing anything
            sens.open_backend(spec, sens.study_name(cfg)).close()
    except sens.StorageError as exc:
        raise UsageError("--storage", mask_url_password(str(args.storage)), str(exc)) from None
    out_dir.mkdir(parents=True, exist_ok=True)

    def progress(line: str) -> None:
        print(mask_url_password(line), file=sys.stderr, flush=True)

    report = sens.run_study(cfg, spec, n_trials, workers=workers, worker_index=worker_index, cache_dir=args.cache,
                            progress=progress)
    print(f"study: {report.study_name} in {report.storage}")
    print(f"trials: {report.total} of {n_trials} ({report.complete} complete, {report.failed} failed, "
          f"{report.running} running)")
    print(f"this run: {report.evaluated} trials in {report.seconds:.2f} s = {report.trials_per_second:.1f} trials/s "
          f"with {workers} worker(s); objective {report.objective_ms:.2f} ms/trial (fixed point + Jacobian)")
    if not report.finished:
        print(f"not exported: {report.running} trial(s) still running in other workers; rerun this command when they "
              "are done (it runs no new trial) to export the tables")
        return 0
    from bbstudy.io.tables import read_table
    from bbstudy.analysis.symbolic import generate

    progress("sensitivity: exporting the tables (importances, partial dependence)")
    paths = sens.export_tables(cfg, sens.load_trials(cfg, spec), out_dir, generate(args.cache), spec=spec,
                               extra={"command": "sensitivity", "n_trials": n_trials, "workers": workers})
    trials = read_table(paths["trials"])[0]
    done = trials[trials.state == "COMPLETE"]
    if len(done):
        best = done.loc[done.spectral_radius.idxmin()]
        values = ", ".join(f"{p}={best[p]:.4g}" for p in sens.PARAMETERS)
        print(f"best: spectral radius {best.spectral_radius:.4f} (trial {int(best.number)}) at {values}")
    importances = read_table(paths["importances"])[0]
    for name in sens.EVALUATORS:
        sub = importances[importances.evaluator == name].sort_values("rank")
        if len(sub):
            print(f"importance {name}: " + ", ".join(f"{r.parameter} {r.importance:.3f}" for r in sub.itertuples()))
    ratio = read_table(paths["ratio"])[0]
    if len(ratio):
        print("importance(gain) / importance(arm_stiffness): "
              + ", ".join(f"{r.evaluator} {r.ratio:.3g}" for r in ratio.itertuples()))
    ranges = sens.dependence_ranges(read_table(paths["partial_dependence"])[0])
    for method in ("uniform_average", "sweep_at_defaults", "trial_bins"):
        sub = ranges[ranges.method == method]
        if len(sub):
            print(f"spectral radius range along each parameter ({method}): "
                  + ", ".join(f"{r.parameter} {r.range:.4f}" for r in sub.itertuples()))
    print("tables: " + ", ".join(str(p) for p in paths.values()))
    return 0


# ----------------------------------------------------------------------- registry


@dataclass(frozen=True)
class Command:
    """A subcommand: its name, one-line help, arguments and body."""

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


#: The subcommands, in the order ``--help`` lists them.
COMMANDS: tuple[Command, ...] = (
    Command("simulate", "simulate bounce sequences (map or continuous) to a table and optional MCAP log",
            _add_simulate, _run_simulate),
    Command("fixed-point", "fixed point of the reduced map, its residual and eigenvalues, as JSON",
            _add_fixed_point, _run_fixed_point),
    Command("eigen-sweep", "fixed points and eigenvalues on the config's eigen_sweep grid", _add_eigen_sweep,
            _run_eigen_sweep),
    Command("perturb", "search the perturbation grid for Fig. 6 limit cases", _add_perturb, _run_perturb),
    Command("stability-region", "Monte Carlo stability region of one ball mass (Fig. 8)", _add_stability_region,
            _run_stability_region),
    Command("claims", "check every claim of the paper on a run's tables (and update the README)", _add_claims,
            _run_claims),
    Command("compare", "what-if runs side by side: each claim's metric and verdict per run", _add_compare,
            _run_compare),
    Command("sensitivity", "Optuna study: which parameters move the largest eigenvalue (paper IV.A.2)",
            _add_sensitivity, _run_sensitivity),
    Command("inspect", "print the provenance and size of a .parquet or .mcap output", _add_inspect, _run_inspect),
)


# ----------------------------------------------------------- matsuoka (Fig. 1, 7)
# The Matsuoka closed loop: calibrate, floquet, and the matsuoka model of simulate and
# stability-region (bbstudy.model.matsuoka, .matsuoka_fast, .calibration, .floquet).

MATSUOKA_ENGINES = ("ode", "fast")



def _parse_releases(text: str, option: str = "--starts") -> list[tuple[float, float]]:
    import math

    out = []
    for i, entry in enumerate(text.split(";")):
        fields = entry.split(",")
        if len(fields) != 2:
            raise UsageError(f"{option}[{i}]", entry, "must be two comma-separated numbers x_b0,v_b0 (matsuoka model)")
        try:
            x0, v0 = float(fields[0]), float(fields[1])
        except ValueError:
            raise UsageError(f"{option}[{i}]", entry, "must be two numbers x_b0 [m],v_b0 [m/s]") from None
        if not (math.isfinite(x0) and math.isfinite(v0)) or x0 <= 0:
            raise UsageError(f"{option}[{i}]", entry, "x_b0 must be finite and > 0 m, v_b0 finite")
        out.append((x0, v0))
    return out


def _progress(label: str) -> Callable[[int, int], None]:
    def progress(done: int, total: int) -> None:
        print(f"{label}: {done}/{total}", file=sys.stderr, flush=True)

    return progress


def _run_simulate_matsuoka(args: argparse.Namespace, cfg: dict) -> int:
    engine = _choice("--engine", args.engine, MATSUOKA_ENGINES, " (matsuoka model)")
    bounces = _int_option("--bounces", args.bounces, 1, 100000)
    cfg = _with_contact_end(args, cfg)
    releases = None if args.starts is None else _parse_releases(args.starts)
    out, mcap = _simulation_outputs(args)
    if mcap is not None and engine != "ode":
        raise UsageError("--mcap", args.mcap, "needs --engine ode (the fast engine keeps no trajectory)")
    from bbstudy.studies.experiments import matsuoka_runs

    print(f"simulate matsuoka: {engine} engine, {bounces} bounces, K_low and K_high", file=sys.stderr, flush=True)
    table, trajectories = matsuoka_runs(cfg, bounces=bounces, releases=releases, log=mcap is not None, engine=engine)
    extra = {"command": "simulate", "model": "matsuoka", "engine": engine, "bounces": bounces,
             "releases": releases, "contact_end": cfg["simulation"]["contact_end"]}
    _write_simulation(out, mcap, table, trajectories, cfg, extra)
    return 0


def _run_stability_region_matsuoka(args: argparse.Namespace, cfg: dict, mass: float, out: Path) -> int:
    from bbstudy.studies.montecarlo import matsuoka_stability_region
    from bbstudy.config import derived_seed
    from bbstudy.io.tables import write_table

    region, highest = matsuoka_stability_region(cfg, [mass], progress=_progress("matsuoka stability region"))
    write_table(region, out, cfg, seed=derived_seed(cfg, "matsuoka_starts", mass),
                extra={"command": "stability-region", "model": "matsuoka", "ball_mass": mass})
    for _, row in highest.iterrows():
        top = " (top of the height grid)" if row.reached_grid_top else ""
        print(f"matsuoka {row.stiffness_level}: highest target height {row.highest_height:g} m{top}", file=sys.stderr)
    return 0


def _add_calibrate(p: argparse.ArgumentParser) -> None:
    add_config_options(p)
    p.add_argument("--out", required=True, metavar="FILE.parquet", help="calibration report (success before/after)")
    p.add_argument("--trials", metavar="FILE.parquet", default=None, help="also write every trial")
    p.add_argument("--values", metavar="FILE.yaml", default=None, help="also write the calibrated values (YAML)")


def _distinct_outputs(options: Sequence[tuple[str, Path | None]]) -> None:
    """Two output options naming one file would overwrite each other: refuse."""
    seen: dict[Path, str] = {}
    for option, path in options:
        if path is None:
            continue
        key = path.resolve()
        if key in seen:
            raise UsageError(option, str(path), f"must differ from {seen[key]}")
        seen[key] = option


def _run_calibrate(args: argparse.Namespace) -> int:
    cfg = resolve_config(args)
    out = output_path("--out", args.out, ".parquet")
    trials_path = None if args.trials is None else output_path("--trials", args.trials, ".parquet")
    values_path = None if args.values is None else output_path("--values", args.values, ".yaml")
    _distinct_outputs([("--out", out), ("--trials", trials_path), ("--values", values_path)])
    from contextlib import ExitStack

    from bbstudy.studies.calibration import calibrate, calibrated_fragment
    from bbstudy.config import derived_seed
    from bbstudy.io.atomic import atomic_output
    from bbstudy.io.tables import write_table

    best, report, trials = calibrate(cfg, progress=_progress("calibration trials"))
    seed = derived_seed(cfg, "matsuoka_calibration", "optuna")
    extra = {"command": "calibrate", "calibrated": best}
    text = yaml.safe_dump(calibrated_fragment(best), sort_keys=True)
    with ExitStack() as stack:  # all files or none
        write_table(report, stack.enter_context(atomic_output(out)), cfg, seed=seed, extra=extra)
        if trials_path is not None:
            write_table(trials, stack.enter_context(atomic_output(trials_path)), cfg, seed=seed, extra=extra)
        if values_path is not None:
            stack.enter_context(atomic_output(values_path)).write_text(text)
    print(text, end="")
    before = float((report.success_rate_before * report.starts).sum() / report.starts.sum())
    after = float((report.success_rate_after * report.starts).sum() / report.starts.sum())
    print(f"success rate over the calibration heights: {before:.3f} before, {after:.3f} after", file=sys.stderr)
    return 0


def _add_floquet(p: argparse.ArgumentParser) -> None:
    add_config_options(p)
    p.add_argument("--out", default=None, metavar="FILE.parquet",
                   help="summary table (one row per stiffness level and target height)")
    p.add_argument("--eigen", default=None, metavar="FILE.parquet", help="multipliers table")


def _run_floquet(args: argparse.Namespace) -> int:
    import json

    import numpy as np

    cfg = resolve_config(args)
    out = None if args.out is None else output_path("--out", args.out, ".parquet")
    eigen_path = None if args.eigen is None else output_path("--eigen", args.eigen, ".parquet")
    _distinct_outputs([("--out", out), ("--eigen", eigen_path)])
    from contextlib import ExitStack

    from bbstudy.studies.floquet import floquet_table
    from bbstudy.io.atomic import atomic_output
    from bbstudy.io.tables import write_table

    summary, eigen = floquet_table(cfg, progress=_progress("floquet orbits (stiffness level x target height)"))
    with ExitStack() as stack:  # both files or none
        if out is not None:
            write_table(summary, stack.enter_context(atomic_output(out)), cfg, extra={"command": "floquet"})
        if eigen_path is not None:
            write_table(eigen, stack.enter_context(atomic_output(eigen_path)), cfg, extra={"command": "floquet"})
    rows = []
    for _, r in summary.iterrows():
        ev = eigen[(eigen.model == "matsuoka") & (eigen.stiffness_level == r.stiffness_level) & (eigen.target_height == r.target_height)]
        rows.append({"level": r.stiffness_level, "stiffness": float(r.stiffness), "target_height": float(r.target_height),
                     "found": bool(r.found), "reason": r.reason,
                     "residual": None if not np.isfinite(r.residual) else float(r.residual),
                     "spectral_radius": None if not np.isfinite(r.spectral_radius) else float(r.spectral_radius),
                     "stable": bool(r.stable), "simplified_spectral_radius": float(r.simplified_spectral_radius),
                     "multipliers": [{"re": float(a), "im": float(b)} for a, b in zip(ev.re, ev.im)]})
    print(json.dumps(rows, sort_keys=True))
    return 0 if summary.found.all() else 1


MATSUOKA_COMMANDS: tuple[Command, ...] = (
    Command("calibrate", "calibrate the Matsuoka loop (seeded Optuna TPE) and report success before/after",
            _add_calibrate, _run_calibrate),
    Command("floquet", "Floquet multipliers of the Matsuoka loop's orbit beside the simplified map's eigenvalues",
            _add_floquet, _run_floquet),
)
COMMANDS = COMMANDS + MATSUOKA_COMMANDS


def build_parser() -> argparse.ArgumentParser:
    """The ``bbstudy`` argument parser, with one subparser per :data:`COMMANDS` entry.

    Returns
    -------
    parser : argparse.ArgumentParser
    """
    parser = _Parser(prog=PROG, description="Arm stiffness and stability in the ball-bouncing task.",
                     allow_abbrev=False)
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=_Parser)
    for command in COMMANDS:
        p = sub.add_parser(command.name, help=command.help, description=command.help, allow_abbrev=False)
        command.add_arguments(p)
        p.set_defaults(_run=command.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    code : int
        0 on success, 2 on bad input (after one line on stderr).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args))
    except ConfigError as exc:
        _report(exc)
        return 2
    except BrokenPipeError:  # `bbstudy inspect FILE | head`: the reader left, not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        return 0


if __name__ == "__main__":
    sys.exit(main())
