"""Hashes, checksums and the per-frame JSON sidecar that makes outputs resumable.

A frame is *complete* when its sidecar ``<stem>.json`` exists, names the same frame, shot hash
and settings hash, and every file it lists has the recorded size and checksum. The sidecar is
written last (atomically), so a frame interrupted anywhere before that has no sidecar.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import time as _time

from ..imageio import atomic_path

SIDECAR_VERSION = 1
_CHUNK = 1 << 20


def file_digest(path: str) -> str:
    """blake2b-256 hex digest of a file's bytes."""
    h = hashlib.blake2b(digest_size=32)
    with open(path, "rb") as f:
        while True:
            block = f.read(_CHUNK)
            if not block:
                break
            h.update(block)
    return h.hexdigest()


def shot_files(shot) -> tuple[list[str], list[str]]:
    """(layer identifiers, asset files) a shot depends on (:meth:`qcusd.reading.Shot.files`)."""
    return shot.files()


def shot_hash(shot) -> str:
    """Hash of the stage's layers' contents and of every asset file the shot uses."""
    from pxr import Sdf

    h = hashlib.blake2b(digest_size=16)
    layer_ids, assets = shot_files(shot)
    for ident in layer_ids:
        layer = Sdf.Layer.Find(ident)
        # anonymous layers (the session layer) are named by their address: hash the content only
        h.update(b"layer\0" + (b"anonymous" if layer is not None and layer.anonymous else ident.encode()) + b"\0")
        if layer is not None and layer.realPath and os.path.isfile(layer.realPath) and not layer.dirty:
            h.update(file_digest(layer.realPath).encode())
        elif layer is not None:
            h.update(hashlib.blake2b(layer.ExportToString().encode(), digest_size=32).hexdigest().encode())
    for path in assets:
        h.update(b"asset\0" + path.encode() + b"\0" + file_digest(path).encode())
    return h.hexdigest()


def settings_hash(settings: dict) -> str:
    """Hash of the batch settings that change the output files (spp override, compression, …)."""
    blob = json.dumps(settings, sort_keys=True, separators=(",", ":")).encode()
    return hashlib.blake2b(blob, digest_size=16).hexdigest()


def sidecar_path(stem: str) -> str:
    return f"{stem}.json"


def write_sidecar(stem: str, *, frame: float, shot_path: str, shot_digest: str, settings_digest: str,
                  files: list[str], seconds: dict) -> dict:
    """Checksum ``files`` and write ``<stem>.json`` atomically (after the files themselves)."""
    folder = os.path.dirname(os.path.abspath(stem))
    record = {
        "version": SIDECAR_VERSION,
        "frame": float(frame),
        "shot": os.path.abspath(shot_path),
        "shot_hash": shot_digest,
        "settings_hash": settings_digest,
        "files": [{"name": os.path.relpath(os.path.abspath(f), folder), "bytes": os.path.getsize(f),
                   "blake2b": file_digest(f)} for f in files],
        "seconds": {k: round(float(v), 6) for k, v in seconds.items()},
        "written": _time.strftime("%Y-%m-%dT%H:%M:%SZ", _time.gmtime()),
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }
    with atomic_path(sidecar_path(stem)) as tmp, open(tmp, "w") as f:
        json.dump(record, f, indent=1)
        f.write("\n")
    return record


def check_frame(stem: str, *, frame: float, shot_digest: str, settings_digest: str,
                expected_files: list[str]) -> str | None:
    """None when the frame's outputs are complete and match; otherwise why not (one line)."""
    side = sidecar_path(stem)
    if not os.path.isfile(side):
        return "no sidecar"
    try:
        with open(side) as f:
            record = json.load(f)
    except (OSError, ValueError) as exc:
        return f"unreadable sidecar ({exc.__class__.__name__})"
    if not isinstance(record, dict) or record.get("version") != SIDECAR_VERSION:
        return "sidecar of another version"
    if record.get("frame") != float(frame):
        return f"sidecar is for frame {record.get('frame')}"
    if record.get("shot_hash") != shot_digest:
        return "the shot or its assets changed"
    if record.get("settings_hash") != settings_digest:
        return "the render settings changed"
    folder = os.path.dirname(os.path.abspath(stem))
    listed = {os.path.normpath(os.path.join(folder, e.get("name", ""))): e for e in record.get("files", [])}
    for path in expected_files:
        entry = listed.get(os.path.normpath(os.path.abspath(path)))
        if entry is None:
            return f"{os.path.basename(path)} not in the sidecar"
        if not os.path.isfile(path):
            return f"{os.path.basename(path)} missing"
        if os.path.getsize(path) != entry.get("bytes"):
            return f"{os.path.basename(path)} has {os.path.getsize(path)} bytes (expected {entry.get('bytes')})"
        if file_digest(path) != entry.get("blake2b"):
            return f"{os.path.basename(path)} checksum mismatch"
    return None


def remove_temporaries(stems) -> None:
    """Remove the temporary files (:func:`qcusd.imageio.atomic_path` names: ``.<name>.<random>.tmp<ext>``)
    of these frames' outputs — what stopped workers were writing. One listing per folder."""
    import re

    by_folder: dict[str, set[str]] = {}
    for stem in stems:
        folder, base = os.path.split(os.path.abspath(stem))
        by_folder.setdefault(folder, set()).add(base)
    temp = re.compile(r"^\.(?P<base>.+)\.[A-Za-z0-9_]+\.tmp")
    for folder, bases in by_folder.items():
        try:
            names = os.listdir(folder)
        except OSError:
            continue
        for name in names:
            m = temp.match(name)
            if m and m.group("base") in bases:
                try:
                    os.unlink(os.path.join(folder, name))
                except OSError:
                    pass
