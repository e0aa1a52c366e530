"""The drop-off of a point light on a plane (Akleman Ch. 12.1) in the object's own illumination:
T/T_max = 1/(1 + (r/d)²)^{3/2}, d the light's height above the plane, r the distance from its foot."""

from __future__ import annotations

import numpy as np
import pytest

from qcusd.backend import mitsuba
from qcusd.values import Camera, CGMesh, LightSpec, Receives, RenderSettings

mi = mitsuba()

from qcusd.renderer import FrameRenderer  # noqa: E402
from qcusd.renderer.lights import LightModel, dropoff_factor, shot_lights  # noqa: E402
from qcusd.renderer.synthetic import plane_gbuffer  # noqa: E402

LAMP = np.array([7.0, -5.0, 30.0])


def book(d, r):
    return 1.0 / (1.0 + (r / d) ** 2) ** 1.5


def lamp(dropoff=True, **kw):
    return LightSpec("/lamp", "sphere", index=0, position=LAMP, treat_as_point=True, dropoff=dropoff, **kw)


def test_factor_formulas():
    d, r = 4.0, np.array([0.0, 1.0, 3.0, 4.0, 100.0])
    assert np.allclose(dropoff_factor(d, r), book(d, r))
    assert np.allclose(dropoff_factor(d, r), (d / np.hypot(d, r)) ** 3)  # (d/D)³
    # the book's LDR form x³/(0.5x + 0.5)³, x = d/r, normalised by its maximum 8 (r → 0)
    x = d / r[1:]
    assert np.allclose(dropoff_factor(d, r[1:], "ldr"), x ** 3 / (0.5 * x + 0.5) ** 3 / 8.0)
    assert dropoff_factor(d, 0.0, "ldr") == 1.0
    assert dropoff_factor(-1.0, 1.0) == 0.0  # light below the plane
    with pytest.raises(ValueError):
        dropoff_factor(d, r, "cubic")


@pytest.mark.parametrize("offset", [None, 0.0])
def test_light_model_on_the_plane_matches_the_book(offset):
    model = LightModel(lamp(), ground_normal=(0, 0, 1), ground_offset=offset)
    rng = np.random.default_rng(2)
    p = np.column_stack([rng.uniform(-60, 60, 200), rng.uniform(-60, 60, 200), np.zeros(200)])
    r = np.hypot(p[:, 0] - LAMP[0], p[:, 1] - LAMP[1])
    expect = book(LAMP[2], r)
    assert np.allclose(model.dropoff_factor_np(p), expect, rtol=1e-12)
    pt = mi.Point3f(*[p[:, i].astype(np.float32) for i in range(3)])
    got = np.asarray(model.dropoff_factor(pt), dtype=np.float64)
    assert np.allclose(got, expect, rtol=2e-5)
    assert np.allclose(np.asarray(model.cone_factor(pt)), expect, rtol=2e-5)  # no cone: the drop-off alone
    assert np.asarray(model.dropoff_factor(mi.Point3f(float(LAMP[0]), float(LAMP[1]), 0.0)))[0] == 1.0


def test_ground_offset_fixes_d_for_points_off_the_plane():
    above = np.array([[LAMP[0] + 9.0, LAMP[1], 10.0]])
    through_p = LightModel(lamp(), ground_normal=(0, 0, 1))
    ground = LightModel(lamp(), ground_normal=(0, 0, 1), ground_offset=0.0)
    assert through_p.dropoff_factor_np(above)[0] == pytest.approx(book(20.0, 9.0))
    assert ground.dropoff_factor_np(above)[0] == pytest.approx(book(30.0, 9.0))
    ldr = LightModel(lamp(), ground_normal=(0, 0, 1), ground_offset=0.0, dropoff_form="ldr")
    assert ldr.dropoff_factor_np(above)[0] == pytest.approx((30.0 / 39.0) ** 3)


