"""Files written so that a reader never sees one half-written, with the user's permissions.

One home for atomic writes: :func:`atomic_write` (a temporary file in the same folder, then a
rename, removed again if the write fails), :func:`write_text` on it, and :func:`user_mode`,
which gives a file made through a temporary (``mkstemp`` makes them 0600) the mode a plain
``open`` would have under the process's umask (0644 under the usual 022).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Callable

import numpy as np

from flutter_env._validate import FlutterInputError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def user_mode(path: str | Path, directory: bool = False) -> None:
    """chmod ``path`` to 0666 (0777 for a folder) less the process's umask."""
    os.chmod(path, (0o777 if directory else 0o666) & ~_umask())


def atomic_write(path: str | Path, write: Callable[[str], None], suffix: str = ".tmp") -> Path:
    """Create ``path`` atomically: ``write(tmp)`` fills a temporary file beside it, which is
    then given the user's mode and renamed into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=suffix)
    os.close(fd)
    try:
        write(tmp)
        user_mode(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_text(path: str | Path, text: str) -> Path:
    """Write text atomically (:func:`atomic_write`)."""
    return atomic_write(path, lambda tmp: Path(tmp).write_text(text))


def check_inside(folder: str | Path, *names: str, written: bool = False) -> None:
    """Refuse, in one line, any of ``names`` in ``folder`` that is a link leading out of it
    (a handed folder must not make a reader read, or a writer append to, a file elsewhere);
    ``written``: the files will be written or appended to, so a hard link (the same file under
    a name elsewhere) is refused too (a reader may share one: installers hard-link from caches)."""
    root = Path(folder).resolve()
    for name in names:
        p = Path(folder) / name
        if p.is_symlink() and not p.resolve().is_relative_to(root):
            raise FlutterInputError(f"{p} is a link to {p.resolve()}, outside {root}: refused")
        if written and p.is_file() and not p.is_symlink() and p.stat().st_nlink > 1:  # another name elsewhere
            raise FlutterInputError(f"{p} has {p.stat().st_nlink} hard links (it is also a file elsewhere): refused; "
                                    "copy it in place of the link")


def finite_or_null(obj):
    """A copy of a JSON-able structure with non-finite floats as None (JSON has no NaN), numpy
    scalars as Python numbers."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite_or_null(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_or_null(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        return finite_or_null(obj.item())
    return obj


def write_json(path: str | Path, obj, indent: int | None = 2) -> Path:
    """Strict JSON (non-finite values as null, keys sorted), atomically (:func:`atomic_write`)."""
    return write_text(path, json.dumps(finite_or_null(obj), indent=indent, sort_keys=True, allow_nan=False))


#: the schema version of every JSON record the project writes, unless its module declares its own
#: (the suite's ``results.json``: :data:`benchmarks.studies.grid.SCHEMA_VERSION`)
SCHEMA_VERSION = 1


def write_record(path: str | Path, record: dict, version: int = SCHEMA_VERSION, indent: int | None = 1,
                 default=None) -> Path:
    """A JSON record with ``schema_version`` as its first key, atomically (:func:`atomic_write`);
    a version the record already carries is kept."""
    data = {"schema_version": record.get("schema_version", version), **record}
    return write_text(path, json.dumps(data, indent=indent, default=default) + "\n")


def write_study(folder: str | Path, stem: str, record: dict, report: str, default=None) -> str:
    """A study's two outputs: ``stem.json`` (:func:`write_record`) and ``stem.md`` (its report);
    returns the report."""
    write_record(Path(folder) / f"{stem}.json", record, default=default)
    write_text(Path(folder) / f"{stem}.md", report)
    return report


def check_version(data, path: str | Path, version: int = SCHEMA_VERSION):
    """``data`` as read from ``path``, refused in one line where it is not a JSON object or a newer
    ``schema_version`` than this code reads (a record without one predates the field: version 0)."""
    if not isinstance(data, dict):
        raise FlutterInputError(f"{path}: not a JSON object (a record is one)")
    v = data.get("schema_version", 0)
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= version:
        raise FlutterInputError(f"{path}: schema_version {v!r} is not one this code reads (valid: 0 to {version}); "
                                "written by a newer flutter_env?")
    return data


#: result keys of earlier records and today's name of the same quantity: a record is read through
#: this one mapping (:func:`read_record`), so no reader knows the old names
LEGACY_KEYS = {"robust_mil_ratio": "robust_mil_boundary_ratio", "robust_disk_ratio": "robust_disk_boundary_ratio",
               "gust_m_s": "gust_intensity_m_s", "ratios": "qbar_ratios", "gusts": "gust_intensities"}


def today_keys(obj):
    """``obj`` with every key of :data:`LEGACY_KEYS` renamed, at any depth."""
    if isinstance(obj, dict):
        return {LEGACY_KEYS.get(k, k): today_keys(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [today_keys(v) for v in obj]
    return obj


def read_record(path: str | Path, version: int = SCHEMA_VERSION) -> dict:
    """:func:`read_json` of a record, its schema version checked (:func:`check_version`) and its
    keys today's (:func:`today_keys`)."""
    return today_keys(check_version(read_json(path), path, version))


def read_json(path: str | Path):
    """The JSON value of a file, or one line naming the file: unreadable, not UTF-8, or not JSON
    (``NaN`` and ``Infinity`` tokens refused: the project writes strict JSON)."""
    p = Path(path)

    def no_constant(token: str):
        raise ValueError(f"the non-standard token {token}")

    try:
        return json.loads(p.read_text(encoding="utf-8"), parse_constant=no_constant)
    except OSError as exc:
        raise FlutterInputError(f"{p}: cannot read ({exc.strerror or exc})") from None
    except (UnicodeDecodeError, ValueError) as exc:  # json.JSONDecodeError is a ValueError
        raise FlutterInputError(f"{p}: not a JSON file ({exc})") from None
