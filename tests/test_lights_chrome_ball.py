"""Ch. 11.3 (Fig. 11.6b): a light direction from a chrome ball's brightest highlight.

Reference for the multi_illumination flash directions: the dataset's own SDK,
github lmurmann/multi_illumination, ``multilum.py`` (``FRONTAL_DIRECTIONS = [2, 3, 19, 20, 21,
22, 24]``, "Directions where the flash is directly visible"; the others "only visible
indirectly"). The SDK, its README and its test data publish no per-index direction vectors
(the flash is aimed by a servo and bounced off the room), so there is no numeric "known"
direction to compare within 10°; the multilum test below checks what the reference does state
(frontal vs indirect), and the 10° accuracy is tested on synthetic chrome balls whose light
is known exactly.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shotkit import SHARED_DATA

from qcusd.exceptions import QcusdError
from qcusd.imageio import read_image
from qcusd.lights import (
    Pinhole,
    angle_between,
    ball_cone,
    light_from_chrome_ball,
    perspective_ball_normal,
    reflect_view,
)
from qcusd.lights.chrome_ball import _outline

MULTILUM = os.path.join(SHARED_DATA, "plates", "multilum", "probes")


def _synthetic_ball(light, size=64, sharpness=400.0):
    """An orthographic mirror ball (filling the crop) under one small light and a dim room."""
    light = np.asarray(light, float) / np.linalg.norm(light)
    ys, xs = np.mgrid[0:size, 0:size]
    u = (xs + 0.5 - size / 2) / (size / 2)
    v = -(ys + 0.5 - size / 2) / (size / 2)
    inside = u * u + v * v < 1
    n = np.stack([u, v, np.sqrt(np.clip(1 - u * u - v * v, 0, 1))], -1)
    r = 2 * n[..., 2:3] * n - np.array([0, 0, 1.0])  # reflected view, E = (0, 0, 1)
    room = 0.25 + 0.1 * r[..., 1]
    spot = np.exp(-sharpness * (1 - np.clip(r @ light, -1, 1)))
    img = np.where(inside, np.clip(room + spot, 0, 1), 0.0)
    return np.repeat(img[..., None], 3, -1)


@pytest.mark.parametrize("light", [(0, 0, 1), (0.5, 0.5, 0.7), (-0.6, 0.3, 0.5), (0.1, 0.9, 0.2),
                                   (0.8, -0.2, 0.4), (-0.3, -0.4, 0.85), (0.7, 0.6, -0.2)])
def test_synthetic_chrome_ball_within_a_few_degrees(light):
    fit = light_from_chrome_ball(_synthetic_ball(light), (32, 32, 32))
    assert angle_between(fit.direction, light) < 5.0  # well inside the 10° of the issue


# --- a perspective plate: a mirror ball path-traced by Mitsuba off the optical axis ------------

PW, PH, FOV = 320, 240, 60.0
FX = (PW / 2) / np.tan(np.radians(FOV / 2))
BALL_R = 0.45


def _outline_points(centre, n=720):
    """The sphere's true outline in the image: its tangent cone's rays projected, and the cone's
    axis and half-angle."""
    c = np.asarray(centre, float)
    d = np.linalg.norm(c)
    axis = c / d
    a = np.cross(axis, [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(axis, a)
    half = np.arcsin(BALL_R / d)
    ph = np.linspace(0, 2 * np.pi, n)
    rays = np.cos(half) * axis + np.sin(half) * (np.cos(ph)[:, None] * a + np.sin(ph)[:, None] * b)
    return PW / 2 + FX * rays[:, 0] / -rays[:, 2], PH / 2 - FX * rays[:, 1] / -rays[:, 2], axis, half


def _path_traced_ball(centre, light):
    """Mitsuba ``path`` render of a perfect mirror sphere (camera at the origin looking down −Z)
    under a small distant sphere light (1.7° across) in direction ``light`` and a dim sky; and the
    circle a user would mark: the outline ellipse's bounding-box centre and mean half-extent,
    from the sphere's tangent cone."""
    from qcusd.backend import mitsuba

    mi = mitsuba()
    c = np.asarray(centre, float)
    lt = np.asarray(light, float) / np.linalg.norm(light)
    scene = mi.load_dict({
        "type": "scene", "integrator": {"type": "path", "max_depth": 3},
        "sensor": {"type": "perspective", "fov": FOV, "fov_axis": "x",
                   "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 0], target=[0, 0, -1], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": PW, "height": PH, "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": 16}},
        "ball": {"type": "sphere", "center": c.tolist(), "radius": BALL_R,
                 "bsdf": {"type": "conductor", "material": "none"}},
        "sun": {"type": "sphere", "center": (c + 100 * lt).tolist(), "radius": 1.5,
                "emitter": {"type": "area", "radiance": {"type": "rgb", "value": [50.0, 50.0, 50.0]}}},
        "sky": {"type": "constant", "radiance": {"type": "rgb", "value": [0.2, 0.2, 0.2]}}})
    img = np.array(mi.render(scene, seed=1))
    sx, sy, _, _ = _outline_points(c)
    circle = ((sx.min() + sx.max()) / 2, (sy.min() + sy.max()) / 2, (np.ptp(sx) + np.ptp(sy)) / 4)
    return img, circle, lt


