# %% [markdown]
# # Open a recording and plot it
#
# A pendulum run recorded to MCAP, read back with `ncs.open_recording` (the same summary as the
# run), and Fig. 6(a) drawn from it. A notebook in Jupytext's percent format: open it as a
# notebook (Jupyter with Jupytext, VS Code) or run it as a script.
#
#     python examples/recording.py             # 5 s of the pendulum (the paper's T)
#     NCS_FULL=1 python examples/recording.py  # 50 s
#
# The file is what `ncs sim pendulum --record pendulum.mcap` writes, and what Foxglove opens
# (docs/recording.md). Writes pendulum.mcap and recording.png into the working folder.

# %% Record a run
import os

import matplotlib.pyplot as plt

import ncs

DURATION = 50.0 if os.environ.get("NCS_FULL") == "1" else 5.0
# record.overwrite: a second run of this notebook replaces its own file (ncs overwrites none unless told to)
ran = ncs.simulate(ncs.load("pendulum", {"duration": DURATION, "record.overwrite": True}), record="pendulum.mcap")

# %% Read it back: the file alone gives the run's summary, every guarantee counted again
recorded = ncs.open_recording("pendulum.mcap")
assert recorded.summary.digest == ran.summary.digest and recorded.summary.R_s == ran.summary.R_s
print(f"{recorded.summary.ticks} ticks, {recorded.summary.modes[0].packets} packets, "
      f"R_s {recorded.summary.R_s:.2f} bit/s, guarantees {'hold' if recorded.ok else 'BROKEN'}")

# %% One row per tick
frame = recorded.to_pandas()
frame.head()

# %% Fig. 6(a): |z| of the unstable mode against its trigger level J
# z1 is mode 1's coordinate of the estimation error x - x^ in the modal form (unit-norm
# eigenvectors; docs/paper.md, "Eigen-data"). The sensor sends a packet when |z| reaches J; |z| grows on
# until the packet arrives, up to gamma later, and the decoder's jump brings it down: Lemma 1
# bounds it by J e^(A gamma) + (M/A)(e^(A gamma) - 1)
mode = recorded.summary.modes[0]
fig, ax = plt.subplots(figsize=(6, 3.5))
ax.plot(frame["t"], frame["z1"].abs(), label="|z| of mode 1")
ax.axhline(mode.J, color="k", linestyle="--", label=f"trigger level J = {mode.J:.3g}")
ax.axhline(mode.z_bound, color="r", linestyle=":", label=f"Lemma 1's bound {mode.z_bound:.3g}")
ax.set_xlabel("t (s)")
ax.set_ylabel("|z| (modal coordinate, units of x)")
ax.set_title(f"Fig. 6(a): pendulum, mode 1, {DURATION:g} s read from the recording", fontsize=10)
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig("recording.png", dpi=120)
plt.show()
