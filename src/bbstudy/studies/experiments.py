"""Experiments: turn a validated config into tables (no file I/O here).

Each function returns pandas DataFrames (and trajectories for the MCAP logs); the CLI
and the Snakemake scripts write them with :mod:`bbstudy.io`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from bbstudy.engines.map import simulate_map, start_state
from bbstudy.engines.ode import simulate_continuous, simulate_matsuoka
from bbstudy.model import status as st
from bbstudy.model.matsuoka import params_from_config
from bbstudy.model.parameters import control_parameters, impact_parameters
from bbstudy.model.racket import sinusoid_racket
from bbstudy.model.registry import ENGINES
from bbstudy.studies.grids import stiffness_levels

#: columns of a bounce table, in order
BOUNCE_COLUMNS = [
    "run_id",
    "engine",
    "contact_end",
    "gain",
    "start",
    "k",
    "t",
    "amplitude",
    "phase",
    "omega",
    "flight",
    "apex",
    "x_b",
    "x_r",
    "v_b",
    "v_r",
    "contact_duration",
    "status",
    "reason",
]


@dataclass
class SimulationResult:
    """A bounce table and, when logged, the continuous trajectories."""

    table: pd.DataFrame
    trajectories: list = field(default_factory=list)


def _run_id(gain, start_index, engine):
    return f"{engine}_lambda{gain:g}_start{start_index}"


def map_bounce_table(cfg, starts, bounces, gain=None, arm_stiffness=None):
    """Bounce table of the full discretized map for several starts (batched).

    Parameters
    ----------
    cfg : dict
        Validated config.
    starts : list of dict
        ``amplitude`` [m], ``phase`` [rad], ``ball_velocity`` [m/s] at the end of contact 0.
    bounces : int
    gain, arm_stiffness : float, optional
        Replace ``control.gain`` and ``arm.stiffness``.
    """
    p = impact_parameters(cfg, arm_stiffness=arm_stiffness)
    c = control_parameters(cfg, gain=gain)
    A, xb, vb, xr = start_state(
        [s["amplitude"] for s in starts],
        [s["phase"] for s in starts],
        [s["ball_velocity"] for s in starts],
        p.ball_radius,
    )
    run = simulate_map(A, xb, vb, xr, bounces, p, c)
    n, K = run.amplitude.shape
    # the flight to the next contact, as the simulator measures it: the period law's dt,
    # or under racket.flight: persist the contact's start (MODEL 9 item 1)
    flight = run.flight if run.contact_start is None else run.contact_start
    # time of each end of contact: cumulative flight + contact
    t = np.concatenate([np.zeros((n, 1)), np.cumsum(flight + p.contact_time, axis=1)[:, :-1]], axis=1)
    frame = pd.DataFrame(
        {
            "run_id": np.repeat([_run_id(c.gain, i, "map") for i in range(n)], K),
            "engine": "map",
            "contact_end": "fixed",
            "gain": float(c.gain),
            "start": np.repeat(np.arange(n), K),
            "k": np.tile(np.arange(K), n),
            "t": t.ravel(),
            "amplitude": run.amplitude.ravel(),
            "phase": run.phase.ravel(),
            "omega": run.omega.ravel(),
            "flight": flight.ravel(),
            "apex": run.apex.ravel(),
            "x_b": run.x_b.ravel(),
            "x_r": run.x_r.ravel(),
            "v_b": run.v_b.ravel(),
            "v_r": run.v_r.ravel(),
            "contact_duration": np.where(np.isfinite(run.flight.ravel()), p.contact_time, np.nan),
            "status": run.status.ravel().astype(np.int16),
        }
    )
    frame["reason"] = frame["status"].map(st.NAMES)
    return frame[BOUNCE_COLUMNS]


def _padded_rows(bounces, n):
    """A continuous run's bounce rows, ``n`` of them: a run that stopped early keeps its
    failure code in the rows it did not reach."""
    rows = pd.DataFrame(bounces)
    missing = n - len(rows)
    if missing:
        tail = pd.DataFrame({"k": np.arange(len(rows), n), "status": int(rows["status"].iloc[-1])})
        rows = pd.concat([rows, tail], ignore_index=True)
    return rows


def ode_bounce_table(cfg, starts, bounces, gain=None, arm_stiffness=None, contact_end=None, log=False):
    """Bounce table of the continuous DOP853 simulator, one run per start.

    Returns
    -------
    table : DataFrame
    trajectories : list of dict
        Dense trajectories (empty unless ``log``), each with its ``run_id``.
    """
    p = impact_parameters(cfg, arm_stiffness=arm_stiffness)
    c = control_parameters(cfg, gain=gain)
    sim = cfg["simulation"]
    contact_end = contact_end or sim["contact_end"]
    frames, trajectories = [], []
    for i, s in enumerate(starts):
        A, xb, vb, xr = start_state(s["amplitude"], s["phase"], s["ball_velocity"], p.ball_radius)
        gen = sinusoid_racket(float(A), c, p)
        run = simulate_continuous(
            p,
            gen,
            (float(xb), float(vb)),
            (float(xr), float("nan")),
            bounces,
            contact_end=contact_end,
            rtol=sim["rtol"],
            atol=sim["atol"],
            sample_rate=sim["sample_rate"] if log else None,
        )
        rows = _padded_rows(run.bounces, bounces)
        run_id = _run_id(c.gain, i, "ode")
        rows["run_id"], rows["engine"], rows["contact_end"] = run_id, "ode", contact_end
        rows["gain"], rows["start"] = float(c.gain), i
        rows["status"] = rows["status"].astype(np.int16)
        rows["reason"] = rows["status"].map(st.NAMES)
        frames.append(rows.reindex(columns=BOUNCE_COLUMNS))
        if log:
            trajectories.append({"run_id": run_id, **run.trajectory})
    return pd.concat(frames, ignore_index=True), trajectories


def simulate(cfg, model="sinus", engine="map", bounces=50, starts=None, contact_end=None, log=False):
    """The ``bbstudy simulate`` command: one engine, the config's gain, several starts."""
    if model != "sinus":  # the matsuoka model: matsuoka_runs
        raise ValueError(f"model {model!r}: simulate runs the 'sinus' model (the matsuoka model: matsuoka_runs)")
    starts = starts or cfg["fig3"]["starts"]
    if engine == "map":
        return SimulationResult(map_bounce_table(cfg, starts, bounces))
    if engine == "ode":
        table, traj = ode_bounce_table(cfg, starts, bounces, contact_end=contact_end, log=log)
        return SimulationResult(table, traj)
    raise ValueError(f"engine {engine!r} is not one of {ENGINES['sinus']}")