def test_off_by_default_and_only_for_sphere_lights():
    p = mi.Point3f(20.0, 20.0, 0.0)
    assert np.asarray(LightModel(lamp(dropoff=False)).cone_factor(p))[0] == 1.0
    sun = LightSpec("/sun", "distant", index=0, direction=np.array([0.0, 0.0, 1.0]), dropoff=True)
    assert np.asarray(LightModel(sun).cone_factor(p))[0] == 1.0
    lights = shot_lights([lamp(), LightSpec("/sky", "dome", ground_normal=np.array([0.0, 0.0, 1.0]))])
    assert np.allclose(lights.models[0].ground_normal, (0, 0, 1))


def test_spot_cone_times_dropoff():
    spec = lamp(axis=np.array([0.0, 0.0, -1.0]), cone_angle=40.0, cone_softness=0.0)
    model = LightModel(spec, ground_normal=(0, 0, 1))
    r_in, r_out = 30.0 * np.tan(np.radians(35)), 30.0 * np.tan(np.radians(45))
    p = mi.Point3f([float(LAMP[0] + r_in), float(LAMP[0] + r_out)], [float(LAMP[1])] * 2, [0.0, 0.0])
    f = np.asarray(model.cone_factor(p))
    assert f[0] == pytest.approx(book(30.0, r_in), rel=1e-5) and f[1] == 0.0


def flat_object(half=60.0):
    pts = np.array([[-half, -half, 0], [half, -half, 0], [half, half, 0], [-half, half, 0]], np.float32)
    return CGMesh("/quad", pts, np.array([[0, 1, 2], [0, 2, 3]], np.int32), None, material=0)


def test_objlight_of_a_plane_through_the_renderer():
    """The object's own illumination t = F(n·n_L) × drop-off: with and without the option, their
    ratio on a flat CG object is the book's factor at the shading point."""
    w = h = 96
    cam = Camera.default(w, h)
    gb = plane_gbuffer(cam, (0, 0, -500), (0, 0, 1), receives=Receives.NONE)
    out = {}
    for drop in (False, True):
        sky = LightSpec("/sky", "dome", ground_normal=np.array([0.0, 0.0, 1.0]))  # n_G: the plane's normal
        fr = FrameRenderer(cam, gb, None, [lamp(drop), sky], RenderSettings(shadow_samples=1, ao_samples=0, spp=64))
        out[drop] = fr.render([flat_object()], [(0.0, 1.0)]).objlight[0].astype(np.float64)
    # the pixel means of the analytic values (the renderer averages its object samples per pixel)
    sub = (np.arange(16) + 0.5) / 16
    px = np.arange(w)[None, :, None, None] + sub[None, None, None, :]
    py = np.arange(h)[:, None, None, None] + sub[None, None, :, None]
    px, py = np.broadcast_arrays(px, py)
    o, _ = cam.pixel_rays(px, py)
    r = np.hypot(o[..., 0] - LAMP[0], o[..., 1] - LAMP[1])
    d = LAMP[2]
    cos = d / np.hypot(d, r)  # F(cos θ) on (0, 1) = cos θ = d/D
    assert np.allclose(out[False], cos.mean(axis=(2, 3)), rtol=2e-3)
    assert np.allclose(out[True], (cos * book(d, r)).mean(axis=(2, 3)), rtol=2e-3)
    assert np.allclose(out[True], (cos ** 4).mean(axis=(2, 3)), rtol=2e-3)  # (d/D)·(d/D)³


def test_dropoff_relative_to_a_reference_point():
    ref = np.array([LAMP[0] + 30.0, LAMP[1], 0.0])
    model = LightModel(lamp(), ground_normal=(0, 0, 1), ground_offset=0.0, dropoff_reference=ref)
    p = np.array([[LAMP[0], LAMP[1], 0.0], ref, [LAMP[0] + 60.0, LAMP[1], 0.0]])
    expect = book(30.0, np.array([0.0, 30.0, 60.0])) / book(30.0, 30.0)
    assert np.allclose(model.dropoff_factor_np(p), expect)
    assert expect[0] > 1  # the foot point is brighter than the reference: not clipped
    pt = mi.Point3f(*[p[:, i].astype(np.float32) for i in range(3)])
    assert np.allclose(np.asarray(model.dropoff_factor(pt)), expect, rtol=2e-5)
    with pytest.raises(ValueError):
        LightModel(lamp(), ground_normal=(0, 0, 1), dropoff_reference=LAMP + [0, 0, 5.0])


