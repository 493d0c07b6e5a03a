"""The evaluation engine: the protocol's numbers, the batched episodes, their records and
summaries, the drawn distributions."""