def fig3_tables(cfg, log=True):
    """Fig. 3 data: map against continuous, for every gain and start of ``fig3``.

    The continuous simulator runs twice: with ``contact_end: fixed`` (must agree with the
    map to round-off) and with the config's ``simulation.contact_end`` (the physical
    separation rule; the difference to the map is the modelling error of the map's fixed
    contact time).

    Returns
    -------
    bounces : DataFrame
        All bounce rows, with ``amplitude_difference`` and ``apex_difference`` (this row
        minus the map's at the same gain, start and ``k``; NaN on map rows).
    differences : DataFrame
        Per gain, start and contact end: the largest absolute differences to the map.
    trajectories : list of dict
        Continuous trajectories for the MCAP log (the config's contact end).
    """
    f3 = cfg["fig3"]
    starts, K = f3["starts"], f3["bounces"]
    frames, trajectories = [], []
    ends = ["fixed"] + ([cfg["simulation"]["contact_end"]] if cfg["simulation"]["contact_end"] != "fixed" else [])
    for gain in f3["gains"]:
        frames.append(map_bounce_table(cfg, starts, K, gain=gain))
        for end in ends:
            table, traj = ode_bounce_table(
                cfg, starts, K, gain=gain, contact_end=end, log=log and end == cfg["simulation"]["contact_end"]
            )
            table["run_id"] = table["run_id"] + f"_{end}"
            for tr in traj:
                tr["run_id"] = tr["run_id"] + f"_{end}"
            frames.append(table)
            trajectories.extend(traj)
    bounces = pd.concat(frames, ignore_index=True)
    ref = bounces[bounces.engine == "map"].set_index(["gain", "start", "k"])[["amplitude", "apex"]]
    joined = bounces.join(ref, on=["gain", "start", "k"], suffixes=("", "_map"))
    is_ode = joined.engine == "ode"
    bounces["amplitude_difference"] = np.where(is_ode, joined.amplitude - joined.amplitude_map, np.nan)
    bounces["apex_difference"] = np.where(is_ode, joined.apex - joined.apex_map, np.nan)
    ode = bounces[is_ode]
    differences = (
        ode.assign(abs_amp=ode.amplitude_difference.abs(), abs_apex=ode.apex_difference.abs())
        .groupby(["gain", "start", "contact_end"], as_index=False)
        .agg(
            max_amplitude_difference=("abs_amp", "max"),
            max_apex_difference=("abs_apex", "max"),
            failed_bounces=("status", lambda s: int((s != st.OK).sum())),
        )
    )
    return bounces, differences, trajectories