def test_shot_lights_pass_the_dropoff_settings():
    ref = np.array([LAMP[0] + 30.0, LAMP[1], 0.0])
    sky = LightSpec("/sky", "dome", ground_normal=np.array([0.0, 0.0, 1.0]))
    lights = shot_lights([lamp(), sky], ground_offset=0.0, dropoff_form="ldr", dropoff_reference=ref)
    m = lights.models[0]
    assert m.ground_offset == 0.0 and m.dropoff_form == "ldr"
    assert m.dropoff_factor_np(ref[None])[0] == pytest.approx(1.0)


def test_a_lights_own_dropoff_form_and_reference_win():
    ref = np.array([LAMP[0] + 30.0, LAMP[1], 0.0])
    sky = LightSpec("/sky", "dome", ground_normal=np.array([0.0, 0.0, 1.0]))
    own = lamp(dropoff_form="ldr", dropoff_reference=ref)
    m = shot_lights([own, sky]).models[0]
    assert m.dropoff_form == "ldr" and m.dropoff_factor_np(ref[None])[0] == pytest.approx(1.0)
    foot = np.array([[LAMP[0], LAMP[1], 0.0]])
    assert m.dropoff_factor_np(foot)[0] == pytest.approx(1.0 / (30.0 / 60.0) ** 3)  # (d/(d+r))³ at ref: 1/8


def test_dropoff_attributes_from_the_shot(tmp_path):
    """qc:light:dropoffReference / dropoffForm on a SphereLight reach the renderer; a bad form or
    a non-finite point is a one-line problem naming the attribute."""
    from pxr import Gf, UsdGeom, UsdLux
    from shotkit import edit, make_shot

    from qcusd import schema as qc
    from qcusd.shot import read_shot

    shot = make_shot(str(tmp_path))
    stage = edit(shot)
    lamp_prim = UsdLux.SphereLight.Define(stage, "/Shot/Lights/Lamp")
    UsdGeom.XformCommonAPI(lamp_prim.GetPrim()).SetTranslate(Gf.Vec3d(*LAMP))
    api = qc.LightAPI.Apply(lamp_prim.GetPrim())
    api.CreateIndexAttr(1)
    api.CreateDropoffAttr(True)
    api.CreateDropoffFormAttr("ldr")
    api.CreateDropoffReferenceAttr(Gf.Vec3f(37.0, -5.0, 0.0))
    stage.GetRootLayer().Save()
    s = read_shot(shot)
    assert s.problems.items == []
    spec = next(l for l in s.lights if l.path == "/Shot/Lights/Lamp")
    assert spec.dropoff and spec.dropoff_form == "ldr" and np.allclose(spec.dropoff_reference, [37, -5, 0])
    m = shot_lights(s.lights).models[1]
    assert m.dropoff_factor_np(np.array([[37.0, -5.0, 0.0]]))[0] == pytest.approx(1.0)

    api.GetDropoffFormAttr().Set("cubic")
    api.GetDropoffReferenceAttr().Set(Gf.Vec3f(float("nan"), 0, 0))
    stage.GetRootLayer().Save()
    items = [str(p) for p in read_shot(shot).problems.items]
    assert any(i.startswith("</Shot/Lights/Lamp>.qc:light:dropoffForm: 'cubic' (expected one of exact, ldr)")
               for i in items), items
    assert any(i.startswith("</Shot/Lights/Lamp>.qc:light:dropoffReference:") and "finite" in i for i in items)
