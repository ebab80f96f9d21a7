"""
One claim across the readings of the paper
==========================================

The paper allows more than one model where it is ambiguous (MODEL 9 on :doc:`/model`),
and the config names readings, each a set of overrides. ``make paper`` judges every
claim under every reading and writes the matrix ``results/<run>/readings/matrix.parquet``:
a run's output, not in the repository. What the repository holds is that matrix's
summary as generated into :doc:`/results` (between its ``readings`` markers). So this
example needs no run of the pipeline: it reads that committed block, and recomputes one
claim's check under every reading on the spot to set beside it.

The claim is C2, "the equilibrium amplitude is smaller with higher stiffness"; its check
at the default point is ``A*(K_low) - A*(K_high)`` [m], two fixed points per reading.
"""

import re
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

import bbstudy

# %%
# The readings of the config, and the verdicts of the committed matrix. Each line of the
# block gives, per claim, the verdict and the value of its first check.

cfg = bbstudy.load_config()
readings = bbstudy.readings(cfg)
print(readings.assign(overrides=readings.overrides.map(" ".join)).to_string(index=False))

try:
    here = Path(__file__).resolve().parent  # run as a script
except NameError:  # run by sphinx-gallery, in the example's folder
    here = Path.cwd()
results = here.parent / "results.md"  # docs/results.md of the repository
block = results.read_text(encoding="utf-8").split("<!-- readings:start", 1)[1].split("<!-- readings:end -->", 1)[0]
committed = []
for name, cells in re.findall(r"^- `([^`]+)`: (C1 .*)$", block, flags=re.MULTILINE):
    for claim, verdict, check, value in re.findall(r"(C\d) (\w+) \((\w+) ([^)]+)\)", cells):
        committed.append({"reading": name, "claim": claim, "verdict": verdict, "check": check, "value": float(value)})
matrix = pd.DataFrame(committed)
print(
    matrix.pivot_table(index="reading", columns="claim", values="verdict", aggfunc="first")
    .loc[readings.reading]
    .to_string()
)

# %%
# C2's check recomputed under every reading, beside the committed value. (Under
# ``matsuoka_per_stiffness`` the matrix has no value: that reading recomputes the
# Matsuoka loop alone, so the simplified model's checks are ``not_testable`` there.)

k_low, k_high = cfg["study"]["stiffness_low"], cfg["study"]["stiffness_high"]
live = {}
for name in readings.reading:
    a = [
        bbstudy.fixed_point(bbstudy.load_config(reading=name, overrides=[f"arm.stiffness={k}"]))["A"]
        for k in (k_low, k_high)
    ]
    live[name] = a[0] - a[1]
c2 = matrix[matrix.claim == "C2"].set_index("reading").reindex(readings.reading)
c2["recomputed"] = pd.Series(live)
print(c2[["verdict", "value", "recomputed"]].to_string())

# %%
# The plot: C2's check per reading, coloured by the committed verdict; above zero the
# stiffer arm has the smaller amplitude.

colours = {"reproduced": "tab:green", "partly": "tab:olive", "not_reproduced": "tab:red", "not_testable": "0.6"}
fig, ax = plt.subplots(figsize=(8, 5.5))
ax.barh(c2.index, 1e3 * c2.recomputed, color=[colours.get(v, "0.3") for v in c2.verdict])
ax.plot(1e3 * c2.value, c2.index, "k|", ms=12, label="committed matrix")
ax.axvline(0, color="k", lw=0.8)
ax.invert_yaxis()
ax.set_xlabel("A*(K_low) - A*(K_high) [mm]")
ax.set_title("Claim C2 under each reading")
ax.legend(loc="lower right")
fig.tight_layout()
plt.show()
