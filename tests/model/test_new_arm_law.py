"""Adding an arm law is three edits (docs, design: "Adding an arm law"): in a copy of the
package, a law ``halfway`` (half the reference's acceleration fed forward, half its
spring) is added to the readings registry and to the coefficients of
``bbstudy.model.contact.arm_law``, nothing else; the config then takes ``arm.law:
halfway``, and the contact's closed form, its matrix exponential, the absolute equations
by DOP853, the numpy map, the symbolic map and its Jacobian all run it and agree."""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import watched  # tests/watched.py: subprocesses under a hang guard

import bbstudy

CHECK = r"""
import json, sys
import numpy as np
from scipy.integrate import solve_ivp
import bbstudy
from bbstudy.analysis import symbolic
from bbstudy.config import load_config
from bbstudy.engines.map import reduced_map
from bbstudy.model import status as st
from bbstudy.model.contact import contact_modes, contact_propagator, contact_propagator_expm, contact_rhs
from bbstudy.model.parameters import control_parameters, impact_parameters

cfg = load_config(overrides=["arm.law=halfway"])
rng = np.random.default_rng(5)
n = 40
p = impact_parameters(cfg, arm_stiffness=rng.uniform(25.0, 1025.0, n), ball_mass=rng.uniform(0.01, 0.3, n))
z0 = np.column_stack([np.full(n, p.ball_radius), np.zeros(n), rng.uniform(-6.0, -1.0, n), np.zeros(n)])
A, w, th = rng.uniform(0.02, 0.3, n), rng.uniform(4.0, 12.0, n), rng.uniform(0.0, 2 * np.pi, n)
modal = contact_propagator(contact_modes(p), z0, A, w, p.contact_time, th)
expm = contact_propagator_expm(p, z0, A, w, p.contact_time, th)
i = 3
pi = impact_parameters(cfg, arm_stiffness=float(p.arm_stiffness[i]), ball_mass=float(p.ball_mass[i]))
def rhs(t, X):
    a = w[i] * t + th[i]
    return contact_rhs(pi, X, A[i] * np.sin(a), A[i] * w[i] * np.cos(a), -A[i] * w[i] ** 2 * np.sin(a))
xu0, vu0 = A[i] * np.sin(th[i]), A[i] * w[i] * np.cos(th[i])
T = float(pi.contact_time)
X0 = [xu0 + z0[i, 0], xu0 + z0[i, 1], vu0 + z0[i, 2], vu0 + z0[i, 3]]
sol = solve_ivp(rhs, (0, T), X0, method="DOP853", rtol=1e-12, atol=1e-13)
xuT, vuT = A[i] * np.sin(w[i] * T + th[i]), A[i] * w[i] * np.cos(w[i] * T + th[i])
absolute = sol.y[:, -1] - [xuT, xuT, vuT, vuT]
c = control_parameters(cfg, target_height=rng.uniform(0.3, 2.0, n))
X = np.column_stack(
    [rng.uniform(0.05, 0.3, n), rng.uniform(0.05, 0.5, n), rng.uniform(0.4, 1.2, n), rng.uniform(2.5, 7.0, n)]
)
ref, code = reduced_map(X, p, c)
sym = symbolic.generate(sys.argv[1])
mapped = sym.map(X, p, c)
J = sym.jacobian(X, p, c)
h = 1e-6
fd = np.empty_like(J)
for j in range(4):
    up, down = X.copy(), X.copy()
    up[:, j] += h * np.abs(X[:, j]); down[:, j] -= h * np.abs(X[:, j])
    fd[:, :, j] = (reduced_map(up, p, c)[0] - reduced_map(down, p, c)[0]) / (2 * h * np.abs(X[:, j]))[:, None]
ok = code == st.OK
impedance = reduced_map(X, impact_parameters(load_config(), arm_stiffness=p.arm_stiffness, ball_mass=p.ball_mass), c)[0]
print(json.dumps({
    "package": bbstudy.__file__,
    "law": cfg["arm"]["law"],
    "ok": int(ok.sum()),
    "modal_vs_expm": float(np.max(np.abs(modal - expm) / np.maximum(1.0, np.abs(expm)))),
    "modal_vs_dop853": float(np.max(np.abs(modal[i] - absolute))),
    "symbolic_vs_numpy": float(np.max(np.abs(mapped[ok] - ref[ok]))),
    "jacobian_vs_fd": float(np.max(np.abs(J[ok] - fd[ok]) / np.maximum(1.0, np.abs(fd[ok])))),
    "moves_the_map": float(np.nanmax(np.abs(impedance[ok] - ref[ok]))),
}))
"""


def _add_the_law(package: Path) -> None:
    """The two edits of the package (the third, the law's written equation, is a test's)."""
    readings = package / "model" / "readings.py"
    text = readings.read_text()
    old = 'for law in ("impedance", "anchored", "printed")'
    assert text.count(old) == 1
    readings.write_text(text.replace(old, 'for law in ("impedance", "anchored", "printed", "halfway")'))
    contact = package / "model" / "contact.py"
    text = contact.read_text()
    old = '        "printed": ArmLaw(feedforward=0.0, reference=0.0, spring=-1.0, damper=-1.0),\n'
    assert text.count(old) == 1
    new = old + '        "halfway": ArmLaw(feedforward=0.5, reference=0.5, spring=1.0, damper=1.0),\n'
    contact.write_text(text.replace(old, new))


@pytest.mark.slow
def test_a_new_arm_law_is_the_registry_and_its_coefficients(tmp_path):
    package = tmp_path / "src" / "bbstudy"
    shutil.copytree(Path(bbstudy.__file__).parent, package, ignore=shutil.ignore_patterns("__pycache__"))
    _add_the_law(package)
    env = {**os.environ, "PYTHONPATH": str(package.parent)}
    done = watched.run(
        [sys.executable, "-c", CHECK, str(tmp_path / "symbolic")], env=env, capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr[-3000:]
    found = json.loads(done.stdout.strip().splitlines()[-1])
    assert Path(found["package"]).is_relative_to(package) and found["law"] == "halfway"
    assert found["ok"] >= 20
    assert found["modal_vs_expm"] < 1e-9
    assert found["modal_vs_dop853"] < 1e-8
    assert found["symbolic_vs_numpy"] < 1e-10
    assert found["jacobian_vs_fd"] < 1e-5
    assert found["moves_the_map"] > 1e-4  # a law of its own, not the impedance one
