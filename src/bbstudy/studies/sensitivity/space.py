"""The search space of the sensitivity study (paper IV.A.2) and the config slices it uses.

The searched parameters, their defaults and labels, the study name (the run and a hash
of the config slice the trials depend on), the seeded TPE sampler, and the physical parameter
objects of a parameter set with the reasons a set is invalid.
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np
import optuna
from optuna.distributions import FloatDistribution

from bbstudy.config import ConfigError, config_hash, derived_seed
from bbstudy.model.ball import modal_forbidden_window
from bbstudy.model.parameters import control_parameters, swept_impact_parameters

#: the searched parameters, in the order they are suggested (the order is part of the
#: sampler's random stream: do not reorder)
PARAMETERS = ("gain", "arm_stiffness", "ball_mass", "contact_time", "quality_factor", "target_height", "arm_damping")

#: where each searched parameter's default lives in the config
CONFIG_KEYS = {
    "gain": ("control", "gain"),
    "arm_stiffness": ("arm", "stiffness"),
    "ball_mass": ("ball", "mass"),
    "contact_time": ("impact", "contact_time"),
    "quality_factor": ("ball", "quality_factor"),
    "target_height": ("control", "target_height"),
    "arm_damping": ("arm", "damping"),
}

#: parameters that must be > 0 (the others, gain and arm damping, may be 0)
_POSITIVE = ("arm_stiffness", "ball_mass", "contact_time", "quality_factor", "target_height")

#: axis labels with units
LABELS = {
    "gain": r"$\lambda$ [-]",
    "arm_stiffness": r"arm stiffness $k_r$ [N/m]",
    "ball_mass": r"ball mass $m_b$ [kg]",
    "contact_time": r"contact time $T_c$ [s]",
    "quality_factor": r"quality factor $Q$ [-]",
    "target_height": r"target height $h_p$ [m]",
    "arm_damping": r"arm damping $c_r$ [N s/m]",
}

#: parameters of the partial-dependence table and of the grid (the paper's question;
#: here, not in .dependence, for the figures: bbstudy.report.figures.sensitivity)
PD_PARAMETERS = ("gain", "arm_stiffness")

#: the two importance evaluators, in table order (.importance; here for the figures too)
EVALUATORS = ("fanova", "ped_anova")

#: bump when the objective's meaning changes (a new study name, old studies untouched)
OBJECTIVE_VERSION = 1

#: the study name's first word (``bbstudy-sensitivity <run> <hash>``)
STUDY_PREFIX = "bbstudy-sensitivity"

#: sensitivity settings that do not change any trial (left out of :func:`study_slice`)
_NOT_IN_SLICE = ("trials", "studies")


def search_space(cfg: Mapping) -> dict:
    """The Optuna distributions of ``sensitivity.search_space``.

    Returns
    -------
    dict of str to optuna.distributions.FloatDistribution
        In :data:`PARAMETERS` order.

    Raises
    ------
    ConfigError
        ``low >= high``, a non-positive ``low`` for a positive parameter, or
        ``log: true`` with ``low <= 0`` (the schema cannot say these).
    """
    space = cfg["sensitivity"]["search_space"]
    out = {}
    for name in PARAMETERS:
        spec = space[name]
        key = f"sensitivity.search_space.{name}"
        low, high, log_scale = float(spec["low"]), float(spec["high"]), bool(spec.get("log", False))
        if not low < high:
            raise ConfigError(key, dict(spec), "must have low < high (a range to search)")
        if name in _POSITIVE and low <= 0:
            raise ConfigError(f"{key}.low", spec["low"], f"must be > 0 ({name} is a positive quantity)")
        if log_scale and low <= 0:
            raise ConfigError(f"{key}.low", spec["low"], "must be > 0 with log: true")
        out[name] = FloatDistribution(low, high, log=log_scale)
    return out


def study_slice(cfg: Mapping) -> dict:
    """The config values the trials depend on (hashed into the study name).

    The physics sections without the searched parameters (their values come from the
    sampler), the root seed, and the sensitivity settings without ``trials`` and
    ``studies`` (the budget does not change trial ``k``, nor the number of studies study
    ``s``; a larger budget extends the same studies, more studies add to them).
    """
    out: dict[str, Any] = {"objective_version": OBJECTIVE_VERSION, "seed": cfg["seed"], "gravity": cfg["gravity"]}
    for section in ("ball", "racket", "arm", "impact", "control"):
        out[section] = copy.deepcopy(dict(cfg[section]))
    for section, key in CONFIG_KEYS.values():
        out[section].pop(key, None)
    out["sensitivity"] = {k: copy.deepcopy(v) for k, v in cfg["sensitivity"].items() if k not in _NOT_IN_SLICE}
    return out


def n_studies(cfg: Mapping) -> int:
    """``sensitivity.studies``: how many independent studies the stage runs (1 when the
    key is absent, as in a table written before it existed)."""
    return int(cfg["sensitivity"].get("studies", 1))


def study_name(cfg: Mapping, study: int = 0) -> str:
    """``bbstudy-sensitivity <run> <first 16 hex digits of the hash of study_slice(cfg)>``,
    and `` study <s>`` after it for study ``s > 0``.

    The run says whose study it is (in optuna-dashboard, on a shared database); the
    hash keeps two config slices apart, whatever their runs are called. Study 0 keeps
    the name of the one study the stage ran before there were several.
    """
    base = f"{STUDY_PREFIX} {cfg['run']} {config_hash(study_slice(cfg))[:16]}"
    return base if int(study) == 0 else f"{base} study {int(study)}"


def study_labels(study: int = 0) -> tuple:
    """The :func:`~bbstudy.config.derived_seed` labels of a study's seeds after
    ``"sensitivity"``: none for study 0 (the seeds of the one study there was before),
    ``("study", s)`` for study ``s > 0``."""
    return () if int(study) == 0 else ("study", int(study))


def sampler_seed(cfg: Mapping, worker_index: int = 0, study: int = 0) -> int:
    """Seed of a worker's TPE sampler in study ``study``.

    Study 0: ``derived_seed(cfg, "sensitivity")`` for worker 0 and
    ``derived_seed(cfg, "sensitivity", "worker", i)`` for worker ``i > 0``, so parallel
    workers do not draw the same random start-up trials. Study ``s > 0``: the same with
    ``"study", s`` after ``"sensitivity"`` (:func:`study_labels`), so every study draws
    its own trials.
    """
    labels = ("sensitivity", *study_labels(study))
    if worker_index == 0:
        return derived_seed(cfg, *labels)
    return derived_seed(cfg, *labels, "worker", int(worker_index))


def sampler_settings(cfg: Mapping, worker_index: int = 0, study: int = 0) -> dict:
    """The TPE sampler's settings, all explicit (recorded in the provenance)."""
    return {
        "name": "TPESampler",
        "seed": sampler_seed(cfg, worker_index, study),
        "n_startup_trials": int(cfg["sensitivity"]["startup_trials"]),
        "multivariate": True,
        "constant_liar": True,
    }


