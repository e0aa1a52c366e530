"""Faults around a batch render: two renders into one output folder, a full disk or a read-only
output folder (one line, exit 2, nothing partial left, ``--resume`` finishes the job), and a
Ctrl-C / SIGTERM whose KeyboardInterrupt a library swallows (the render still stops, 130 / 143).

The mocked faults run the batch in this process (an in-process executor, so the mocks reach
the writers); a real full disk and a real read-only file system use a small tmpfs, mounted
when this process may mount (root in a container that allows it), skipped otherwise."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import types

import pytest
from test_batch_render import anim_shot, assert_identical, valid

import qcusd.batch.runner as runner
from qcusd.batch import BatchOptions, run_batch
from qcusd.batch.executors import InProcess
from qcusd.batch.lock import LOCK_NAME, lock_output_folder
from qcusd.cli import main
from qcusd.imageio import read_exr, read_image

N = 4  # frames rendered here (of the animated shot's 6)
FRAMES = f"1-{N}"


@pytest.fixture(scope="module")
def shot(tmp_path_factory):
    """The animated shot and its in-process reference render of frames 1-N."""
    root = tmp_path_factory.mktemp("faults")
    path = anim_shot(root / "shot")
    ref = root / "ref"
    assert run_batch(path, BatchOptions(out_dir=str(ref), frames=FRAMES, in_process=True, progress=False)) == 0
    names = [f"shot.{f:04d}" for f in range(1, N + 1)]
    return path, ref, names


@pytest.fixture
def in_process(monkeypatch):
    """Every batch of this test runs in this process (where the mocks are)."""
    monkeypatch.setattr(runner, "make_executor", lambda **kw: InProcess())


def render(path, out, *extra):
    return main(["render", path, "-o", str(out), "--frames", FRAMES, "-q", *extra])


def error_line(capsys) -> str:
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1, err
    return err[0]


def assert_nothing_partial(out):
    """No temporaries; every image in the folder decodes whole (a frame that could not be
    finished has no sidecar, and so is redone by --resume)."""
    names = sorted(os.listdir(out))
    assert not [n for n in names if ".tmp" in n], names
    for n in names:
        if n.endswith(".exr"):
            read_exr(str(out / n))
        elif n.endswith(".png"):
            read_image(str(out / n))


def status(path, out):
    return valid(path, out, frames=range(1, N + 1))


def resume_finishes(path, out, ref, names, capsys, skipped: int):
    assert render(path, out, "--resume") == 0
    captured = capsys.readouterr()
    assert (f"{skipped} complete frame" in captured.out) == (skipped > 0), captured
    assert all(v is None for v in status(path, out).values())
    assert json.loads((out / "shot.summary.json").read_text())["rendered"] == N - skipped
    assert not [n for n in os.listdir(out) if n.startswith(".")]  # no temporaries, no lock file
    assert_identical(ref, out, names)


# --- one render per output folder -------------------------------------------------------------


def test_a_second_render_into_a_busy_folder_refuses_at_once(shot, tmp_path, capsys, in_process):
    path, _, _ = shot
    out = tmp_path / "out"
    held = lock_output_folder(str(out))  # a render of this process holds it
    try:
        before = sorted(os.listdir(out))
        t0 = time.perf_counter()
        assert render(path, out) == 2
        assert time.perf_counter() - t0 < 30
        assert error_line(capsys) == (
            f"qcusd: error: {out}: another qcusd render (pid {os.getpid()}) is writing here (expected one render "
            "per output folder; wait for it or use another -o)")
        assert sorted(os.listdir(out)) == before == [LOCK_NAME]  # nothing else written
    finally:
        held.release()
    assert render(path, out) == 0  # free again; the lock file goes with the render
    assert LOCK_NAME not in os.listdir(out)


def test_two_render_processes_and_a_killed_one(shot, tmp_path):
    """A second ``qcusd render`` while the first is writing refuses (exit 2, one line with the
    first's pid) and writes nothing; after a kill -9 of the first, its lock file is left but
    does not block: ``--resume`` takes the folder and finishes the job."""
    path, ref, names = shot
    out = tmp_path / "out"
    marker = tmp_path / "held"
    env = dict(os.environ, QCUSD_TEST_HOLD_FRAME="2", QCUSD_TEST_HOLD_MARKER=str(marker))
    first = subprocess.Popen([sys.executable, "-m", "qcusd", "render", path, "-o", str(out), "--frames", FRAMES,
                              "--workers", "1", "--chunk", "1", "-q"], env=env, start_new_session=True,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 300
        while not marker.exists():  # frame 1 written, frame 2 held: the first render is mid-batch
            assert first.poll() is None, "the first render ended before the second started"
            assert time.time() < deadline, "the first render did not reach frame 2"
            time.sleep(0.05)
        snapshot = {n: os.stat(out / n).st_mtime_ns for n in os.listdir(out)}
        second = subprocess.run([sys.executable, "-m", "qcusd", "render", path, "-o", str(out), "--frames", FRAMES,
                                 "--workers", "1"], capture_output=True, text=True, timeout=300, check=False)
        assert second.returncode == 2, second.stderr
        assert second.stderr.splitlines() == [
            f"qcusd: error: {out}: another qcusd render (pid {first.pid}) is writing here (expected one render per "
            "output folder; wait for it or use another -o)"]
        assert {n: os.stat(out / n).st_mtime_ns for n in os.listdir(out)} == snapshot  # nothing written
    finally:
        os.killpg(first.pid, signal.SIGKILL)  # the render and its worker
        first.wait()
    assert (out / LOCK_NAME).exists()  # left behind by the killed render…
    run = subprocess.run([sys.executable, "-m", "qcusd", "render", path, "-o", str(out), "--frames", FRAMES,
                          "--resume", "--workers", "1", "-q"], capture_output=True, text=True, timeout=300,
                         check=False)
    assert run.returncode == 0, run.stderr  # …and no obstacle
    assert all(v is None for v in status(path, out).values())
    assert not [n for n in os.listdir(out) if n.startswith(".")]
    assert_identical(ref, out, names)


# --- a full disk, a read-only folder (mocked) -------------------------------------------------


def test_full_disk_while_an_exr_is_written(shot, tmp_path, capsys, monkeypatch, in_process):
    """OpenEXR fails frame 3's EXR half-way with 'No space left on device' (as it does): the batch
    stops at once (exit 2, one line naming the folder), not retried as a failing frame; the
    half-written temporary is gone, frames 1-2 are complete, 4 is not attempted."""
    path, ref, names = shot
    out = tmp_path / "out"
    import OpenEXR

    class File:
        def __init__(self, *args, **kwargs):
            self._f = OpenEXR.File(*args, **kwargs)

        def __getattr__(self, name):  # reading (header, parts) as the real File
            return getattr(self._f, name)

        def __enter__(self):
            self._f.__enter__()
            return self

        def __exit__(self, *exc):
            return self._f.__exit__(*exc)

        def write(self, filename):
            self._f.write(filename)
            if ".shot.0003." in os.path.basename(filename):
                with open(filename, "r+b") as f:
                    f.truncate(os.path.getsize(filename) // 2)
                raise RuntimeError(f'Failed to write pixel data to image file "{filename}". No space left on device.')

    fake = types.ModuleType("OpenEXR")
    fake.__dict__.update({k: v for k, v in vars(OpenEXR).items() if not k.startswith("__")})
    fake.File = File
    monkeypatch.setitem(sys.modules, "OpenEXR", fake)
    assert render(path, out, "--retries", "3") == 2
    line = error_line(capsys)
    assert line.startswith(f"qcusd: error: {out}: no space left on device writing frame 0003 (expected a writable "
                           "output folder with free space"), line
    assert "retrying" not in line
    st = status(path, out)
    assert st[1] is None and st[2] is None and st[3] is not None and st[4] is not None
    assert not (out / "shot.0003.exr").exists() and not (out / "shot.0004.exr").exists()
    assert not (out / "shot.summary.json").exists()
    assert_nothing_partial(out)
    monkeypatch.setitem(sys.modules, "OpenEXR", OpenEXR)  # space again
    resume_finishes(path, out, ref, names, capsys, skipped=2)


@pytest.mark.parametrize("what, code, reason", [
    ("sidecar", errno.ENOSPC, "no space left on device"),
    ("png", errno.EDQUOT, "disk quota exceeded"),
])
def test_full_disk_reported_only_at_fsync(shot, tmp_path, capsys, monkeypatch, in_process, what, code, reason):
    """A file system that reports ENOSPC / EDQUOT only when the data are flushed (NFS, quotas):
    frame 2's file is never renamed into place, so nothing truncated is left to look complete."""
    path, ref, names = shot
    out = tmp_path / "out"
    real_fsync = os.fsync
    suffix = {"sidecar": ".tmp.json", "png": ".tmp.png"}[what]

    def fsync(fd):
        name = os.path.basename(os.readlink(f"/proc/self/fd/{fd}"))
        if name.startswith(".shot.0002.") and name.endswith(suffix):
            raise OSError(code, os.strerror(code))
        return real_fsync(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    assert render(path, out) == 2
    assert error_line(capsys).startswith(f"qcusd: error: {out}: {reason} writing frame 0002 (")
    st = status(path, out)
    assert st[1] is None and all(st[f] is not None for f in (2, 3, 4))
    assert not (out / "shot.0002.json").exists()
    assert_nothing_partial(out)
    monkeypatch.setattr(os, "fsync", real_fsync)
    resume_finishes(path, out, ref, names, capsys, skipped=1)


def test_read_only_folder_mid_batch(shot, tmp_path, capsys, monkeypatch, in_process):
    """The folder turns read-only (EROFS) at frame 2: one line, exit 2; --resume finishes."""
    path, ref, names = shot
    out = tmp_path / "out"
    real = tempfile.mkstemp

    def mkstemp(*args, prefix=None, **kwargs):
        if prefix and prefix.startswith(".shot.0002."):
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), os.path.join(kwargs.get("dir") or ".", prefix))
        return real(*args, prefix=prefix, **kwargs)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    assert render(path, out) == 2
    assert error_line(capsys).startswith(f"qcusd: error: {out}: read-only file system writing frame 0002 (")
    assert_nothing_partial(out)
    monkeypatch.setattr(tempfile, "mkstemp", real)
    resume_finishes(path, out, ref, names, capsys, skipped=1)


