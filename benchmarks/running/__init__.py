"""Where tasks run: the executors (local pool, Ray), the cells and their memory budget."""
