"""Shipped wings, looked up by name."""

from __future__ import annotations

from flutter_env._validate import FlutterInputError
from flutter_env.wings.base import Wing
from flutter_env.wings.beam_wing import BeamWing
from flutter_env.wings.goland import GOLAND, GOLAND_DLM
from flutter_env.wings.newsom import NEWSOM, NEWSOM_AIR
from flutter_env.wings.typical_section import FlappedSection, TypicalSection

WINGS: dict[str, Wing] = {"newsom": NEWSOM, "newsom-air": NEWSOM_AIR, "goland": GOLAND, "goland-dlm": GOLAND_DLM,
                          "typical-section": TypicalSection(),
                          "typical-section-flap": FlappedSection()}


def get_wing(name: str, /, **overrides) -> Wing:
    """A shipped wing by name, with parameters overridden (``--set NAME=VALUE``)."""
    if isinstance(name, Wing):
        return name.with_overrides(**overrides) if overrides else name
    if name not in WINGS:
        raise FlutterInputError(f"unknown wing {name!r}; valid: {', '.join(sorted(WINGS))}")
    w = WINGS[name]
    return w.with_overrides(**overrides) if overrides else w


__all__ = ["WINGS", "Wing", "BeamWing", "TypicalSection", "FlappedSection", "get_wing", "NEWSOM", "NEWSOM_AIR",
           "GOLAND", "GOLAND_DLM"]