def _outline_circle(centre):
    """The circle a user fits to the ball's outline: a least-squares (Kåsa) circle through the
    centres of the boundary pixels of the ball's coverage in a Mitsuba render (``aov`` depth)."""
    from qcusd.backend import mitsuba

    mi = mitsuba()
    scene = mi.load_dict({
        "type": "scene", "integrator": {"type": "aov", "aovs": "dd:depth"},
        "sensor": {"type": "perspective", "fov": FOV, "fov_axis": "x",
                   "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 0], target=[0, 0, -1], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": PW, "height": PH, "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": 4}},
        "ball": {"type": "sphere", "center": list(centre), "radius": BALL_R}})
    cov = np.array(mi.render(scene))[..., 0] > 0
    inner = cov.copy()
    inner[1:-1, 1:-1] = cov[1:-1, 1:-1] & cov[:-2, 1:-1] & cov[2:, 1:-1] & cov[1:-1, :-2] & cov[1:-1, 2:]
    ys, xs = np.nonzero(cov & ~inner)
    x, y = xs + 0.5, ys + 0.5
    a = np.stack([x, y, np.ones_like(x)], 1)
    (d, e, f), *_ = np.linalg.lstsq(a, x * x + y * y, rcond=None)
    cx, cy = d / 2, e / 2
    return cx, cy, np.sqrt(f + cx * cx + cy * cy) + 0.5  # boundary pixel centres sit ~½ px inside


@pytest.mark.parametrize("centre", [(1.1, -0.75, -3.0), (-1.0, 0.5, -2.8), (0.0, 0.0, -3.0)])
@pytest.mark.parametrize("light", [(-0.3, 0.7, 0.65), (0.5, 0.5, 0.7), (-0.7, -0.1, 0.4)])
def test_perspective_ball_against_a_path_traced_plate(centre, light):
    img, (cx, cy, r), truth = _path_traced_ball(centre, light)
    x0, y0 = int(cx - r - 2), int(cy - r - 2)
    crop = img[y0:int(cy + r + 3), x0:int(cx + r + 3)]
    circle = (cx - x0, cy - y0, r)
    fit = light_from_chrome_ball(crop, circle, camera=Pinhole(FX, FX, PW / 2, PH / 2), origin=(x0, y0))
    ortho = light_from_chrome_ball(crop, circle)
    assert fit.projection == "perspective" and ortho.projection == "orthographic"
    err = angle_between(fit.direction, truth)
    assert err < 2.0, f"perspective view: {err:.2f}° off"
    # the head-on (orthographic) reading is what a ball this close and off-axis breaks
    assert err < angle_between(ortho.direction, truth)


@pytest.mark.parametrize("centre", [(1.1, -0.75, -3.0), (-1.0, 0.5, -2.8)])
def test_perspective_ball_with_a_circle_fitted_to_the_rendered_outline(centre):
    img, _, truth = _path_traced_ball(centre, (-0.3, 0.7, 0.65))
    cx, cy, r = _outline_circle(centre)
    fit = light_from_chrome_ball(img, (cx, cy, r), camera=Pinhole(FX, FX, PW / 2, PH / 2))
    assert angle_between(fit.direction, truth) < 2.0


@pytest.mark.parametrize("centre", [(1.1, -0.75, -3.0), (-1.0, 0.5, -2.8), (0.0, 0.0, -3.0), (2.0, 1.2, -3.5),
                                    (3.5, 0.5, -2.0), (2.5, 2.0, -1.5)])  # the last two: θ = 61°, 65°
def test_ball_cone_recovers_the_sphere_from_its_outline(centre):
    """The outline's circle (centre and mean semi-axis) → the sphere's true direction and
    angular radius."""
    sx, sy, axis, half = _outline_points(centre, 4000)
    # an axis-aligned bbox of a tilted ellipse is not its mean semi-axis: fit along/across instead
    e = np.array([sx.mean() - PW / 2, sy.mean() - PH / 2])
    e = e / np.linalg.norm(e) if np.linalg.norm(e) > 1e-9 else np.array([1.0, 0.0])
    along = (sx - PW / 2) * e[0] + (sy - PH / 2) * e[1]
    across = -(sx - PW / 2) * e[1] + (sy - PH / 2) * e[0]
    mid = (along.min() + along.max()) / 2
    circle = (PW / 2 + mid * e[0], PH / 2 + mid * e[1], (np.ptp(along) + np.ptp(across)) / 4)
    got, alpha = ball_cone(circle, Pinhole(FX, FX, PW / 2, PH / 2))
    assert angle_between(got, axis) < 0.01 and abs(np.degrees(alpha - half)) < 0.01


