"""The aeroelastic model, in the data's order: geometry and structure, the rational fits of the
aerodynamic tables (Roger, Karpel), the state space, the flutter point; the atmosphere and the
published references (the wings and the tables are the rooms ``flutter_env.wings`` and
``flutter_env.aero``)."""
