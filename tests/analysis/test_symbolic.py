"""The generated symbolic reduced map and Jacobian (eqs. 12-13) and their cache."""

import hashlib
import json
import pickle
import shutil

import numpy as np
import pytest
import sympy

from bbstudy.analysis import symbolic
from bbstudy.analysis.symbolic import cache as symbolic_cache
from bbstudy.engines.map import reduced_map
from bbstudy.model import status as st
from bbstudy.model.contact import contact_modes
from bbstudy.model.control import flight_time
from bbstudy.model.parameters import ControlParameters, ImpactParameters

G = 9.81


@pytest.fixture(scope="module")
def sym(symbolic_map):
    """The session's map (tests/conftest.py), generated in a fresh cache directory."""
    return symbolic_map


def _params(rng, n=None):
    """Random parameter sets (arrays of shape (n,), or scalars when n is None)."""
    impact = ImpactParameters.from_physical(
        ball_mass=rng.uniform(0.01, 0.2, n),
        ball_radius=0.02,
        quality_factor=5.48,
        racket_mass=1.0,
        arm_stiffness=rng.uniform(25.0, 2000.0, n),
        arm_damping=5.0,
        contact_time=rng.uniform(0.02, 0.03, n),
        gravity=G,
    )
    control = ControlParameters(gain=rng.uniform(0.0, 0.3, n), target_height=rng.uniform(0.3, 1.0, n))
    return impact, control


def _states(rng, n):
    A, phi, v = rng.uniform(0.02, 0.15, n), rng.uniform(0.05, 0.6, n), rng.uniform(2.0, 5.0, n)
    dt = flight_time(A * np.sin(phi), v, G) * (1.0 + rng.uniform(-0.02, 0.02, n))
    return np.column_stack([A, phi, dt, v])


def _rel_err(a, b):
    return np.abs(a - b) / np.maximum(np.abs(b), 1.0)


def _central_jacobian(state, p, c, rel_step=1e-6):
    """Central differences of the numeric reduced_map, and whether every probe was OK."""
    n = state.shape[0]
    J = np.empty((n, 4, 4))
    ok = np.ones(n, bool)
    for j in range(4):
        h = rel_step * np.abs(state[:, j])
        plus, minus = state.copy(), state.copy()
        plus[:, j] += h
        minus[:, j] -= h
        fp, cp = reduced_map(plus, p, c)
        fm, cm = reduced_map(minus, p, c)
        J[:, :, j] = (fp - fm) / (2.0 * h[:, None])
        ok &= (cp == st.OK) & (cm == st.OK)
    return J, ok


# --- the map ----------------------------------------------------------------------------


def test_generation_is_recorded(sym):
    assert sym.regenerated is True
    assert sym.generation_seconds > 0.0  # its duration is the benchmarks' (bench_jacobian.py)
    manifest = json.loads((sym.path / symbolic.MANIFEST_FILE).read_text())
    assert manifest["generation_seconds"] == pytest.approx(sym.generation_seconds)
    assert manifest["structure_hash"] == sym.structure_hash == sym.path.name
    assert manifest["sympy_version"] == sympy.__version__
    assert set(manifest["files"]) == {symbolic.MODULE_FILE, symbolic.EXPRESSIONS_FILE}


def test_map_matches_numeric_reduced_map_batched_parameters(sym):
    rng = np.random.default_rng(20240613)
    n = 2000
    p, c = _params(rng, n)
    X = _states(rng, n)
    ref, code = reduced_map(X, p, c)
    out, sym_code = sym.map(X, p, c, return_status=True)
    np.testing.assert_array_equal(sym_code, code)
    ok = code == st.OK
    assert ok.sum() >= 100
    assert np.all(np.isnan(out[~ok]))
    assert _rel_err(out[ok], ref[ok]).max() <= 1e-12


def test_map_matches_numeric_reduced_map_scalar_parameters_and_given_modes(sym):
    rng = np.random.default_rng(5)
    worst, n_ok = 0.0, 0
    for _ in range(8):
        p, c = _params(rng)
        X = _states(rng, 40)
        ref, code = reduced_map(X, p, c)
        modes = contact_modes(p)
        out = sym.map(X, p, c, modes=modes)
        np.testing.assert_array_equal(out, sym.map(X, p, c))
        ok = code == st.OK
        np.testing.assert_array_equal(np.isnan(out).any(axis=1), ~ok)
        n_ok += ok.sum()
        worst = max(worst, _rel_err(out[ok], ref[ok]).max())
    assert n_ok >= 100
    assert worst <= 1e-12


