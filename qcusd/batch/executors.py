"""Execution backends behind one ``concurrent.futures``-style interface.

Every backend has ``submit(fn, *args) -> concurrent.futures.Future``, ``workers`` (how many
tasks run at once), ``restart()`` (replace workers after a death that broke the backend) and
``shutdown()``; :func:`is_worker_death` tells a dead worker from a task that raised.

- :class:`InProcess` — runs the task in this process when it is submitted (one frame, tests)
- :class:`ProcessPool` — a local ``ProcessPoolExecutor`` (spawned processes, ``--workers N``)
- :class:`Dask` — a Dask ``distributed`` cluster: an existing scheduler (``--scheduler
  tcp://HOST:PORT``) or a LocalCluster started for the batch (``--dask-local N``). Dask's
  nanny replaces a worker that dies and the scheduler re-runs its task by itself. Workers
  started elsewhere should not get Dask's default ``MALLOC_TRIM_THRESHOLD_`` (config
  ``distributed.nanny.pre-spawn-environ``): it makes qcusd's frames about 30 % slower.
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import multiprocessing
import os
import re
import threading
from concurrent.futures.process import BrokenProcessPool

from ..exceptions import QcusdError

# tcp://HOST:PORT with a port, HOST a name, an IPv4 address or a bracketed IPv6 address
SCHEDULER_ADDRESS = re.compile(r"^tcp://(\[[0-9A-Fa-f:.]+\]|[^\s/:\[\]]+):(\d{1,5})$")


def is_worker_death(exc: BaseException) -> bool:
    """True when a task failed because its worker process died (not because it raised)."""
    return isinstance(exc, BrokenProcessPool) or exc.__class__.__name__ == "KilledWorker"


class InProcess:
    """Runs each task synchronously in the calling process."""

    name = "in-process"
    workers = 1
    threads = None

    def submit(self, fn, *args) -> cf.Future:
        fut: cf.Future = cf.Future()
        fut.set_running_or_notify_cancel()
        try:
            fut.set_result(fn(*args))
        except BaseException as exc:  # noqa: BLE001 - delivered through the future
            fut.set_exception(exc)
        return fut

    def restart(self) -> None:
        pass

    def shutdown(self, *, abort: bool = False) -> None:
        pass


class ProcessPool:
    """A local pool of ``n`` spawned worker processes (Dr.Jit/LLVM must not be forked)."""

    name = "process pool"

    def __init__(self, n: int):
        if n < 1:
            raise QcusdError(f"--workers {n}: expected ≥ 1")
        self.workers = n
        self.threads = _threads_per_worker(n)
        self._pool = self._new()

    def _new(self) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
                                      initializer=_die_with_parent, initargs=(os.getpid(),))

    def submit(self, fn, *args) -> cf.Future:
        return self._pool.submit(fn, *args)

    def restart(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = self._new()

    def shutdown(self, *, abort: bool = False) -> None:
        """Wait for the running frames; ``abort`` (an interrupt): stop the workers now."""
        if abort:
            processes = list((getattr(self._pool, "_processes", None) or {}).values())
            self._pool.shutdown(wait=False, cancel_futures=True)
            for p in processes:
                p.terminate()
            for p in processes:
                p.join(timeout=5)
            return
        self._pool.shutdown(wait=True, cancel_futures=True)


def _die_with_parent(parent: int) -> None:
    """Pool worker start-up: end this process when the qcusd process that started it dies (a
    killed render must not leave workers rendering on): the kernel's parent-death signal on
    Linux, and a watchdog thread everywhere. Ctrl-C is the parent's to handle (a terminal sends
    it to the whole process group): it stops the batch and terminates the workers, which must
    not take it for a failing frame or die on their own with a traceback each."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(1)

    def watch():
        import time

        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="qcusd-parent-watch").start()


