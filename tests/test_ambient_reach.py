"""``qcusd check``'s note on an ambient radius that reaches much of the frame (issue: the default,
the object's diameter, changed 29 % of a real plate without a word)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pxr import Usd
from shotkit import make_shot

import qcusd  # noqa: F401
from qcusd import schema as qc
from qcusd.check import AMBIENT_REACH_NOTE, ambient_reach, run_check
from qcusd.values import Camera


def _sphere_points(centre, r, n=2000):
    v = np.random.default_rng(0).normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    v[:6] = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]  # the exact extent
    return np.asarray(centre) + r * v


def test_reach_is_the_ring_around_the_object_on_an_orthographic_plate():
    cam = Camera.default(400, 400)  # 1 world unit = 1 pixel, looking down -Z
    pts = _sphere_points((0.0, 0.0, 0.0), 20.0)
    frac, r, reach = ambient_reach(cam, pts, 30.0)
    assert r == pytest.approx(20.0) and reach == 30.0
    assert frac == pytest.approx(math.pi * (50 ** 2 - 20 ** 2) / 400 ** 2, rel=0.03)
    frac_default, _, reach_default = ambient_reach(cam, pts, 0.0)  # the default: the diameter
    assert reach_default == pytest.approx(40.0)
    assert frac_default == pytest.approx(math.pi * (60 ** 2 - 20 ** 2) / 400 ** 2, rel=0.03)


def test_check_notes_a_wide_reach_and_not_a_tight_one(tmp_path, capsys):
    shot = make_shot(str(tmp_path))  # 64x48 orthographic plate, a cube of side 8 (radius 6.9)
    assert run_check(shot) == 0
    out = capsys.readouterr().out
    assert "lets the ambient pass darken up to" in out and "qc:render:aoRadius" in out
    stage = Usd.Stage.Open(shot)
    qc.RenderSettingsAPI(stage.GetPrimAtPath("/Render/Settings")).CreateAoRadiusAttr(1.0)
    stage.GetRootLayer().Save()
    assert run_check(shot) == 0
    assert "ambient pass" not in capsys.readouterr().out
    frac, _, _ = ambient_reach(Camera.default(64, 48), _sphere_points((0, 0, 4.0), 6.93), 1.0)
    assert frac < AMBIENT_REACH_NOTE
