"""Continuous reference simulator: DOP853 with event location (paper III.A.2, MODEL.md 4-5).

Design notes: ``docs/design.md``, section ``bbstudy.engines.ode``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bbstudy.model import status as st
from bbstudy.model.contact import contact_defined, contact_rhs
from bbstudy.model.integration import integrate
from bbstudy.model.matsuoka import MatsuokaRacket
from bbstudy.model.registry import CONTACT_ENDS

#: a contact longer than this many T_c without separating fails (reason no_separation)
MAX_CONTACT_FACTOR = 20.0


@dataclass
class ContinuousRun:
    """Output of :func:`simulate_continuous`.

    Attributes
    ----------
    bounces : list of dict
        One row per end of contact ``k``: ``k``, ``t`` [s], ``amplitude`` A_k [m],
        ``phase`` phi_k [rad], ``omega`` [rad/s], ``flight_planned`` dt_k [s] (period
        law), ``flight`` [s] (measured time to the next contact), ``apex`` h_a(k) [m]
        (measured), ``x_b, x_r`` [m], ``v_b, v_r`` [m/s] at the end of contact ``k``,
        ``contact_duration`` [s] of contact ``k + 1``, ``status`` code.
    trajectory : dict of ndarray or None
        ``t, x_b, v_b, x_r, v_r, x_u, v_u, in_contact`` and ``events`` (list of dicts).
    """

    bounces: list = field(default_factory=list)
    trajectory: dict | None = None


class _Recorder:
    """Collects dense samples on a fixed time grid and the events."""

    def __init__(self, sample_rate):
        self.dt = None if not sample_rate else 1.0 / float(sample_rate)
        self.next_index = 0
        self.columns: dict[str, list[np.ndarray]] = {
            k: [] for k in ("t", "x_b", "v_b", "x_r", "v_r", "x_u", "v_u", "in_contact")
        }
        self.events = []

    def add(self, t, x_b, v_b, x_r, v_r, x_u, v_u, contact):
        for key, val in zip(self.columns, (t, x_b, v_b, x_r, v_r, x_u, v_u, contact), strict=True):
            self.columns[key].append(np.atleast_1d(val))

    def grid(self, t_start, t_end):
        """Grid times in [t_start, t_end) not yet recorded."""
        if self.dt is None:
            return np.zeros(0)
        i_end = int(np.ceil(t_end / self.dt - 1e-9))
        i0 = max(self.next_index, int(np.ceil(t_start / self.dt - 1e-9)))
        self.next_index = max(self.next_index, i_end)
        return np.arange(i0, i_end) * self.dt

    def event(self, t, kind, bounce, **fields):
        self.events.append({"t": float(t), "kind": kind, "bounce": int(bounce), **fields})

    def result(self):
        out = {k: (np.concatenate(v) if v else np.zeros(0)) for k, v in self.columns.items()}
        out["in_contact"] = out["in_contact"].astype(bool)
        order = np.argsort(out["t"], kind="stable")
        result: dict[str, Any] = {k: v[order] for k, v in out.items()}
        result["events"] = self.events
        return result


def simulate_continuous(
    params,
    generator,
    ball,
    racket,
    n_bounces,
    *,
    contact_end="separation",
    rtol=1e-12,
    atol=1e-12,
    sample_rate=None,
    t0=0.0,
):
    """Simulate ``n_bounces`` cycles of the hybrid system from an end of contact.

    Parameters
    ----------
    params : ImpactParameters
        Scalar fields.
    generator : bbstudy.model.racket.RacketReference
        Racket reference and its sensorimotor laws (e.g. :class:`~bbstudy.model.racket.SinusoidRacket`).
    ball : (x_b, v_b)
        Ball state at the end of contact 0 [m, m/s].
    racket : (x_r, v_r)
        Racket state at the end of contact 0 [m, m/s].
    n_bounces : int
        Number of bounce rows.
    contact_end : {'separation', 'fixed'}
        How a contact ends (MODEL.md 4).
    rtol, atol : float
        DOP853 tolerances.
    sample_rate : float, optional
        Dense trajectory sampling [Hz]; no trajectory when omitted.
    t0 : float
        Time of the end of contact 0 [s].

    Returns
    -------
    ContinuousRun
        A run that fails stops at the failed row, which carries the status code: ``diverged``
        when the parameters give no finite contact dynamics
        (:func:`bbstudy.model.contact.contact_defined`; row 0, nothing is integrated),
        ``solver`` when DOP853 fails, including a segment (flight to the apex, to the
        contact, a contact) that needs more than
        :data:`~bbstudy.model.integration.MAX_STEPS` steps (a very stiff contact).
    """
    if contact_end not in CONTACT_ENDS:
        raise ValueError(f"contact_end {contact_end!r} is not one of {CONTACT_ENDS}")
    s = np.asarray(generator.initial_states(), float)
    rec = _Recorder(sample_rate) if sample_rate else None
    run = ContinuousRun()
    t = float(t0)
    (x_b, v_b), (x_r, v_r) = map(float, ball), map(float, racket)
    solver = {"rtol": rtol, "atol": atol}
    # parameters that overflow the contact (m_b = 1e308, T_c = 1e-308) fail the run before
    # it is integrated, as the map fails it (engines.map), instead of NaN derivatives
    contact_ok = bool(np.all(contact_defined(params)))
    racket_in_flight = _racket_in_flight(generator)

    for k in range(int(n_bounces)):
        s, code = generator.on_contact_end(t, (x_b, v_b), (x_r, v_r), s)
        if code == st.OK and not contact_ok:
            code = st.DIVERGED
        row = _contact_end_row(k, t, generator, (x_b, x_r, v_b, v_r), code, rec)
        run.bounces.append(row)
        t_failed = t
        if code == st.OK:
            code, t_failed, end = _cycle(
                params, generator, racket_in_flight, contact_end, (t, x_b, v_b, s), row, k, rec, solver
            )
        if code != st.OK:
            row["status"] = code
            if rec is not None:
                rec.event(t_failed, "failure", k, reason=st.name(code))
            break
        t, (x_b, x_r, v_b, v_r), s = end

    if rec is not None:
        run.trajectory = rec.result()
    return run


def _terminal(event: Any, direction: int) -> None:
    """Make ``event`` one of ``solve_ivp``'s terminal events, crossing in ``direction``."""
    event.terminal, event.direction = True, direction


