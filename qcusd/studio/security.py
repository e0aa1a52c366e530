"""The studio's two guards: a random token on every request, and paths confined to the shot's folder.

The server binds 127.0.0.1 unless told otherwise, but any local process (or a web page the
user visits, through DNS rebinding) can reach a loopback port: the token, printed only on the
command's stdout, is what makes a request the user's own.
"""

from __future__ import annotations

import hmac
import os
import secrets
from urllib.parse import unquote

from ..exceptions import StudioError

TOKEN_PARAM = "token"
TOKEN_HEADER = "x-qcusd-token"


def new_token() -> str:
    """32 random bytes, URL-safe (256 bits: not guessable over a loopback port)."""
    return secrets.token_urlsafe(32)


def token_ok(expected: str, given: str | None) -> bool:
    """Constant-time comparison (no timing oracle on the token)."""
    return given is not None and hmac.compare_digest(expected.encode(), given.encode())


def request_token(query: dict, headers: dict) -> str | None:
    """The token a request carries: the header the page's fetches send, else ``?token=`` (image
    URLs and the first page load)."""
    return headers.get(TOKEN_HEADER) or query.get(TOKEN_PARAM)


def inside(root: str, relative: str, *, what: str = "path") -> str:
    """The real path of ``relative`` under the folder ``root``, or StudioError.

    Refused: absolute paths, ``..`` components, percent-encoded separators or dots that decode
    to them (a request path may arrive encoded twice), NUL bytes, and anything whose real path
    (symlinks resolved) is not inside ``root``'s real path."""
    text = str(relative)
    for _ in range(3):  # %252e%252e → %2e%2e → ..
        decoded = unquote(text)
        if decoded == text:
            break
        text = decoded
    if not text or "\x00" in text or text.startswith(("/", "\\")) or os.path.isabs(text) or ":" in text[:3]:
        raise StudioError(f"{what} {relative!r}: expected a path relative to the shot's folder")
    parts = text.replace("\\", "/").split("/")
    if any(p == ".." for p in parts):
        raise StudioError(f"{what} {relative!r}: expected a path inside the shot's folder (no '..')")
    base = os.path.realpath(root)
    real = os.path.realpath(os.path.join(base, *[p for p in parts if p not in ("", ".")]))
    if real != base and not real.startswith(base + os.sep):
        raise StudioError(f"{what} {relative!r}: resolves outside the shot's folder")
    return real
