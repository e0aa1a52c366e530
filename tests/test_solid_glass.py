"""Solid glass (beyond the book; qc:proxy:glass = "solid"): both interfaces of a closed proxy traced.

Against the analytic ball lens (paraxial focal length f = nR / (2(n − 1)) from the centre, and the
inverted image of a point behind the ball), against rays traced by hand with Snell's law in
numpy (written out here, independent of qcusd.algebra.optics), total internal reflection in a
glass cube, the Fresnel equations at both interfaces, the reader's fallback and validation, and
the path-traced truth shot ``shots/solid_glass``: the solid model beats the shell model there."""

from __future__ import annotations

import dataclasses
import math
import os
import shutil

import numpy as np
import pytest
from shotkit import REPO

from qcusd.algebra.optics import PATH_LEFT, PATH_TRAPPED, solid_path
from qcusd.backend import mitsuba
from qcusd.values import Camera, ProxySpec, Receives, RenderSettings

mi = mitsuba()

from qcusd.proxy import build_gbuffer, glass_model, glass_solids, is_closed_mesh, solid_intersector  # noqa: E402
from qcusd.renderer import FrameRenderer  # noqa: E402
from qcusd.renderer.solid_glass import SolidGlass  # noqa: E402
from qcusd.renderer.synthetic import uv_sphere  # noqa: E402

N_GLASS = 1.5
#: shots/solid_glass, changed-region PSNR (measured: solid 26.6 dB, shell 18.1, paste 17.5)
SOLID_OVER_SHELL_DB = 6.0
SOLID_OVER_PASTE_DB = 6.0


# ------------------------------------------------------------------ by hand, in numpy


def snell(d, n, eta):
    """Refracted unit direction for unit d meeting unit n (n against d), η = n1/n2 ratio inverse:
    eta = n2/n1. None under total internal reflection."""
    cos_i = -float(np.dot(n, d))
    sin_t2 = (1.0 - cos_i ** 2) / eta ** 2
    if sin_t2 > 1.0:
        return None
    cos_t = math.sqrt(1.0 - sin_t2)
    return d / eta + (cos_i / eta - cos_t) * n


def fresnel_unpolarised(theta_i, n1, n2):
    """The Fresnel equations: reflectance of natural light, (R_s + R_p)/2."""
    s = n1 / n2 * math.sin(theta_i)
    if s >= 1.0:
        return 1.0
    theta_t = math.asin(s)
    ci, ct = math.cos(theta_i), math.cos(theta_t)
    rs = (n1 * ci - n2 * ct) / (n1 * ci + n2 * ct)
    rp = (n2 * ci - n1 * ct) / (n2 * ci + n1 * ct)
    return 0.5 * (rs * rs + rp * rp)


def sphere_hit(o, d, c, r, far=False):
    oc = o - c
    b = float(np.dot(oc, d))
    disc = b * b - (float(np.dot(oc, oc)) - r * r)
    if disc < 0:
        return None
    t = -b + math.sqrt(disc) if far else -b - math.sqrt(disc)
    return o + t * d


def through_ball_by_hand(o, d, c, r, n):
    """(exit point, exit direction) of a ray through a glass ball, Snell in and out."""
    p = sphere_hit(o, d, c, r)
    nrm = (p - c) / r
    d1 = snell(d, nrm, n)
    q = sphere_hit(p, d1, c, r, far=True)
    nrm2 = -(q - c) / r  # against the ray, inside
    d2 = snell(d1, nrm2, 1.0 / n)
    return q, d2


def ball(radius=1.0, center=(0.0, 0.0, 0.0), ior=N_GLASS):
    m = np.eye(4)
    m[:3, 3] = center
    return ProxySpec("/Ball", "sphere", receives=Receives.REFRACTION, to_world=m, params={"radius": radius}, ior=ior)


def entry(spec, o, d):
    t, n = solid_intersector(spec)(o, d)
    return o + t[:, None] * d, n


# ------------------------------------------------------------------ the analytic ball lens


def test_ball_lens_focuses_paraxial_rays_at_nR_over_2_n_minus_1():
    for n, r in ((1.5, 1.0), (1.33, 2.5), (1.9, 0.4)):
        spec = ball(r, ior=n)
        h = np.array([1e-3, 2e-3, 4e-3]) * r
        o = np.stack([h, np.zeros(3), np.full(3, 10.0 * r)], -1)
        d = np.tile([0.0, 0.0, -1.0], (3, 1))
        p, nrm = entry(spec, o, d)
        xo, xd, w, status = solid_path(p, d, nrm, n, solid_intersector(spec))
        assert np.all(status == PATH_LEFT)
        t_axis = -xo[:, 0] / xd[:, 0]  # where each exit ray crosses the axis x = 0
        z_focus = xo[:, 2] + t_axis * xd[:, 2]
        f = n * r / (2.0 * (n - 1.0))
        assert np.allclose(-z_focus, f, rtol=1e-4)


