# %% [markdown]
# # R_s against the delay bound γ (Fig. 6(d) of the paper)
#
# The pendulum's information transmission rate R_s against the delay bound γ, from `ncs.sweep`
# into pandas, beside the data-rate theorem's A/ln 2. A notebook in Jupytext's percent format:
# open it as a notebook (Jupyter with Jupytext, VS Code) or run it as a script.
#
#     python examples/rate_against_gamma.py             # 4 values of gamma x 2 seeds x 10 s
#     NCS_FULL=1 python examples/rate_against_gamma.py  # the paper's grid: 20 x 5 seeds x 100 s
#
# `ncs figures` draws the same figure (with the bounds, from ncs/studies/figures.py).
# Writes rate_against_gamma.csv and rate_against_gamma.png into the working folder.

# %% Settings: CI-sized unless NCS_FULL=1
import math
import os

import matplotlib.pyplot as plt

import ncs

FULL = os.environ.get("NCS_FULL") == "1"
POINTS, SEEDS, DURATION = (20, 5, 100.0) if FULL else (4, 2, 10.0)
# from 2 dt (the shortest gamma in-tick localization allows) to 0.2 s, as the paper's figure
GAMMAS = [0.01 + (0.2 - 0.01) * i / (POINTS - 1) for i in range(POINTS)]

# %% The sweep: every (gamma, seed) a run, one row each
pendulum = ncs.load("pendulum", {"duration": DURATION})  # Appendix A, M = 0.2, uniform w
# jobs=2 would run two worker processes: fine in a notebook, but a script then needs its code under
# `if __name__ == "__main__":`, since each spawned worker imports the script
table = ncs.sweep(pendulum, {"channel.gamma": GAMMAS}, seeds=SEEDS).to_pandas()
assert len(table) == POINTS * SEEDS
assert table["ok"].all(), table[~table["ok"]]  # every guarantee held in every run

# %% R_s over the seeds of each gamma
rate = table.groupby("channel.gamma")["R_s"].agg(["mean", "min", "max"])
rate.to_csv("rate_against_gamma.csv")
rate

# %% [markdown]
# ## The data-rate theorem's A/ln 2
#
# The data-rate theorem bounds the *average* rate from below for any scheme that stabilizes the
# plant with packets that carry only payload: none does it below A/ln 2 bit/s (A the unstable
# eigenvalue). R_s here counts the timing scheme's payload bits only, and its packets carry more
# than their payload: when a packet arrives tells the controller when the trigger fired. So its
# R_s may lie below A/ln 2 while every guarantee holds; the next cell prints which points of this
# sweep do.

# %%
A = max(mode.eigenvalue.real for mode in ncs.theory(pendulum).modes)
data_rate = A / math.log(2)
assert math.isclose(data_rate, table["data_rate"].iloc[0])  # the sweep's column of the same bound
below = rate.index[rate["max"] < data_rate]
print(f"A/ln 2 = {data_rate:.3f} bit/s; every seed below it at gamma = "
      f"{', '.join(f'{g:.3f}' for g in below) or 'none'} s (of {POINTS} values, {SEEDS} seeds, {DURATION:g} s runs)")

# %% The figure
fig, ax = plt.subplots(figsize=(6, 4))
ax.errorbar(rate.index, rate["mean"], yerr=[rate["mean"] - rate["min"], rate["max"] - rate["mean"]],
            fmt="o-", capsize=3, label=f"timing scheme's R_s (mean, min-max over {SEEDS} seeds)")
ax.axhline(data_rate, color="k", linestyle="--", label=f"A/ln 2 = {data_rate:.2f} bit/s (payload-only schemes)")
ax.set_xlabel("delay bound γ (s)")
ax.set_ylabel("R_s (bit/s)")
ax.set_title(f"Fig. 6(d): pendulum, M = 0.2, uniform w, {DURATION:g} s runs")
ax.legend()
fig.tight_layout()
fig.savefig("rate_against_gamma.png", dpi=120)
plt.show()
