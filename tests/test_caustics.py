"""Ch. 17: the CG object's shadow removes existing caustics (qcusd.composite.caustics and the
pipeline hook)."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from pxr import Sdf, UsdLux
from shotkit import edit, make_shot

import qcusd  # noqa: F401
from qcusd import schema as qc
from qcusd.composite.caustics import apply_caustics, caustic_visibility
from qcusd.composite.errors import CompositeInputError
from qcusd.imageio import write_png
from qcusd.shot import read_shot

floats = st.floats(-0.5, 1.5, allow_nan=False, width=32)


@settings(max_examples=50, deadline=None)
@given(p=arrays(np.float32, (5, 7, 3), elements=floats), c=arrays(np.float32, (5, 7, 3), elements=floats))
def test_visibility_one_is_the_plate_bit_for_bit_and_zero_the_caustic_free_plate(p, c):
    ones = np.ones((5, 7), np.float32)
    assert np.array_equal(apply_caustics(p, c, ones), p)
    assert np.array_equal(apply_caustics(p, c, np.zeros_like(ones)), c)


def test_blend_in_between():
    p = np.full((2, 2, 3), 0.9, np.float32)
    c = np.full((2, 2, 3), 0.3, np.float32)
    s = np.array([[0.0, 0.25], [0.5, 1.0]], np.float32)
    out = apply_caustics(p, c, s)
    assert np.allclose(out[..., 0], 0.9 * s + (1 - s) * 0.3)
    with pytest.raises(CompositeInputError):
        apply_caustics(p, c[:1], s)


def test_caustic_image_scaled_to_max_one():
    img = np.array([[0.0, 2.0], [8.0, np.nan]], np.float32)
    v = caustic_visibility(img)
    assert v.max() == 1.0 and v[0, 1] == 0.25 and v[1, 1] == 0.0
    assert np.array_equal(caustic_visibility(np.zeros((2, 2))), np.zeros((2, 2)))


def _caustic_shot(folder, free_value=None, light="/Shot/Lights/Sun"):
    shot = make_shot(folder)
    stage = edit(shot)
    plate = qc.Plate.Get(stage, "/Shot/Plate")
    if free_value is None:
        plate.CreateCausticFreeFileAttr(Sdf.AssetPath("./plate.png"))
    else:
        write_png(os.path.join(folder, "free.png"), np.full((48, 64, 3), free_value))
        plate.CreateCausticFreeFileAttr(Sdf.AssetPath("./free.png"))
    if light:
        plate.CreateCausticLightRel().SetTargets([light])
    _low_sun(stage)
    stage.GetRootLayer().Save()
    return shot


def _low_sun(stage):
    """A lower sun than shotkit's, so that the cube's shadow reaches past the cube."""
    from pxr import UsdGeom

    from qcusd.lights.authoring import set_light_direction

    set_light_direction(stage.GetPrimAtPath("/Shot/Lights/Sun"), np.array([0.6, 0.3, 0.74]))
    ground = UsdGeom.Plane(stage.GetPrimAtPath("/Shot/Proxies/Ground"))
    ground.CreateWidthAttr(200.0)
    ground.CreateLengthAttr(200.0)


def test_reader_resolves_the_caustic_light(tmp_path):
    s = read_shot(_caustic_shot(str(tmp_path)))
    assert not s.problems and s.plate.caustic_light_index == 0 and s.plate.caustic_free_path


def test_reader_rejects_a_caustic_light_without_index(tmp_path):
    shot = _caustic_shot(str(tmp_path), light="/Shot/Lights/Lamp")
    stage = edit(shot)
    qc.LightAPI.Apply(UsdLux.SphereLight.Define(stage, "/Shot/Lights/Lamp").GetPrim())
    stage.GetRootLayer().Save()
    s = read_shot(shot)
    assert any("qc:causticLight" in str(p) and "index" in str(p) for p in s.problems)


def test_pipeline_hook(tmp_path):
    from qcusd.pipeline import ShotContext

    base_path = make_shot(str(tmp_path / "a"))
    stage = edit(base_path)
    _low_sun(stage)
    stage.GetRootLayer().Save()
    base = read_shot(base_path)
    same = read_shot(_caustic_shot(str(tmp_path / "b")))  # caustic-free = the plate itself
    free = read_shot(_caustic_shot(str(tmp_path / "c"), free_value=0.1))
    r0 = ShotContext(base, spp=1).render(base.frames[0])
    r1 = ShotContext(same, spp=1).render(same.frames[0])
    r2 = ShotContext(free, spp=1).render(free.frames[0])
    # I_causticFree = I_plate: nothing changes (to float rounding of p·s + (1 − s)·p)
    assert np.allclose(r0.comp, r1.comp, atol=1e-6, rtol=0)
    vis = r2.aovs.shadow[0]
    untouched = (vis == 1.0) & (r2.aovs.ao == 1.0) & (r2.obj[..., 3] == 0)
    assert untouched.any() and np.array_equal(r2.comp[untouched], r0.comp[untouched])
    shadowed = (vis < 1.0) & (r2.obj[..., 3] == 0)
    assert shadowed.any()
    # inside the new shadow the caustic-free plate (darker here) shows through
    assert np.all(r2.comp[shadowed][:, :3] <= r0.comp[shadowed][:, :3] + 1e-6)


def test_a_caustic_free_plate_of_another_size_is_a_check_problem(tmp_path):
    from qcusd.shot import read_shot

    shot = _caustic_shot(str(tmp_path), free_value=0.5)
    write_png(os.path.join(str(tmp_path), "free.png"), np.full((24, 32, 3), 0.5))
    problems = read_shot(shot).problems.items
    assert any(str(p).startswith("</Shot/Plate>.qc:causticFreeFile: free.png is 32x24 (expected the plate's 64x48)")
               for p in problems), problems