class Dask:
    """Tasks on a Dask distributed cluster (``address``) or on a LocalCluster of ``local`` workers."""

    name = "dask"

    def __init__(self, address: str | None = None, local: int | None = None, *, timeout: float = 15.0):
        from distributed import Client, LocalCluster

        self.cluster = None
        self.threads = _threads_per_worker(local) if local else None  # remote workers: their own
        self._futures: dict = {}
        self._lock = threading.Lock()
        logging.getLogger("distributed").setLevel(logging.ERROR)
        if local is not None:
            if local < 1:
                raise QcusdError(f"--dask-local {local}: expected ≥ 1 workers")
            import dask

            # Dask's nanny exports MALLOC_TRIM_THRESHOLD_=65536 to its workers, which also freezes
            # glibc's dynamic mmap threshold: every large array of a frame is then a fresh mmap
            # (page faults), ~30 % slower frames. qcusd's own workers keep glibc's defaults.
            environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}))
            environ.pop("MALLOC_TRIM_THRESHOLD_", None)
            try:
                with dask.config.set({"distributed.nanny.pre-spawn-environ": environ}):
                    self.cluster = LocalCluster(n_workers=local, threads_per_worker=1, processes=True,
                                                dashboard_address=None, silence_logs=logging.ERROR)
            except (OSError, RuntimeError, TimeoutError) as exc:
                raise QcusdError(f"--dask-local {local}: cannot start a Dask LocalCluster "
                                 f"({exc.__class__.__name__}: {exc})") from None
            self.client = Client(self.cluster, set_as_default=False)
            self.client.wait_for_workers(local, timeout=120)
            self.name = f"dask LocalCluster ({local} workers)"
        else:
            check_scheduler_address(address)
            try:
                self.client = Client(address, set_as_default=False, timeout=timeout)
            except (OSError, TimeoutError, ValueError) as exc:
                raise QcusdError(f"--scheduler {address}: cannot connect ({exc.__class__.__name__}: "
                                 f"{str(exc).strip().splitlines()[0] if str(exc).strip() else 'no answer'})") from None
            self.name = f"dask {address}"

    @property
    def workers(self) -> int:
        info = self.client.scheduler_info()
        return max(1, len(info.get("workers", {})))

    def submit(self, fn, *args) -> cf.Future:
        out: cf.Future = cf.Future()
        out.set_running_or_notify_cancel()
        dfut = self.client.submit(fn, *args, pure=False)
        with self._lock:
            self._futures[dfut.key] = dfut  # a Dask future is cancelled when released

        def done(f):
            with self._lock:
                self._futures.pop(f.key, None)
            try:
                out.set_result(f.result())
            except BaseException as exc:  # noqa: BLE001 - delivered through the future
                out.set_exception(exc)

        dfut.add_done_callback(done)
        return out

    def restart(self) -> None:
        pass  # the nanny restarts dead workers

    def shutdown(self, *, abort: bool = False) -> None:
        with self._lock:
            futures, self._futures = list(self._futures.values()), {}
        if abort:  # tasks still being cancelled as the client closes: their tracebacks are noise
            for name in ("tornado.application", "asyncio", "distributed"):
                logging.getLogger(name).setLevel(logging.CRITICAL)
        for f in futures:
            f.cancel()
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def _threads_per_worker(n: int) -> int:
    """Share this machine's cores between ``n`` worker processes (no oversubscription)."""
    import os

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, cores // max(1, n))


def check_scheduler_address(address: str | None) -> None:
    match = SCHEDULER_ADDRESS.match(address or "")
    if not match or not 1 <= int(match.group(2)) <= 65535:
        raise QcusdError(f"--scheduler {address!r}: expected a Dask scheduler address tcp://HOST:PORT "
                         "(port 1-65535)")


def make_executor(*, frames: int, workers: int | None = None, scheduler: str | None = None,
                  dask_local: int | None = None, in_process: bool = False):
    """The backend the options ask for: in-process for one frame unless told otherwise, else a
    process pool (default: one worker per core), or Dask."""
    import os

    chosen = [o for o, v in (("--workers", workers), ("--scheduler", scheduler), ("--dask-local", dask_local))
              if v is not None]
    if len(chosen) > 1:
        raise QcusdError(f"{' and '.join(chosen)}: expected at most one of --workers, --scheduler, --dask-local")
    if workers is not None and workers < 1:
        raise QcusdError(f"--workers {workers}: expected ≥ 1")
    if dask_local is not None and dask_local < 1:
        raise QcusdError(f"--dask-local {dask_local}: expected ≥ 1 workers")
    if scheduler is not None:
        check_scheduler_address(scheduler)
    if in_process or (not chosen and frames <= 1):
        return InProcess()
    if scheduler is not None or dask_local is not None:
        return Dask(scheduler, dask_local)
    return ProcessPool(workers or os.cpu_count() or 1)
