"""Runs of the Matsuoka loop for the engines' tests: a config's parameter row, random
releases, and which runs are sensitive to a 1e-12 m nudge (their verdict or apexes move),
so that engines are compared on the runs that can agree."""

from __future__ import annotations

import numpy as np

from bbstudy.config import load_config
from bbstudy.engines.fast import exact as ex
from bbstudy.engines.fast import loop
from bbstudy.model.matsuoka import params_from_config

#: the paper's two arm stiffnesses [N/m]
K_LOW, K_HIGH = 25.0, 1025.0


def setup(overrides=(), arm_stiffness=K_LOW, ball_mass=None):
    """The loop's parameters under ``overrides`` (``KEY=VALUE``): ``(mp, impact, row)``."""
    cfg = load_config(overrides=list(overrides))
    mp, impact = params_from_config(cfg, arm_stiffness=arm_stiffness, ball_mass=ball_mass)
    contact_end = cfg["simulation"]["contact_end"]
    return mp, impact, loop.param_row(mp, impact, contact_end)


def release(mp, impact, n, seed):
    """``n`` seeded releases around 0.5 m: ``(Y0, c0, tau0)``."""
    rng = np.random.default_rng(seed)
    x0 = 0.5 + rng.uniform(-0.1, 0.1, n)
    v0 = rng.uniform(-0.5, 0.5, n)
    return loop.release_states(mp, impact, x0, v0)


def sensitive(Y0, c0, tau0, P, n_bounces, t0, exact):
    """Per run, whether it is sensitive (its verdict or an apex moves by more than 1e-6 m
    when the release height moves by 1e-12 m either way) and its largest apex change
    then [m], measured on the exact engine."""
    flag = np.zeros(Y0.shape[0], dtype=bool)
    response = np.zeros(Y0.shape[0])
    for shift in (1e-12, -1e-12):
        Y = Y0.copy()
        Y[:, 0] += shift
        moved = ex.simulate_exact(Y, c0, tau0, P, n_bounces, t0=t0)
        flag |= (moved.status != exact.status).any(axis=1)
        response = np.maximum(response, apart(moved.apex, exact.apex).max(axis=1))
    return flag | (response > 1e-6), response


def apart(a, b):
    """``|a - b|``, 0 where both are NaN (no apex in either), inf where one is."""
    d = np.abs(a - b)
    return np.where(np.isnan(a) & np.isnan(b), 0.0, np.where(np.isnan(a) | np.isnan(b), np.inf, d))