def test_full_disk_for_the_summary(shot, tmp_path, capsys, monkeypatch, in_process):
    """Every frame written, then no room for the summary: one line, exit 2; --resume writes it."""
    path, ref, names = shot
    out = tmp_path / "out"
    real_fsync = os.fsync

    def fsync(fd):
        if os.path.basename(os.readlink(f"/proc/self/fd/{fd}")).startswith(".shot.summary."):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_fsync(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    assert render(path, out) == 2
    assert error_line(capsys).startswith(f"qcusd: error: {out}: no space left on device (")
    assert all(v is None for v in status(path, out).values()) and not (out / "shot.summary.json").exists()
    assert_nothing_partial(out)
    monkeypatch.setattr(os, "fsync", real_fsync)
    resume_finishes(path, out, ref, names, capsys, skipped=N)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a 0o555 folder whatever its mode (the mocked "
                    "EROFS and the read-only tmpfs tests cover this as root)")
def test_unwritable_output_folder(shot, tmp_path, capsys, in_process):
    path, _, _ = shot
    out = tmp_path / "out"
    out.mkdir()
    out.chmod(0o555)
    try:
        assert render(path, out) == 2
        assert error_line(capsys) == (f"qcusd: error: {out}: permission denied (expected a writable output folder "
                                      "with free space)")
        assert os.listdir(out) == []
    finally:
        out.chmod(0o755)


# --- a real full disk and a real read-only file system (tmpfs) --------------------------------


@pytest.fixture
def tmpfs(tmp_path):
    """A 100 KiB tmpfs (room for two of these frames, not three); skipped where mounting is not
    permitted. Yields (mount point, remount(options))."""
    mnt = tmp_path / "tmpfs"
    mnt.mkdir()
    run = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=100k,mode=0755", "tmpfs", str(mnt)],
                         capture_output=True, text=True, check=False)
    if run.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({(run.stderr or 'mount failed').strip().splitlines()[0]})")

    def remount(options: str) -> None:
        subprocess.run(["mount", "-o", f"remount,{options}", str(mnt)], check=True)

    try:
        yield mnt, remount
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def test_writers_on_a_real_full_disk_leave_nothing(tmpfs):
    """OpenImageIO's PNG writer reports a short write only in geterror() (write_image returns
    True): the PNG is not kept truncated. Both writers raise OSError(ENOSPC) naming the file."""
    import numpy as np

    from qcusd.imageio import write_exr, write_png

    mnt, _ = tmpfs
    noise = np.random.default_rng(0).random((400, 400, 3))  # ~480 KB of PNG, 1.9 MB of EXR
    for path, write in ((mnt / "big.png", lambda p: write_png(p, noise)),
                        (mnt / "big.exr", lambda p: write_exr(p, {c: noise[..., i] for i, c in enumerate("RGB")},
                                                              half=False, compression="zip"))):
        with pytest.raises(OSError) as caught:
            write(str(path))
        assert caught.value.errno == errno.ENOSPC and caught.value.filename == str(path)
        assert os.listdir(mnt) == []


