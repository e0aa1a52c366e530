"""Where a render may write: the output folder, and every file name a shot's RenderProduct asks
for confined to it.

A shot file is untrusted (README "Rendering shots from others"): its ``productName`` is
resolved against the output folder — ``..`` and symlinks included — and must stay inside it,
unless the user passes ``--allow-absolute-output``. Names that resolve to a folder, a device,
the output folder itself, an empty name once the frame tokens are expanded, or a component
longer than the filesystem allows, are refused the same way. ``qcusd check`` reports the same
problems against the default output folder, before any frame is rendered.
"""

from __future__ import annotations

import os
import stat

from ..exceptions import QcusdError

#: folders no render writes into (virtual filesystems: a "file" there is a kernel interface)
_VIRTUAL = ("/proc", "/sys", "/dev")
_PATH_MAX = 4096


class OutputError(QcusdError):
    """An output folder or output name that a render must not write."""


def _name_max(folder: str) -> int:
    """The longest file name the filesystem of ``folder`` (or its nearest existing ancestor) takes."""
    f = folder
    while f and not os.path.isdir(f):
        parent = os.path.dirname(f)
        if parent == f:
            break
        f = parent
    try:
        return int(os.pathconf(f or "/", "PC_NAME_MAX"))
    except (OSError, ValueError):
        return 255


def _virtual(path: str) -> str | None:
    for root in _VIRTUAL:
        if path == root or path.startswith(root + os.sep):
            return root
    return None


def check_output_folder(arg: str | None, default: str, *, what: str = "-o") -> str:
    """The absolute, resolved output folder; OutputError naming it and what is wrong (empty, too
    long, below a regular file, on a virtual filesystem, not a folder, not writable)."""
    if arg is not None and not str(arg).strip():
        raise OutputError(f"{what} '': an empty output folder (expected a folder path)")
    raw = default if arg is None else str(arg)
    if "\0" in raw:
        raise OutputError(f"{what} {raw!r}: has a NUL character (expected a folder path)")
    folder = os.path.abspath(raw)
    shown = folder if len(folder) <= 120 else folder[:60] + "…" + folder[-40:]
    if len(folder) >= _PATH_MAX:
        raise OutputError(f"{what} {shown}: the path is {len(folder)} characters (expected fewer than {_PATH_MAX})")
    limit = _name_max(folder)
    for part in folder.split(os.sep):
        if len(part.encode("utf-8", "surrogateescape")) > limit:
            raise OutputError(f"{what} {shown}: a folder name of {len(part)} characters (expected at most {limit})")
    resolved = os.path.realpath(folder)
    root = _virtual(resolved)
    if root:
        raise OutputError(f"{what} {resolved}: is under {root}, a virtual filesystem (expected a real folder)")
    # every existing ancestor must be a folder: "below a regular file" fails here, not mid-render
    probe = resolved
    while True:
        if os.path.lexists(probe):
            if not os.path.isdir(probe):
                kind = "a file" if os.path.isfile(probe) else "not a folder"
                if probe == resolved:
                    raise OutputError(f"{what} {resolved}: is {kind} (expected an output folder)")
                raise OutputError(f"{what} {resolved}: {probe} is {kind} (expected an output folder)")
            if not os.access(probe, os.W_OK | os.X_OK):
                raise OutputError(f"{what} {resolved}: {probe} is not writable (expected a folder you can write)")
            break
        parent = os.path.dirname(probe)
        if parent == probe:
            break
        probe = parent
    return resolved


_MAX_DEPTH = 32  # folders below the output folder that a product name may ask for


def _temp_name(base: str, ext: str) -> str:
    """The longest temporary name qcusd.imageio.atomic_path writes beside ``base + ext``."""
    return f".{base}{ext}.XXXXXXXX.tmp{ext}"


def reserved_names(out_dir: str, shot_name: str) -> tuple[str, ...]:
    """The files a batch writes into the output folder besides the frames: its summary and lock."""
    from .lock import LOCK_NAME

    return (os.path.join(out_dir, f"{shot_name}.summary.json"), os.path.join(out_dir, LOCK_NAME))


def _inside(path: str, folder: str) -> bool:
    try:
        return os.path.commonpath([path, folder]) == folder
    except ValueError:
        return False


def confine(out_dir: str, stem: str, *, allow_absolute: bool = False, where: str = "productName",
            extensions: tuple[str, ...] = (".exr", ".png", ".json")) -> str:
    """The stem (path without extension) of a frame's outputs, resolved; OutputError when any
    of its files would land outside ``out_dir`` (unless ``allow_absolute``), on the folder
    itself, on an existing folder or device, or has a name the filesystem cannot hold.
    ``out_dir`` is absolute and resolved (:func:`check_output_folder`)."""
    base = os.path.basename(stem)
    if not base or base in (".", ".."):
        raise OutputError(f"{where}: {stem!r} names no file (expected a file name such as shot.####.exr)")
    folder = os.path.dirname(stem) or out_dir
    resolved_folder = os.path.realpath(folder)
    resolved = os.path.join(resolved_folder, base)
    if not allow_absolute and not _inside(resolved_folder, out_dir):
        raise OutputError(f"{where}: resolves to {resolved}.exr, outside the output folder {out_dir} "
                          "(expected a name inside it; --allow-absolute-output permits names elsewhere)")
    root = _virtual(resolved_folder)
    if root:
        raise OutputError(f"{where}: resolves to {resolved}.exr, under {root} (expected a real folder)")
    longest = max(extensions, key=len)
    if len(os.fsencode(resolved)) + len(_temp_name("", longest)) >= _PATH_MAX:
        raise OutputError(f"{where}: resolves to a path of {len(os.fsencode(resolved))} bytes (expected fewer than "
                          f"{_PATH_MAX - len(_temp_name('', longest))})")
    if _inside(resolved_folder, out_dir) and len(os.path.relpath(resolved_folder, out_dir).split(os.sep)) > _MAX_DEPTH:
        raise OutputError(f"{where}: resolves to a folder more than {_MAX_DEPTH} levels below the output folder "
                          "(expected a shallower name)")
    limit = _name_max(resolved_folder)
    # the longest name written there is the temporary one the finished file is renamed from
    for part in resolved.split(os.sep)[:-1] + [_temp_name(base, longest)]:
        if len(os.fsencode(part)) > limit:
            raise OutputError(f"{where}: resolves to a name of {len(os.fsencode(part))} bytes in {resolved_folder} "
                              f"(with its temporary name; expected at most {limit})")
    for ext in extensions:
        target = resolved + ext
        if target == out_dir or _inside(out_dir, target):
            raise OutputError(f"{where}: resolves to {target}, the output folder itself (expected a file in it)")
        try:
            st = os.lstat(target)
        except FileNotFoundError:
            continue
        except OSError as exc:
            raise OutputError(f"{where}: {target}: {exc.strerror} (expected a writable file name)") from None
        if stat.S_ISLNK(st.st_mode):
            continue  # replaced by the rename of the finished file, never written through
        if not stat.S_ISREG(st.st_mode):
            kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file"
            raise OutputError(f"{where}: resolves to {target}, which is {kind} (expected a file name)")
    return resolved
