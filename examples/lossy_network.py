# %% [markdown]
# # A lossy network: what the recovery packet buys, and the loss a loop survives
#
# The paper assumes every packet arrives within γ. Here the scalar plant (Fig. 3's, A = 5.545,
# M = 0.4, uniform w) loses each packet independently with probability p. A sensor whose
# acknowledgement does not come within D + 1 ticks gives the packet up and triggers again; with
# `scheme.recovery = true` (the default) its next packet is a *recovery packet*, which says how far
# |z| went, so one delivery brings it back within ρ0 J. With `scheme.recovery = false` it is the
# paper's packet, whose fixed-size jump cannot undo a long streak of losses.
# A notebook in Jupytext's percent format: open it as a notebook (Jupyter with Jupytext, VS Code)
# or run it as a script.
#
#     python examples/lossy_network.py             # 200 s runs, 3 seeds
#     NCS_FULL=1 python examples/lossy_network.py  # 1000 s runs, 10 seeds
#
# docs/channel.md derives the recovery packet and the loss condition. Writes lossy_network.csv
# and lossy_network.png into the working folder.

# %% Settings: CI-sized unless NCS_FULL=1
import os

import matplotlib.pyplot as plt
import pandas as pd

import ncs

FULL = os.environ.get("NCS_FULL") == "1"
DURATION, SEEDS = (1000.0, 10) if FULL else (200.0, 3)
LOSSES = [0.05, 0.1, 0.2, 0.3]

# %% The loss the theory allows: the mean-square condition p e^{2 A (D+1) dt} < 1
scalar = ncs.load("scalar", {"duration": DURATION})
limit = next(b for b in ncs.theory(scalar).modes[0].bounds if b.name == "i.i.d. loss p, upper (mean square)")
print(f"mean square bounded under i.i.d. loss p < p* = {limit.value:.3f} (with recovery; without it, no p > 0 is enough)")

# %% The same losses, seeds and runs, with the recovery packet and without it
runs = []
for recovery in (True, False):
    sc = ncs.with_overrides(scalar, {"scheme.recovery": recovery})
    rows = ncs.sweep(sc, {"channel.loss": LOSSES}, seeds=SEEDS).to_pandas()
    runs.append(rows.assign(recovery=recovery))
table = pd.concat(runs, ignore_index=True)
survival = table.groupby(["recovery", "channel.loss"]).agg(
    diverged=("diverged", "sum"), runs=("diverged", "size"), largest_z_over_J=("max_z_over_J", "max"),
    R_s_mean=("R_s", "mean"))
survival.to_csv("lossy_network.csv")
survival

# %% [markdown]
# "Diverged" is the point of no return: past it a fixed-size jump removes less than z grows
# whatever the channel does (docs/channel.md). Every loss is a broken assumption of the paper, so
# each run's checks say "only after an assumption broke"; what matters here is whether |z| came back.

# %%
with_recovery = survival.loc[True]
assert with_recovery["diverged"].sum() == 0, with_recovery  # no run diverged with the recovery packet
below = [p for p in LOSSES if p < limit.value]
print(f"with recovery: 0 of {int(with_recovery['runs'].sum())} runs diverged; "
      f"without: {int(survival.loc[False]['diverged'].sum())} of {int(survival.loc[False]['runs'].sum())} "
      f"({DURATION:g} s runs, {SEEDS} seeds; of the losses {LOSSES}, below p*: {below})")

# %% The figure: the largest |z|/J each run reached, against the loss
fig, ax = plt.subplots(figsize=(6, 4))
finite = table[table["max_z_over_J"] < float("inf")]
top = 10 * finite["max_z_over_J"].max()  # where a diverged run is marked: its |z| grew without bound
for recovery, marker in ((True, "o"), (False, "x")):
    part = finite[finite["recovery"] == recovery]
    label = "recovery packet (default)" if recovery else "paper's packet (scheme.recovery = false)"
    ax.semilogy(part["channel.loss"], part["max_z_over_J"], marker, label=label)
gone = table[table["diverged"]]
if len(gone):
    ax.semilogy(gone["channel.loss"], [top] * len(gone), "^", color="C3",
                label=f"diverged ({len(gone)} runs, marked at {top:.3g})")
ax.axvline(limit.value, color="k", linestyle="--", label=f"mean-square limit p* = {limit.value:.3f}")
ax.set_xlabel("loss probability p (per packet)")
ax.set_ylabel("largest |z|/J of the run (ratio), log scale")
ax.set_title(f"scalar plant, M = 0.4 uniform, {DURATION:g} s runs, {SEEDS} seeds per p")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig("lossy_network.png", dpi=120)
plt.show()