def test_real_full_disk_then_resume(shot, tmpfs, capsys):
    """``qcusd render`` (a worker process) into a tmpfs that fills up at frame 3: one line, exit 2,
    no temporaries, no truncated file; once there is room, --resume finishes the job."""
    path, ref, names = shot
    mnt, remount = tmpfs
    out = mnt / "out"
    run = subprocess.run([sys.executable, "-m", "qcusd", "render", path, "-o", str(out), "--frames", FRAMES,
                          "--workers", "1", "--chunk", "1", "-q"], capture_output=True, text=True, timeout=300,
                         check=False)
    assert run.returncode == 2, run.stderr
    lines = run.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"qcusd: error: {out}: no space left on device writing frame 0003"), \
        run.stderr
    st = status(path, out)
    assert st[1] is None and st[2] is None and st[3] is not None and st[4] is not None
    assert_nothing_partial(out)
    assert not (out / "shot.summary.json").exists()
    remount("size=4m")
    resume_finishes(path, out, ref, names, capsys, skipped=2)


def test_real_read_only_file_system_then_resume(shot, tmpfs, tmp_path, capsys):
    """The output folder's file system turns read-only while frame 2 renders (a real EROFS):
    one line, exit 2, nothing partial; writable again, --resume finishes the job."""
    path, ref, names = shot
    mnt, remount = tmpfs
    remount("size=4m")
    out = mnt / "out"
    marker = tmp_path / "held"
    env = dict(os.environ, QCUSD_TEST_HOLD_FRAME="2", QCUSD_TEST_HOLD_MARKER=str(marker))
    proc = subprocess.Popen([sys.executable, "-m", "qcusd", "render", path, "-o", str(out), "--frames", FRAMES,
                             "--workers", "1", "--chunk", "1", "-q"], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 300
        while not marker.exists():
            assert proc.poll() is None, proc.stderr.read()
            assert time.time() < deadline, "the render did not reach frame 2"
            time.sleep(0.05)
        remount("ro")
        marker.unlink()  # frame 2 goes on, and cannot be written
        assert proc.wait(timeout=300) == 2
        lines = proc.stderr.read().splitlines()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert len(lines) == 1 and lines[0].startswith(f"qcusd: error: {out}: read-only file system writing frame "
                                                   "0002 (expected a writable output folder"), lines
    st = status(path, out)
    assert st[1] is None and all(st[f] is not None for f in (2, 3, 4))
    assert_nothing_partial(out)
    # read-only from the start: refused before anything (the output-folder check, or the lock)
    run = subprocess.run([sys.executable, "-m", "qcusd", "render", path, "-o", str(out), "--frames", FRAMES, "-q"],
                         capture_output=True, text=True, timeout=300, check=False)
    assert run.returncode == 2 and len(run.stderr.splitlines()) == 1, run.stderr
    assert run.stderr.startswith("qcusd: error: ") and str(out) in run.stderr
    remount("rw")
    resume_finishes(path, out, ref, names, capsys, skipped=1)


# --- a stop whose KeyboardInterrupt is swallowed ---------------------------------------------


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_swallowed_stop_still_stops_the_render(shot, tmp_path, capsys, monkeypatch, in_process, sig, code):
    """The signal's KeyboardInterrupt is raised inside code that catches and drops it (as USD's
    bindings do while a module imports, or a __del__, an atexit callback, a broad except): the
    render stops all the same after that frame, 130 for Ctrl-C and 143 for SIGTERM — it used to
    render on and exit 0."""
    path, _, _ = shot
    out = tmp_path / "out"
    real = runner.render_chunk

    def swallowing(task):
        if any(t == 2.0 for t, _ in task.frames):
            try:
                os.kill(os.getpid(), sig)
                time.sleep(5)  # the handler raises in here…
            except KeyboardInterrupt:
                pass  # …and the exception is dropped
        return real(task)

    monkeypatch.setattr(runner, "render_chunk", swallowing)
    assert render(path, out, "--chunk", "1") == code
    assert "qcusd: interrupted" in capsys.readouterr().err
    st = status(path, out)
    assert st[1] is None and st[3] is not None and st[4] is not None  # stopped after frame 2
    assert not (out / "shot.summary.json").exists() and not (out / LOCK_NAME).exists()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # main() restored the handlers
