"""Batched runs of the Matsuoka closed loop on the compiled kernels (:mod:`.dop853`):
parameter rows, release states after the warm-up, and the per-bounce results.
"""

from __future__ import annotations

import functools
from types import SimpleNamespace

import numpy as np

from bbstudy.engines.fast.batch import batch_arrays, batch_runs
from bbstudy.engines.fast.dop853 import _EPS, _cpg_crossings, _cpg_zeta, _run_batch, _warm_generator
from bbstudy.engines.fast.loop_law import _LAW_CODES, NY, param_record
from bbstudy.model import integration
from bbstudy.model.contact import arm_law, contact_defined
from bbstudy.model.matsuoka import CPG_MEASUREMENT, N_STATES, MatsuokaParameters, flight_arm, initial_tau
from bbstudy.model.parameters import ImpactParameters

#: rtol = atol of the compiled warm-up. The reference warms up at 1e-12, but the 5 s
#: warm-up is ill-conditioned, and there the compiled DOP853 lands ~17x farther from the
#: exact state than scipy's (2e-9 against 1.2e-10 at h_p = 0.3 m; the right-hand sides
#: agree bit for bit, the cause is not found), which a sensitive start amplifies past
#: 1e-6 m of apex by the 60th bounce. At 1e-13 it is closer to the exact state than the
#: reference (6e-11), still ~100x faster than scipy; at 1e-14, below DOP853's rtol floor
#: (100 eps), round-off makes it worse again (tests/engines/test_fast.py).
WARMUP_TOL = 1e-13


def param_row(mp: MatsuokaParameters, impact, contact_end="separation"):
    """The parameters of one run: a record of :data:`~.loop_law.PARAM_DTYPE`, a field per
    name of :data:`~.loop_law.PARAM_NAMES` (``row["k_r"]``; the kernels read ``P.k_r``).

    The arm's damper where it enters (MODEL 9 item 2, the damping rule at each place's
    stiffness): ``c_r`` the reference filter's (``mp.filter_damping``), ``c_r_flight`` the
    deviation's in flight (:func:`bbstudy.model.matsuoka.flight_arm`), ``c_r_contact`` the
    contact's (``impact.arm_damping``); ``arm_*`` the coefficients of ``impact.arm_law``
    (item 3, :func:`bbstudy.model.contact.arm_law`).
    Besides the physics, the reference's limits: ``max_steps``
    (:data:`bbstudy.model.integration.MAX_STEPS`, steps per segment) and
    ``contact_defined`` (:func:`bbstudy.model.contact.contact_defined`, 1 or 0).
    """
    vals = {
        "g": impact.gravity,
        "r": impact.ball_radius,
        "m_b": impact.ball_mass,
        "k_b": impact.ball_stiffness,
        "c_b": impact.ball_damping,
        "m_r": impact.racket_mass,
        "k_r": impact.arm_stiffness,
        "c_r": mp.filter_damping,
        "c_r_flight": flight_arm(mp, impact)[1],
        "c_r_contact": impact.arm_damping,
        **{f"arm_{name}": value for name, value in vars(arm_law(impact.arm_law)).items()},
        "T_c": impact.contact_time,
        "tau_ratio": mp.tau_ratio,
        "beta": mp.beta,
        "w": mp.w,
        "period_ratio": mp.period_ratio,
        "G": mp.arm_gain,
        "K_filter": mp.filter_stiffness,
        "schedule_always": float(mp.schedule == "always"),
        "law_gain": mp.law_gain,
        "period_law": _LAW_CODES[mp.period_law],
        "period_filter": mp.period_filter,
        "rate_limit": mp.period_rate_limit,
        "coupling_gain": mp.coupling_gain,
        "target": mp.target_height,
        "contact_fixed": float(contact_end == "fixed"),
        "max_steps": float(integration.MAX_STEPS),  # read at each call, as the reference does
        "contact_defined": float(bool(np.all(contact_defined(impact)))),
    }
    return param_record(**vals)


