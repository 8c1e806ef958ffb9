# %% [markdown]
# # Many loops on one network: the delay the traffic makes, and how many loops a link carries
#
# Eight pendulums (the paper's Appendix A design, M = 0.2, uniform w) share one FIFO link: each
# packet waits behind the others' in the link's queue, so the delay a loop sees comes from the
# traffic the loops make, and ncs derives the bound it can reach (network calculus: one packet in
# flight per loop). Then the link is cut until delays pass γ, and `ncs.capacity` counts the loops a
# link carries per scheme. A notebook in Jupytext's percent format: open it as a notebook (Jupyter
# with Jupytext, VS Code) or run it as a script.
#
#     python examples/many_loops.py             # 2 s runs; capacity at 20 kbit/s, 1 s runs
#     NCS_FULL=1 python examples/many_loops.py  # 20 s runs; capacity at 250 kbit/s, 5 s runs
#
# docs/network.md holds the models, the bounds and their proofs. Writes many_loops.png and
# many_loops_capacity.png into the working folder.

# %% Settings: CI-sized unless NCS_FULL=1
import os

import ncs

FULL = os.environ.get("NCS_FULL") == "1"
DURATION = 20.0 if FULL else 2.0
CAPACITY, CAPACITY_T = (250_000, 5.0) if FULL else (20_000, 1.0)

# %% Eight pendulums on a 250 kbit/s link (scenarios/pendulum-8-link.toml), seeds 1..8
eight = ncs.load("pendulum-8-link", {"duration": DURATION})
run = ncs.simulate_network(eight)  # ncs sim; ncs up runs a process per role per loop, same digest
assert run.ok, run  # every loop held every guarantee
run

# %% [markdown]
# The derived bound is a worst case: every other loop's packet queued ahead of one's own. The
# longest delay measured must lie below it, and the design's γ above it (else the design's
# assumption "every delay ≤ γ" would rest on luck).

# %% A row per loop: its own figures, and what the network did to its packets
loops = run.to_pandas()
assert (loops["delay_max"] <= loops["delay_bound"]).all() and (loops["delay_bound"] <= loops["gamma"]).all()
loops[["loop", "seed", "R_s", "packets", "delay_max", "delay_bound", "gamma", "delays_past_gamma"]]

# %% The figure: each loop's longest delay against its bound and γ, and its R_s
fig = run.plot()  # a matplotlib Figure: the cell's last expression shows it inline
fig.savefig("many_loops.png", dpi=120)
fig

# %% [markdown]
# ## The link cut until delays pass γ
#
# At 6 kbit/s the queue no longer drains within γ: delays past γ are counted per loop, and each
# loop's result is labelled as after a broken assumption. Once a sensor gives a packet up it sends
# again, so a loop may have several packets queued: each packet is held to the bound of what was
# offered up to then, and where the resends can outrun the link no finite bound exists. Those
# deliveries are counted (`unbounded`), not hidden; every other delivery stays within its bound.

# %%
cut = ncs.simulate_network(ncs.with_overrides(eight, {"network.capacity": 6000}))
rows = cut.to_pandas()
net = cut.summary.network
assert net is not None and net.delays_past_gamma > 0 and not rows["assumptions_held"].all()
assert sum(n.over_bound for n in net.per_loop) == 0  # no delivery past the bound it was held to
print(f"6 kbit/s, {DURATION:g} s: {net.delays_past_gamma} delays past gamma over {len(rows)} loops, "
      f"longest {net.delay_max:.3g} s; bound at the design {net.design_bound:.3g} s; "
      f"{net.unbounded} deliveries held to no finite bound (after a give-up)")
rows[["loop", "delays_past_gamma", "delay_max", "delay_bound", "assumptions_held", "ok"]]

# %% [markdown]
# ## How many loops a link carries
#
# Per scheme, the most copies of the pendulum's loop for which a design exists whose γ covers the
# bound the network's traffic makes (the smallest γ with bound(γ) ≤ γ, a fixed point, since a
# packet's size grows with γ), confirmed by a run of that many loops; with one more loop no γ
# covers the bound. Each packet here carries UDP, IPv4 and PPP headers besides its payload.

# %%
link = ncs.load("pendulum", {"network.capacity": CAPACITY, "network.framing": "udp-ipv4-ppp"})
carried = ncs.capacity(link, duration=CAPACITY_T)
assert carried.ok, carried
carried

# %%
fig = carried.plot()
fig.savefig("many_loops_capacity.png", dpi=120)
fig
