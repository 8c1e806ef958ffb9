# %% [markdown]
# # What timing is worth
#
# The paper's timing scheme against two schemes whose packets carry only payload, on the same
# plant, channel and seeds, with `ncs.compare`: `no-timing` (the same trigger |z| = J, but the
# decoder never learns the sending time from when a packet arrives: the packet says it) and
# `periodic` (the lowest-rate periodic design with the timing design's worst-case |z|). Each point
# runs twice: under the scenario's own disturbance and delays, and under the worst ncs has against
# each scheme (the closed-loop adversary with the adversarial channel; docs/compare.md,
# "What timing is worth"). A notebook in Jupytext's percent format: open it as a notebook (Jupyter with Jupytext,
# VS Code) or run it as a script.
#
#     python examples/what_timing_is_worth.py             # 3 values of gamma x 1 seed x 5 s
#     NCS_FULL=1 python examples/what_timing_is_worth.py  # 4 values x 3 seeds x 20 s
#
# `ncs compare scenarios/scalar.toml --set channel.gamma=0.01:0.2:4` draws the same comparison.
# Writes what_timing_is_worth.csv and what_timing_is_worth.png into the working folder.

# %% Settings: CI-sized unless NCS_FULL=1
import os

import matplotlib.pyplot as plt
import pandas as pd

import ncs

FULL = os.environ.get("NCS_FULL") == "1"
GAMMAS, SEEDS, DURATION = ([0.01, 0.0733, 0.137, 0.2], 3, 20.0) if FULL else ([0.01, 0.1, 0.2], 1, 5.0)
SCHEMES = ("timing", "no-timing", "periodic")

# %% The comparison: every (disturbance, scheme, gamma) a row, over the seeds
scalar = ncs.load("scalar", {"duration": DURATION})  # x' = A x + u + w, A = 5.5651 (the pendulum's unstable mode)
comparison = ncs.compare(scalar, {"channel.gamma": GAMMAS}, schemes=SCHEMES, seeds=SEEDS,
                         disturbances=("scenario", "worst"))
assert comparison.ok  # every run of every scheme held its own guarantees and stayed within its rate bound
rows = pd.DataFrame([row.to_dict() for row in comparison.rows])
rows.to_csv("what_timing_is_worth.csv", index=False)
for disturbance in comparison.disturbances:
    print(f"{disturbance}: {rows.loc[rows['disturbance'] == disturbance, 'conditions'].iloc[0]}")
rows[["disturbance", "scheme", "channel.gamma", "R_s_mean", "R_s_min", "R_s_max", "bits_per_packet", "bound", "ok"]]

# %% [markdown]
# ## Which scheme sent the fewest bits, point by point
#
# R_s is the payload rate: bits sent per second. The timing scheme's packets also carry when they
# arrive; the other two carry only payload, so the data-rate theorem's A/ln 2 bounds their average
# rate from below, and not the timing scheme's. The next cell prints, from the rows above, the
# scheme with the lowest mean R_s at each point and the timing scheme's R_s against A/ln 2.

# %%
data_rate = rows["data_rate"].iloc[0]
for (disturbance, gamma), point in rows.groupby(["disturbance", "channel.gamma"]):
    fewest = point.loc[point["R_s_mean"].idxmin()]
    timing = point.loc[point["scheme"] == "timing", "R_s_mean"].iloc[0]
    print(f"{disturbance:8} gamma = {gamma:.4g} s: fewest bits {fewest['scheme']} ({fewest['R_s_mean']:.3g} bit/s); "
          f"timing {timing:.3g} bit/s, {'below' if timing < data_rate else 'at or above'} A/ln 2 = {data_rate:.3g}")

# %% The figure: R_s against gamma, a panel per disturbance
fig, axes = plt.subplots(1, len(comparison.disturbances), figsize=(10, 4), sharey=True)
for ax, disturbance in zip(axes, comparison.disturbances):
    under = rows[rows["disturbance"] == disturbance]
    for scheme in SCHEMES:
        one = under[under["scheme"] == scheme]
        ax.errorbar(one["channel.gamma"], one["R_s_mean"],
                    yerr=[one["R_s_mean"] - one["R_s_min"], one["R_s_max"] - one["R_s_mean"]],
                    fmt="o-", capsize=3, label=scheme)
    ax.axhline(data_rate, color="k", linestyle="--", label=f"A/ln 2 = {data_rate:.2f} bit/s")
    ax.set_xlabel("delay bound γ (s)")
    ax.set_ylabel("R_s (bit/s)")
    ax.set_title(f"{disturbance}: {under['conditions'].iloc[0]}", fontsize=9)
    ax.legend()
fig.suptitle(f"scalar plant, {SEEDS} seed(s), runs of H = {comparison.horizon_s:g} s: mean and min-max R_s")
fig.tight_layout()
fig.savefig("what_timing_is_worth.png", dpi=120)
plt.show()
