"""flutter_env: active flutter suppression by optimal control, and a Gymnasium benchmark.

Importing the package registers the task ids of :mod:`flutter_env.tasks` (``FlutterSection-v0``,
``FlutterGoland-v0``, ``FlutterPaperWing-v0`` alias ``FlutterSuppression-v0``,
``FlutterPaperEnvelope-v0``); :func:`plant` gives a condition's linear plant as a
python-control ``StateSpace``.
"""

from flutter_env.plant import plant
from flutter_env.tasks import TASKS, register_tasks

ENV_ID = "FlutterSuppression-v0"

register_tasks()

__all__ = ["ENV_ID", "TASKS", "plant"]
