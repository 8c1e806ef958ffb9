# %% [markdown]
# # Bring your own plant
#
# A linear plant of your own, written as a scenario from Python, run under
# the paper's scheme, its guarantees checked, its trace in pandas.
#
#     python examples/own_plant.py             # 20 s runs
#     NCS_FULL=1 python examples/own_plant.py  # 200 s runs
#
# The plant is an unstable second-order one, x' = A x + B u + w with A = [[0, 1], [2, 0]] (eigenvalues
# +-sqrt 2), held by u = -K x^ with K = [4, 3] (closed-loop eigenvalues -1 and -2). Any linear plant
# goes the same way: A, B, K, x0 and the disturbance bound M; docs/scenario-keys.md lists every key.
# For an FMU, give [plant] kind = "fmu" and a [plant.fmu] table instead (docs/fmu.md, "A user's FMU").
# Writes own_plant.toml and own_plant.png into the working folder.

# %% The scenario, written as a TOML file (what `ncs sim own_plant.toml` would run too)
import os
from pathlib import Path

import matplotlib.pyplot as plt

import ncs

DURATION = 200.0 if os.environ.get("NCS_FULL") == "1" else 20.0
Path("own_plant.toml").write_text(f"""
name = "saddle"
duration = {DURATION}
dt = 0.005

[plant]
A = [[0.0, 1.0], [2.0, 0.0]]
B = [[0.0], [1.0]]
x0 = [0.01, 0.0]
state_names = ["angle", "rate"]  # in rad and rad/s
# without this table the disturbance is M = 0: none at all (docs/scenario-keys.md)
disturbance = {{ kind = "uniform", bound = 0.05 }}

[controller]
K = [[4.0, 3.0]]

[channel]
gamma = 0.05
""")
plant = ncs.load("own_plant.toml")

# %% What the paper promises for it, before any run
for mode in ncs.theory(plant).modes:
    print(f"mode {mode.mode}, eigenvalue {mode.eigenvalue.real:g}: trigger level J = {mode.J:.4g}")
    for bound in mode.bounds:
        print(f"  {bound.name}: {bound.value:.4g} {bound.unit}")

# %% One run: its summary and every guarantee checked
run = ncs.simulate(plant, trace=True)
print(f"R_s {run.summary.R_s:.3f} bit/s over {run.summary.ticks} ticks, digest {run.summary.digest}")
for check in run.checks:
    print(f"  {check.name}: {'holds' if check.held else 'BROKEN'} ({check.violations} of {check.of})")
assert run.ok

# %% The same plant under the worst disturbance the box |w_j| <= M allows: more packets, same guarantees
worst = ncs.simulate(ncs.load("own_plant.toml", {"plant.disturbance.kind": "worst"}))
print(f"worst-case disturbance: R_s {worst.summary.R_s:.3f} bit/s")
assert worst.ok and worst.summary.R_s >= run.summary.R_s

# %% Its trace, one row per tick
frame = run.to_pandas()
fig, ax = plt.subplots(figsize=(6, 3))
for name, unit in (("angle", "rad"), ("rate", "rad/s")):
    ax.plot(frame["t"], frame[f"x.{name}"], label=f"{name} ({unit})")
ax.set_xlabel("t (s)")
ax.set_ylabel("state x (rad, rad/s)")
w = plant.plant.disturbance
ax.set_title(f"{plant.name} plant, timing scheme: γ = {plant.channel.gamma:g} s, w {w.kind}, M = {w.bound:g}", fontsize=10)
ax.legend()
fig.tight_layout()
fig.savefig("own_plant.png", dpi=120)
plt.show()
