"""On-disk cache for costly arrays (doublet-lattice panel matrices).

An entry is keyed by a SHA-256 hash of every input (arrays by their bytes, shapes and
dtypes), written to a temporary file and renamed into place (never half-written), and
carries a checksum of its content: a corrupt or truncated entry is detected, removed and
rebuilt.  The folder is ``$FLUTTER_ENV_CACHE`` (``off`` disables the cache), else
``~/.cache/flutter_env``.
"""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path
from typing import Any, Callable

import numpy as np

from flutter_env.records.files import atomic_write


def cache_dir() -> Path | None:
    env = os.environ.get("FLUTTER_ENV_CACHE")
    if env is not None and env.strip().lower() in ("off", "0", "none", "false"):
        return None
    return Path(env) if env else Path.home() / ".cache" / "flutter_env"


def _feed(h: "hashlib._Hash", obj: Any) -> None:
    if isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        h.update(f"nd{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    elif isinstance(obj, dict):
        h.update(b"dict")
        for k in sorted(obj):
            _feed(h, str(k))
            _feed(h, obj[k])
    elif isinstance(obj, (list, tuple)):
        h.update(f"seq{len(obj)}".encode())
        for o in obj:
            _feed(h, o)
    elif isinstance(obj, float):
        h.update(f"f{obj!r}".encode())
    else:
        h.update(f"{type(obj).__name__}:{obj!r}".encode())


def key_of(*parts: Any) -> str:
    """Hex digest identifying the inputs."""
    h = hashlib.sha256()
    for p in parts:
        _feed(h, p)
    return h.hexdigest()


def _save(tmp: str, data: np.ndarray, key: str) -> None:
    with open(tmp, "wb") as fh:
        np.savez(fh, data=data, checksum=np.array(_checksum(data)), key=np.array(key))


def _checksum(arr: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(arr).tobytes()).hexdigest()


#: how entries are computed (part of every key: entries computed otherwise are not read)
COMPUTED_ON = "one BLAS thread"


def entry_key(key: str) -> str:
    """The stored key of an entry: the caller's key and :data:`COMPUTED_ON` (its file is
    ``NAME-<first 32 hex digits>.npz``)."""
    return hashlib.sha256(f"{key}|{COMPUTED_ON}".encode()).hexdigest()


def pinned(compute: Callable[[], np.ndarray]) -> np.ndarray:
    """``compute()`` with the BLAS and OpenMP pools on one thread: a cached array does not
    depend on the thread count of the process that happened to fill the cache (the
    doublet-lattice tables differ by up to 1e-10 relative between 1 and 2 BLAS threads)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return compute()


def cached_array(name: str, key: str, compute: Callable[[], np.ndarray]) -> np.ndarray:
    """Return the array stored under (name, key), computing it (:func:`pinned`) and storing it
    when absent or corrupt."""
    folder = cache_dir()
    if folder is None:
        return pinned(compute)
    key = entry_key(key)
    path = folder / f"{name}-{key[:32]}.npz"
    if path.exists():
        try:
            with np.load(path, allow_pickle=False) as f:
                data = f["data"]
                if str(f["checksum"]) == _checksum(data) and str(f["key"]) == key:
                    return data
        except Exception:  # noqa: BLE001 - any unreadable entry is rebuilt
            pass
        try:
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            else:
                path.unlink()
        except OSError:
            pass
    data = pinned(compute)
    try:
        atomic_write(path, lambda tmp: _save(tmp, data, key))
    except OSError as exc:  # a read-only or full cache folder costs speed, not correctness
        import warnings

        # shown once per process for a given folder and reason (the warnings registry)
        warnings.warn(f"flutter_env: the cache {folder} cannot be written ({exc.strerror or exc}); "
                      "results are computed anew each run", RuntimeWarning, stacklevel=2)
    return data

