"""Animated cameras, proxies and lights (a matchmoved camera, a light that moves, a real object
that moves): each frame is read at its own time and the G-buffer/BVH rebuilt when it changes.

Truth here is the static path, which the example shots test against path-traced renders: a
frame of the animated shot must be bit-identical to the same frame of a static shot whose
camera/proxy/light is authored at that frame's value.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd
from shotkit import REPO

import qcusd  # noqa: F401  (registers the schemas)
from qcusd.exceptions import ShotError
from qcusd.pipeline import ShotContext
from qcusd.shot import open_shot, read_shot

BASE = os.path.join(REPO, "shots", "sunlit_box", "shot.usda")
PRIMS = {"camera": "/World/Camera", "light": "/World/Lights/Sun", "proxy": "/World/Proxies/Box"}


def _moved(matrix: Gf.Matrix4d, k: float) -> Gf.Matrix4d:
    """``matrix`` turned k·2° about world Y and moved k·3 cm along world X."""
    turn = Gf.Matrix4d().SetRotate(Gf.Rotation(Gf.Vec3d(0, 1, 0), 2.0 * k))
    shift = Gf.Matrix4d().SetTranslate(Gf.Vec3d(0.03 * k, 0, 0))
    return matrix * turn * shift


def _layer(path: str, prim: str, samples: dict[float, float] | None, default_k: float = 0.0) -> str:
    """A shot over sunlit_box with frames 1–3 whose ``prim`` transform is moved by
    ``samples`` {time: k} (time-sampled) or by ``default_k`` (static)."""
    base = Usd.Stage.Open(BASE)
    m0 = base.GetPrimAtPath(prim).GetAttribute("xformOp:transform").Get()
    stage = Usd.Stage.CreateNew(path)
    stage.GetRootLayer().subLayerPaths.append(BASE)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(3)
    attr = stage.OverridePrim(prim).CreateAttribute("xformOp:transform", Sdf.ValueTypeNames.Matrix4d)
    if samples is None:
        attr.Set(_moved(m0, default_k))
    else:
        for t, k in samples.items():
            attr.Set(_moved(m0, k), Usd.TimeCode(t))
    stage.GetRootLayer().Save()
    return path


@pytest.mark.parametrize("what", sorted(PRIMS))
def test_an_animated_frame_equals_the_static_shot_at_that_frame(tmp_path, what):
    prim = PRIMS[what]
    anim = open_shot(_layer(str(tmp_path / "anim.usda"), prim, {1: 0.0, 2: 1.0, 3: 1.0}))
    assert anim.animated == [prim]
    ctx = ShotContext(anim, spp=1)
    first = ctx.render(1.0)
    moved = ctx.render(2.0)
    assert ctx.builds == 2 and "rebuild" in moved.seconds
    # a moving light needs new light tables, not a new G-buffer
    assert ctx.gbuffer_builds == (1 if what == "light" else 2)
    held = ctx.render(3.0)  # frame 3 holds frame 2's value: nothing is rebuilt
    assert ctx.builds == 2 and "rebuild" not in held.seconds

    static = open_shot(_layer(str(tmp_path / "static.usda"), prim, None, default_k=1.0))
    assert static.animated == []
    truth = ShotContext(static, spp=1).render(2.0)
    assert np.array_equal(moved.comp, truth.comp)
    for name in ("shadow", "ao", "objlight", "objlight_a", "obj_depth"):
        assert np.array_equal(getattr(moved.aovs, name), getattr(truth.aovs, name)), name
    # and the move shows: frame 2 differs from frame 1
    assert not np.array_equal(first.comp, moved.comp)


def test_an_unanimated_shot_is_read_once():
    shot = open_shot(BASE)
    assert shot.animated == [] and shot.at(5.0) is shot


def test_check_notes_what_is_animated(tmp_path):
    shot = read_shot(_layer(str(tmp_path / "anim.usda"), PRIMS["camera"], {1: 0.0, 3: 1.0}))
    assert shot.problems.items == []
    assert any("</World/Camera>: the plate camera is animated (re-read per frame" in n
               for n in shot.problems.notes)


def test_a_bad_value_on_one_frame_is_refused_up_front_naming_that_time(tmp_path):
    path = _layer(str(tmp_path / "anim.usda"), PRIMS["light"], {1: 0.0, 2: 1.0})
    stage = Usd.Stage.Open(path)
    nan = Gf.Matrix4d(float("nan"))
    stage.GetPrimAtPath(PRIMS["light"]).GetAttribute("xformOp:transform").Set(nan, Usd.TimeCode(3))
    stage.GetRootLayer().Save()
    # every time sample is checked when the shot is opened (issue 11): frame 1 is fine, but the
    # shot is not, and the message names the sample's time
    with pytest.raises(ShotError, match=r"</World/Lights/Sun>.xformOp:transform: nan at time 3 .*expected finite"):
        open_shot(path)


def test_frames_in_any_order_are_bit_identical(tmp_path):
    """A worker may start anywhere (resume, chunks): frame 2 after frame 3, or in a fresh context
    started at frame 2, is the frame rendered in order — also when a material's range changes."""
    path = _layer(str(tmp_path / "anim.usda"), PRIMS["camera"], {1: 0.0, 2: 1.0, 3: 1.0})
    stage = Usd.Stage.Open(path)
    rng = stage.OverridePrim("/World/Looks/TorusDiffuse").CreateAttribute("qc:illuminationRange",
                                                                          Sdf.ValueTypeNames.Float2)
    rng.Set(Gf.Vec2f(0.0, 0.616), Usd.TimeCode(1))
    rng.Set(Gf.Vec2f(-0.2, 0.9), Usd.TimeCode(3))  # held from frame 3 on: camera holds, range moves
    stage.GetRootLayer().Save()
    shot = open_shot(path)
    assert "/World/Looks/TorusDiffuse" in shot.animated
    in_order = ShotContext(shot, spp=1)
    frames = {t: in_order.render(t) for t in (1.0, 2.0, 3.0)}
    backwards = ShotContext(shot, spp=1)
    for t in (3.0, 2.0, 1.0):
        assert np.array_equal(backwards.render(t).comp, frames[t].comp), t
    fresh = ShotContext(shot, spp=1, time=3.0)
    assert fresh.builds == 1  # built for the frame it renders first, not for frame 1
    assert np.array_equal(fresh.render(3.0).comp, frames[3.0].comp)
    assert not np.array_equal(frames[2.0].obj, frames[3.0].obj)  # the range change shows


def test_check_and_render_see_a_problem_on_a_later_frame(tmp_path, capsys):
    from qcusd.check import run_check
    from qcusd.cli import main

    path = _layer(str(tmp_path / "anim.usda"), PRIMS["light"], {1: 0.0, 2: 1.0})
    stage = Usd.Stage.Open(path)
    stage.GetPrimAtPath(PRIMS["light"]).GetAttribute("xformOp:transform").Set(
        Gf.Matrix4d(float("nan")), Usd.TimeCode(3))
    stage.GetRootLayer().Save()
    assert run_check(path) == 2
    err = capsys.readouterr().err
    assert "</World/Lights/Sun>.xformOp:transform: nan at time 3" in err
    out = tmp_path / "out"
    assert main(["render", path, "-o", str(out), "-q", "--spp", "1"]) == 2
    assert "nan at time 3" in capsys.readouterr().err.strip().splitlines()[-1]
    assert not out.exists() or os.listdir(out) == []  # nothing rendered before the refusal