def simulate_fast(
    states,
    tonic,
    tau,
    params,
    n_bounces,
    *,
    rtol=1e-12,
    atol=1e-12,
    start_at_apex=False,
    t0=0.0,
    deadline=None,
    settle=None,
):
    """Integrate a batch of runs.

    Parameters
    ----------
    states : (N, NY)
        ``x_b, v_b`` and the 8 generator states at the release (or at an apex).
    tonic, tau : (N,)
        Controller state at the start.
    params : record or (N,) records
        From :func:`param_row` (a record of :data:`~.loop_law.PARAM_DTYPE`): one for
        every run or one per run.
    n_bounces : int
    start_at_apex : bool
        The start is an apex whose law already ran (no apex event in the first flight).
    t0 : float or (N,)
        Time of the start [s] (the reference releases at ``t = warmup``; the step-size
        control sees absolute times, so the same ``t0`` gives the same steps).
    deadline : float or (N,), optional
        With ``start_at_apex``: the end of the first flight's time limit [s] (``t`` of the
        contact before it + ``MAX_FLIGHT``); then, from a recorded apex (``apex_state``,
        ``t_apex``), a run goes on bit for bit as the run it was recorded from. NaN or
        omitted: ``t0 + MAX_FLIGHT``.
    settle : (tolerance, judged), optional
        Stop a run at the first apex after which every apex provably stays within
        ``tolerance`` [m] of the target (``params``' target) if its apex-to-apex map
        keeps contracting as it did over the last 2 x :data:`SETTLE_WINDOW` apexes, and
        the apexes of the last ``judged`` bounces so far are within it
        (``loop_law._settled_bound``): its success is then decided. Later apexes stay NaN,
        their status OK; ``stopped`` and ``settled`` of the result say where and how close.
    """
    b = batch_arrays(
        states, tonic, tau, params, n_bounces, start_at_apex=start_at_apex, t0=t0, deadline=deadline, settle=settle
    )
    rtol = max(float(rtol), 100 * _EPS)  # as scipy's validate_tol
    _run_batch(b.starts, b.rules, rtol, float(atol), b.rows)
    return batch_runs(b)


#: the engines of the Matsuoka loop's batches (config ``matsuoka.engine``): the exact
#: engine (:mod:`.exact`, no tolerances) and the compiled DOP853 (at rtol, atol)
MATSUOKA_ENGINES = ("exact", "fast")


def release_states(mp, impact, x_b0, v_b0, engine="fast"):
    """Start states of runs released at ``(x_b0, v_b0)`` after the warm-up: ``(Y0, c0, tau0)``.

    The warm-up (ball-free, deterministic) is integrated once (:func:`warmup_states` on
    ``engine``: the compiled DOP853 at :data:`WARMUP_TOL`, its states ~1e-9 from the
    reference's, or the exact engine, ~1e-12 from Radau's) and shared by every start of
    the same parameters.
    """
    s, c0, tau0 = _warm(
        engine,
        mp,
        float(impact.racket_mass),
        float(impact.arm_damping),
        float(impact.arm_stiffness),
        float(impact.gravity),
        float(impact.ball_radius),
        float(impact.contact_time),
    )
    x_b0 = np.atleast_1d(np.asarray(x_b0, float))
    v_b0 = np.broadcast_to(np.asarray(v_b0, float), x_b0.shape)
    Y0 = np.zeros((x_b0.size, NY))
    Y0[:, 0], Y0[:, 1], Y0[:, 2:] = x_b0, v_b0, s
    return Y0, c0, tau0


@functools.lru_cache(maxsize=4096)
def _warm(engine, mp, m_r, c_r, k_r, g, r, T_c):
    """The ball-free warm-up depends on these only (cached across ball masses)."""
    impact = SimpleNamespace(
        racket_mass=m_r,
        arm_damping=c_r,
        arm_stiffness=k_r,
        gravity=g,
        ball_radius=r,
        contact_time=T_c,
    )
    # the controller's start, as the reference's MatsuokaRacket sets it
    tonic, tau = float(mp.tonic_input), initial_tau(mp, impact)
    return warmup_states(mp, impact, tonic, tau, engine), tonic, tau


def warmup_states(mp: MatsuokaParameters, impact, tonic: float, tau: float, engine: str = "fast") -> np.ndarray:
    """Generator states after ``mp.warmup`` seconds of the CPG and arm alone, from
    ``initial_cpg * c_0``: :meth:`bbstudy.model.matsuoka.MatsuokaRacket.warmup_states` on
    the compiled DOP853 (``engine`` ``fast``: rtol = atol = :data:`WARMUP_TOL`) or the
    exact engine (``exact``); NaN states when it fails.

    ``impact`` needs the racket's fields only (``racket_mass``, ``arm_damping`` and
    ``arm_stiffness``: the deviation's in flight under the schedule ``always``, ``gravity``).
    """
    s0 = np.zeros(N_STATES)
    s0[:4] = np.asarray(mp.initial_cpg, float) * tonic
    if mp.warmup <= 0:
        return s0
    # the parameter row with an inert ball: the warm-up's right-hand side never reads it
    racket = ImpactParameters(  # no contact in the warm-up: the arm law is not read
        gravity=impact.gravity,
        racket_mass=impact.racket_mass,
        arm_stiffness=impact.arm_stiffness,
        arm_damping=impact.arm_damping,
        contact_time=getattr(impact, "contact_time", 1.0),
        ball_radius=0.0,
        ball_mass=1.0,
        ball_stiffness=1.0,
        ball_damping=1.0,
    )
    out = np.empty(N_STATES)
    _engine(engine).warm(s0, float(tonic), float(tau), param_row(mp, racket), float(mp.warmup), out)
    return out


