"""Run a shot's frames as a batch: resume, chunking, retries, re-queueing, summary, progress.

Every input is checked (options, the whole shot, the frame list, the backend) before anything
is written. Frames whose complete, matching outputs exist are skipped with ``resume``; the
rest are chunked (a few frames per task: the per-process ShotContext cache amortises start-up,
small chunks keep the workers balanced and the progress bar moving) and submitted to the
executor. A frame that raises is retried up to ``retries`` times on its own; the frames of a
task whose worker died are checked on disk (those written before the death are kept) and the
others re-queued. ``<out>/<shot>.summary.json`` records every frame.
"""

from __future__ import annotations

import concurrent.futures as cf
import glob
import json
import math
import os
import sys
import time as _time
from collections import deque
from dataclasses import dataclass, replace

from ..exceptions import QcusdError
from ..frames import frame_label, parse_frames
from ..imageio import EXR_COMPRESSIONS, atomic_path
from .executors import InProcess, is_worker_death, make_executor
from ..limits import MAX_FRAMES, MAX_WORKERS
from ..vocabulary import MAX_SAMPLES
from .naming import check_product_layers, output_stems, product_layers, product_problems
from .outputs import OutputError, check_output_folder
from ..log import fields, get_logger
from .progress import Progress
from .sidecar import check_frame, settings_hash, shot_hash
from .worker import ChunkTask, ShotJob, job_source, one_line, render_chunk

EXIT_FAILED_FRAMES = 1

log = get_logger("batch")


@dataclass
class BatchOptions:
    out_dir: str | None = None
    frames: str | list | None = None  # an expression ("1-24x2") or time codes; None: the stage's
    spp: int | None = None
    compression: str = "dwaa"
    preview: bool = True
    resume: bool = False
    retries: int = 1
    workers: int | None = None
    scheduler: str | None = None
    dask_local: int | None = None
    in_process: bool = False
    chunk: int | None = None  # frames per task (default: from the frame and worker counts)
    progress: bool = True
    allow_absolute_output: bool = False  # product names may resolve outside out_dir


def check_options(o: BatchOptions) -> None:
    """QcusdError naming the first option out of its range (the CLI's and the Python API's)."""
    if o.compression not in EXR_COMPRESSIONS:
        raise QcusdError(f"--compression {o.compression!r}: expected one of {', '.join(EXR_COMPRESSIONS)}")
    if o.spp is not None and not 1 <= o.spp <= MAX_SAMPLES:
        raise QcusdError(f"--spp {o.spp}: expected 1…{MAX_SAMPLES}")
    if o.retries is None or not 0 <= o.retries <= 100:
        raise QcusdError(f"--retries {o.retries}: expected 0…100")
    if o.chunk is not None and not 1 <= o.chunk <= MAX_FRAMES:
        raise QcusdError(f"--chunk {o.chunk}: expected 1…{MAX_FRAMES} frames per task")
    from .executors import check_scheduler_address

    if o.workers is not None and not 1 <= o.workers <= MAX_WORKERS:
        raise QcusdError(f"--workers {o.workers}: expected 1…{MAX_WORKERS}")
    if o.dask_local is not None and not 1 <= o.dask_local <= MAX_WORKERS:
        raise QcusdError(f"--dask-local {o.dask_local}: expected 1…{MAX_WORKERS} workers")
    if o.scheduler is not None:
        check_scheduler_address(o.scheduler)


def _remove_stale_temporaries(stem: str) -> None:
    """Temp files a killed run left beside a frame's outputs (imageio.atomic_path names)."""
    folder, base = os.path.split(stem)
    for path in glob.glob(os.path.join(glob.escape(folder or "."), f".{glob.escape(base)}.*.tmp*")):
        try:
            os.unlink(path)
        except OSError:
            pass


