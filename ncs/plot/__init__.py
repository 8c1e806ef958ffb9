"""Plotting: matplotlib figures of a run, a sweep, a comparison and the paper's figures, drawn from
results the layers below made (ncs.record's analysis and trace, ncs.verdict's summaries)."""
