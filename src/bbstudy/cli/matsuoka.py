"""Commands of the Matsuoka closed loop (Fig. 1, 7; MODEL 8): ``calibrate`` and ``floquet``.
(Its ``simulate`` and ``stability-region``: :mod:`bbstudy.cli.simulation`, ``--model matsuoka``.)"""

from __future__ import annotations

import argparse
import json
import math
import sys

from bbstudy import stages
from bbstudy.cli.options import (
    Command,
    UsageError,
    add_config_options,
    distinct_outputs,
    output_file,
    resolve_config,
)

__all__ = ["COMMANDS"]


def _add_calibrate(p: argparse.ArgumentParser) -> None:
    add_config_options(p)
    p.add_argument(
        "--out",
        required=True,
        metavar="FILE.parquet",
        type=output_file(".parquet"),
        help="calibration report (success before/after)",
    )
    p.add_argument(
        "--trials", metavar="FILE.parquet", default=None, type=output_file(".parquet"), help="also write every trial"
    )
    p.add_argument(
        "--values",
        metavar="FILE.yaml",
        default=None,
        type=output_file(".yaml"),
        help="also write the calibrated values (YAML)",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="no search: check the configured values (success beside the prototype's, and whether "
        "they were calibrated for this physics) and write that table to --out",
    )


def _run_calibrate(args: argparse.Namespace) -> int:
    cfg = resolve_config(args)
    if args.check:
        for option, path in (("--trials", args.trials), ("--values", args.values)):
            if path is not None:
                raise UsageError(option, str(path), "is not written with --check (which writes only --out)")
        table = stages.matsuoka_calibration_check(None, cfg, args.out, command="calibrate --check")
        configured = float((table.success_rate_configured * table.starts).sum() / table.starts.sum())
        state = "current" if bool(table.physics_current.iloc[0]) else "stale (calibrated for other physics)"
        print(
            f"configured values: success rate {configured:.3f} over the calibration heights; "
            f"physics fingerprint {table.fingerprint.iloc[0]}: {state}",
            file=sys.stderr,
        )
        return 0
    distinct_outputs([("--out", args.out), ("--trials", args.trials), ("--values", args.values)])
    _, report, text = stages.matsuoka_calibration(None, cfg, args.out, args.trials, args.values, command="calibrate")
    print(text, end="")
    before = float((report.success_rate_before * report.starts).sum() / report.starts.sum())
    after = float((report.success_rate_after * report.starts).sum() / report.starts.sum())
    configured = float((report.success_rate_configured * report.starts).sum() / report.starts.sum())
    print(
        f"success rate over the calibration heights: {before:.3f} before, {after:.3f} after, "
        f"{configured:.3f} with the values in force: {report.decision.iloc[0]} "
        "(adopt only when better beyond the Wilson interval of the values in force)",
        file=sys.stderr,
    )
    return 0


def _add_floquet(p: argparse.ArgumentParser) -> None:
    add_config_options(p)
    p.add_argument(
        "--out",
        default=None,
        metavar="FILE.parquet",
        type=output_file(".parquet"),
        help="summary table (one row per stiffness level and target height)",
    )
    p.add_argument(
        "--eigen", default=None, metavar="FILE.parquet", type=output_file(".parquet"), help="multipliers table"
    )


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _multipliers(eigen, level: str, height: float) -> list[dict[str, float]]:
    """The Matsuoka orbit's multipliers at one point (none where its orbit was not found;
    a table without a single multiplier may have no columns at all)."""
    if eigen.empty or not {"model", "stiffness_level", "target_height", "re", "im"} <= set(eigen.columns):
        return []
    ev = eigen[(eigen.model == "matsuoka") & (eigen.stiffness_level == level) & (eigen.target_height == height)]
    return [{"re": float(a), "im": float(b)} for a, b in zip(ev.re, ev.im, strict=True)]


def _run_floquet(args: argparse.Namespace) -> int:
    cfg = resolve_config(args)
    distinct_outputs([("--out", args.out), ("--eigen", args.eigen)])
    summary, eigen = stages.matsuoka_floquet(None, cfg, args.out, args.eigen, command="floquet")
    rows = [
        {
            "level": r.stiffness_level,
            "stiffness": float(r.stiffness),
            "target_height": float(r.target_height),
            "found": bool(r.found),
            "reason": r.reason,
            "residual": _finite_or_none(r.residual),
            "spectral_radius": _finite_or_none(r.spectral_radius),
            "stable": bool(r.stable),
            "simplified_spectral_radius": _finite_or_none(r.simplified_spectral_radius),
            "multipliers": _multipliers(eigen, r.stiffness_level, r.target_height),
        }
        for r in summary.itertuples()
    ]
    print(json.dumps(rows, sort_keys=True, allow_nan=False))
    # An orbit not found is a finding, not a failure: its row says why (the table too).
    missing = summary[~summary.found.astype(bool)]
    if len(missing):
        reasons = "; ".join(f"{reason} ({n})" for reason, n in missing.reason.value_counts().sort_index().items())
        print(
            f"floquet: no periodic orbit found at {len(missing)} of {len(summary)} (stiffness level, target height) "
            f"points, rows with found false: {reasons}",
            file=sys.stderr,
        )
    return 0


COMMANDS: tuple[Command, ...] = (
    Command(
        "calibrate",
        "calibrate the Matsuoka loop (seeded Optuna TPE) and report success before/after",
        _add_calibrate,
        _run_calibrate,
    ),
    Command(
        "floquet",
        "Floquet multipliers of the Matsuoka loop's orbit beside the simplified map's eigenvalues",
        _add_floquet,
        _run_floquet,
    ),
)
