"""Parameter grids, stiffness levels and seeded random starts (config -> arrays)."""

from __future__ import annotations

import numpy as np

from bbstudy.config import derived_seed


def replicate_seed(cfg, label, value, replicate=0):
    """Seed of Monte Carlo replicate ``replicate`` of the starts labelled ``(label, value)``.

    Replicate 0 keeps the seed the pipeline used before replicates existed,
    ``derived_seed(cfg, label, value)``, so its rows equal those of a one-replicate run;
    replicate ``r >= 1`` uses ``derived_seed(cfg, label, value, "replicate", r)``.
    """
    r = int(replicate)
    if r == 0:
        return derived_seed(cfg, label, float(value))
    return derived_seed(cfg, label, float(value), "replicate", r)


def random_releases(cfg, label, value, count, replicate=0):
    """``count`` releases ``(x_b0, v_b0)`` around nominal, seeded by :func:`replicate_seed`."""
    s = cfg["matsuoka"]["start"]
    rng = np.random.default_rng(replicate_seed(cfg, label, value, replicate))
    x0 = s["ball_height"] + rng.uniform(-s["height_spread"], s["height_spread"], count)
    v0 = s["ball_velocity"] + rng.uniform(-s["velocity_spread"], s["velocity_spread"], count)
    return x0, v0


def linear_grid(spec):
    """``{start, stop, num}`` -> ndarray (``numpy.linspace``)."""
    return np.linspace(spec["start"], spec["stop"], int(spec["num"]))


def stiffness_levels(cfg):
    """``{'low': K_low, 'high': K_high}`` [N/m]."""
    return {"low": cfg["study"]["stiffness_low"], "high": cfg["study"]["stiffness_high"]}


def random_phases(cfg, ball_mass, replicate=0):
    """The N start phases of one ball mass and replicate (seeded by the config seed, the
    mass and the replicate, :func:`replicate_seed`)."""
    s = cfg["starts"]
    rng = np.random.default_rng(replicate_seed(cfg, "starts", ball_mass, replicate))
    phi = s["phase"] + rng.uniform(-s["phase_spread"], s["phase_spread"], s["count"])
    return np.clip(phi, -np.pi / 2 + 1e-9, np.pi / 2 - 1e-9)


def nominal_velocity(cfg, target_height, amplitude, phase):
    """``v_b0 = factor sqrt(2 g (h_p - r - A_0 sin phi_0))`` [m/s] (at least 0.1 m/s).

    ``inf`` where it overflows (e.g. ``starts.velocity_factor = 1e308``), without a warning:
    the engines fail that start (reason ``diverged``).
    """
    g, r = cfg["gravity"], cfg["ball"]["radius"]
    with np.errstate(all="ignore"):
        rise = np.maximum(np.asarray(target_height) - r - amplitude * np.sin(phase), 0.0)
        return np.maximum(cfg["starts"]["velocity_factor"] * np.sqrt(2 * g * rise), 0.1)
