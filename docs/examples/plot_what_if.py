"""
A what-if in ten lines
======================

What if the contact lasted 20 ms instead of the default 25 ms (the paper gives
20-30 ms)? Change the config value, recompute, compare: the same question a what-if run
of the whole pipeline answers (``make paper RUN=tc20 SET="impact='{contact_time: 0.02}'"``),
here for the fixed point and its largest eigenvalue at both stiffnesses.
"""

import pandas as pd

import bbstudy

rows = []
for contact_time in (0.025, 0.02):
    for k in (25.0, 1025.0):
        cfg = bbstudy.load_config(overrides=[f"impact.contact_time={contact_time}", f"arm.stiffness={k}"])
        fp = bbstudy.fixed_point(cfg)
        rows.append({"T_c [s]": contact_time, "k_r [N/m]": k, "A* [mm]": 1e3 * fp["A"], "rho": fp["spectral_radius"]})
table = pd.DataFrame(rows)
print(table.to_string(index=False))

# %%
# The stiffness effect on the largest eigenvalue, ``(rho_high - rho_low) / rho_low``, is
# what the paper's claim C5 puts at 5-15 %. Per contact time:

wide = table.pivot_table(index="T_c [s]", columns="k_r [N/m]", values="rho")
print(((wide[1025.0] - wide[25.0]) / wide[25.0]).rename("relative change of rho").to_string())

# %%
# A shorter contact moves the equilibrium amplitude by a fraction of a millimetre and the
# stiffness effect stays far below the paper's 5 %: the contact time does not explain
# the difference (:doc:`/results`, claim C5).

ax = table.pivot_table(index="k_r [N/m]", columns="T_c [s]", values="rho").plot.bar(rot=0)
ax.set_ylabel("spectral radius rho [1]")
ax.set_ylim(0.7, 0.8)
ax.set_title("Largest eigenvalue modulus, by stiffness and contact time")