def _engine(engine):
    """What ``engine`` of :data:`MATSUOKA_ENGINES` runs: ``simulate`` (the arguments of
    :func:`simulate_fast`), ``warm`` (those of ``exact.warm_generator``) and
    ``cpg_constants`` (those of :func:`cpg_constants_fast`)."""
    if engine not in MATSUOKA_ENGINES:
        raise ValueError(f"engine {engine!r} is not one of {MATSUOKA_ENGINES}")
    if engine == "fast":
        return SimpleNamespace(
            simulate=simulate_fast,
            warm=lambda s0, c, tau, P, duration, out: _warm_generator(
                s0, c, tau, P, duration, WARMUP_TOL, WARMUP_TOL, out
            ),
            cpg_constants=cpg_constants_fast,
        )
    from bbstudy.engines.fast import exact  # the exact engine: its module only where it runs

    def simulate(states, tonic, tau, params, n_bounces, *, rtol=None, atol=None, **options):
        return exact.simulate_exact(states, tonic, tau, params, n_bounces, **options)  # no tolerances

    return SimpleNamespace(simulate=simulate, warm=exact.warm_generator, cpg_constants=exact.cpg_constants_exact)


def simulate_loop(engine, states, tonic, tau, params, n_bounces, *, rtol=1e-12, atol=1e-12, **options):
    """:func:`simulate_fast` (``engine`` ``fast``, at ``rtol``, ``atol``) or
    :func:`bbstudy.engines.fast.exact.simulate_exact` (``exact``: no tolerances) with
    the same arguments and result; ``options`` those of :func:`simulate_fast` after
    ``atol``."""
    return _engine(engine).simulate(states, tonic, tau, params, n_bounces, rtol=rtol, atol=atol, **options)


def run_starts(mp, impact, x_b0, v_b0, n_bounces, contact_end="separation", rtol=1e-12, atol=1e-12, engine="fast"):
    """Runs of one parameter set from several releases ``(x_b0[i], v_b0[i])`` on
    ``engine`` (:func:`simulate_loop`), warmed up on it too."""
    Y0, c0, tau0 = release_states(mp, impact, x_b0, v_b0, engine)
    P = param_row(mp, impact, contact_end)
    return simulate_loop(engine, Y0, c0, tau0, P, n_bounces, rtol=rtol, atol=atol, t0=mp.warmup)


def cpg_constants_on(engine):
    """The CPG measurement of ``engine``: :func:`cpg_constants_fast` or
    :func:`bbstudy.engines.fast.exact.cpg_constants_exact` (both cached)."""
    return _engine(engine).cpg_constants


@functools.lru_cache(maxsize=256)
def cpg_constants_fast(tau_ratio: float, beta: float, w: float) -> tuple[float, float]:
    """``(P, a)``, the CPG's period / tau and amplitude of zeta / c, as
    :func:`bbstudy.model.matsuoka.cpg_constants` measures them (the same start, settling
    time, window, tolerances and sampling of the last period, :data:`CPG_MEASUREMENT`),
    on the compiled DOP853 with the crossings found as events: ~100x faster, the same
    numbers to ~1e-10 (tests/engines/test_fast.py). ``(nan, 0)`` without a rhythm (the
    amplitude below ``min_amplitude``), ``(nan, nan)`` when the integration fails or zeta
    crosses zero fewer than three times.
    """
    m = CPG_MEASUREMENT
    nominal = m["nominal_period"]
    p = param_record(  # g and target: the coupling term's scale, off (gain 0) and finite
        g=1.0, target=1.0, tau_ratio=tau_ratio, beta=beta, w=w, max_steps=integration.MAX_STEPS_CPG
    )
    s0 = np.array(m["initial"], dtype=float)
    t_end = (m["settle"] + m["periods"]) * nominal
    crossings = np.empty(4 * m["periods"])
    states = np.empty((crossings.size, 4))
    # after each crossing a tenth of a nominal period without events: shorter than any
    # period, long enough that the crossing just found is not found again
    k = _cpg_crossings(s0, p, m["settle"] * nominal, t_end, 0.1 * nominal, m["rtol"], m["atol"], crossings, states)
    if k < 3:
        return np.nan, np.nan
    ts = np.linspace(crossings[k - 2], crossings[k - 1], m["samples"])
    zs = np.empty(ts.size)
    _cpg_zeta(states[k - 2].copy(), ts, p, m["rtol"], m["atol"], zs)
    amplitude = float(0.5 * (zs.max() - zs.min()))
    if not amplitude >= m["min_amplitude"]:  # round-off crossing zero, or NaN: no rhythm
        return np.nan, 0.0 if np.isfinite(amplitude) else np.nan
    return float(np.mean(np.diff(crossings[:k]))), amplitude
