"""Fig. 6(d) of the paper: the pendulum's information transmission rate R_s against the
delay bound gamma, from `ncs.sweep` into pandas, beside the data-rate theorem's A/ln 2.

    python examples/rate_against_gamma.py             # 4 values of gamma x 2 seeds x 10 s
    NCS_FULL=1 python examples/rate_against_gamma.py  # the paper's grid: 20 x 5 seeds x 100 s

`ncs figures` draws the same figure (with the bounds, from ncs/studies/figures.py).
Writes rate_against_gamma.csv and rate_against_gamma.png into the working folder.
"""

# %% Settings: CI-sized unless NCS_FULL=1
import math
import os

import matplotlib

matplotlib.use("Agg")  # files only: no window
import matplotlib.pyplot as plt

import ncs

FULL = os.environ.get("NCS_FULL") == "1"
POINTS, SEEDS, DURATION = (20, 5, 100.0) if FULL else (4, 2, 10.0)
# from 2 dt (the shortest gamma in-tick localization allows) to 0.2 s, as the paper's figure
GAMMAS = [0.01 + (0.2 - 0.01) * i / (POINTS - 1) for i in range(POINTS)]

# %% The sweep: every (gamma, seed) a run, one row each
pendulum = ncs.load("pendulum", {"duration": DURATION})  # Appendix A, M = 0.2
# jobs=2 would run two worker processes: fine in a notebook, but a script then needs its code under
# `if __name__ == "__main__":`, since each spawned worker imports the script
table = ncs.sweep(pendulum, {"channel.gamma": GAMMAS}, seeds=SEEDS).to_pandas()
assert len(table) == POINTS * SEEDS
assert table["ok"].all(), table[~table["ok"]]  # every guarantee held in every run

# %% R_s over the seeds of each gamma
rate = table.groupby("channel.gamma")["R_s"].agg(["mean", "min", "max"])
rate.to_csv("rate_against_gamma.csv")
print(rate)

# %% The data-rate theorem: no scheme keeps the plant bounded below A/ln 2 bit/s
A = max(mode.eigenvalue.real for mode in ncs.theory(pendulum).modes)
data_rate = A / math.log(2)
assert math.isclose(data_rate, table["data_rate"].iloc[0])  # the sweep's column of the same bound
print(f"A/ln 2 = {data_rate:.3f} bit/s")

# %% The figure
fig, ax = plt.subplots(figsize=(6, 4))
ax.errorbar(rate.index, rate["mean"], yerr=[rate["mean"] - rate["min"], rate["max"] - rate["mean"]],
            fmt="o-", capsize=3, label=f"measured R_s (mean, min-max over {SEEDS} seeds)")
ax.axhline(data_rate, color="k", linestyle="--", label="data-rate theorem A/ln 2")
ax.set_xlabel("delay bound gamma (s)")
ax.set_ylabel("R_s (bit/s)")
ax.set_title("Fig. 6(d): pendulum, M = 0.2")
ax.legend()
fig.tight_layout()
fig.savefig("rate_against_gamma.png", dpi=120)
