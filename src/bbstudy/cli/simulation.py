"""Commands that simulate and analyse one configuration: ``simulate``, ``fixed-point``,
``eigen-sweep``, ``perturb``, ``stability-region``. Each parses its arguments, calls its
stage in :mod:`bbstudy.stages` and prints a summary."""

from __future__ import annotations

import argparse
import copy
import json
import sys

from bbstudy import stages
from bbstudy.cli.options import (
    Command,
    UsageError,
    add_cache_option,
    add_config_options,
    choice,
    distinct_outputs,
    integer,
    output_file,
    parse_releases,
    parse_starts,
    positive_number,
    resolve_config,
    schema_maximum,
)
from bbstudy.config import validate_config
from bbstudy.stages.catalog import ALL_ENGINES, CONTACT_ENDS, ENGINES, MODELS

__all__ = ["COMMANDS"]


def _engines(model: str) -> str:
    return ", ".join(map(repr, ENGINES[model])) + f" (model {model})"


#: what --engine allows, model by model (the registry's engines)
ENGINE_CHOICES = "must be one of " + " or ".join(_engines(m) for m in MODELS)


# ----------------------------------------------------------------------- simulate


def _add_simulate(p: argparse.ArgumentParser) -> None:
    add_config_options(p)
    p.add_argument("--model", required=True, type=choice(MODELS), choices=MODELS, help="racket reference model")
    p.add_argument(
        "--engine",
        required=True,
        type=choice(ALL_ENGINES, ENGINE_CHOICES),
        choices=ALL_ENGINES,
        help="sinus: map (MODEL 5) or ode (DOP853); matsuoka: ode (DOP853 reference) or fast (numba)",
    )
    p.add_argument(
        "--bounces",
        required=True,
        metavar="N",
        type=integer(1, schema_maximum("fig3", "bounces")),
        help="bounces per run (>= 1)",
    )
    p.add_argument(
        "--starts",
        metavar="A,PHI,VB;...",
        default=None,
        help="sinus: starting states amplitude [m], phase [rad], ball velocity [m/s] (default "
        "fig3.starts); matsuoka: releases X_B0,V_B0;... [m, m/s] (default matsuoka.start)",
    )
    p.add_argument(
        "--contact-end",
        type=choice(CONTACT_ENDS),
        choices=CONTACT_ENDS,
        default=None,
        help="end of contact in the ode engine; default simulation.contact_end",
    )
    p.add_argument("--out", required=True, metavar="FILE.parquet", type=output_file(".parquet"), help="result table")
    p.add_argument(
        "--mcap",
        metavar="FILE.mcap",
        default=None,
        type=output_file(".mcap"),
        help="also log the trajectories to MCAP (engine ode)",
    )


def _run_simulate(args: argparse.Namespace) -> int:
    # Every input is checked here, before anything is computed or written.
    cfg = resolve_config(args)
    model, engine = args.model, args.engine
    if engine not in ENGINES[model]:
        raise UsageError("--engine", engine, "must be one of " + _engines(model))
    if args.contact_end is not None:  # recorded in the provenance with the config
        cfg = copy.deepcopy(cfg)
        cfg["simulation"]["contact_end"] = args.contact_end
    starts = None
    if args.starts is not None:
        starts = parse_starts(args.starts, cfg) if model == "sinus" else parse_releases(args.starts)
    distinct_outputs([("--out", args.out), ("--mcap", args.mcap)])
    if args.mcap is not None and engine in ("fast", "exact"):
        raise UsageError("--mcap", str(args.mcap), f"needs --engine ode (the {engine} engine keeps no trajectory)")
    if model == "matsuoka":
        print(
            f"simulate matsuoka: {engine} engine, {args.bounces} bounces, K_low and K_high", file=sys.stderr, flush=True
        )
    stages.simulate(
        cfg, args.out, args.mcap, model=model, engine=engine, bounces=args.bounces, starts=starts, command="simulate"
    )
    return 0


# ------------------------------------------------------------ fixed-point, eigen-sweep


def _add_fixed_point(p: argparse.ArgumentParser) -> None:
    add_config_options(p)
    add_cache_option(p)
    p.add_argument("--json", action="store_true", help="print one JSON object (the only format for now)")


def _run_fixed_point(args: argparse.Namespace) -> int:
    result = stages.fixed_point(resolve_config(args), cache=args.cache)
    print(json.dumps(result, sort_keys=True))
    return 0 if result["found"] else 1


def _add_eigen_sweep(p: argparse.ArgumentParser) -> None:
    add_config_options(p)
    add_cache_option(p)
    p.add_argument(
        "--out",
        required=True,
        metavar="FILE.parquet",
        type=output_file(".parquet"),
        help="sweep table (grid of config eigen_sweep)",
    )


def _run_eigen_sweep(args: argparse.Namespace) -> int:
    table = stages.eigen_sweep(None, resolve_config(args), None, args.out, cache=args.cache, command="eigen-sweep")
    n_ok = int(table.converged.sum())
    print(
        f"{len(table)} grid points, {n_ok} fixed points found, {len(table) - n_ok} without (reasons in the table)",
        file=sys.stderr,
    )
    return 0


