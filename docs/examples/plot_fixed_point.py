"""
A fixed point and its eigenvalues at two stiffnesses
=====================================================

The simplified model's discretized cycle has a fixed point (eq. 14 of the paper,
corrected: MODEL 5 on :doc:`/model`) where the ball bounces to the target height for
ever. Its stability is that of the reduced map's Jacobian (eq. 13): the fixed point is
stable when every eigenvalue lies inside the unit circle. Here are both at the paper's
two arm stiffnesses, K_low = 25 N/m and K_high = 1025 N/m, at the default ball (50 g),
gain (0.05) and target height (0.5 m).
"""

import matplotlib.pyplot as plt
import numpy as np

import bbstudy

cfg = bbstudy.load_config()
stiffness = {"K_low": cfg["study"]["stiffness_low"], "K_high": cfg["study"]["stiffness_high"]}
fixed = {
    name: bbstudy.fixed_point(bbstudy.load_config(overrides=[f"arm.stiffness={k}"])) for name, k in stiffness.items()
}

for name, fp in fixed.items():
    print(
        f"{name} ({stiffness[name]:g} N/m): A* = {fp['A'] * 1e3:.3f} mm, phi* = {fp['phi']:.4f} rad, "
        f"dt* = {fp['dt']:.4f} s, v_b* = {fp['v_b']:.4f} m/s, spectral radius {fp['spectral_radius']:.4f}"
    )
    for e in fp["eigenvalues"]:
        value = complex(e["re"], e["im"])
        print(f"    {value:.4f}  |{e['abs']:.4f}|  {e['label']:8s} dominant state {e['dominant_state']}")

# %%
# The equilibrium amplitude is smaller with the stiffer arm (the paper's claim C2), and
# the eigenvalues are those the paper describes (claim C3): a structural zero (``dt`` is
# a redundant state), a complex-conjugate pair and one small real eigenvalue.

fig, ax = plt.subplots(figsize=(5, 5))
circle = np.exp(1j * np.linspace(0, 2 * np.pi, 400))
ax.plot(circle.real, circle.imag, color="0.6", lw=1, label="unit circle")
for (name, fp), marker in zip(fixed.items(), ("o", "x"), strict=True):
    ev = np.array([complex(e["re"], e["im"]) for e in fp["eigenvalues"]])
    ax.plot(ev.real, ev.imag, marker, ms=9, mfc="none" if marker == "o" else None, ls="none", label=name)
ax.set_aspect("equal")
ax.set_xlabel("Re")
ax.set_ylabel("Im")
ax.set_title("Eigenvalues of the reduced map's Jacobian")
ax.legend(loc="lower left")
plt.show()
