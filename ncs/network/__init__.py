"""Shared networks: many loops' packets through one queue, delays from the traffic (docs/network.md).

Pure models, no I/O and no clocks: time is the tick grid passed in, every instant an exact
`Fraction` of a second, randomness from a seed given to the model. One module per model:

- `base`: the interface every model offers (`SharedNetwork.step`), the tick rule a delay is
  rounded by, and the `DelayBound` a model derives with its terms;
- `link`: one shared link (FIFO or priority queue, a buffer, background traffic, framing presets);
- `can`: CAN 2.0A, arbitration by identifier, frames with their stuff bits;
- `tdma`: a slot per loop in a fixed cycle;
- `priority`: the fixed-priority non-preemptive response-time analysis `can` and a priority
  `link` share;
- `fixed_point`: the smallest gamma that covers the bound derived at it, and how many loops fit.
"""
