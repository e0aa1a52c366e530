"""The batch task: render a chunk of frames of one shot and write them (EXR, PNG, sidecar).

Each worker process keeps a :class:`~qcusd.pipeline.ShotContext` per shot (keyed by the shot's
path, shot hash and spp), built by the first task that needs it and reused by every later
frame: only the first frame in a process pays for reading the shot, the G-buffer, the proxy
BVH and the kernels' JIT. A shot is opened by the worker itself (a pxr stage cannot be pickled):
from its path, or — for a stage a host has open, saved or not — from the flattened layer string
the job carries (:class:`~qcusd.reading.memory.FlatShot`), so unsaved edits reach every worker
and the same task runs in-process, in a process pool or on a Dask worker.

Test hooks (inert unless set; used by tests/test_batch_*.py):

- ``QCUSD_TEST_CRASH_FRAME=F`` — the worker process ``os._exit``\\ s when it starts frame F; with
  ``QCUSD_TEST_CRASH_ONCE=PATH`` only the first time (PATH is created as the marker).
- ``QCUSD_TEST_FRAME_DELAY=S`` — sleep S seconds after each frame (to interrupt a batch).
- ``QCUSD_TEST_HOLD_FRAME=F`` with ``QCUSD_TEST_HOLD_MARKER=PATH`` — when the worker starts
  frame F it creates PATH and waits while PATH exists (at most 10 minutes): the batch cannot
  finish by itself, so a test can stop it, or change its output folder, in a known state.

An OSError of the output folder while a frame is written (no space left, quota, read-only,
permission: :data:`~qcusd.batch.lock.OUTPUT_FAULTS`) would fail every frame alike: the frame's
record then carries ``fault`` (one line naming the folder), the rest of the chunk is not
attempted, and the runner stops the batch (exit 2) instead of retrying.
"""

from __future__ import annotations

import contextlib
import os
import socket
import threading
import time as _time
import traceback
from dataclasses import dataclass, field

from ..exceptions import QcusdError
from ..log import fields, get_logger
from ..reading.memory import FlatShot, flatten, open_flat

from pxr import Usd  # noqa: E402  (after qcusd registers schemas)

log = get_logger("batch")

_LOCK = threading.Lock()  # one frame at a time per process (Dr.Jit runs its own thread pool)
_CONTEXTS: dict[tuple, object] = {}


@dataclass(frozen=True)
class ShotJob:
    """What every task of a batch shares (plain, picklable values)."""

    path: str
    shot_hash: str
    settings_hash: str
    spp: int | None = None
    compression: str = "dwaa"
    preview: bool = True
    threads: int | None = None  # Dr.Jit threads per worker process (None: its default, all cores)
    layers: tuple[str, ...] | None = None  # the RenderProduct's orderedVars (None: every layer)
    flat: FlatShot | None = None  # a host's stage, flattened: opened from this instead of path


def job_source(source) -> tuple[str, FlatShot | None]:
    """(path, flat) for a ShotJob: a shot file's absolute path, or for a ``Usd.Stage`` its label
    and the stage flattened to one layer string (every edit, saved or not, travels with it)."""
    if isinstance(source, Usd.Stage):
        flat = flatten(source)
        return flat.label, flat
    return os.path.abspath(os.fspath(source)), None


@dataclass
class ChunkTask:
    job: ShotJob
    frames: list[tuple[float, str]] = field(default_factory=list)  # (time code, output stem)


def worker_id() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def shot_context(job: ShotJob, time: float | None = None):
    """This process's ShotContext for the job's shot (built once, for ``time`` — the first
    frame it renders — then cached)."""
    key = (job.path, job.shot_hash, job.spp)
    ctx = _CONTEXTS.get(key)
    if ctx is None:
        from ..pipeline import ShotContext
        from ..shot import open_shot

        _CONTEXTS.clear()  # one shot per process at a time: free the previous one
        if job.threads:
            from ..backend import mitsuba

            mitsuba()
            import drjit as dr

            if dr.thread_count() != job.threads:
                dr.set_thread_count(job.threads)
        shot = open_shot(open_flat(job.flat), name=job.flat.name) if job.flat else open_shot(job.path)
        log.debug("%s: shot read in process %s", job.path, worker_id(), extra=fields(shot=job.path))
        ctx = ShotContext(shot, spp=job.spp, time=time)
        _CONTEXTS[key] = ctx
    return ctx


