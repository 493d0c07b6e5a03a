"""Timing scripts (`python -m benchmarks.timing.speed_X`): speed and memory, nothing imports them."""