def _racket_in_flight(generator):
    """The racket's ``(x_r, v_r)`` in flight: on its reference (MODEL 3) unless the
    generator models the arm's deviation there too (the Matsuoka arm: x_r = x_u + e)."""
    return getattr(generator, "racket_in_flight", None) or (lambda tt, ss: generator.kinematics(tt, ss)[:2])


def _contact_end_row(k, t, generator, state, code, rec):
    """The bounce row of the end of contact ``k``, ``state = (x_b, x_r, v_b, v_r)``, with
    its status ``code`` (its flight and contact filled by :func:`_cycle`), recorded."""
    x_b, x_r, v_b, v_r = state
    row = {"k": k, "t": t, **generator.log(), "flight": np.nan, "apex": np.nan}
    row.update(x_b=x_b, x_r=x_r, v_b=v_b, v_r=v_r, contact_duration=np.nan, status=code)
    if rec is not None:
        rec.event(t, "contact_end", k, x_b=x_b, v_b=v_b, x_r=x_r, v_r=v_r)
    return row


def _cycle(params, generator, racket_in_flight, contact_end, start, row, k, rec, solver):
    """Flight ``k`` (the ball ballistic, the racket on its reference) and contact ``k + 1``
    (the coupled spring-dampers about the reference) from the end of contact ``k``,
    ``start = (t, x_b, v_b, s)``; fills ``row``'s flight and contact duration.

    Returns ``(code, t, end)``: the status, the time of the failure or of the contact's
    end, and ``end = (t_end, (x_b, x_r, v_b, v_r), s)`` (None on a failure)."""
    code, t_c, y = _flight(
        generator, racket_in_flight, (params.gravity, params.ball_radius), start, row, k, rec, solver
    )
    if code != st.OK:
        return code, t_c, None
    row["flight"] = t_c - start[0]
    s = y[2:]
    x_b, v_b = float(y[0]), float(y[1])
    x_r, v_r = map(float, racket_in_flight(t_c, s))
    if rec is not None:
        rec.event(t_c, "contact_start", k + 1, x_b=x_b, v_b=v_b, x_r=x_r, v_r=v_r)
    y0 = np.concatenate(([x_b, x_r, v_b, v_r], s))
    code, t_end, y_end = _contact(params, generator, contact_end, t_c, y0, rec, solver)
    if code != st.OK:
        return code, t_end, None
    row["contact_duration"] = t_end - t_c
    return code, t_end, (t_end, tuple(map(float, y_end[:4])), y_end[4:])