# ------------------------------------------------------------ boundary


def _add_boundary(p: argparse.ArgumentParser) -> None:
    add_config_options(p)
    add_cache_option(p)
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument(
        "--json",
        action="store_true",
        help="print the first critical gain at the configured point, its type and Lyapunov coefficient",
    )
    what.add_argument(
        "--out",
        metavar="FILE.parquet",
        type=output_file(".parquet"),
        help="write every boundary curve of the config (boundaries, eigen_sweep masses)",
    )


def _run_boundary(args: argparse.Namespace) -> int:
    cfg = resolve_config(args)
    if args.json:
        result = stages.boundary(cfg, cache=args.cache)
        print(json.dumps(result, sort_keys=True))
        return 0 if result["found"] else 1
    table = stages.boundary_curves(None, cfg, None, args.out, cache=args.cache, command="boundary")
    n_ok = int((table.reason == "ok").sum())
    types = ", ".join(f"{k}: {v}" for k, v in table[table.reason == "ok"].type.value_counts().sort_index().items())
    print(
        f"{len(table)} curve points, {n_ok} on a boundary ({types}); the others' reasons in the table", file=sys.stderr
    )
    return 0


# ------------------------------------------------------------ perturb, stability-region


def _add_perturb(p: argparse.ArgumentParser) -> None:
    add_config_options(p)
    p.add_argument(
        "--out",
        required=True,
        metavar="FILE.parquet",
        type=output_file(".parquet"),
        help="limit-case table over the config's perturbation grid (lambda, h_p, m_b)",
    )


def _run_perturb(args: argparse.Namespace) -> int:
    cases = stages.perturbation_study(None, resolve_config(args), args.out, command="perturb")
    n = int((cases.case == "high_returns_low_diverges").sum())
    counts = ", ".join(f"{k}: {v}" for k, v in cases.case.value_counts().sort_index().items())
    print(f"{len(cases)} grid points; {n} limit cases (K_high returns, K_low diverges); {counts}", file=sys.stderr)
    return 0


def _add_stability_region(p: argparse.ArgumentParser) -> None:
    add_config_options(p)
    p.add_argument(
        "--model",
        default="sinus",
        type=choice(MODELS),
        choices=MODELS,
        help="sinus: the simplified model (MODEL 7, Fig. 8); matsuoka: the closed loop (MODEL 8, Fig. 7)",
    )
    p.add_argument("--ball-mass", required=True, metavar="M", type=positive_number, help="ball mass [kg] (> 0)")
    p.add_argument(
        "--out",
        required=True,
        metavar="FILE.parquet",
        type=output_file(".parquet"),
        help="region table (per height and stiffness level); its seed is the config's root seed",
    )


def _run_stability_region(args: argparse.Namespace) -> int:
    cfg = resolve_config(args)
    if cfg["impact"]["ball_stiffness_rule"] == "modal":
        validate_config({**cfg, "ball": {**cfg["ball"], "mass": args.ball_mass}})  # the modal window moves with m_b
    highest = stages.stability_region(
        cfg, args.out, model=args.model, ball_mass=args.ball_mass, command="stability-region"
    )
    prefix = "" if args.model == "sinus" else f"{args.model} "
    # the paper's definition, mean over the replicates (the table has both definitions per replicate)
    paper = highest[highest.definition == "paper"].groupby("stiffness_level", sort=False)
    for level, g in paper:
        top = (
            f" ({int(g.censored.sum())} of {len(g)} replicates at the top of the height grid)"
            if g.censored.any()
            else ""
        )
        mean = g.highest_height.mean()
        print(f"{prefix}{level}: highest target height {mean:g} m (mean of {len(g)} replicates){top}", file=sys.stderr)
    return 0


COMMANDS: tuple[Command, ...] = (
    Command(
        "simulate",
        "simulate bounce sequences (map or continuous) to a table and optional MCAP log",
        _add_simulate,
        _run_simulate,
    ),
    Command(
        "fixed-point",
        "fixed point of the reduced map, its residual and eigenvalues, as JSON",
        _add_fixed_point,
        _run_fixed_point,
    ),
    Command(
        "eigen-sweep",
        "fixed points and eigenvalues on the config's eigen_sweep grid",
        _add_eigen_sweep,
        _run_eigen_sweep,
    ),
    Command(
        "boundary",
        "where the fixed point first loses stability along the gain (by continuation), as JSON or a table",
        _add_boundary,
        _run_boundary,
    ),
    Command("perturb", "search the perturbation grid for Fig. 6 limit cases", _add_perturb, _run_perturb),
    Command(
        "stability-region",
        "Monte Carlo stability region of one ball mass (Fig. 8, or Fig. 7 with the matsuoka model)",
        _add_stability_region,
        _run_stability_region,
    ),
)