def test_exit_rays_match_snell_by_hand_and_the_renderer_matches_them():
    rng = np.random.default_rng(3)
    c, r = np.array([0.3, -0.2, -4.0]), 1.2
    spec = ball(r, c)
    renderer = SolidGlass(glass_solids([spec]))
    o = np.tile([0.0, 0.0, 5.0], (40, 1))
    aim = c + rng.uniform(-0.95, 0.95, (40, 3)) * r / math.sqrt(3)
    d = aim - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    by_hand = [through_ball_by_hand(o[i], d[i], c, r, N_GLASS) for i in range(len(o))]
    q_hand = np.array([b[0] for b in by_hand])
    d_hand = np.array([b[1] for b in by_hand])
    # the numpy path (exact intersection) and the renderer (Mitsuba, float32)
    p, nrm = entry(spec, o, d)
    xo, xd, _, status = solid_path(p, d, nrm, N_GLASS, solid_intersector(spec))
    assert np.all(status == PATH_LEFT)
    assert np.abs(xd - d_hand).max() < 1e-9 and np.abs(xo - q_hand).max() < 1e-9
    entered, ro, rd, rw = renderer.trace(np.zeros(len(o), np.int64), o, d)
    assert entered.all() and np.all(rw > 0)
    assert np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", rd, d_hand), -1, 1))).max() < 0.01
    assert np.abs(ro - q_hand).max() < 1e-4 * r
    # a ray that misses the ball passes by untouched
    miss_o, miss_d = np.array([[5.0, 5.0, 5.0]]), np.array([[0.0, 0.0, -1.0]])
    entered, ro, rd, rw = renderer.trace(np.zeros(1, np.int64), miss_o, miss_d)
    assert not entered[0] and rw[0] == 1.0 and np.array_equal(rd, miss_d)


@pytest.mark.parametrize("kind,params", [("cylinder", {"radius": 0.8, "height": 2.0, "axis": "Y"}),
                                         ("cube", {"size": 1.6}),
                                         ("sphere", {"radius": 0.9})])
def test_renderer_follows_the_exact_surface_of_each_closed_gprim(kind, params):
    rng = np.random.default_rng(7)
    m = np.eye(4)
    m[:3, :3] = np.diag([1.0, 1.3, 0.8]) if kind == "sphere" else np.eye(3)  # an ellipsoid: tessellated
    m[:3, 3] = (0.1, 0.2, -3.0)
    spec = ProxySpec("/G", kind, receives=Receives.REFRACTION, to_world=m, params=params, ior=N_GLASS)
    o = np.tile([0.0, 0.0, 4.0], (60, 1))
    aim = m[:3, 3] + rng.uniform(-0.45, 0.45, (60, 3))
    d = aim - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    p, nrm = entry(spec, o, d)
    xo, xd, xw, status = solid_path(p, d, nrm, N_GLASS, solid_intersector(spec))
    entered, ro, rd, rw = SolidGlass(glass_solids([spec])).trace(np.zeros(60, np.int64), o, d)
    ok = (status == PATH_LEFT) & entered
    assert ok.sum() >= 50
    ang = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", rd[ok], xd[ok]), -1, 1)))
    assert np.median(ang) < 0.02 and ang.max() < 0.5
    assert np.abs(rw[ok] - xw[ok]).max() < 2e-3


