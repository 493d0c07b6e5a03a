"""Controllers for the flutter wing.

- :mod:`agents.controllers.linear`: the LQR baseline laws (full, partial, weighted, user Q/R; sampled
  counterparts) as small frozen objects with stable-baselines3's ``predict``.
- :mod:`agents.ppo`: PPO training on the batched twin, exact resume, learned policies.
- :mod:`agents.certificate`: local stability certificate of any policy (linearisation).
- :mod:`agents.policies`: controllers by name, the shipped PPO policies.

Physics (``flutter_env``) never imports this package.
"""
