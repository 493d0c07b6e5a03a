"""Learners: the algorithm table, hyperparameter resolution, training callbacks,
checkpoints and the training loop (``flutter-bench train``)."""
