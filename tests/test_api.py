"""The Python API (qcusd.open_shot / render_frame / write_frame / render_batch), in-process: the
arrays it returns are the pixels `qcusd render` writes for the same shot, and a host's stage —
edited and unsaved, or made in memory — renders as the same edits saved to a file render."""

from __future__ import annotations

import json
import os
import re

import numpy as np
import pytest

import qcusd
from qcusd.cli import main
from qcusd.exceptions import QcusdError, SettingsError, ShotError
from qcusd.imageio import read_exr

from pxr import Gf, Sdf, Usd, UsdGeom

from shotkit import REPO, make_shot

SPP = 2


def _cli_render(path, out) -> dict[str, np.ndarray]:
    assert main(["render", str(path), "-o", str(out), "--spp", str(SPP), "--compression", "zip", "-q"]) == 0
    (exr,) = [p for p in os.listdir(out) if p.endswith(".exr")]
    return read_exr(os.path.join(out, exr))[0]


def _assert_same_as_file(frame, channels: dict[str, np.ndarray]) -> None:
    assert set(frame.names) == set(channels)
    for name, written in channels.items():
        ours = frame[name]
        half = np.asarray(ours, np.float16).astype(np.float32)
        full = np.asarray(ours, np.float32)
        assert np.array_equal(full, written, equal_nan=True) or np.array_equal(half, written, equal_nan=True), name


def _move_sun(stage) -> None:
    """An edit that changes the object's lighting: the sun turned to another direction."""
    sun = stage.GetPrimAtPath("/Shot/Lights/Sun")
    UsdGeom.XformCommonAPI(sun).SetRotate(Gf.Vec3f(-35, 25, 0))


@pytest.fixture(scope="module")
def shot(tmp_path_factory):
    folder = tmp_path_factory.mktemp("api")
    path = make_shot(str(folder / "shot"))
    return path, _cli_render(path, folder / "cli")


def test_render_frame_returns_the_files_pixels(shot):
    path, written = shot
    frame = qcusd.render_frame(Usd.Stage.Open(path), 1, spp=SPP)
    _assert_same_as_file(frame, written)
    assert frame.composite.shape == (48, 64, 4) and frame.composite.dtype == np.float32
    comp = [n for n in frame.names if n.rpartition(".")[2] == "R" and np.array_equal(frame[n], frame.composite[..., 0])]
    assert comp, "the composite is one of the named layers"
    assert frame.time == 1.0


def test_a_host_time_code_is_a_time(shot):
    path, written = shot
    stage = Usd.Stage.Open(path)
    assert qcusd.render_frame(stage, Usd.TimeCode(1), spp=SPP).time == 1.0
    frame = qcusd.render_frame(stage, Usd.TimeCode.Default(), spp=SPP)  # the shot's first frame
    assert frame.time == 1.0
    _assert_same_as_file(frame, written)


def test_a_path_and_an_open_shot_render_the_same(shot):
    path, written = shot
    s = qcusd.open_shot(path)
    assert s.name == "shot" and not s.problems
    a = qcusd.render_frame(s, 1, spp=SPP)
    b = qcusd.render_frame(s, 1, spp=SPP)  # the second reuses the shot's static work
    _assert_same_as_file(a, written)
    for name in a.names:
        assert np.array_equal(a[name], b[name], equal_nan=True), name


def test_an_unsaved_edit_renders_as_the_saved_edit(tmp_path):
    path = make_shot(str(tmp_path / "shot"))
    before = _cli_render(path, tmp_path / "before")
    stage = Usd.Stage.Open(path)
    _move_sun(stage)
    assert stage.GetRootLayer().dirty
    frame = qcusd.render_frame(stage, 1, spp=SPP)
    # the truth: the same edit saved beside the shot, rendered by the console tool
    saved = os.path.join(os.path.dirname(path), "edited.usda")
    stage.GetRootLayer().Export(saved)
    _assert_same_as_file(frame, _cli_render(saved, tmp_path / "saved"))
    changed = [n for n in before if not np.array_equal(frame[n].astype(np.float16).astype(np.float32), before[n],
                                                       equal_nan=True)]
    assert len(changed) >= 4, changed  # the object's light and the composite


def test_an_in_memory_stage_renders(shot, tmp_path, monkeypatch):
    path, written = shot
    folder = os.path.dirname(path)
    stage = Usd.Stage.CreateInMemory("pub.usda")
    with open(path) as f:
        assert stage.GetRootLayer().ImportFromString(f.read())
    assert stage.GetRootLayer().anonymous
    frame = qcusd.render_frame(stage, 1, base_dir=folder, spp=SPP)
    _assert_same_as_file(frame, written)
    assert frame.shot.name == "pub"
    # without base_dir its relative asset paths resolve against the working folder, as USD's do
    monkeypatch.chdir(folder)
    _assert_same_as_file(qcusd.render_frame(stage, 1, spp=SPP), written)
    paths = qcusd.write_frame(frame, tmp_path / "out", compression="zip")
    assert [os.path.basename(p) for p in paths] == ["pub.0001.exr", "pub.0001.png"]