def one_line(exc: BaseException) -> str:
    if isinstance(exc, QcusdError):
        return str(exc).strip().splitlines()[0] if str(exc).strip() else exc.__class__.__name__
    text = str(exc).strip().splitlines()
    return f"{exc.__class__.__name__}: {text[0]}" if text else exc.__class__.__name__


def _test_hooks_crash(time: float) -> None:
    crash = os.environ.get("QCUSD_TEST_CRASH_FRAME")
    if not crash or float(crash) != float(time):
        return
    marker = os.environ.get("QCUSD_TEST_CRASH_ONCE")
    if marker:
        try:
            os.close(os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            return
    os._exit(70)


class OutputFault(Exception):
    """The output folder cannot take the frame (full, read-only, …): not the frame's fault."""


@contextlib.contextmanager
def _writing(stem: str, time: float):
    """Around a frame's writes: an output-folder OSError becomes :class:`OutputFault`."""
    from ..frames import frame_label
    from .lock import output_fault

    try:
        yield
    except OSError as exc:
        reason = output_fault(exc)
        if reason is None:
            raise
        folder = os.path.dirname(os.path.abspath(exc.filename if isinstance(exc.filename, str) else stem))
        raise OutputFault(f"{folder}: {reason} writing frame {frame_label(time)} (expected a writable output "
                          "folder with free space; the frames already written are complete and --resume "
                          "renders the rest)") from exc


def _test_hooks_hold(time: float) -> None:
    hold, marker = os.environ.get("QCUSD_TEST_HOLD_FRAME"), os.environ.get("QCUSD_TEST_HOLD_MARKER")
    if not hold or not marker or float(hold) != float(time):
        return
    with open(marker, "w") as f:
        f.write(f"{os.getpid()}\n")
    deadline = _time.monotonic() + 600.0
    while os.path.exists(marker) and _time.monotonic() < deadline:
        _time.sleep(0.1)


def render_frame(job: ShotJob, time: float, stem: str) -> dict:
    """Render, write and sidecar one frame; a record (never raises for a failing frame)."""
    from ..output import write_frame
    from .sidecar import sidecar_path, write_sidecar

    t0 = _time.perf_counter()
    record = {"frame": float(time), "stem": stem, "worker": worker_id(), "ok": False}
    try:
        _test_hooks_crash(time)
        _test_hooks_hold(time)
        with _writing(stem, time):
            try:  # the frame is being redone: it is incomplete until its new sidecar exists
                os.unlink(sidecar_path(stem))
            except FileNotFoundError:
                pass
        fresh = (job.path, job.shot_hash, job.spp) not in _CONTEXTS
        ctx = shot_context(job, time)
        t1 = _time.perf_counter()
        result = ctx.render(time)
        out_dir, name = os.path.split(stem)
        with _writing(stem, time):
            paths = write_frame(result, ctx.gbuffer, out_dir, name, compression=job.compression,
                                preview=job.preview, metadata={"qcusd:shotHash": job.shot_hash}, layers=job.layers)
            seconds = dict(result.seconds)
            if fresh:
                seconds["setup"] = t1 - t0
            seconds["total"] = _time.perf_counter() - t0
            write_sidecar(stem, frame=time, shot_path=job.path, shot_digest=job.shot_hash,
                          settings_digest=job.settings_hash, files=paths, seconds=seconds)
        record.update(ok=True, first_in_process=fresh)
    except OutputFault as exc:
        record["error"] = record["fault"] = str(exc)
    except QcusdError as exc:
        record["error"] = one_line(exc)
    except Exception as exc:  # noqa: BLE001 - any failure of one frame is reported, not fatal
        record["error"] = one_line(exc)
        record["traceback"] = traceback.format_exc(limit=8)
    record["seconds"] = _time.perf_counter() - t0
    delay = os.environ.get("QCUSD_TEST_FRAME_DELAY")
    if delay:
        _time.sleep(float(delay))
    return record


def render_chunk(task: ChunkTask) -> list[dict]:
    """The task every executor runs: the chunk's frames in order, one record per frame (up to
    and including one whose output folder failed: the others would fail alike)."""
    records = []
    with _LOCK:
        for t, stem in task.frames:
            records.append(render_frame(task.job, t, stem))
            if records[-1].get("fault"):
                break
    return records