def test_image_of_a_point_behind_a_glass_ball_is_inverted_where_snell_puts_it():
    """An orthographic camera (parallel rays, 1 unit = 1 px) looks through a glass ball (R = 20 px)
    at a small CG sphere 60 px behind its centre, 2 px off the axis: the renderer's refracted
    image lies where rays traced by hand land on it, inverted, near the paraxial ball-lens
    prediction −y·f/(z₀ − f)."""
    w = h = 96
    cam = Camera.default(w, h)
    r, y, z0, r_obj = 20.0, 2.0, 60.0, 1.0
    f = N_GLASS * r / (2 * (N_GLASS - 1))
    gb = build_gbuffer(cam, [ball(r)])
    assert len(gb.solids) == 1 and gb.solids[0].sphere_radius == pytest.approx(r)
    centre = np.array([0.0, y, -z0])
    fr = FrameRenderer(cam, gb, None, [], RenderSettings(ao_samples=0, shadow_samples=0, spp=64))
    alpha = fr.render([uv_sphere(centre, r_obj, segments=48, rings=24)], [(-1.0, 1.0)]).refr_hits.alpha
    yy, xx = np.mgrid[0:h, 0:w] + 0.5
    cy = (alpha * yy).sum() / alpha.sum()
    cx = (alpha * xx).sum() / alpha.sum()
    # by hand: camera rays through a fine grid of the plate, through the ball, onto the object
    sub = 8
    gy, gx = np.mgrid[0:h * sub, 0:w * sub]
    px, py = (gx.ravel() + 0.5) / sub, (gy.ravel() + 0.5) / sub
    near = (np.abs(px - w / 2) < r) & (np.abs(py - h / 2) < r)
    o, d = cam.pixel_rays(px[near], py[near])
    hit = np.zeros(len(o), bool)
    for i in range(len(o)):
        if sphere_hit(o[i], d[i], np.zeros(3), r) is None:
            continue
        q, d2 = through_ball_by_hand(o[i], d[i], np.zeros(3), r, N_GLASS)
        hit[i] = sphere_hit(q, d2, centre, r_obj) is not None
    want_y = py[near][hit].mean()
    want_x = px[near][hit].mean()
    # plate y grows downward: the object is above the axis (world +y), its image below the centre
    assert want_y > h / 2 and cy > h / 2
    assert cy == pytest.approx(want_y, abs=0.15) and cx == pytest.approx(want_x, abs=0.15)
    assert (cy - h / 2) == pytest.approx(y * f / (z0 - f), rel=0.1)  # paraxial magnification −f/(z₀ − f)


# ------------------------------------------------------------------ TIR and Fresnel


def test_total_internal_reflection_in_a_glass_cube():
    """A ray enters the top of a glass cube at 45°, meets its side at 61.9° (> the critical 41.8°:
    totally reflected, all of its light kept), and leaves through the bottom at 45°."""
    cube = ProxySpec("/Cube", "cube", receives=Receives.REFRACTION, params={"size": 2.0}, ior=N_GLASS)
    s45 = math.sqrt(0.5)
    o = np.array([[0.6 - 2.0, 3.0, 0.0]])  # reaches the top face y = 1 at x = 0.6
    d = np.array([[s45, -s45, 0.0]])
    p, nrm = entry(cube, o, d)
    assert np.allclose(p, [[0.6, 1.0, 0.0]])
    xo, xd, w, status = solid_path(p, d, nrm, N_GLASS, solid_intersector(cube))
    theta_t = math.asin(s45 / N_GLASS)
    x_side_y = 1.0 - 0.4 / math.tan(theta_t)
    x_exit = 1.0 - (x_side_y + 1.0) * math.tan(theta_t)
    assert status[0] == PATH_LEFT
    assert np.allclose(xo, [[x_exit, -1.0, 0.0]], atol=1e-9)
    assert np.allclose(xd, [[-s45, -s45, 0.0]], atol=1e-9)
    t_in = 1.0 - fresnel_unpolarised(math.pi / 4, 1.0, N_GLASS)
    t_out = 1.0 - fresnel_unpolarised(theta_t, N_GLASS, 1.0)
    assert w[0] == pytest.approx(t_in * t_out, rel=1e-9)
    # the renderer's cube (a closed mesh) follows the same path
    entered, ro, rd, rw = SolidGlass(glass_solids([cube])).trace(np.zeros(1, np.int64), o, d)
    assert entered[0] and np.allclose(rd, xd, atol=1e-5) and np.allclose(ro, xo, atol=1e-4)
    assert rw[0] == pytest.approx(w[0], rel=1e-5)
    # not allowed to bounce: trapped inside, no light
    _, _, w0, status0 = solid_path(p, d, nrm, N_GLASS, solid_intersector(cube), max_bounces=0)
    assert status0[0] == PATH_TRAPPED and w0[0] == 0.0


def test_fresnel_weight_at_both_interfaces_of_a_ball():
    spec = ball(1.0)
    h = np.linspace(0.0, 0.98, 12)
    o = np.stack([h, np.zeros_like(h), np.full_like(h, 5.0)], -1)
    d = np.tile([0.0, 0.0, -1.0], (len(h), 1))
    p, nrm = entry(spec, o, d)
    _, _, w, status = solid_path(p, d, nrm, N_GLASS, solid_intersector(spec))
    assert np.all(status == PATH_LEFT)
    for hi, wi in zip(h, w):
        theta_i = math.asin(hi)
        theta_t = math.asin(hi / N_GLASS)  # inside, the exit meets the surface at θt again
        want = (1 - fresnel_unpolarised(theta_i, 1.0, N_GLASS)) * (1 - fresnel_unpolarised(theta_t, N_GLASS, 1.0))
        assert wi == pytest.approx(want, rel=1e-9)
    assert w[0] == pytest.approx((1 - 0.04) ** 2, rel=1e-9)  # head on: ((n − 1)/(n + 1))² = 4 % each


