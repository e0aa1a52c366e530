"""Batch rendering with real processes (loopback only): Dask LocalCluster vs in-process
bit-identity, a worker killed mid-task, kill -9 of ``qcusd render`` then ``--resume``, a
truncated EXR, a NaN frame that fails alone, and the bad-input contract of the new options."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from pxr import Gf, Sdf, UsdGeom, Vt
from shotkit import edit, make_shot

from qcusd.batch import BatchOptions, run_batch
from qcusd.batch.naming import frame_stem
from qcusd.batch.sidecar import check_frame, settings_hash, shot_hash
from qcusd import schema as qc
from qcusd.cli import main
from qcusd.imageio import read_exr
from qcusd.shot import open_shot

FRAMES = 6
SIZE = (96, 64)


def anim_shot(folder, *, corrupt_frame: int | None = None) -> str:
    """A small shot whose cube slides and turns over FRAMES frames (time-sampled xformOps);
    with ``corrupt_frame`` the plate is a time-sampled qc:file whose file at that frame is cut
    short (its header reads, its pixels do not): a frame that fails alone at render time."""
    path = make_shot(str(folder), plate_size=SIZE)
    stage = edit(path)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(FRAMES)
    settings = stage.GetPrimAtPath("/Render/Settings")
    settings.GetAttribute("qc:render:shadowSamples").Set(16)
    settings.GetAttribute("qc:render:aoSamples").Set(8)
    xf = UsdGeom.Xformable(stage.GetPrimAtPath("/Shot/CG/Object"))
    translate, rotate = xf.AddTranslateOp(), xf.AddRotateZOp()
    for f in range(1, FRAMES + 1):
        translate.Set(Gf.Vec3d(-12 + 4 * f, 3 * np.sin(f), 0), f)
        rotate.Set(15.0 * f, f)
    if corrupt_frame is not None:
        plate = os.path.join(str(folder), "plate.png")
        data = open(plate, "rb").read()
        file_attr = qc.Plate(stage.GetPrimAtPath("/Shot/Plate")).GetFileAttr()
        file_attr.Clear()
        for f in range(1, FRAMES + 1):
            name = f"plate_{f}.png"
            with open(os.path.join(str(folder), name), "wb") as out:
                out.write(data if f != corrupt_frame else data[:len(data) // 2])
            file_attr.Set(Sdf.AssetPath(f"./{name}"), f)
    stage.GetRootLayer().Save()
    return path


def stems(path, out):
    shot = open_shot(path)
    return {f: frame_stem(shot, str(out), float(f)) for f in range(1, FRAMES + 1)}


def valid(path, out, frames=range(1, FRAMES + 1), opts=None):
    """{frame: None or why not} for the outputs in ``out``."""
    from qcusd.batch.runner import frame_settings, output_colour

    opts = opts or BatchOptions()
    shot = open_shot(path)
    sh = shot_hash(shot)
    st = settings_hash(frame_settings(opts, output_colour(opts, shot)))
    result = {}
    for f in frames:
        stem = frame_stem(shot, str(out), float(f))
        result[f] = check_frame(stem, frame=float(f), shot_digest=sh, settings_digest=st,
                                expected_files=[stem + ".exr", stem + ".png"])
    return result


def assert_identical(out_a, out_b, names):
    for name in names:
        a, _ = read_exr(os.path.join(str(out_a), name + ".exr"))
        b, _ = read_exr(os.path.join(str(out_b), name + ".exr"))
        assert a.keys() == b.keys()
        for k in a:
            assert np.array_equal(a[k], b[k], equal_nan=True), f"{name} {k} differs"


@pytest.fixture(scope="module")
def anim(tmp_path_factory):
    """The animated shot and its in-process reference render."""
    root = tmp_path_factory.mktemp("anim")
    path = anim_shot(root / "shot")
    ref = root / "ref"
    assert run_batch(path, BatchOptions(out_dir=str(ref), in_process=True, progress=False)) == 0
    names = [os.path.basename(s) for s in stems(path, ref).values()]
    return path, ref, names


def test_in_process_outputs_are_complete(anim):
    path, ref, names = anim
    assert all(v is None for v in valid(path, ref).values())
    summary = json.loads((ref / "shot.summary.json").read_text())
    assert summary["rendered"] == FRAMES and summary["failed"] == [] and summary["backend"] == "in-process"
    frames = summary["frames"]
    assert frames[0]["first_in_process"] and not any(f["first_in_process"] for f in frames[1:])
    # the object moves: its coverage differs between frames
    a = read_exr(str(ref / (names[0] + ".exr")))[0]["obj.A"]
    b = read_exr(str(ref / (names[-1] + ".exr")))[0]["obj.A"]
    assert a.sum() > 0 and b.sum() > 0 and not np.array_equal(a, b)


def test_dask_local_cluster_is_bit_identical(anim, tmp_path):
    path, ref, names = anim
    out = tmp_path / "dask"
    # chunks of one frame: frames interleave over both workers in any order
    code = run_batch(path, BatchOptions(out_dir=str(out), dask_local=2, chunk=1, progress=False))
    assert code == 0
    summary = json.loads((out / "shot.summary.json").read_text())
    assert summary["backend"].startswith("dask") and summary["workers"] == 2
    assert len({f["worker"] for f in summary["frames"]}) == 2  # both workers rendered
    assert_identical(ref, out, names)


def test_dask_worker_killed_mid_task(anim, tmp_path, monkeypatch):
    path, ref, names = anim
    marker = tmp_path / "crashed"
    monkeypatch.setenv("QCUSD_TEST_CRASH_FRAME", "3")
    monkeypatch.setenv("QCUSD_TEST_CRASH_ONCE", str(marker))
    out = tmp_path / "out"
    code = run_batch(path, BatchOptions(out_dir=str(out), dask_local=2, chunk=2, progress=False))
    assert marker.exists(), "the worker did not crash"
    assert code == 0
    assert all(v is None for v in valid(path, out).values())
    assert_identical(ref, out, names)


def test_process_pool_worker_death_is_requeued(anim, tmp_path, monkeypatch):
    path, ref, names = anim
    marker = tmp_path / "crashed"
    monkeypatch.setenv("QCUSD_TEST_CRASH_FRAME", "5")
    monkeypatch.setenv("QCUSD_TEST_CRASH_ONCE", str(marker))
    out = tmp_path / "out"
    # chunks [1 2 3] [4 5 6]: the worker dies on 5 after writing 4, which is kept, not redone
    assert main(["render", path, "-o", str(out), "--workers", "2", "--chunk", "3", "-q"]) == 0
    assert marker.exists()
    assert all(v is None for v in valid(path, out).values())
    summary = json.loads((out / "shot.summary.json").read_text())
    frame4 = next(f for f in summary["frames"] if f["frame"] == 4.0)
    assert frame4["status"] == "rendered" and frame4.get("note") == "finished before a worker died"
    assert_identical(ref, out, names)


def test_truncated_exr_is_redone_on_resume(anim, tmp_path, capsys):
    import shutil

    path, ref, names = anim
    out = tmp_path / "out"
    shutil.copytree(ref, out)
    target = out / (names[2] + ".exr")
    with open(target, "r+b") as f:
        f.truncate(os.path.getsize(target) // 2)
    before = {n: os.stat(out / (n + ".json")).st_mtime_ns for n in names}
    assert valid(path, out)[3] is not None
    assert main(["render", path, "-o", str(out), "--resume", "--workers", "1", "-q"]) == 0
    assert "5 complete frames skipped" in capsys.readouterr().out
    assert all(v is None for v in valid(path, out).values())
    after = {n: os.stat(out / (n + ".json")).st_mtime_ns for n in names}
    assert [n for n in names if before[n] != after[n]] == [names[2]]
    assert_identical(ref, out, names)


def test_a_failing_frame_fails_alone(tmp_path, capsys):
    path = anim_shot(tmp_path / "shot", corrupt_frame=4)
    out = tmp_path / "out"
    code = main(["render", path, "-o", str(out), "--workers", "2", "--retries", "1", "-q"])
    captured = capsys.readouterr()
    assert code == 1
    lines = [ln for ln in captured.err.splitlines() if "0004" in ln]
    assert any("plate_4.png: could not read its pixels" in ln for ln in lines), captured.err
    assert "qcusd: 1 frame failed: 0004" in captured.err
    status = valid(path, out)
    assert status[4] is not None and all(status[f] is None for f in (1, 2, 3, 5, 6))
    summary = json.loads((out / "shot.summary.json").read_text())
    assert [f["frame"] for f in summary["failed"]] == [4.0]
    assert "could not read its pixels" in summary["failed"][0]["error"]
    frame4 = next(f for f in summary["frames"] if f["frame"] == 4.0)
    assert frame4["status"] == "failed" and frame4["attempts"] == 2  # retried once
    assert not (out / "shot.0004.exr").exists()


def test_a_nan_in_one_frames_mesh_is_refused_up_front(tmp_path, capsys):
    """Since issue 11 every time sample is checked when the shot is read: a NaN point at frame 4
    makes the shot invalid (check and render exit 2, nothing written)."""
    path = anim_shot(tmp_path / "shot")
    stage = edit(path)
    points = UsdGeom.Mesh(stage.GetPrimAtPath("/Shot/CG/Object/Cube")).GetPointsAttr()
    bad = np.asarray(points.Get(), dtype=np.float32).copy()
    bad[3] = np.nan
    points.Set(Vt.Vec3fArray.FromNumpy(bad), 4)
    stage.GetRootLayer().Save()
    out = tmp_path / "out"
    assert main(["render", path, "-o", str(out), "--workers", "2", "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "</Shot/CG/Object/Cube>.points: nan at time 4" in err[0]
    assert not out.exists() or os.listdir(out) == []


def test_kill_9_then_resume(anim, tmp_path):
    path, ref, names = anim
    out = tmp_path / "out"
    env = dict(os.environ, QCUSD_TEST_FRAME_DELAY="0.6")
    proc = subprocess.Popen([sys.executable, "-m", "qcusd", "render", path, "-o", str(out), "--workers", "1",
                             "--chunk", "1"], env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while time.time() < deadline:
            # a finished frame's sidecar (pathlib's glob also matches the hidden temporaries, which
            # a kill may leave half-renamed)
            done = sorted(p.name for p in out.glob("*.json")
                          if not p.name.endswith("summary.json") and not p.name.startswith("."))
            if done:
                break
            assert proc.poll() is None, "qcusd render ended before it could be killed"
            time.sleep(0.05)
        else:
            pytest.fail("no frame finished in time")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the render and its worker process
        proc.wait()
    assert not (out / "shot.summary.json").exists()
    finished = {n: ((out / n).stat().st_mtime_ns, (out / n).read_bytes()) for n in done}
    assert 1 <= len(finished) < FRAMES
    run = subprocess.run([sys.executable, "-m", "qcusd", "render", path, "-o", str(out), "--resume",
                          "--workers", "2", "-q"], capture_output=True, text=True, timeout=300, check=False)
    assert run.returncode == 0, run.stderr
    assert all(v is None for v in valid(path, out).values())
    for n, (mtime, content) in finished.items():  # not re-rendered
        assert (out / n).stat().st_mtime_ns == mtime and (out / n).read_bytes() == content
    summary = json.loads((out / "shot.summary.json").read_text())
    assert summary["skipped"] >= len(finished) and summary["rendered"] + summary["skipped"] == FRAMES
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]  # no temporaries left
    assert_identical(ref, out, names)


def _descendants(pid: int) -> set[int]:
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        try:
            with open(f"/proc/{p}/task/{p}/children") as f:
                kids = [int(k) for k in f.read().split()]
        except OSError:
            kids = []
        out.update(kids)
        todo.extend(kids)
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _held(proc, marker, timeout: float = 300.0) -> set[int]:
    """Wait until a worker holds its frame (QCUSD_TEST_HOLD_FRAME: the render cannot finish by
    itself, however slow the machine); the render's descendant processes then."""
    deadline = time.time() + timeout
    while not marker.exists():
        assert proc.poll() is None, f"qcusd render ended ({proc.returncode}) before it could be stopped"
        assert time.time() < deadline, "no worker reached the held frame in time"
        time.sleep(0.05)
    return _descendants(proc.pid)


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc to find the worker processes")
@pytest.mark.parametrize("held", [1, FRAMES], ids=["first-frame", "last-frame"])
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_stopped_render_stops_its_workers(anim, tmp_path, sig, held):
    """SIGTERM or Ctrl-C on ``qcusd render --workers 2``: it ends with status 143 / 130 and its pool
    workers end with it — none goes on rendering the rest of the shot. The signal is sent while a
    worker holds frame ``held`` (the first, or the last, when the render waits for its final
    frame), so the render cannot have finished first on a loaded machine."""
    path, _, _ = anim
    out = tmp_path / "out"
    marker = tmp_path / "held"
    env = dict(os.environ, QCUSD_TEST_HOLD_FRAME=str(held), QCUSD_TEST_HOLD_MARKER=str(marker))
    proc = subprocess.Popen([sys.executable, "-m", "qcusd", "render", path, "-o", str(out), "--workers", "2",
                             "--chunk", "1"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    try:
        workers = _held(proc, marker)
        assert proc.poll() is None and workers, "qcusd render ended before it could be stopped"
        proc.send_signal(sig)
        assert proc.wait(timeout=60) == (143 if sig == signal.SIGTERM else 130)
        assert "interrupted" in proc.stderr.read()
        deadline = time.time() + 20
        while time.time() < deadline and any(_alive(w) for w in workers):
            time.sleep(0.1)
        assert not [w for w in workers if _alive(w)], "worker processes outlived qcusd render"
        done = [p for p in out.glob("shot.*.json") if not p.name.endswith("summary.json")]
        assert len(done) < FRAMES and not (out / f"shot.{held:04d}.json").exists()  # stopped, not finished
        assert not (out / "shot.summary.json").exists()
        assert not [p.name for p in out.iterdir() if ".tmp" in p.name]  # the stopped workers' temporaries
    finally:
        _kill_all(proc)


def _kill_all(proc) -> None:
    """A test's render and whatever worker processes it left, killed."""
    if proc.poll() is None:
        proc.kill()
    for w in _descendants(proc.pid):
        try:
            os.kill(w, signal.SIGKILL)
        except OSError:
            pass


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc to find the worker processes")
def test_ctrl_c_in_a_terminal_stops_the_render_quietly(anim, tmp_path):
    """A terminal's Ctrl-C reaches the whole process group, workers included: the render stops
    (130) with its one 'interrupted' line — no worker traceback, no frame taken for failing."""
    path, _, _ = anim
    out = tmp_path / "out"
    marker = tmp_path / "held"
    env = dict(os.environ, QCUSD_TEST_HOLD_FRAME="3", QCUSD_TEST_HOLD_MARKER=str(marker))
    proc = subprocess.Popen([sys.executable, "-m", "qcusd", "render", path, "-o", str(out), "--workers", "2",
                             "--chunk", "1"], env=env, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    try:
        workers = _held(proc, marker)
        os.killpg(proc.pid, signal.SIGINT)
        assert proc.wait(timeout=60) == 130
        err = proc.stderr.read()
        assert "interrupted" in err and "Traceback" not in err and "failed" not in err, err
        deadline = time.time() + 20
        while time.time() < deadline and any(_alive(w) for w in workers):
            time.sleep(0.1)
        assert not [w for w in workers if _alive(w)], "worker processes outlived qcusd render"
    finally:
        _kill_all(proc)


@pytest.mark.parametrize("args, expect", [
    (["--scheduler", "localhost:8786"], "--scheduler 'localhost:8786': expected a Dask scheduler address"),
    (["--workers", "0"], "--workers 0: expected 1…1024"),
    (["--dask-local", "0"], "--dask-local 0: expected 1…1024 workers"),
    (["--retries", "-1"], "--retries -1: expected 0…100"),
])
def test_bad_options_write_nothing(anim, tmp_path, capsys, args, expect):
    path, _, _ = anim
    out = tmp_path / "out"
    assert main(["render", path, "-o", str(out), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"qcusd: error: {expect}")
    assert not out.exists()


def test_bad_shot_with_workers_writes_nothing(tmp_path):
    path = anim_shot(tmp_path / "shot")
    os.remove(os.path.join(os.path.dirname(path), "plate.png"))
    out = tmp_path / "out"
    run = subprocess.run([sys.executable, "-m", "qcusd", "render", path, "-o", str(out), "--workers", "2"],
                         capture_output=True, text=True, check=False)
    assert run.returncode == 2
    assert run.stderr.startswith("qcusd: error: </Shot/Plate>.qc:file") and len(run.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_conflicting_backends_are_a_usage_error(anim, tmp_path):
    path, _, _ = anim
    run = subprocess.run([sys.executable, "-m", "qcusd", "render", path, "-o", str(tmp_path / "o"),
                          "--workers", "2", "--dask-local", "2"], capture_output=True, text=True, check=False)
    assert run.returncode == 2 and "qcusd: error:" in run.stderr and not (tmp_path / "o").exists()


def test_time_sampled_visibility_and_points(tmp_path):
    """The reader evaluates the CG object at each frame: visibility and points are time-sampled."""
    from qcusd.pipeline import ShotContext

    path = anim_shot(tmp_path / "shot")
    stage = edit(path)
    vis = UsdGeom.Imageable(stage.GetPrimAtPath("/Shot/CG/Object")).CreateVisibilityAttr()
    for f, v in ((1, UsdGeom.Tokens.inherited), (2, UsdGeom.Tokens.invisible), (3, UsdGeom.Tokens.inherited)):
        vis.Set(v, f)
    points = UsdGeom.Mesh(stage.GetPrimAtPath("/Shot/CG/Object/Cube")).GetPointsAttr()
    p = np.asarray(points.Get(), dtype=np.float32)
    points.Set(Vt.Vec3fArray.FromNumpy(p), 1)
    points.Set(Vt.Vec3fArray.FromNumpy(p * np.float32(0.5)), 3)  # shrinks by frame 3
    stage.GetRootLayer().Save()
    shot = open_shot(path)
    assert [len(shot.cg_meshes(t)) for t in (1.0, 2.0, 3.0)] == [1, 0, 1]
    ctx = ShotContext(shot)
    cover = [float(ctx.render(t).aovs.obj_alpha.sum()) for t in (1.0, 2.0, 3.0)]
    assert cover[0] > 0 and cover[1] == 0 and 0 < cover[2] < cover[0]


def test_existing_dask_scheduler(anim, tmp_path):
    """``--scheduler tcp://HOST:PORT``: a cluster started outside qcusd (loopback)."""
    import logging

    from distributed import LocalCluster

    path, ref, names = anim
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        out = tmp_path / "out"
        assert main(["render", path, "-o", str(out), "--scheduler", address, "-q"]) == 0
    summary = json.loads((out / "shot.summary.json").read_text())
    assert summary["backend"] == f"dask {address}" and summary["rendered"] == FRAMES
    assert_identical(ref, out, names)


def test_frame_that_always_kills_its_worker_fails_alone(anim, tmp_path, monkeypatch):
    """A deterministic worker crash: the frames in flight with it are not blamed (each suspect
    then runs alone); the culprit fails after --retries, the others complete."""
    path, ref, names = anim
    monkeypatch.setenv("QCUSD_TEST_CRASH_FRAME", "3")
    monkeypatch.delenv("QCUSD_TEST_CRASH_ONCE", raising=False)
    out = tmp_path / "out"
    code = run_batch(path, BatchOptions(out_dir=str(out), workers=2, chunk=1, retries=1, progress=False))
    assert code == 1
    summary = json.loads((out / "shot.summary.json").read_text())
    assert [f["frame"] for f in summary["failed"]] == [3.0]
    assert "worker process died" in summary["failed"][0]["error"]
    status = valid(path, out)
    assert status[3] is not None and all(status[f] is None for f in (1, 2, 4, 5, 6))
    assert_identical(ref, out, [n for n in names if not n.endswith("0003")])


def test_render_product_names_and_ordered_vars(tmp_path):
    """A RenderProduct's productName names the files (a name without frame tokens gets
    ``.####`` for a shot of several frames) and its orderedVars choose the EXR's layers."""
    from pxr import Sdf, UsdRender

    path = anim_shot(tmp_path / "shot")
    stage = edit(path)
    product = UsdRender.Product.Define(stage, "/Render/Products/Beauty")
    product.CreateProductNameAttr("renders/beauty.exr")
    for name, source in (("comp", "comp"), ("shadow", "shadow.L0")):
        var = UsdRender.Var.Define(stage, f"/Render/Vars/{name}")
        var.CreateSourceNameAttr(source)
        product.CreateOrderedVarsRel().AddTarget(var.GetPath())
    UsdRender.Settings(stage.GetPrimAtPath("/Render/Settings")).CreateProductsRel().SetTargets(
        [Sdf.Path("/Render/Products/Beauty")])
    stage.GetRootLayer().Save()
    out = tmp_path / "out"
    assert main(["render", path, "-o", str(out), "--frames", "2", "-q", "--spp", "1"]) == 0
    ch, _ = read_exr(str(out / "renders" / "beauty.0002.exr"))
    # sourceName comp (the composite's old name) writes R, G, B, A; Var "shadow" (sourceName
    # shadow.L0) writes the channel under the light's name
    assert sorted(ch) == ["A", "B", "G", "R", "shadow.Sun"]
    assert (out / "renders" / "beauty.0002.png").exists()


def test_a_stopped_in_process_render_is_not_retried(anim, tmp_path):
    """SIGTERM during a one-frame (in-process) render stops it (status 143), rather than being
    taken for a failing frame and retried."""
    path, _, _ = anim
    out = tmp_path / "out"
    marker = tmp_path / "held"
    env = dict(os.environ, QCUSD_TEST_HOLD_FRAME="1", QCUSD_TEST_HOLD_MARKER=str(marker))
    proc = subprocess.Popen([sys.executable, "-m", "qcusd", "render", path, "-o", str(out), "--frames", "1"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        _held(proc, marker)
        proc.send_signal(signal.SIGTERM)  # while the frame is being rendered in this process
        assert proc.wait(timeout=60) == 143
        err = proc.stderr.read()
        assert "retrying" not in err and "interrupted" in err
    finally:
        if proc.poll() is None:
            proc.kill()


def test_an_unknown_ordered_var_is_bad_input(tmp_path, capsys):
    from pxr import Sdf, UsdRender

    from qcusd.check import run_check

    path = anim_shot(tmp_path / "shot")
    stage = edit(path)
    product = UsdRender.Product.Define(stage, "/Render/Products/Beauty")
    var = UsdRender.Var.Define(stage, "/Render/Vars/color")
    var.CreateSourceNameAttr("color")
    product.CreateOrderedVarsRel().AddTarget(var.GetPath())
    UsdRender.Settings(stage.GetPrimAtPath("/Render/Settings")).CreateProductsRel().SetTargets(
        [Sdf.Path("/Render/Products/Beauty")])
    stage.GetRootLayer().Save()
    out = tmp_path / "out"
    assert main(["render", path, "-o", str(out), "-q"]) == 2
    assert "sourceName 'color' names no layer" in capsys.readouterr().err
    assert not out.exists()
    assert run_check(path) == 2
