"""Controllers by name: the LQR laws and the shipped PPO policies.

``ppo-partial`` and ``ppo-full`` live in ``agents/policies/<name>/`` (model.zip,
normalization.json, config.json with the command and seed that trained them); ``ppo:PATH``
loads any run folder or policy folder.
"""

from __future__ import annotations

from pathlib import Path

from flutter_env._validate import FlutterInputError

POLICY_DIR = Path(__file__).parent / "policies"
SHIPPED = ("ppo-partial", "ppo-full")
LINEAR = ("open-loop", "lqr-full", "lqr-partial", "lqr-weighted")


def is_learned(name: str) -> bool:
    return name in SHIPPED or name.startswith("ppo:")


def policy_path(name: str) -> Path:
    """Folder of a learned controller name; raises at once if it is missing."""
    if name in SHIPPED:
        p = POLICY_DIR / name
    elif name.startswith("ppo:"):
        p = Path(name[4:]).expanduser()
    else:
        raise FlutterInputError(f"unknown controller {name!r}; valid: {', '.join(LINEAR + SHIPPED)}, ppo:PATH")
    if not p.exists():
        raise FlutterInputError(f"policy file not found for {name!r}: {p}")
    return p


def check_controller(name: str) -> str:
    """Validate a controller name before any work (missing policy files included)."""
    if name in LINEAR:
        return name
    policy_path(name)
    return name


def load_policy(name: str):
    """A :class:`agents.ppo.LearnedPolicy` by name."""
    from agents.ppo import load_learned

    return load_learned(policy_path(name))