# ------------------------------------------------------------------ the attribute


def test_glass_model_fallback_and_closed_meshes():
    cube_faces = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                           [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]])
    pts = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    assert is_closed_mesh(cube_faces) and not is_closed_mesh(cube_faces[:-1])
    closed = ProxySpec("/M", "mesh", mesh_points=pts, mesh_faces=cube_faces)
    open_ = ProxySpec("/M", "mesh", mesh_points=pts, mesh_faces=cube_faces[:-2])
    assert [glass_model(ProxySpec("/S", k)) for k in ("sphere", "cube", "cylinder", "cone")] == ["solid"] * 4
    assert glass_model(closed) == "solid" and glass_model(open_) == "shell"
    assert [glass_model(ProxySpec("/P", k)) for k in ("plane", "depth", "normal")] == ["shell"] * 3
    assert glass_model(ProxySpec("/S", "sphere", glass="shell")) == "shell"
    # only refraction receivers become solids; a shell sphere stays the book's model
    assert glass_solids([ProxySpec("/S", "sphere")]) == []
    assert glass_solids([dataclasses.replace(ball(), glass="shell")]) == []
    from qcusd.exceptions import ShotError

    with pytest.raises(ShotError, match="needs a closed proxy"):
        glass_solids([dataclasses.replace(open_, receives=Receives.REFRACTION, glass="solid")])


def _copy_shot(tmp_path, name):
    dst = tmp_path / name
    shutil.copytree(os.path.join(REPO, "shots", name), dst)
    return str(dst / "shot.usda")


def test_reader_reads_validates_and_falls_back(tmp_path):
    from pxr import Usd

    from qcusd.shot import read_shot

    path = _copy_shot(tmp_path, "glass")
    shot = read_shot(path)
    globe = next(p for p in shot.proxies if p.path.endswith("Globe"))
    ground = next(p for p in shot.proxies if p.path.endswith("Ground"))
    assert globe.glass == "shell" and ground.glass == "shell" and not shot.problems
    stage = Usd.Stage.Open(path)
    stage.GetPrimAtPath("/World/Proxies/Globe").GetAttribute("qc:proxy:glass").Clear()
    stage.GetPrimAtPath("/World/Proxies/Ground").GetAttribute("qc:proxy:glass").Set("solid")
    stage.GetRootLayer().Save()
    shot = read_shot(path)
    assert next(p for p in shot.proxies if p.path.endswith("Globe")).glass == "solid"  # a closed Sphere
    items = [str(p) for p in shot.problems.items]
    assert any(i.startswith("</World/Proxies/Ground>.qc:proxy:glass: 'solid' on a plane proxy") for i in items), items
    stage.GetPrimAtPath("/World/Proxies/Ground").GetAttribute("qc:proxy:glass").Set("glassy")
    stage.GetRootLayer().Save()
    items = [str(p) for p in read_shot(path).problems.items]
    assert any(i.startswith("</World/Proxies/Ground>.qc:proxy:glass") and "glassy" in i for i in items), items


# ------------------------------------------------------------------ the truth shot


def test_solid_glass_shot_solid_beats_shell_and_paste():
    from qcusd.evaluate import evaluate
    from qcusd.imageio import read_image
    from qcusd.pipeline import ShotContext
    from qcusd.shot import read_shot

    folder = os.path.join(REPO, "shots", "solid_glass")
    shot = read_shot(os.path.join(folder, "shot.usda"))
    assert not shot.problems
    truth = read_image(os.path.join(folder, "truth.png"), channels=3)
    plate = read_image(os.path.join(folder, "plate.png"), channels=3)
    mask = read_image(os.path.join(folder, "truth_object_mask.png"))[..., 0] > 0.5
    psnr = {}
    for model in ("solid", "shell"):
        s = dataclasses.replace(shot, proxies=[dataclasses.replace(p, glass=model) if p.path.endswith("Ball") else p
                                               for p in shot.proxies])
        res = ShotContext(s).render(1.0)
        comp = np.round(np.clip(res.comp[..., :3], 0, 1) * 255) / 255  # as the 8-bit preview
        r = evaluate(comp, truth, plate, mask)
        psnr[model], psnr["paste"] = r.row("composite").psnr_changed, r.row("paste").psnr_changed
    assert psnr["solid"] >= psnr["shell"] + SOLID_OVER_SHELL_DB, psnr
    assert psnr["solid"] >= psnr["paste"] + SOLID_OVER_PASTE_DB, psnr
