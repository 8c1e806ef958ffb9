"""Pure role logic: every role is `step(tick, inputs) -> frame`, with no I/O, clock or network.

Each role publishes one frame per tick; a consumer reads the producer's frame of tick k - L, where
L is the edge's lookahead (see `ncs.roles.dataflow`). Frames are immutable tuples of plain numbers and
strings, so any transport can carry them and every copy of the logic computes the same bits.
"""
