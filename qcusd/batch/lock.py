"""One render per output folder: an advisory lock on ``<out>/.qcusd.lock``.

The lock is ``flock`` on an open descriptor, so it is the kernel's: it goes with the process
(a killed or crashed render never leaves a stale lock — its lock file may stay behind, and
does not block the next render). The holder writes its pid into the file for the message of
a second render, which refuses at once and writes nothing. A render that ends normally
removes the file; the next one checks that the file it locked is still the one named
``.qcusd.lock`` (not one just removed), so two renders can never both hold it.
"""

from __future__ import annotations

import errno
import os
import stat
import time as _time

from ..exceptions import QcusdError
from .outputs import OutputError

LOCK_NAME = ".qcusd.lock"

# the output folder's own faults: they hit every frame, so they stop the batch (exit 2)
OUTPUT_FAULTS = {
    errno.ENOSPC: "no space left on device",
    errno.EDQUOT: "disk quota exceeded",
    errno.EROFS: "read-only file system",
    errno.EACCES: "permission denied",
    errno.EPERM: "operation not permitted",
}


class OutputFolderBusy(QcusdError):
    """Another qcusd render holds the output folder's lock."""


def output_fault(exc: BaseException) -> str | None:
    """The reason (``"no space left on device"``, …) when ``exc`` is an OSError of the output
    folder (full, over quota, read-only, not writable); None otherwise."""
    return OUTPUT_FAULTS.get(exc.errno) if isinstance(exc, OSError) else None


def folder_error(folder: str, exc: OSError) -> QcusdError:
    reason = output_fault(exc) or (exc.strerror or exc.__class__.__name__).lower()
    return QcusdError(f"{folder}: {reason} (expected a writable output folder with free space)")


class FolderLock:
    """The held lock of one output folder (see :func:`lock_output_folder`)."""

    def __init__(self, folder: str, fd: int | None, created: bool):
        self.folder = folder
        self.path = os.path.join(folder, LOCK_NAME)
        self.fd = fd
        self.created = created  # the folder did not exist before this render

    def release(self, *, remove_folder: bool = False) -> None:
        """Remove the lock file and unlock; ``remove_folder``: also remove the folder this
        render created, if it is still empty (nothing was written)."""
        fd, self.fd = self.fd, None
        if fd is None:
            return
        try:
            try:  # only our own file: never one another render has created since
                st, cur = os.fstat(fd), os.stat(self.path)
                if (st.st_dev, st.st_ino) == (cur.st_dev, cur.st_ino):
                    os.unlink(self.path)
            except OSError:
                pass
        finally:
            os.close(fd)
        if remove_folder and self.created:
            try:
                os.rmdir(self.folder)
            except OSError:
                pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()


def _holder(fd: int) -> str:
    """The pid the holder wrote (it writes it right after locking: wait a moment for it)."""
    for _ in range(20):
        try:
            text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
        except OSError:
            text = ""
        if text.isdigit():
            return text
        _time.sleep(0.01)
    return "unknown"


def lock_output_folder(folder: str) -> FolderLock:
    """Create ``folder`` if needed and lock it for this render; :class:`OutputFolderBusy` (one
    line) when another render holds it. A file system without ``flock`` gets no lock."""
    import fcntl

    created = not os.path.isdir(folder)
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as exc:
        raise folder_error(folder, exc) from None
    path = os.path.join(folder, LOCK_NAME)
    while True:
        try:
            # read-only: flock needs no more, and a descriptor open for writing would keep the
            # file system from being remounted read-only while the render runs
            fd = os.open(path, os.O_RDONLY | os.O_CREAT | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0)
                         | getattr(os, "O_NOFOLLOW", 0), 0o644)
        except OSError as exc:
            raise folder_error(folder, exc) from None
        if not stat.S_ISREG(os.fstat(fd).st_mode):  # a FIFO planted there would block the open
            os.close(fd)
            raise OutputError(f"{path}: is not a regular file (expected qcusd's lock file, or nothing)")
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise OutputFolderBusy(
                    f"{folder}: another qcusd render (pid {_holder(fd)}) is writing here (expected one render "
                    "per output folder; wait for it or use another -o)") from None
            except OSError as exc:
                if exc.errno in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL):
                    os.close(fd)
                    return FolderLock(folder, None, created)  # no locking on this file system
                raise folder_error(folder, exc) from None
            # a render that was ending may have removed the file between our open and lock
            try:
                cur = os.stat(path)
            except FileNotFoundError:
                cur = None
            st = os.fstat(fd)
            if cur is None or (cur.st_dev, cur.st_ino) != (st.st_dev, st.st_ino):
                os.close(fd)
                continue
        except BaseException:
            try:
                os.close(fd)
            except OSError:
                pass
            raise
        break
    try:  # for a second render's message; a full disk must not stop the lock itself
        w = os.open(path, os.O_WRONLY | os.O_TRUNC | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOFOLLOW", 0))
        try:
            os.write(w, f"{os.getpid()}\n".encode())
        finally:
            os.close(w)
    except OSError:
        pass
    return FolderLock(folder, fd, created)
