"""
Passive and NAC on the paper's Case 2
=====================================

One run of each system on Case 2 of the paper (a bump, then a pothole), 3 s each: the body
travel xs of the passive suspension and of the NAC, and the road under the wheel.
:func:`suspensionlab.simulate` returns a :class:`~suspensionlab.sim.results.Result`; its
signals are arrays on the output grid (1 ms), in SI units.
"""

# %%
# Two runs
# --------
# The first call of each system compiles its kernel (numba), later calls are fast.
import matplotlib.pyplot as plt

from suspensionlab import simulate

passive = simulate("passive", case=2, t_end=3.0)
nac = simulate("nac", case=2, t_end=3.0)
print(passive)
print(nac)

# %%
# Body travel
# -----------
# Displacements are measured from static equilibrium, upward positive; ``xr`` is the road.
fig, ax = plt.subplots(figsize=(7, 3.5), layout="constrained")
ax.plot(passive.t, 100 * passive["xr"], color="0.6", lw=1, label="road xr")
ax.plot(passive.t, 100 * passive["xs"], label="passive xs")
ax.plot(nac.t, 100 * nac["xs"], label="NAC xs")
ax.set_xlabel("t [s]")
ax.set_ylabel("displacement [cm]")
ax.set_title("Case 2: body travel")
ax.legend()
plt.show()

# %%
# A few numbers
# -------------
# Some metrics of each run: the RMS body acceleration (m/s^2), the largest body travel (m)
# and the intervals in which the wheel leaves the road (s).
for res in (passive, nac):
    m = res.metrics
    print(f"{res.system:8s} rms(as) = {m['rms_accel']:.3f} m/s^2, "
          f"max|xs| = {m['max_abs_xs']:.4f} m, "
          f"liftoff {[[round(a, 3), round(b, 3)] for a, b in m['liftoff_intervals']]}")
