"""The measuring code: one evaluation path, the statistics, the test split."""