def _flight(generator, racket_in_flight, constants, start, row, k, rec, solver):
    """The flight after contact ``k``, from ``start = (t, x_b, v_b, s)``: to the apex (the
    generator's law may change its states there: ``row["apex"]``), then on to the contact
    start. Returns ``(status, t, y)``: the contact start and ``(x_b, v_b, *states)`` there,
    or a failure's status and the start of the segment that failed."""
    g, r = constants
    t, x_b, v_b, s = start

    def flight_rhs(tt, y):
        return np.concatenate(([y[1], -g], generator.derivatives(tt, y[2:], (y[0], y[1]))))

    def contact_start(tt, y):
        return y[0] - r - racket_in_flight(tt, y[2:])[0]

    def apex_event(tt, y):
        return y[1]

    _terminal(contact_start, -1)
    _terminal(apex_event, -1)
    planned = row.get("flight_planned", np.nan)
    t_stop = t + 3.0 * (planned if np.isfinite(planned) else 1.0) + 1.0
    y = np.concatenate(([x_b, v_b], s))
    events: tuple[Callable, ...] = (contact_start, apex_event)
    t_seg, touched = t, False
    while not touched:
        sol = integrate(flight_rhs, (t_seg, t_stop), y, events=events, dense_output=rec is not None, **solver)
        if sol.status != 1:
            return (st.SOLVER if sol.status == -1 else st.FLIGHT), t_seg, None
        touched = sol.t_events[0].size > 0
        t_hit = float(sol.t_events[0][0] if touched else sol.t_events[1][0])
        y = (sol.y_events[0][0] if touched else sol.y_events[1][0]).copy()
        if rec is not None:
            ts = rec.grid(t_seg, t_hit)
            if ts.size:
                Y = sol.sol(ts)
                kin = np.array([generator.kinematics(tt, Y[2:, i]) for i, tt in enumerate(ts)]).T
                rac = np.array([racket_in_flight(tt, Y[2:, i]) for i, tt in enumerate(ts)]).T
                rec.add(ts, Y[0], Y[1], rac[0], rac[1], kin[0], kin[1], np.zeros(ts.size))
        if not touched:
            row["apex"] = float(y[0])
            y[2:] = generator.on_apex(t_hit, row["apex"], y[2:])
            if rec is not None:
                rec.event(t_hit, "apex", k, height=row["apex"])
            events = (contact_start,)
        t_seg = t_hit
    return st.OK, t_hit, y


def _contact(params, generator, contact_end, t_c, y0, rec, solver):
    """The contact from ``t_c`` and ``y0 = (x_b, x_r, v_b, v_r, *states)``: for the fixed
    contact time, or to the separation. Returns ``(status, t, y)`` at its end (a failure's
    status and the last time integrated)."""
    r, T_c = params.ball_radius, params.contact_time

    def contact_ode(tt, y):
        x_u, v_u, a_u = generator.kinematics(tt, y[4:])
        return np.concatenate(
            (contact_rhs(params, y[:4], x_u, v_u, a_u), generator.derivatives(tt, y[4:], (y[0], y[2])))
        )

    def separation(tt, y):
        return y[0] - y[1] - r

    _terminal(separation, 1)
    if contact_end == "fixed":
        sol = integrate(contact_ode, (t_c, t_c + T_c), y0, dense_output=rec is not None, **solver)
        ok = sol.status == 0
        t_end, y_end = float(sol.t[-1]), sol.y[:, -1]
    else:
        sol = integrate(
            contact_ode,
            (t_c, t_c + MAX_CONTACT_FACTOR * T_c),
            y0,
            events=separation,
            dense_output=rec is not None,
            **solver,
        )
        ok = sol.status == 1 and sol.t_events[0].size > 0
        if ok:
            t_end, y_end = float(sol.t_events[0][0]), sol.y_events[0][0]
    if not ok:
        return (st.SOLVER if sol.status == -1 else st.NO_SEPARATION), sol.t[-1], None
    if rec is not None:
        ts = rec.grid(t_c, t_end)
        if ts.size:
            Y = sol.sol(ts)
            kin = np.array([generator.kinematics(tt, Y[4:, i]) for i, tt in enumerate(ts)]).T
            rec.add(ts, Y[0], Y[2], Y[1], Y[3], kin[0], kin[1], np.ones(ts.size))
    return st.OK, t_end, y_end


def simulate_matsuoka(
    mp,
    impact,
    x_b0,
    v_b0,
    n_bounces,
    *,
    contact_end="separation",
    rtol=1e-12,
    atol=1e-12,
    sample_rate=None,
    states=None,
):
    """One run of the closed loop with the DOP853 simulator (the reference).

    The ball is released at ``(x_b0, v_b0)`` at ``t = warmup``, CPG and arm having run
    alone before (its own DOP853 warm-up, or the generator ``states`` given, (8,): to
    compare engines from the same release). Returns ``(ContinuousRun, generator)``; the
    run's trajectory (when ``sample_rate``) carries a ``cpg`` dict.
    """
    gen = MatsuokaRacket(mp, impact, states=states, record_rate=sample_rate)
    s = gen.initial_states()
    run = simulate_continuous(
        impact,
        gen,
        (x_b0, v_b0),
        (s[4] + s[6], s[5] + s[7]),
        n_bounces,
        contact_end=contact_end,
        rtol=rtol,
        atol=atol,
        sample_rate=sample_rate,
        t0=mp.warmup,
    )
    if run.trajectory is not None:
        run.trajectory["cpg"] = gen.cpg_signals(run.trajectory["t"])
    return run, gen


def apex_series(run, n_bounces):
    """``(apex, status)`` arrays of length ``n_bounces`` from a run (failure code carried on)."""
    apex = np.full(n_bounces, np.nan)
    status = np.full(n_bounces, st.OK, dtype=np.int16)
    rows = run.bounces
    for i, row in enumerate(rows):
        apex[i] = row["apex"]
        status[i] = row["status"]
    if len(rows) < n_bounces or (rows and rows[-1]["status"] != st.OK):
        last = rows[-1]["status"] if rows else st.SOLVER
        status[len(rows) - 1 if rows else 0 :] = last if last != st.OK else st.SOLVER
    return apex, status