@given(st.floats(0.0, 10.0), st.floats(0.0, 2 * np.pi), st.floats(1e-3, 10.0))
@settings(max_examples=200, deadline=None)
def test_ball_cone_inverts_the_outline_anywhere_in_front_of_the_camera(rho, phi, rad):
    """Any outline (centre ρ from the principal point, mean semi-axis, focal 1) has its sphere:
    the cone found reproduces it, and lies wholly in front of the camera."""
    cam = Pinhole(100.0, 100.0, 0.0, 0.0)
    axis, alpha = ball_cone((100 * rho * np.cos(phi), 100 * rho * np.sin(phi), 100 * rad), cam)
    theta = np.arctan2(np.hypot(axis[0], axis[1]), -axis[2])  # (arccos loses θ near the axis)
    assert 0 < alpha and theta + alpha < np.pi / 2
    centre, mean_axis = _outline(theta, alpha)
    assert np.isclose(centre, rho, rtol=1e-7, atol=1e-9) and np.isclose(mean_axis, rad, rtol=1e-7)
    if rho > 1e-6:  # the axis leans toward the circle's side of the image (y down → camera −y)
        assert np.isclose(np.arctan2(-axis[1], axis[0]), np.arctan2(np.sin(phi), np.cos(phi)), atol=1e-6)


def test_perspective_ball_normal_on_axis_is_the_orthographic_limit():
    cam = Pinhole(1e6, 1e6, 50.0, 50.0)  # a very long lens: rays nearly parallel
    n, e = perspective_ball_normal((60.0, 45.0), (50.0, 50.0, 20.0), cam)
    assert np.allclose(e, [0, 0, 1], atol=1e-4)
    assert np.allclose(n, [0.5, 0.25, np.sqrt(1 - 0.25 - 0.0625)], atol=1e-3)
    # the silhouette: a ray past the outline takes the tangent point (n ⊥ E)
    n2, e2 = perspective_ball_normal((75.0, 50.0), (50.0, 50.0, 20.0), cam)
    assert abs(np.dot(n2, e2)) < 1e-3


def test_reflect_view_is_the_mirror_direction():
    assert np.allclose(reflect_view([0, 0, 1]), [0, 0, 1])
    n = np.array([1.0, 0, 1.0]) / np.sqrt(2)
    assert np.allclose(reflect_view(n), [1, 0, 0], atol=1e-12)


def test_bad_circle_and_black_crop():
    with pytest.raises(QcusdError, match="radius"):
        light_from_chrome_ball(np.ones((8, 8, 3)), (4, 4, 0))
    with pytest.raises(QcusdError, match="no highlight"):
        light_from_chrome_ball(np.zeros((8, 8, 3)), (4, 4, 4))


FRONTAL = [2, 3, 19, 20, 21, 22, 24]  # lmurmann/multi_illumination multilum.py FRONTAL_DIRECTIONS


@pytest.mark.skipif(not os.path.isdir(MULTILUM), reason="shared multilum data not present")
def test_multilum_chrome_probes_match_the_sdk_frontal_classification():
    """Flash directions the SDK calls frontal (the flash hits a surface in front of the camera,
    "directly visible") come out pointing into the scene's side of the ball (small n_L·E);
    the indirect ones light the scene from the camera's side (n_L·E ≥ 0.3)."""
    dirs = {}
    for name in sorted(os.listdir(MULTILUM)):
        if not name.endswith("_chrome32.jpg"):
            continue
        index = int(name.split("_")[1])
        img = read_image(os.path.join(MULTILUM, name), channels=3)
        dirs[index] = light_from_chrome_ball(img, (16, 16, 16)).direction
    assert len(dirs) >= 4
    for index, d in dirs.items():
        assert abs(np.linalg.norm(d) - 1) < 1e-9
        assert d[1] > 0.1, f"dir {index}: the flash bounces come from above the ball"
        if index in FRONTAL:
            assert d[2] < 0.25, f"dir {index} (frontal): n_L·E = {d[2]:.3f}"
        else:
            assert d[2] >= 0.3, f"dir {index} (indirect): n_L·E = {d[2]:.3f}"
