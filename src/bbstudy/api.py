"""The public Python API: a small, stable set of functions, each a thin call into a stage
(:mod:`bbstudy.stages`) or a study (:mod:`bbstudy.studies`), returning tables (pandas) or
plain results and writing nothing.

Every name here is also an attribute of the package (``bbstudy.fixed_point``), imported
on first use, so that ``import bbstudy`` stays light. Units are SI throughout; the unit
and meaning of every column of a returned table is in :func:`units`. Section numbers
("MODEL 5") refer to the model page of the documentation (``docs/model.md``).

Examples
--------
>>> import bbstudy
>>> cfg = bbstudy.load_config(overrides=["arm.stiffness=1025"])
>>> fp = bbstudy.fixed_point(cfg)
>>> fp["found"], round(fp["A"], 4)
(True, 0.0611)
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from bbstudy import __all__ as _PUBLIC  # the one list of the public names (the package's __init__)

__all__ = list(_PUBLIC)

PathLike = str | os.PathLike[str]
#: a configuration, as :func:`load_config` returns it (any mapping of the same keys)
Config = Mapping[str, Any]


def _symbolic_cache(cache: PathLike | None) -> Path:
    """The symbolic Jacobian's cache: ``cache``, else the user's (as the ``bbstudy`` command)."""
    from bbstudy.io.paths import user_cache_dir

    return Path(cache) if cache is not None else user_cache_dir("symbolic")


def _computed(config: Config) -> Config:
    """The config a stage computes with (:func:`bbstudy.stages.common.resolved`): validated,
    an actuator cap ``{needed_at_height: h}`` turned into its number."""
    from bbstudy.stages.common import resolved

    return resolved(config, None)


def load_config(
    path: PathLike | Sequence[PathLike] | None = None,
    overrides: Iterable[str] = (),
    *,
    reading: str | None = None,
) -> dict[str, Any]:
    """Read, override and validate a configuration, as every ``bbstudy`` command does.

    Parameters
    ----------
    path : path-like or sequence of path-like, optional
        A YAML config file, or several layered in order (a partial file such as
        ``tests/smoke.yaml`` after ``config.yaml``). Default: the config shipped in the
        package (the repository's ``config.yaml``).
    overrides : iterable of str
        Dotted ``KEY=VALUE`` overrides, applied in order, e.g. ``["ball.mass=0.1"]``
        (the command line's ``--set``).
    reading : str, optional
        A reading of the paper named in the config's ``readings`` section (MODEL 9),
        applied before ``overrides`` (the command line's ``--reading``).

    Returns
    -------
    config : dict
        The resolved, validated configuration: physical values in SI units (masses in kg,
        stiffnesses in N/m, times in s, heights in m).

    Raises
    ------
    bbstudy.config.ConfigError
        A missing file, an unknown key, or a value the schema or the rules across keys
        reject; its message is one line naming the key, the value and what is allowed.
    """
    from bbstudy.config import apply_overrides, validate_config
    from bbstudy.config import load_config as _load
    from bbstudy.config.readings import apply_reading

    if reading is None:
        return _load(path, overrides)
    return dict(validate_config(apply_overrides(apply_reading(_load(path), reading), overrides)))


def readings(config: Config) -> pd.DataFrame:
    """The readings of the paper the config names (MODEL 9), each validated.

    Parameters
    ----------
    config : mapping
        A config from :func:`load_config`.

    Returns
    -------
    readings : pandas.DataFrame
        One row per reading, in config order: ``reading`` (its name, for
        ``load_config(reading=...)``), ``overrides`` (list of ``KEY=VALUE`` strings, values
        as JSON) and ``included`` (bool: the readings stage of ``make paper`` judges the
        claims under it, ``readings_stage.include``).

    Raises
    ------
    bbstudy.config.ConfigError
        A reading whose overrides make an invalid config, named ``readings.<name>.<key>``.
    """
    from bbstudy.config.readings import apply_reading, included_readings, reading_names, reading_overrides

    included = set(included_readings(config))
    rows = []
    for name in reading_names(config):
        apply_reading(config, name)  # valid, or the error names the reading's key
        rows.append({"reading": name, "overrides": reading_overrides(config, name), "included": name in included})
    return pd.DataFrame(rows, columns=["reading", "overrides", "included"])


def simulate(
    config: Config,
    *,
    model: str = "sinus",
    engine: str | None = None,
    bounces: int = 50,
    starts: Sequence[Mapping[str, float] | Sequence[float]] | None = None,
) -> pd.DataFrame:
    """Bounce sequences of one racket model and engine (the ``bbstudy simulate`` command,
    without its files).

    Parameters
    ----------
    config : mapping
        A config from :func:`load_config`; the gain, target height, stiffness (sinus model)
        and the contact end (``simulation.contact_end``, engine ``ode``) are its own.
    model : {'sinus', 'matsuoka'}
        The simplified model (a sinusoidal racket reference, MODEL 5) or the full loop of
        CPG and arm (MODEL 8).
    engine : str, optional
        sinus: ``'map'`` (the discretized cycle, MODEL 5; default) or ``'ode'`` (the
        continuous simulator, DOP853 with events). matsuoka: ``'ode'`` (the DOP853
        reference), ``'fast'`` (compiled DOP853) or ``'exact'`` (compiled piecewise-affine
        propagation, no tolerances); default ``matsuoka.engine``. The compiled engines
        compile their kernels into the user's cache on first use (tens of seconds once).
    bounces : int
        Bounces per run.
    starts : sequence, optional
        sinus: mappings ``{"amplitude": A_0 [m], "phase": phi_0 [rad], "ball_velocity":
        v_b0 [m/s]}``, end-of-contact states (default ``fig3.starts``); matsuoka:
        releases ``(x_b0 [m], v_b0 [m/s])`` (default the nominal ``matsuoka.start``), each
        run at K_low and K_high.

    Returns
    -------
    bounces : pandas.DataFrame
        One row per bounce of every run: ``run_id``, ``engine``, the bounce ``k``, the
        time ``t`` [s] at the end of contact k, the amplitude command ``amplitude`` [m]
        (sinus) or the CPG's tonic input ``tonic`` and time constant ``tau`` [s]
        (matsuoka), ``omega`` [rad/s], the ``flight`` time [s], the ball's ``apex`` [m],
        the states at the end of contact (``x_b``, ``x_r`` [m], ``v_b``, ``v_r`` [m/s]),
        ``contact_duration`` [s], ``status`` and ``reason`` (``ok`` or why the run
        failed); the Matsuoka runs add ``stiffness_level``, ``arm_stiffness`` [N/m] and
        the release ``x_b0`` [m], ``v_b0`` [m/s]. :func:`units` gives every column's unit
        and meaning.

    Raises
    ------
    ValueError
        ``engine`` is not one of ``model``'s engines.
    """
    from bbstudy.model.registry import engines_of
    from bbstudy.studies import experiments

    config = _computed(config)
    if engine is None:
        engine = "map" if model == "sinus" else str(config["matsuoka"]["engine"])
    if engine not in engines_of(model):
        raise ValueError(f"engine {engine!r} is not one of {engines_of(model)} (model {model!r})")
    if model == "sinus":
        result = experiments.simulate(
            config,
            model=model,
            engine=engine,
            bounces=bounces,
            starts=None if starts is None else list(starts),
            contact_end=config["simulation"]["contact_end"],
        )
        return result.table
    releases = None if starts is None else [tuple(s) for s in starts]
    table, _ = experiments.matsuoka_runs(config, bounces=bounces, releases=releases, engine=engine)
    return table


def fixed_point(config: Config, *, cache: PathLike | None = None) -> dict[str, Any]:
    """The fixed point of the reduced map (eq. 14, MODEL 5) at the config's values and the
    eigenvalues of its Jacobian (eq. 13), as ``bbstudy fixed-point --json`` prints it.

    Parameters
    ----------
    config : mapping
        A config from :func:`load_config` (``arm.stiffness``, ``ball.mass``,
        ``control.gain``, ``control.target_height``, ...).
    cache : path-like, optional
        The symbolic Jacobian's cache folder; default the user's cache
        (``$BBSTUDY_CACHE_DIR/symbolic``, else ``~/.cache/bbstudy/symbolic``). The first
        call derives the Jacobian with sympy (about 10 s); later calls load it.

    Returns
    -------
    result : dict
        ``arm_stiffness`` [N/m], ``ball_mass`` [kg], ``gain`` [1], ``target_height`` [m],
        ``found`` (bool), ``reason`` (``'ok'`` or why not), ``residual`` [1] and, when
        found: the fixed point ``A`` [m], ``phi`` [rad], ``dt`` [s], ``v_b`` [m/s] (and the
        racket's deviation ``e`` [m], ``e_rate`` [m/s] under ``racket.flight: persist``),
        ``eigenvalues`` (a list of dicts: ``re``, ``im``, ``abs`` [1], ``label``,
        ``dominant_state``), ``spectral_radius`` [1] and ``stable`` (bool).
    """
    from bbstudy import stages

    return stages.fixed_point(_computed(config), cache=_symbolic_cache(cache))


def eigen_sweep(config: Config, *, cache: PathLike | None = None) -> pd.DataFrame:
    """Fixed points and eigenvalues on the config's ``eigen_sweep`` grid (the data of
    Fig. 5; the ``eigen_sweep`` stage without its file).

    Parameters
    ----------
    config : mapping
        A config from :func:`load_config`; its ``eigen_sweep`` section is the grid of ball
        mass x stiffness (K_low, K_high) x target height x gain. Shrink it for a quick look
        (``eigen_sweep.ball_mass.num=5``).
    cache : path-like, optional
        The symbolic Jacobian's cache folder, as in :func:`fixed_point`.

    Returns
    -------
    sweep : pandas.DataFrame
        One row per grid point: ``ball_mass`` [kg], ``stiffness_level`` (``low``,
        ``high``), ``stiffness`` [N/m], ``target_height`` [m], ``gain`` [1], the fixed
        point (``A`` [m], ``phi`` [rad], ``dt`` [s], ``V`` [m/s]), its ``residual``,
        ``converged``, ``reason``, ``spectral_radius`` [1] and ``stable``, then per
        eigenvalue sorted by modulus ``ev{i}_re``, ``ev{i}_im``, ``ev{i}_abs`` [1], its
        label, dominant state and participation factors ``p{i}_<state>`` [1], and the
        eigenvalues by branch. Points without a fixed point keep their row with the
        reason. :func:`units` names every column.
    """
    from bbstudy.stages.symbolic import symbolic_map
    from bbstudy.studies.sweeps import eigen_sweep_table

    return eigen_sweep_table(_computed(config), jacobian=symbolic_map(cache=_symbolic_cache(cache)).jacobian)


def boundary(config: Config, *, cache: PathLike | None = None) -> dict[str, Any]:
    """Where the fixed point first loses stability as the gain lambda grows, at the
    config's ball, stiffness and target (``bbstudy boundary --json``).

    Parameters
    ----------
    config : mapping
        A config from :func:`load_config`; ``boundaries.gain`` is the gain range scanned.
    cache : path-like, optional
        The symbolic Jacobian's cache folder, as in :func:`fixed_point`.

    Returns
    -------
    result : dict
        The point's values (``arm_stiffness`` [N/m], ``ball_mass`` [kg], ...), ``found``
        (bool), ``reason`` and, when found: ``gain_critical`` [1] (lambda_c), ``type``
        (``'neimark_sacker'``, ``'flip'`` or ``'fold'``), ``angle`` [rad] of the critical
        pair (Neimark-Sacker), ``modulus`` [1], ``lyapunov_coefficient`` or
        ``flip_coefficient`` and ``criticality`` (sub- or supercritical), the Newton
        ``residual`` and the ``fixed_point`` there (a dict of its coordinates).
    """
    from bbstudy import stages

    return stages.boundary(_computed(config), cache=_symbolic_cache(cache))


def stability_region(config: Config, ball_mass: float, *, model: str = "sinus") -> tuple[pd.DataFrame, pd.DataFrame]:
    """The Monte Carlo stability region of one ball mass (MODEL 7; a row of Fig. 8 for the
    simplified model, of Fig. 7 for the Matsuoka loop; ``bbstudy stability-region``).

    Parameters
    ----------
    config : mapping
        A config from :func:`load_config`: the height grid (``stability_region`` or
        ``matsuoka.stability_region``), the starts (``starts.count``,
        ``matsuoka.start.count``), the replicates (``uncertainty.replicates``) and the
        success criterion (``success``). The same seeds as the pipeline's, so the rows are
        those of the pipeline's table for that mass.
    ball_mass : float
        The ball mass m_b [kg].
    model : {'sinus', 'matsuoka'}
        The simplified model (with its instantaneous-restitution baseline, MODEL 6) or the
        Matsuoka loop (its engine ``matsuoka.engine``, compiled on first use).

    Returns
    -------
    region : pandas.DataFrame
        Per ``ball_mass`` [kg], stiffness level, replicate and ``target_height`` [m]:
        ``starts``, ``successes`` [count], a count per outcome ``n_<outcome>`` [count] and
        ``success`` (at least one start succeeded).
    highest : pandas.DataFrame
        Per stiffness level (``low``, ``high`` and, for the simplified model,
        ``restitution``), success ``definition`` and replicate: ``stiffness`` [N/m],
        ``highest_height`` [m] (the highest target height that at least one start
        reached), the heights tried and succeeded [count], ``censored`` (still succeeding
        at the top of the search), and the same within the configured grid
        (``highest_in_grid`` [m], ``censored_in_grid``).
    """
    from bbstudy.studies import montecarlo

    sweep: dict[str, Callable[..., tuple[pd.DataFrame, pd.DataFrame]]] = {
        "sinus": montecarlo.stability_region,
        "matsuoka": montecarlo.matsuoka_stability_region,
    }
    if model not in sweep:
        raise ValueError(f"model {model!r} is not one of {tuple(sweep)}")
    return sweep[model](_computed(config), [float(ball_mass)])


def judge_claims(run: PathLike, config: Config | None = None) -> pd.DataFrame:
    """Every claim of the paper (C1-C9) judged on a run's tables, by the declared rules
    (the ``claims`` stage, without its files).

    Parameters
    ----------
    run : path-like
        A run folder (``results/<run>/`` of ``make paper``). Tables it lacks make the
        checks that read them ``not_testable``.
    config : mapping, optional
        The thresholds (``claims``) and intervals (``uncertainty``); default the run's own
        config, as recorded in the provenance of its first table, else :func:`load_config`.

    Returns
    -------
    claims : pandas.DataFrame
        One row per claim: ``claim``, ``section``, ``statement``, ``metric``, ``value``
        (in the metric's unit, named in ``metric``), ``interval_low``, ``interval_high``,
        ``verdict`` (``reproduced``, ``partly``, ``not_reproduced``, ``inconclusive`` or
        ``not_testable``), ``rule``, ``thresholds``, ``reason``, ``source`` and
        ``what_if``.
    """
    from bbstudy.claims.evaluate import evaluate_claims
    from bbstudy.claims.verdicts import TABLE_PATHS
    from bbstudy.io.tables import read_table as _read

    folder = Path(run)
    if not folder.is_dir():
        raise FileNotFoundError(f"no run folder {folder}")
    frames, provenance = {}, None
    for name, rel in TABLE_PATHS.items():
        if (folder / rel).is_file():
            frames[name], prov = _read(folder / rel)
            provenance = provenance or prov
    if config is None:
        config = (provenance or {}).get("bbstudy.config") or load_config()
    what_ifs = frames.pop("claims_what_ifs", None)
    return evaluate_claims(frames, config, what_ifs=what_ifs)


def read_table(path: PathLike) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Read a table the pipeline wrote (any ``.parquet`` under ``results/``).

    Parameters
    ----------
    path : path-like
        The ``.parquet`` file.

    Returns
    -------
    table : pandas.DataFrame
        The table.
    provenance : dict
        What it was computed from: ``bbstudy.config`` (the resolved config),
        ``bbstudy.config_hash``, ``bbstudy.versions`` (Python and every runtime
        dependency), the git commit, the seed and the stage's own entries.
    """
    from bbstudy.io.tables import read_table as _read

    return _read(path)


def units(table: pd.DataFrame) -> pd.DataFrame:
    """The unit and meaning of every column of a table of bbstudy's.

    Parameters
    ----------
    table : pandas.DataFrame
        A table returned by this API or read by :func:`read_table`.

    Returns
    -------
    units : pandas.DataFrame
        One row per column of ``table``, in order: ``column``, ``unit`` (an SI symbol such
        as ``m``, ``m/s``, ``kg``, ``N/m``, ``s``, ``rad``; ``1`` for a dimensionless
        quantity, ``count`` for a number of things; empty for labels, strings and flags)
        and ``description``.
    """
    from bbstudy.io.units import column_unit

    rows = []
    for column in table.columns:
        unit, description = column_unit(str(column)) or ("", "")
        rows.append({"column": str(column), "unit": unit, "description": description})
    return pd.DataFrame(rows, columns=["column", "unit", "description"])
