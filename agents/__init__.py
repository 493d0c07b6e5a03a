"""Controllers and learners for the flutter wing.

- :mod:`agents.controllers`: the controller interface (``predict``, ``linearize``), the LQR
  laws (:mod:`~agents.controllers.linear`), learned policies
  (:mod:`~agents.controllers.learned`) and the name registry
  (:mod:`~agents.controllers.registry`).
- :mod:`agents.learners`: the algorithm table, run configuration, callbacks, checkpoints
  and the training loop.
- :mod:`agents.certificate`: the local stability certificate of any controller.

``load_law(name, env)`` gives any registered law ready to act in an environment.

This package imports ``flutter_env`` and never ``benchmarks``.
"""

from agents.controllers.registry import load_law

__all__ = ["load_law"]
