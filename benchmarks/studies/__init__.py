"""The studies: each a frozen configuration, a run over it and its records (`flutter-bench STUDY`)."""
