"""The suite's cells on disk: each task's result as canonical JSON with its checksum, written
atomically; a cell that is unreadable, altered or another task's is moved aside and recomputed."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
from pathlib import Path

from flutter_env.records.files import finite_or_null, read_json, today_keys, write_json


def _checksum(result: dict) -> str:
    return hashlib.sha256(json.dumps(result, sort_keys=True, allow_nan=False).encode()).hexdigest()


def write_cell(path: Path, result: dict) -> None:
    """A task's result with the checksum of its canonical JSON."""
    r = finite_or_null(result)
    write_json(path, {"checksum": _checksum(r), "result": r})


def read_cell(path: Path, task_id: str) -> dict | None:
    """A stored result, or None where the file is unreadable, altered or another task's; a bad
    file is moved aside to ``cells/.damaged/`` (the task is then run again)."""
    try:
        data = read_json(path)
        r = data["result"]
        if data["checksum"] != _checksum(r) or r.get("id") != task_id:
            raise ValueError("checksum or task id differs")
        return today_keys(r)
    except (OSError, ValueError, KeyError, TypeError, AttributeError, UnicodeDecodeError) as exc:
        bad = path.parent / ".damaged"
        bad.mkdir(exist_ok=True)
        target = bad / f"{path.name}.{os.getpid()}.{len(list(bad.iterdir()))}"
        try:
            os.replace(path, target)
        except OSError:
            shutil.rmtree(path, ignore_errors=True)
        print(f"warning: cell {path.name} unreadable ({type(exc).__name__}); moved to {target}, recomputing",
              file=sys.stderr)
        return None
