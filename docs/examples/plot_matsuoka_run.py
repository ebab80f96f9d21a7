"""
A Matsuoka run, plotted from its table
======================================

The full loop of the paper's Fig. 1 (MODEL 8 on :doc:`/model`): a Matsuoka CPG drives a
compliant arm whose racket bounces the ball, and the sensorimotor laws adjust the CPG's
tonic input at every apex. One release of the ball (0.5 m, at rest, after the CPG's 5 s
warm-up), 25 bounces, at K_low and at K_high, on the exact engine
(``matsuoka.engine: exact``: piecewise-affine propagation without tolerances). Its
kernels are compiled with numba the first time (tens of seconds, once per machine; then
they load from the user's cache).
"""

import matplotlib.pyplot as plt

import bbstudy

cfg = bbstudy.load_config()
table = bbstudy.simulate(cfg, model="matsuoka", engine="exact", bounces=25, starts=[(0.5, 0.0)])
print(table[["stiffness_level", "k", "t", "apex", "tonic", "status", "reason"]].head(8).to_string(index=False))

# %%
# Every column has its unit and meaning:

print(bbstudy.units(table).query("unit != ''").to_string(index=False))

# %%
# The apex of every bounce against the target height, and the 2 cm band of the success
# criterion (MODEL 7):

target = cfg["control"]["target_height"]
tolerance = cfg["success"]["tolerance"]
fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
for level, run in table.groupby("stiffness_level"):
    top.plot(run.k, run.apex, "o-", ms=3, label=f"{level} ({run.arm_stiffness.iloc[0]:g} N/m)")
    bottom.plot(run.k, run.tonic, "o-", ms=3)
top.axhspan(target - tolerance, target + tolerance, color="0.85", label="target +- tolerance")
top.set_ylabel("apex [m]")
top.legend()
bottom.set_xlabel("bounce k")
bottom.set_ylabel("tonic input c [1]")
fig.suptitle("Matsuoka loop, exact engine, one release")
plt.show()