def test_an_in_memory_stage_built_from_scratch_renders(tmp_path):
    """Usd.Stage.CreateInMemory() with prims authored by the host: assets by absolute path."""
    src = make_shot(str(tmp_path / "src"))
    folder = os.path.dirname(src)
    stage = Usd.Stage.CreateInMemory()
    stage.GetRootLayer().TransferContent(Sdf.Layer.FindOrOpen(src))
    for prim in stage.Traverse():
        for attr in prim.GetAttributes():
            value = attr.Get()
            if isinstance(value, Sdf.AssetPath) and value.path.startswith("./"):
                attr.Set(Sdf.AssetPath(os.path.join(folder, value.path[2:])))
    frame = qcusd.render_frame(stage, spp=SPP)
    assert frame.shot.name == "tmp"  # CreateInMemory()'s layer is "tmp.usda"
    _assert_same_as_file(frame, _cli_render(src, tmp_path / "cli"))


def test_write_frame_writes_what_render_writes(shot, tmp_path):
    path, written = shot
    frame = qcusd.render_frame(path, 1, spp=SPP)
    paths = qcusd.write_frame(frame, tmp_path / "out", compression="zip")
    assert paths == [str(tmp_path / "out" / "shot.0001.exr"), str(tmp_path / "out" / "shot.0001.png")]
    channels = read_exr(paths[0])[0]
    assert set(channels) == set(written)
    for name in written:
        assert np.array_equal(channels[name], written[name], equal_nan=True), name
    named = qcusd.write_frame(frame, tmp_path / "out", "take2/plate_fix", preview=False)
    assert named == [str(tmp_path / "out" / "take2" / "plate_fix.exr")]


@pytest.mark.parametrize("name", ["../escape", "/tmp/elsewhere"])
def test_write_frame_stays_inside_its_folder(shot, tmp_path, name):
    frame = qcusd.render_frame(shot[0], 1, spp=1)
    with pytest.raises(QcusdError, match="name"):
        qcusd.write_frame(frame, tmp_path / "out", name)
    assert not os.path.exists(tmp_path / "escape.exr")
    assert not any(p.endswith(".exr") for _, _, files in os.walk(tmp_path) for p in files)


@pytest.mark.parametrize("call, message", [
    (lambda p: qcusd.render_frame(p, 1, samples=4), "samples: not a render setting"),
    (lambda p: qcusd.render_frame(p, 1, spp=0), "spp 0: expected"),
    (lambda p: qcusd.render_frame(p, 1, spp=2.5), "spp 2.5: expected an integer"),
    (lambda p: qcusd.render_frame(p, "x"), "time 'x': expected a time code"),
    (lambda p: qcusd.render_frame(p, float("nan")), "expected a finite time code"),
    (lambda p: qcusd.render_frame(p, 1, base_dir="/tmp"), "base_dir: only for a Usd.Stage"),
    (lambda p: qcusd.write_frame("frame.exr", "out"), "expected the FrameOutput"),
    (lambda p: qcusd.render_batch(p, "out", colour="red"), "colour: not a batch option"),
])
def test_bad_settings_are_named(shot, call, message):
    with pytest.raises(SettingsError, match=re.escape(message)):
        call(shot[0])


def test_not_a_shot_is_a_shot_error(tmp_path):
    with pytest.raises(ShotError, match="expected a USD shot's path or a Usd.Stage"):
        qcusd.open_shot(42)
    with pytest.raises(ShotError):
        qcusd.open_shot(str(tmp_path / "missing.usda"))
    with pytest.raises(ShotError, match="QcPlate"):  # an empty stage is no shot: the check's first problem
        qcusd.render_frame(Usd.Stage.CreateInMemory())


def test_the_api_is_typed():
    import typing

    for fn in (qcusd.open_shot, qcusd.render_frame, qcusd.write_frame, qcusd.render_batch):
        hints = typing.get_type_hints(fn)
        assert "return" in hints and len(hints) >= 2, fn.__name__
    assert set(qcusd.__all__) >= {"open_shot", "render_frame", "write_frame", "render_batch", "FrameOutput"}


def _readme_example() -> str:
    """The README's Python example: README.md once merged, else the notes that carry it."""
    for doc in ("README.md", os.path.join("notes", "api-hosts-readme.md")):
        full = os.path.join(REPO, doc)
        if not os.path.isfile(full):
            continue
        text = open(full).read()
        m = re.search(r"## Using qcusd from Python\n.*?```python\n(.*?)```", text, re.S)
        if m:
            return m.group(1)
    pytest.fail("no '## Using qcusd from Python' example in README.md or notes/api-hosts-readme.md")


def test_the_readme_example_runs(tmp_path, monkeypatch):
    """Exactly the README's example, from a folder where `shots/` is the repository's."""
    os.symlink(os.path.join(REPO, "shots"), tmp_path / "shots")
    monkeypatch.chdir(tmp_path)
    code = _readme_example()
    scope: dict = {}
    exec(compile(code, "README example", "exec"), scope)
    written = sorted(os.listdir(tmp_path / "out" / "sunlit_box_api"))
    assert "sunlit_box.0001.exr" in written and "sunlit_box.0001.png" in written
    assert scope["frame"].composite.shape == (360, 640, 4)
