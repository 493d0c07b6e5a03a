"""Files this user's own runs wrote, told from files handed over: an HMAC under a key of the user's.

Some formats a tool must read are code (Ray Tune's ``tuner.pkl`` is a pickle: restoring an
experiment unpickles it).  Such a file is opened only when the record beside it carries its
HMAC-SHA256 under the user's key — 32 random bytes in ``$FLUTTER_ENV_KEY`` or
``~/.config/flutter_env/trust.key`` (made on first use, mode 0600).  A checksum alone would
not do: whoever hands over the file can hand over a matching checksum; they cannot sign with
a key they do not have.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
from pathlib import Path

from flutter_env._validate import FlutterInputError


def key_path() -> Path:
    env = os.environ.get("FLUTTER_ENV_KEY")
    if env:
        return Path(env).expanduser()
    base = Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config")
    return base / "flutter_env" / "trust.key"


def user_key() -> bytes:
    """The user's key (made, 0600, on first use)."""
    p = key_path()
    if not p.is_file():
        p.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "wb") as fh:
            fh.write(secrets.token_bytes(32))
    key = p.read_bytes()
    if len(key) < 32:
        raise FlutterInputError(f"the trust key {p} is damaged (fewer than 32 bytes); delete it to make a new one")
    return key


def sign(path: str | Path) -> str:
    """HMAC-SHA256 of a file's bytes under the user's key (hex)."""
    return hmac.new(user_key(), Path(path).read_bytes(), hashlib.sha256).hexdigest()


def signed_by_user(path: str | Path, signature: str | None) -> bool:
    """Whether ``path`` is a file whose HMAC under the user's key is ``signature``."""
    p = Path(path)
    if not signature or p.is_symlink() or not p.is_file():
        return False
    return hmac.compare_digest(sign(p), str(signature))
