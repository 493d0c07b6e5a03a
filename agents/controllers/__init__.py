"""Controllers: one interface, the laws, and their registry by name."""
