"""The reader's per-frame value (qcusd.reading.Frame): one plain value per frame with the CG
meshes included and no Usd.Stage anywhere inside it (issue 12, item 1)."""

from __future__ import annotations

import dataclasses

import numpy as np
from shotkit import make_shot

from qcusd.reading import Frame
from qcusd.shot import open_shot

from pxr import Gf, Usd, UsdGeom


def _usd_objects(value, seen=None) -> list[str]:
    """The pxr objects reachable from ``value`` through dataclass fields, lists, tuples and dicts."""
    seen = set() if seen is None else seen
    if id(value) in seen:
        return []
    seen.add(id(value))
    if type(value).__module__.startswith("pxr"):
        return [type(value).__name__]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        children = [getattr(value, f.name) for f in dataclasses.fields(value)]
    elif isinstance(value, (list, tuple, set, frozenset)):
        children = list(value)
    elif isinstance(value, dict):
        children = list(value.keys()) + list(value.values())
    else:
        return []
    return [name for child in children for name in _usd_objects(child, seen)]


def test_a_frame_is_plain_values_with_its_meshes(tmp_path):
    shot = open_shot(make_shot(str(tmp_path)))
    frame = shot.frame(shot.frames[0])
    assert isinstance(frame, Frame) and frame.time == shot.frames[0]
    assert _usd_objects(frame) == []
    assert _usd_objects(shot)  # the shot (the reader's handle) keeps its stage for per-frame reads
    meshes = shot.cg_meshes(shot.frames[0])
    assert [m.path for m in frame.meshes] == [m.path for m in meshes] and meshes
    for a, b in zip(frame.meshes, meshes):
        np.testing.assert_array_equal(a.points, b.points)
        np.testing.assert_array_equal(a.faces, b.faces)
    np.testing.assert_array_equal(frame.pixels, shot.plate.pixels(shot.frames[0]))
    assert frame.camera == shot.camera and frame.settings == shot.settings
    assert [l.path for l in frame.indexed_lights] == [l.path for l in shot.indexed_lights]


def test_a_frame_is_read_at_its_own_time(tmp_path):
    path = make_shot(str(tmp_path))
    stage = Usd.Stage.Open(path)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(3)
    mesh = next(p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh))
    op = UsdGeom.Xformable(mesh).AddTranslateOp(opSuffix="frame")
    op.Set(Gf.Vec3d(0, 0, 0), 1.0)
    op.Set(Gf.Vec3d(0.1, 0, 0), 3.0)
    stage.GetRootLayer().Save()
    shot = open_shot(path)
    first, last = shot.frame(1.0), shot.frame(3.0)
    moved = last.meshes[0].points - first.meshes[0].points
    np.testing.assert_allclose(moved, np.broadcast_to([0.1, 0, 0], moved.shape), atol=1e-6)
    assert first.time == 1.0 and last.time == 3.0