def make_sampler(cfg: Mapping, worker_index: int = 0, study: int = 0):
    """The seeded TPE sampler of a worker in a study (:func:`sampler_settings`)."""
    s = sampler_settings(cfg, worker_index, study)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.samplers.TPESampler(
            seed=s["seed"],
            n_startup_trials=s["n_startup_trials"],
            multivariate=s["multivariate"],
            constant_liar=s["constant_liar"],
        )


def default_values(cfg: Mapping) -> dict[str, float]:
    """The config's value of every searched parameter."""
    return {name: float(cfg[section][key]) for name, (section, key) in CONFIG_KEYS.items()}


def physical_parameters(cfg: Mapping, values: Mapping[str, Any]):
    """``(ImpactParameters, ControlParameters)`` for searched values (defaults elsewhere).

    Parameters
    ----------
    values : mapping
        Some or all of :data:`PARAMETERS`; scalars, or arrays of one shape ``(N,)``
        (every field is then broadcast to ``(N,)``, which the batched solver needs).
    """
    v = {**default_values(cfg), **{k: values[k] for k in values}}
    unknown = set(v) - set(PARAMETERS)
    if unknown:
        raise KeyError(f"not searched parameters: {sorted(unknown)}")
    arrays = [np.asarray(v[name], dtype=float) for name in PARAMETERS]
    if any(a.ndim for a in arrays):
        arrays = [np.ascontiguousarray(a) for a in np.broadcast_arrays(*arrays)]
        v = dict(zip(PARAMETERS, arrays, strict=True))
    else:
        v = {name: float(a) for name, a in zip(PARAMETERS, arrays, strict=True)}
    with np.errstate(invalid="ignore", divide="ignore"):  # invalid sets are reported by parameter_problems
        p = swept_impact_parameters(
            cfg,
            ball_mass=v["ball_mass"],
            quality_factor=v["quality_factor"],
            arm_stiffness=v["arm_stiffness"],
            contact_time=v["contact_time"],
            arm_damping=v["arm_damping"],
        )
    return p, control_parameters(cfg, gain=v["gain"], target_height=v["target_height"])


def parameter_problems(cfg: Mapping, p) -> np.ndarray:
    """Why each parameter set is invalid (``""`` when it is valid), shape ``(N,)``."""
    k_r = np.atleast_1d(np.asarray(p.arm_stiffness, float))
    n = k_r.shape[0]
    m_b = np.broadcast_to(np.asarray(p.ball_mass, float), (n,))
    T_c = np.broadcast_to(np.asarray(p.contact_time, float), (n,))
    m_r = np.broadcast_to(np.asarray(p.racket_mass, float), (n,))
    k_b = np.broadcast_to(np.asarray(p.ball_stiffness, float), (n,))
    c_b = np.broadcast_to(np.asarray(p.ball_damping, float), (n,))
    out = np.full(n, "", dtype=object)
    modal = cfg["impact"]["ball_stiffness_rule"] == "modal"
    for i in range(n):
        if modal:
            low, high = modal_forbidden_window(float(m_b[i]), float(m_r[i]), float(T_c[i]))
            if low <= k_r[i] <= high:
                out[i] = (
                    f"invalid_parameters: arm_stiffness = {k_r[i]:.6g} N/m lies in the modal rule's "
                    f"forbidden window [{low:.6g}, {high:.6g}] N/m (MODEL 2)"
                )
                continue
        with np.errstate(invalid="ignore"):
            if not (np.isfinite(k_b[i]) and k_b[i] > 0):
                out[i] = f"invalid_parameters: ball stiffness k_b = {k_b[i]:.6g} N/m is not positive"
            elif not np.isfinite(c_b[i]):
                out[i] = f"invalid_parameters: ball damping c_b = {c_b[i]:.6g} N s/m is not finite"
    return out
