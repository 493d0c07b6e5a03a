"""The command line's value parsers and checks: each a one-line error naming the option, the
value and the valid range (argparse ``type=`` callables, and the NAME=VALUE items)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Sequence

from agents.controllers.registry import check_controller
from flutter_env._validate import FlutterInputError, check_count, check_nonnegative, check_positive, check_range
from flutter_env.arguments import check_flight_mach
from flutter_env.config import EnvConfig


def check_out_folder(out: str | Path, option: str = "--out") -> Path:
    """Every command's rule for the folder it writes: new or an existing folder, never a file, a
    symbolic link or a path under a file; one line naming the option and the path otherwise."""
    p = Path(out)
    if p.is_symlink():
        raise FlutterInputError(f"{option} {p} is a symbolic link: name the folder itself")
    if p.exists() and not p.is_dir():
        raise FlutterInputError(f"{option} {p} is a file, not a folder")
    under = next((q for q in p.parents if q.exists() and not q.is_dir()), None)
    if under is not None:
        raise FlutterInputError(f"{option} {p} lies under {under}, which is a file, not a folder")
    return p


def parse_sets(items: Sequence[str] | None) -> dict:
    out = {}
    for item in items or []:
        if "=" not in item or not item.split("=", 1)[0].strip():
            raise FlutterInputError(f"--set expects NAME=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


#: environment arguments that count (steps): their numbers are read as integers
INTEGER_ENV_KWARGS = frozenset({"loop_delay", "max_steps"})


def env_kwargs_arg(items: Sequence[str] | None) -> dict:
    """``--env-kwarg NAME=VALUE``: numbers, 'LOW:HIGH' a range (drawn uniformly per episode:
    the range syntax of every option), 'a|b|c' a choice (one picked per episode), 'a,b' a pair
    (``limits=12,1200``; for a drawable argument the same as 'a:b'), anything else as text;
    validated as a whole by :class:`flutter_env.config.EnvConfig` before any work."""
    out = {}
    for item in items or []:
        if "=" not in item or not item.split("=", 1)[0].strip():
            raise FlutterInputError(f"--env-kwarg needs NAME=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        if "|" in v:
            try:
                out[k.strip()] = [float(p) for p in v.split("|")]
                continue
            except ValueError:
                raise FlutterInputError(f"--env-kwarg {k.strip()}: 'a|b|...' must list numbers, got {v!r}") from None
        if v.count(":") == 1:
            try:
                lo, hi = (float(p) for p in v.split(":"))
                out[k.strip()] = {"uniform": [lo, hi]}
                continue
            except ValueError:
                pass
        parts = v.split(",")
        try:
            vals = [float(p) for p in parts]
            out[k.strip()] = vals[0] if len(vals) == 1 else tuple(vals)
        except ValueError:
            out[k.strip()] = v
    for k in INTEGER_ENV_KWARGS.intersection(out):  # '2' or '0|1|2' steps: integers, as the argument takes
        v = out[k]
        if isinstance(v, list) and all(float(x).is_integer() for x in v):
            out[k] = [int(x) for x in v]
        elif isinstance(v, float) and v.is_integer():
            out[k] = int(v)
    return out


def check_env(**kw) -> None:
    EnvConfig.from_kwargs(**kw)


def floats_arg(text: str | None, name: str) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise FlutterInputError(f"--{name} needs comma-separated numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise FlutterInputError(f"--{name} needs finite numbers, got {text!r}")
    return values


def typed(kind: str, check):
    def parse(text: str):
        try:
            return check(text)
        except FlutterInputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    parse.__name__ = kind
    return parse


def int_at_least(name: str, low: int):
    """An integer option >= ``low`` (and at most :data:`flutter_env._validate.LIMITS`' top)."""
    def check(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise FlutterInputError(f"{name} must be an integer >= {low}, got {text!r}") from None
        return check_count(name, v, low)
    return typed(f"integer >= {low}", check)


def _number(name: str, text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise FlutterInputError(f"{name} must be a real number, got {text!r}") from None


def range_arg(name: str):
    """``LOW:HIGH`` (``LOW,HIGH`` accepted too) with 0 < LOW < HIGH."""
    def check(text: str) -> tuple[float, float]:
        try:
            lo, hi = (float(v) for v in text.replace(":", ",").split(","))
        except ValueError:
            raise FlutterInputError(f"{name} must be LOW:HIGH with 0 < LOW < HIGH, got {text!r}") from None
        if not 0 < lo < hi:
            raise FlutterInputError(f"{name} must be LOW:HIGH with 0 < LOW < HIGH, got {text!r}")
        return lo, hi
    return typed("LOW:HIGH", check)


def curriculum_arg(text: str | None) -> dict | None:
    """``--curriculum Q:S``: the q̄ ratio to start at and the survival share that widens it."""
    if not text:
        return None
    try:
        q, s = (float(v) for v in text.split(":"))
    except ValueError:
        raise FlutterInputError(f"--curriculum must be QBAR_RATIO:SURVIVAL (e.g. 1.5:0.5), got {text!r}") from None
    return {"qbar_ratio": q, "survival": s}


def randomise_arg(text: str | None) -> dict | None:
    """``--randomise authority,lag=0:0.02,noise``: names, each with an optional LOW:HIGH."""
    if not text:
        return None
    out = {}
    for item in text.split(","):
        name, sep, rng = item.strip().partition("=")
        if not sep:
            out[name] = None
            continue
        try:
            lo, hi = (float(v) for v in rng.split(":"))
        except ValueError:
            raise FlutterInputError(f"--randomise {name}: the range must be LOW:HIGH, got {rng!r}") from None
        out[name] = (lo, hi)
    return out


def positive(name: str, unit: str = ""):
    return typed("positive number", lambda t: check_positive(name, _number(name, t), unit))


def nonnegative(name: str, unit: str = ""):
    return typed("non-negative number", lambda t: check_nonnegative(name, _number(name, t), unit))


def duration_arg(name: str, high: float):
    """A length in seconds in (0, ``high``]."""
    return typed("duration", lambda t: check_range(name, _number(name, t), 0.0, high, low_open=True, unit="s"))


def mach_arg(low_open: bool):
    return typed("Mach number",
                 lambda t: check_range("mach", _number("mach", t), 0.0, 1.0, low_open=low_open, high_open=True))


def registered_laws(text: str) -> tuple[str, ...]:
    """A comma-separated ``--laws`` list, each name checked against the registry before any work."""
    return tuple(check_controller(n.strip()) for n in text.split(",") if n.strip())


def flight_mach_arg():
    """A Mach number the environment flies a wing at (MACH_MIN <= M < 1)."""
    return typed("Mach number", lambda t: check_flight_mach(_number("mach", t)))


def budget_arg(text: str | None) -> int | dict | None:
    """``--timesteps N`` or ``ALGO=N,...``: one budget, or one an algorithm."""
    timesteps = text
    if timesteps is not None and "=" in timesteps:
        budget = {}
        for part in timesteps.split(","):
            a, _, n = part.partition("=")
            try:
                budget[a.strip()] = int(float(n))
            except (ValueError, OverflowError):
                raise FlutterInputError(f"--timesteps entry {part!r}: expected ALGO=STEPS with STEPS an integer "
                                        ">= 1") from None
            if budget[a.strip()] < 1:
                raise FlutterInputError(f"--timesteps entry {part!r}: STEPS must be an integer >= 1")
        timesteps = budget
    elif timesteps is not None:
        try:
            timesteps = int(timesteps)
        except ValueError:
            raise FlutterInputError(f"--timesteps must be an integer >= 1 or ALGO=STEPS,..., got {timesteps!r}") \
                from None
        if timesteps < 1:
            raise FlutterInputError(f"--timesteps must be an integer >= 1, got {timesteps}")
    return timesteps


def earlier_name(sp, action, old: str):
    """Accept ``old`` as the hidden earlier name of ``action``'s option (one name per quantity,
    commands written before the rename still run); returns ``action``."""
    sp.add_argument(old, dest=action.dest, type=action.type, help=argparse.SUPPRESS)
    return action


def dataclass_options(sp, cls, quick: dict | None = None) -> None:
    """argparse options from a frozen dataclass's fields (their metadata: ``help``, ``choices``,
    ``low`` for a count (``high`` its top, checked by the dataclass), ``unit`` for a positive
    number, ``floats`` for a comma-separated list,
    ``parse`` a function of the option's text, ``none``: what a None default means, ``shown``:
    the default as --help prints it, ``flag``: the option's name where it is not the field's;
    ``was``: an earlier name, still accepted and not shown; ``cli`` False or no metadata: not an
    option; a ``bool`` field: a switch, off by default):
    ``--field-name``, with the unit, range and default in --help, parsed into ``args.field_name``.
    ``quick``: the values of a reduced form (the option's default is then None, so that either
    default applies)."""
    import dataclasses

    for f in dataclasses.fields(cls):
        m = f.metadata
        if not m or m.get("cli") is False:
            continue
        default = f.default
        shown = m.get("none") if default is None else m.get("shown", default)
        if isinstance(shown, tuple):
            shown = ",".join(f"{v:g}" for v in shown)
        elif isinstance(shown, float):
            shown = f"{shown:g}"
        if quick is not None and f.name in quick:
            q = quick[f.name]
            shown = f"{shown}; --quick {','.join(f'{v:g}' for v in q) if isinstance(q, tuple) else format(q, 'g')}"
        kw: dict = {"default": None if quick is not None else default, "dest": f.name}
        option = "--" + m.get("flag", f.name).replace("_", "-")
        if f.type in (bool, "bool"):  # a switch, off by default
            sp.add_argument(option, action="store_true", dest=f.name, help=m["help"])
            continue
        if "parse" in m:
            kw["type"] = typed(f.name.replace("_", " "), m["parse"])
            text = f"{m['help']} (default {shown})"
        elif "choices" in m:
            kw["choices"] = list(m["choices"])
            text = f"{m['help']} (default {shown})"
        elif m.get("floats"):
            kw["type"] = typed("comma-separated numbers", lambda t, n=f.name: floats_arg(t, n))
            text = f"{m['help']}, comma-separated (default {shown})"
        elif "low" in m:
            kw["type"] = int_at_least(f.name, m["low"])
            rng = f"in [{m['low']}, {m['high']}]" if "high" in m else f">= {m['low']}"
            text = f"{m['help']} (integer {rng}; default {shown})"
        elif "unit" in m:
            kw["type"] = positive(f.name, m["unit"])
            rng = f"in (0, {m['high']:g}]" if "high" in m else "> 0"
            text = f"{m['help']} ({m['unit']}, {rng}; default {shown})"
        else:
            text = f"{m['help']} (default {shown})"
        if "flag" in m:
            kw["metavar"] = m["flag"].upper()
        action = sp.add_argument(option, help=text, **kw)
        if "was" in m:
            earlier_name(sp, action, "--" + m["was"].replace("_", "-"))


def dataclass_values(args, cls) -> dict:
    """The parsed values of :func:`dataclass_options`'s fields."""
    import dataclasses

    return {f.name: getattr(args, f.name) for f in dataclasses.fields(cls)
            if f.metadata and f.metadata.get("cli") is not False}