#: columns of a Matsuoka bounce table, in order
MATSUOKA_BOUNCE_COLUMNS = [
    "run_id",
    "engine",
    "stiffness_level",
    "arm_stiffness",
    "start",
    "x_b0",
    "v_b0",
    "k",
    "t",
    "tonic",
    "tau",
    "omega",
    "flight",
    "apex",
    "x_b",
    "x_r",
    "v_b",
    "v_r",
    "contact_duration",
    "status",
    "reason",
]


def matsuoka_runs(cfg, bounces=None, releases=None, levels=None, log=False, engine="ode"):
    """Bounce table (and trajectories with a ``cpg`` channel) of the Matsuoka loop.

    Parameters
    ----------
    cfg : dict
        Config with a ``matsuoka`` section.
    bounces : int, optional
        Default ``success.bounces``.
    releases : list of (x_b0, v_b0), optional
        Default the nominal release ``matsuoka.start``.
    levels : dict name -> k_r, optional
        Names of :data:`bbstudy.model.matsuoka.LEVELS` (each runs on its level's calibration);
        default ``{'low': K_low, 'high': K_high}``.
    log : bool
        Dense trajectories at ``simulation.sample_rate`` (engine ``ode`` only).
    engine : {'ode', 'fast', 'exact'}
        The DOP853 reference simulator, the compiled DOP853 or the exact engine.
    """

    n = int(bounces or cfg["success"]["bounces"])
    start = cfg["matsuoka"]["start"]
    releases = releases or [(start["ball_height"], start["ball_velocity"])]
    levels = levels or stiffness_levels(cfg)
    if engine not in ("ode", "fast", "exact"):
        raise ValueError(f"engine {engine!r} is not one of {ENGINES['matsuoka']}")
    frames, trajectories = [], []
    for level, k in levels.items():
        mp, impact = params_from_config(cfg, arm_stiffness=k, level=level)
        for i, (x0, v0) in enumerate(releases):
            run_id = f"matsuoka_{engine}_{level}_start{i}"
            if engine == "ode":
                rows, trajectory = _reference_rows(cfg, mp, impact, float(x0), float(v0), n, log)
                if trajectory is not None:
                    trajectories.append({"run_id": run_id, **trajectory})
            else:
                rows = _compiled_rows(cfg, mp, impact, x0, v0, n, engine)
            rows["run_id"], rows["engine"], rows["stiffness_level"] = run_id, engine, level
            rows["arm_stiffness"], rows["start"], rows["x_b0"], rows["v_b0"] = float(k), i, float(x0), float(v0)
            rows["status"] = rows["status"].astype(np.int16)
            rows["reason"] = rows["status"].map(st.NAMES)
            frames.append(rows.reindex(columns=MATSUOKA_BOUNCE_COLUMNS))
    return pd.concat(frames, ignore_index=True), trajectories


def _reference_rows(cfg, mp, impact, x0, v0, n, log):
    """One run of the DOP853 reference simulator: its bounce rows (:func:`_padded_rows`)
    and its trajectory (with ``log``, else None)."""
    sim = cfg["simulation"]
    run, _ = simulate_matsuoka(
        mp,
        impact,
        x0,
        v0,
        n,
        contact_end=sim["contact_end"],
        rtol=sim["rtol"],
        atol=sim["atol"],
        sample_rate=sim["sample_rate"] if log else None,
    )
    return _padded_rows(run.bounces, n), run.trajectory if log else None


def _compiled_rows(cfg, mp, impact, x0, v0, n, engine):
    """One run of the compiled DOP853 or the exact engine: its bounce rows."""
    from bbstudy.engines.fast import run_starts  # lazy: numba is slow to import; only these engines need it

    sim = cfg["simulation"]
    r = run_starts(
        mp, impact, [x0], [v0], n, contact_end=sim["contact_end"], rtol=sim["rtol"], atol=sim["atol"], engine=engine
    )
    rows = pd.DataFrame(
        {"k": np.arange(n), "t": r.t[0], "tonic": r.tonic[0], "tau": r.tau[0], "apex": r.apex[0], "status": r.status[0]}
    )
    rows["omega"] = 2 * np.pi / (mp.period_ratio * rows["tau"])
    return rows