def test_single_state_without_batch_axis(sym):
    rng = np.random.default_rng(11)
    p, c = _params(rng)
    X = _states(rng, 20)
    ref, code = reduced_map(X, p, c)
    i = int(np.flatnonzero(code == st.OK)[0])
    assert sym.map(X[i], p, c).shape == (4,)
    assert sym.jacobian(X[i], p, c).shape == (4, 4)
    assert _rel_err(sym.map(X[i], p, c), ref[i]).max() <= 1e-12


# --- the Jacobian -----------------------------------------------------------------------


def test_jacobian_matches_central_differences(sym):
    rng = np.random.default_rng(42)
    n = 600
    p, c = _params(rng, n)
    X = _states(rng, n)
    J = sym.jacobian(X, p, c)
    J_fd, probes_ok = _central_jacobian(X, p, c)
    _, code = reduced_map(X, p, c)
    ok = (code == st.OK) & probes_ok
    assert ok.sum() >= 100
    err = np.linalg.norm(J[ok] - J_fd[ok], axis=(1, 2)) / np.linalg.norm(J_fd[ok], axis=(1, 2))
    assert err.max() <= 1e-6
    assert np.all(np.isnan(J[code != st.OK]))


def test_map_and_jacobian_agree_with_the_separate_functions(sym):
    rng = np.random.default_rng(8)
    p, c = _params(rng, 300)
    X = _states(rng, 300)
    f, J, code = sym.map_and_jacobian(X, p, c)
    np.testing.assert_array_equal(code, reduced_map(X, p, c)[1])
    np.testing.assert_allclose(f, sym.map(X, p, c), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(J, sym.jacobian(X, p, c), rtol=1e-13, atol=1e-13)


def test_jacobian_structure(sym):
    # A' does not depend on dt; phi', dt', v' depend on the state only through
    # (A', x_r', v_b'), so the rank is 3: one structurally zero eigenvalue (MODEL.md 5)
    rng = np.random.default_rng(3)
    p, c = _params(rng, 400)
    X = _states(rng, 400)
    J, code = sym.jacobian(X, p, c, return_status=True)
    J = J[code == st.OK]
    assert len(J) >= 100
    assert np.all(J[:, 0, 2] == 0.0)
    sv = np.linalg.svd(J, compute_uv=False)
    assert np.all(sv[:, 3] <= 1e-12 * sv[:, 0])


def test_imaginary_parts_cancel(sym):
    rng = np.random.default_rng(99)
    n = 1000
    p, c = _params(rng, n)
    X = _states(rng, n)
    _, code = reduced_map(X, p, c)
    ok = code == st.OK
    assert ok.sum() >= 100
    f = sym.map_complex(X, p, c)[ok]
    J = sym.jacobian_complex(X, p, c)[ok]
    assert f.dtype == J.dtype == np.complex128
    assert (np.abs(f.imag) / np.maximum(np.abs(f.real), 1.0)).max() < 1e-10
    j_scale = np.maximum(np.linalg.norm(J.real, axis=(1, 2)), 1.0)
    assert (np.linalg.norm(J.imag, axis=(1, 2)) / j_scale).max() < 1e-10


# --- serialisation ----------------------------------------------------------------------


def test_srepr_expressions_round_trip(sym):
    fresh = symbolic.build_expressions()
    loaded = sym.expressions()
    assert loaded["map"] == fresh["map"]
    assert loaded["jacobian"] == fresh["jacobian"]
    assert loaded["end_of_contact"] == fresh["end_of_contact"]


def test_pickles_by_reloading_the_cache(sym):
    clone = pickle.loads(pickle.dumps(sym))
    assert clone.regenerated is False
    assert clone.path == sym.path


# --- the cache --------------------------------------------------------------------------


def _copy_cache(sym, tmp_path):
    """A private copy of the module's cache root (so a test can damage it)."""
    root = tmp_path / "cache"
    shutil.copytree(sym.path.parent, root)
    return root, root / sym.path.name


def _file_hashes(directory):
    return {f.name: f.read_bytes() for f in directory.iterdir() if f.is_file()}


def test_second_generate_and_new_parameters_do_not_regenerate(sym, tmp_path):
    root, directory = _copy_cache(sym, tmp_path)
    before = _file_hashes(directory)
    again = symbolic.generate(root)
    assert again.regenerated is False
    assert again.structure_hash == sym.structure_hash
    assert again.generation_seconds == pytest.approx(sym.generation_seconds)
    rng = np.random.default_rng(1)
    for _ in range(3):  # other numerical parameters: same artifact
        p, c = _params(rng)
        again.jacobian(_states(rng, 5), p, c)
        assert symbolic.generate(root).regenerated is False
    assert _file_hashes(directory) == before
    assert not (directory / "__pycache__").exists()  # no bytecode cache is trusted or written


def test_structure_hash_ignores_numbers_but_follows_the_version(sym, monkeypatch):
    assert symbolic.structure_hash() == sym.structure_hash
    monkeypatch.setattr(symbolic.derive, "STRUCTURE_VERSION", "test-bump")
    assert symbolic.structure_hash() != sym.structure_hash


@pytest.fixture
def emitted(sym, monkeypatch):
    """The damage tests' regeneration emits the texts the module fixture's generation
    wrote, not sympy's derivation again (10 s each): what they check is the detection,
    the rewrite and the reload. test_missing_manifest_and_force regenerates for real,
    and checks that the derivation gives those bytes again. Returns the structure hashes
    emitted."""
    texts = tuple(
        (sym.path / name).read_bytes().decode("utf-8") for name in (symbolic.MODULE_FILE, symbolic.EXPRESSIONS_FILE)
    )
    calls = []

    def emit(structure_hash):
        calls.append(structure_hash)
        return texts

    monkeypatch.setattr(symbolic_cache, "_emit_module", emit)
    return calls


def _check_regenerated(root, directory, sym, match, emitted):
    with pytest.warns(symbolic.SymbolicCacheWarning, match=match):
        fresh = symbolic.generate(root)
    assert fresh.regenerated is True
    assert emitted == [sym.structure_hash]  # regenerated once, for the right structure
    assert fresh.path == directory
    for name in (symbolic.MODULE_FILE, symbolic.EXPRESSIONS_FILE):
        assert (directory / name).read_bytes() == (sym.path / name).read_bytes(), name
    assert symbolic.generate(root).regenerated is False
    rng = np.random.default_rng(2)
    p, c = _params(rng, 50)
    X = _states(rng, 50)
    np.testing.assert_array_equal(fresh.map(X, p, c), sym.map(X, p, c))


def test_garbage_appended_to_the_module_is_detected(sym, tmp_path, emitted):
    root, directory = _copy_cache(sym, tmp_path)
    with (directory / symbolic.MODULE_FILE).open("a") as fh:
        fh.write("\nthis is not python ][\n")
    _check_regenerated(root, directory, sym, "sha256", emitted)


def test_a_changed_digit_in_the_module_is_detected(sym, tmp_path, emitted):
    # still valid Python that imports fine, but computes something else
    root, directory = _copy_cache(sym, tmp_path)
    path = directory / symbolic.MODULE_FILE
    text = path.read_text()
    assert "2*numpy.pi" in text
    path.write_text(text.replace("2*numpy.pi", "3*numpy.pi", 1))
    _check_regenerated(root, directory, sym, "sha256", emitted)


def test_a_module_that_fails_to_import_is_detected_even_with_a_matching_manifest(sym, tmp_path, emitted):
    root, directory = _copy_cache(sym, tmp_path)
    path = directory / symbolic.MODULE_FILE
    path.write_text(path.read_text() + "\nraise RuntimeError('broken')\n")
    manifest_path = directory / symbolic.MANIFEST_FILE
    manifest = json.loads(manifest_path.read_text())
    manifest["files"][symbolic.MODULE_FILE]["sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
    manifest_path.write_text(json.dumps(manifest))
    _check_regenerated(root, directory, sym, "import failed", emitted)


def test_a_wrong_hash_manifest_is_regenerated(sym, tmp_path, emitted):
    root, directory = _copy_cache(sym, tmp_path)
    manifest_path = directory / symbolic.MANIFEST_FILE
    manifest = json.loads(manifest_path.read_text())
    manifest["structure_hash"] = "0" * 64
    manifest_path.write_text(json.dumps(manifest))
    _check_regenerated(root, directory, sym, "structure hash", emitted)


def test_a_wrong_file_hash_in_the_manifest_is_regenerated(sym, tmp_path, emitted):
    root, directory = _copy_cache(sym, tmp_path)
    manifest_path = directory / symbolic.MANIFEST_FILE
    manifest = json.loads(manifest_path.read_text())
    manifest["files"][symbolic.EXPRESSIONS_FILE]["sha256"] = "0" * 64
    manifest_path.write_text(json.dumps(manifest))
    _check_regenerated(root, directory, sym, "sha256", emitted)


def test_an_unreadable_manifest_is_regenerated(sym, tmp_path, emitted):
    root, directory = _copy_cache(sym, tmp_path)
    (directory / symbolic.MANIFEST_FILE).write_text("{not json")
    _check_regenerated(root, directory, sym, "unreadable manifest", emitted)


def test_a_missing_manifest_regenerates_the_same_bytes(sym, tmp_path):
    """A real regeneration (sympy's derivation again): the generator is deterministic,
    the texts are the module fixture's byte for byte."""
    root, directory = _copy_cache(sym, tmp_path)
    (directory / symbolic.MANIFEST_FILE).unlink()
    assert symbolic.generate(root).regenerated is True
    for name in (symbolic.MODULE_FILE, symbolic.EXPRESSIONS_FILE):
        assert (directory / name).read_bytes() == (sym.path / name).read_bytes(), name
    assert symbolic.generate(root).regenerated is False
    leftovers = [f.name for f in directory.iterdir() if ".tmp-" in f.name]
    assert leftovers == []


def test_force_regenerates_a_valid_artifact(sym, tmp_path, emitted):
    root, directory = _copy_cache(sym, tmp_path)
    assert symbolic.generate(root).regenerated is False
    assert symbolic.generate(root, force=True).regenerated is True
    assert emitted == [sym.structure_hash]
    assert symbolic.load_symbolic_map(root).regenerated is False
    leftovers = [f.name for f in directory.iterdir() if ".tmp-" in f.name]
    assert leftovers == []


# --- one map and one Jacobian per state size ----------------------------------------------


def test_the_module_holds_one_map_and_one_jacobian_per_state_size(sym):
    """The structural options are arguments: no function per arm law or actuator limit."""
    functions = {name for name in vars(sym.module) if callable(getattr(sym.module, name)) and not name.startswith("_")}
    per_size = {"reduced_map", "jacobian", "map_and_jacobian", "end_of_contact"}
    capped = {"capped", "capped_slope", "capped_omega_slope"}
    assert functions == per_size | {f"{name}_persist" for name in per_size} | capped


@pytest.mark.parametrize("limit", ["amplitude", "velocity"])
def test_the_capped_command_differentiates_as_min(sym, limit):
    """The generated module's cap and its two slopes against sympy's own ``Min`` and its
    derivatives, on both sides of the kink and on it (Heaviside 1/2)."""
    x, w, cap = sympy.symbols("x omega cap", positive=True)
    bound = cap if limit == "amplitude" else cap / w
    reference = sympy.Min(x, bound)
    code = symbolic.derive.LIMITS.index(limit)
    rng = np.random.default_rng(4)
    xs, ws, caps = rng.uniform(0.01, 0.2, 50), rng.uniform(4.0, 12.0, 50), rng.uniform(0.02, 0.8, 50)
    xs[:5] = (caps if limit == "amplitude" else caps / ws)[:5]  # on the kink
    for name, expr in (
        ("capped", reference),
        ("capped_slope", sympy.diff(reference, x)),
        ("capped_omega_slope", sympy.diff(reference, w)),
    ):
        f = sympy.lambdify(
            (x, w, cap), expr, modules=[{"Heaviside": lambda a, h=0.5: np.heaviside(a, float(h))}, "numpy"]
        )
        expected = np.broadcast_to(f(xs, ws, caps), xs.shape)
        got = np.broadcast_to(getattr(sym.module, name)(xs, ws, code, caps), xs.shape)
        np.testing.assert_allclose(got, expected, rtol=1e-15, atol=0, err_msg=name)
    # without a limit the command is the law's own
    assert sym.module.capped(xs, ws, 0, caps) is xs
    assert sym.module.capped_slope(xs, ws, 0, caps) == 1.0 and sym.module.capped_omega_slope(xs, ws, 0, caps) == 0.0
