"""Files and reports: the disk cache, safe writes, markdown tables, summaries, plots, the wing
card."""