def _check_plates(shot, times) -> None:
    """Every plate file the frames read is there and has a readable header; the first frame's
    is decoded too (the reader saw headers only). Bad input then, before anything is written; a
    file that turns out corrupt later fails its frame alone."""
    if not times or shot.plate is None:
        return
    from ..exceptions import ImageError, ShotError

    where = f"<{shot.plate.prim}>.qc:file"
    try:
        for f in dict.fromkeys(shot.plate.file_at(t) for t in times):
            shot.plate.header(f)  # through USD's resolver (a packaged plate too)
        shot.plate.pixels(times[0])
    except ImageError as exc:
        raise ShotError(f"{where}: {exc}") from None


def run_batch(path, opts: BatchOptions | None = None, *, out=None, err=None) -> int:
    """Render a shot's frames; 0 when every frame is complete, 1 when some failed (listed).
    ``path``: the shot's file, or a ``Usd.Stage`` (shipped to the workers flattened)."""
    from .. import __version__
    from ..shot import open_shot

    opts = opts or BatchOptions()
    out = out or sys.stdout
    err = err or sys.stderr
    check_options(opts)
    shot = open_shot(path)
    if opts.frames is None:
        if len(shot.frames) > MAX_FRAMES:
            raise QcusdError(f"{shot.path}: the stage's range {shot.frames[0]:g}-{shot.frames[-1]:g} (startTimeCode, "
                             f"endTimeCode) has {len(shot.frames)} frames (expected at most {MAX_FRAMES} in one "
                             "batch: render it in parts with --frames)")
        times = list(shot.frames)
    elif isinstance(opts.frames, str):
        times = parse_frames(opts.frames)
    else:
        times = [float(t) for t in opts.frames]
    if shot.animated:  # every frame's camera, proxies and lights read before anything is written
        for t in times:
            shot.at(t)
    if shot.time_code_range is not None:
        lo, hi = shot.time_code_range
        outside = [t for t in times if t < lo or t > hi]
        if outside:
            raise QcusdError(f"--frames: {', '.join(f'{t:g}' for t in outside[:5])} outside the shot's "
                             f"frames {lo:g}-{hi:g} (expected times within the stage's start/end time codes)")
    _check_plates(shot, times)
    # absolute and resolved: remote Dask workers resolve relative paths against their own folder
    out_dir = check_output_folder(opts.out_dir, os.path.join("out", shot.name))
    stems = output_stems(shot, out_dir, times, allow_absolute=opts.allow_absolute_output)
    summary_path = os.path.join(out_dir, f"{shot.name}.summary.json")
    if os.path.lexists(summary_path) and not os.path.isfile(summary_path):
        raise OutputError(f"-o {out_dir}: {summary_path} is not a file (expected the batch summary's name free "
                          "or a file)")
    settings = {"spp": opts.spp, "compression": opts.compression, "preview": bool(opts.preview),
                "qcusd": __version__}
    problems = product_problems(shot)
    if problems:
        raise QcusdError(problems[0])
    layers = product_layers(shot)
    check_product_layers(layers)
    job_path, flat = job_source(path)
    job = ShotJob(job_path, shot_hash(shot), settings_hash(settings), opts.spp,
                  opts.compression, bool(opts.preview), layers=layers, flat=flat)

    def files_of(t):
        return [stems[t] + ".exr"] + ([stems[t] + ".png"] if opts.preview else [])

    def complete(t) -> str | None:
        return check_frame(stems[t], frame=t, shot_digest=job.shot_hash, settings_digest=job.settings_hash,
                           expected_files=files_of(t))

    records: dict[float, dict] = {}
    todo = []
    for t in times:
        if opts.resume and complete(t) is None:
            records[t] = {"frame": t, "status": "skipped", "stem": stems[t]}
        else:
            todo.append(t)
    shot_name = shot.name
    del shot  # the stage is not needed any more here (workers open their own)

    t_start = _time.perf_counter()
    from ..cli import raise_if_stopped
    from .lock import folder_error, lock_output_folder, output_fault
    from .sidecar import remove_temporaries

    raise_if_stopped()  # a Ctrl-C swallowed while the shot was read (USD's bindings) stops it here
    # one render per output folder: a second one refuses here, before starting any worker
    lock = lock_output_folder(out_dir)
    try:
        executor = make_executor(frames=len(todo), workers=opts.workers, scheduler=opts.scheduler,
                                 dask_local=opts.dask_local, in_process=opts.in_process) if todo else None
    except BaseException:
        lock.release(remove_folder=True)  # a backend that cannot start: nothing written, not even the folder
        raise
    try:
        failed: dict[float, str] = {}
        finished = False
        try:
            if executor is not None:
                job = replace(job, threads=executor.threads)
            for t in todo:
                _remove_stale_temporaries(stems[t])
            if todo:
                _run(executor, job, todo, stems, opts, records, failed, complete, err)
            finished = True
        finally:
            backend = (executor.name, executor.workers) if executor is not None else ("nothing to render", 0)
            if executor is not None:  # interrupted (Ctrl-C, SIGTERM), the output folder failed: stop the workers now
                executor.shutdown(abort=not finished)
            if not finished:  # what the stopped workers were writing
                remove_temporaries(stems[t] for t in todo if t not in records)
        raise_if_stopped()  # a stop swallowed during the last frames or the pool's shutdown
        total = _time.perf_counter() - t_start
        summary = _summary(job.path, shot_name, job, backend, times, records, failed, total)
        summary_path = os.path.join(out_dir, f"{shot_name}.summary.json")
        try:
            with atomic_path(summary_path) as tmp, open(tmp, "w") as f:
                json.dump(summary, f, indent=1)
                f.write("\n")
        except OSError as exc:
            if output_fault(exc) is None:
                raise
            raise folder_error(out_dir, exc) from None
        rendered = [r for r in records.values() if r["status"] == "rendered"]
        timed = [r["seconds"] for r in rendered if r.get("seconds") is not None]
        per = sum(timed) / len(timed) if timed else 0.0
        skipped = sum(1 for r in records.values() if r["status"] == "skipped")
        line = (f"qcusd: rendered {len(rendered)} frame{'s' if len(rendered) != 1 else ''} of {shot_name} to "
                f"{out_dir} in {total:.1f} s ({per:.2f} s/frame, {backend[0]})")
        if skipped:
            line += f", {skipped} complete frame{'s' if skipped != 1 else ''} skipped"
        raise_if_stopped()  # never a success status for a stopped render
        print(line, file=out)
        if failed:
            log.error(f"qcusd: {len(failed)} frame{'s' if len(failed) != 1 else ''} failed: "
                      f"{', '.join(frame_label(t) for t in sorted(failed))} (see {summary_path})",
                      extra=fields(event="frames_failed", frames=sorted(failed), summary=summary_path))
            return EXIT_FAILED_FRAMES
        return 0
    finally:
        lock.release()


def _run(executor, job: ShotJob, todo: list[float], stems: dict, opts: BatchOptions, records: dict,
         failed: dict, complete, err) -> None:
    from ..cli import raise_if_stopped

    workers = executor.workers
    size = opts.chunk or max(1, min(8, math.ceil(len(todo) / (3 * workers))))
    queue: deque[list[float]] = deque(todo[i:i + size] for i in range(0, len(todo), size))
    attempts = {t: 0 for t in todo}
    deaths = {t: 0 for t in todo}
    window = 1 if isinstance(executor, InProcess) else 2 * workers
    in_flight: dict[cf.Future, tuple[list[float], int, bool]] = {}
    # Frames that were in flight when a worker died: which one killed it is not known (a broken
    # process pool fails every task it holds), so each then runs alone; a death while a suspect
    # runs alone is that frame's, and only such deaths count against --retries.
    suspects: deque[float] = deque()
    generation = 0
    bar = Progress(len(todo), opts.progress, stream=err)

    def give_up_or_retry(t: float, reason: str, counter: dict, again: deque, item) -> None:
        counter[t] += 1
        if counter[t] <= opts.retries:
            bar.message(f"qcusd: frame {frame_label(t)} failed ({reason}); retrying "
                        f"({counter[t]}/{opts.retries})", event="frame_retry", frame=t, error=reason)
            again.append(item)
        else:
            failed[t] = reason
            records[t] = {"frame": t, "status": "failed", "stem": stems[t], "error": reason,
                          "attempts": attempts[t] + deaths[t]}
            bar.message(f"qcusd: frame {frame_label(t)} failed: {reason}", event="frame_failed", frame=t,
                        error=reason)

    def submit(frames: list[float], alone: bool) -> None:
        nonlocal generation
        task = ChunkTask(job, [(t, stems[t]) for t in frames])
        try:
            fut = executor.submit(render_chunk, task)
        except Exception as exc:  # a broken pool refuses new work
            if not is_worker_death(exc):
                raise
            executor.restart()
            generation += 1
            fut = executor.submit(render_chunk, task)
        in_flight[fut] = (frames, generation, alone)

    while queue or in_flight or suspects:
        if suspects:
            if not in_flight:
                submit([suspects.popleft()], True)
        else:
            while queue and len(in_flight) < window:
                submit(queue.popleft(), False)
        done, _ = cf.wait(list(in_flight), return_when=cf.FIRST_COMPLETED)
        raise_if_stopped()  # a Ctrl-C or SIGTERM whose exception was swallowed: stop all the same
        for fut in sorted(done, key=lambda f: in_flight[f][0][0]):  # in frame order: the first fault is told
            frames, gen, alone = in_flight.pop(fut)
            try:
                results = fut.result()
            except (KeyboardInterrupt, SystemExit):  # a stop (Ctrl-C, SIGTERM), not a failing frame
                raise
            except BaseException as exc:  # noqa: BLE001
                if not is_worker_death(exc):
                    for t in frames:
                        give_up_or_retry(t, one_line(exc), attempts, queue, [t])
                    continue
                if gen == generation:
                    executor.restart()
                    generation += 1
                for t in frames:
                    if complete(t) is None:  # written before the death: kept
                        records[t] = {"frame": t, "status": "rendered", "stem": stems[t], "seconds": None,
                                      "attempts": attempts[t] + deaths[t] + 1, "note": "finished before a worker died"}
                        bar.step(os.path.basename(stems[t]))
                    elif alone:
                        give_up_or_retry(t, f"its worker process died ({exc.__class__.__name__})", deaths,
                                         suspects, t)
                    else:
                        suspects.append(t)
                continue
            for rec in results:
                t = rec["frame"]
                if rec.get("fault"):  # the output folder is full, read-only, …: every frame would fail
                    raise QcusdError(rec["fault"])
                if rec.get("ok"):
                    records[t] = {"frame": t, "status": "rendered", "stem": stems[t], "seconds": rec["seconds"],
                                  "attempts": attempts[t] + deaths[t] + 1, "worker": rec.get("worker"),
                                  "first_in_process": rec.get("first_in_process", False)}
                    bar.step(os.path.basename(stems[t]))
                else:
                    give_up_or_retry(t, rec.get("error", "unknown error"), attempts, queue, [t])
                    if t in records and rec.get("traceback"):
                        records[t]["traceback"] = rec["traceback"]


def _summary(path, name, job, backend, times, records, failed, total) -> dict:
    frames = []
    for t in times:
        r = dict(records.get(t, {"frame": t, "status": "failed", "error": "not rendered"}))
        r["frame"] = float(t)
        r["stem"] = os.path.basename(r.get("stem", "") or "")
        frames.append(r)
    return {
        "shot": path,  # the job's: a file's absolute path, or an in-memory stage's identifier
        "name": name,
        "shot_hash": job.shot_hash,
        "settings_hash": job.settings_hash,
        "backend": backend[0],
        "workers": backend[1],
        "seconds": round(total, 3),
        "frames_total": len(times),
        "rendered": sum(1 for f in frames if f["status"] == "rendered"),
        "skipped": sum(1 for f in frames if f["status"] == "skipped"),
        "failed": [{"frame": float(t), "error": failed[t]} for t in sorted(failed)],
        "frames": frames,
    }
