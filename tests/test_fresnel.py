"""f_e of Ch. 7.4 and the four compositor cases (Ch. 7.4) on constructed pixels.

f_e: the book prints (cos θT − η cos θi)/(η cos θT + η cos θi); qcusd reads the denominator as
cos θT + η cos θi (the p-polarised amplitude) and, since a mixing weight for the natural light
of a photograph is a reflectance, uses the unpolarised reflectance (R_s + R_p)/2. The tests
compute it independently from the sine/tangent forms R_s = sin²(θi − θt)/sin²(θi + θt),
R_p = tan²(θi − θt)/tan²(θi + θt) (Hecht, Optics, Eqs. 4.42–4.43) with Snell's law
sin θt = sin θi/η, and check its known points: ((η − 1)/(η + 1))² at normal incidence, R_s/2 at
Brewster's angle tan θB = η (where R_p = 0), 1 at grazing and under total internal reflection.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from qcusd.composite.reflection import (case_both, case_new_reflection, case_new_refraction, case_no_new,
                                        case_reflection_exact, case_refraction_exact, fresnel_mix)
from qcusd.proxy import fresnel_fe


def rp_textbook(theta_i, eta):
    theta_t = math.asin(math.sin(theta_i) / eta)
    return (math.tan(theta_i - theta_t) / math.tan(theta_i + theta_t)) ** 2


def rs_textbook(theta_i, eta):
    theta_t = math.asin(math.sin(theta_i) / eta)
    return (math.sin(theta_i - theta_t) / math.sin(theta_i + theta_t)) ** 2


def unpolarised_textbook(theta_i, eta):
    return 0.5 * (rs_textbook(theta_i, eta) + rp_textbook(theta_i, eta))


@pytest.mark.parametrize("eta", [1.1, 1.33, 1.5, 1.9, 2.4])
@pytest.mark.parametrize("deg", [5.0, 20.0, 35.0, 50.0, 65.0, 80.0, 89.0])
def test_fe_is_the_unpolarised_reflectance(eta, deg):
    th = math.radians(deg)
    assert fresnel_fe(math.cos(th), eta) == pytest.approx(unpolarised_textbook(th, eta), rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("eta", [1.2, 1.5, 2.0])
def test_fe_special_angles(eta):
    assert fresnel_fe(1.0, eta) == pytest.approx(((eta - 1) / (eta + 1)) ** 2, rel=1e-12)
    brewster = math.atan(eta)
    assert fresnel_fe(math.cos(brewster), eta) == pytest.approx(0.5 * rs_textbook(brewster, eta), rel=1e-9)
    assert rp_textbook(brewster, eta) == pytest.approx(0.0, abs=1e-15)
    assert fresnel_fe(0.0, eta) == pytest.approx(1.0)
    # leaving the denser medium past the critical angle: total internal reflection
    inv = 1.0 / eta
    crit = math.asin(inv)
    assert fresnel_fe(math.cos(crit + 0.05), inv) == 1.0
    assert 0.0 <= fresnel_fe(math.cos(crit - 0.05), inv) < 1.0


def test_fe_vectorised_and_bounded():
    cos_i = np.linspace(0, 1, 101)
    for eta in (0.7, 1.0, 1.5):
        f = fresnel_fe(cos_i, eta)
        assert f.shape == cos_i.shape and np.all((f >= 0) & (f <= 1))
    assert np.allclose(fresnel_fe(cos_i[1:], 1.0), 0.0)  # no interface, no reflection


# ------------------------------------------------------------------- the four cases


RNG = np.random.default_rng(7)
C = RNG.uniform(0.1, 0.9, (50, 3)).astype(np.float32)       # the plate C = C_Bo(1 − f_o) + C_Fo f_o
C_R = RNG.uniform(0.0, 1.0, (50, 3)).astype(np.float32)     # the object seen in reflection
C_T = RNG.uniform(0.0, 1.0, (50, 3)).astype(np.float32)     # the object seen in refraction
F = RNG.uniform(0.0, 1.0, 50).astype(np.float32)


def point(rgb, a):
    a = np.broadcast_to(np.asarray(a, np.float32), rgb.shape[:-1])
    return np.concatenate([rgb * a[..., None], a[..., None]], -1)


def test_case_1_no_new_contribution():
    assert np.array_equal(fresnel_mix(C, None, None, F), C)
    # full-coverage zero hits are case 1 too
    assert np.allclose(fresnel_mix(C, point(C_R, 0.0), point(C_T, 0.0), F), C)


def test_case_2_new_reflection():
    want = C * (1 - F[:, None]) + C_R * F[:, None]          # the book's C(1 − f_e) + C_R f_e
    assert np.allclose(case_new_reflection(C, C_R, F), want)
    assert np.allclose(fresnel_mix(C, point(C_R, 1.0), None, F), want, atol=1e-6)
    assert np.allclose(fresnel_mix(C, point(C_R, 1.0), point(C_T, 0.0), F), want, atol=1e-6)


def test_case_3_new_refraction():
    want = C_T * (1 - F[:, None]) + C * F[:, None]          # C_T(1 − f_e) + C f_e
    assert np.allclose(case_new_refraction(C, C_T, F), want)
    assert np.allclose(fresnel_mix(C, None, point(C_T, 1.0), F), want, atol=1e-6)
    assert np.allclose(fresnel_mix(C, point(C_R, 0.0), point(C_T, 1.0), F), want, atol=1e-6)


def test_case_4_both():
    want = C_T * (1 - F[:, None]) + C_R * F[:, None]        # C_T(1 − f_e) + C_R f_e
    assert np.allclose(case_both(C_T, C_R, F), want)
    assert np.allclose(fresnel_mix(C, point(C_R, 1.0), point(C_T, 1.0), F), want, atol=1e-6)


def test_the_books_approximations_and_exact_answers():
    """With a separated plate C = C_Bo(1 − f) + C_Fo f and f = f_e = f_o, the book's approximations
    differ from its exact answers by f(1 − f)(C_Fo − C_Bo) (case 2) and f(1 − f)(C_Bo − C_Fo)
    (case 3): as the book says, small where f is large (case 2) or small (case 3)."""
    c_bo, c_fo = C_T[::-1].copy(), C_R[::-1].copy()
    f = F[:, None]
    plate = c_bo * (1 - f) + c_fo * f
    exact2 = case_reflection_exact(c_bo, C_R, F)
    assert np.allclose(exact2, c_bo * (1 - f) + C_R * f)
    approx2 = case_new_reflection(plate, C_R, F)
    assert np.allclose(approx2 - exact2, f * (1 - f) * (c_fo - c_bo), atol=1e-6)
    exact3 = case_refraction_exact(C_T, c_fo, F)
    assert np.allclose(exact3, C_T * (1 - f) + c_fo * f)
    approx3 = case_new_refraction(plate, C_T, F)
    assert np.allclose(approx3 - exact3, f * (1 - f) * (c_bo - c_fo), atol=1e-6)
    big, small = np.float32(0.98), np.float32(0.02)
    assert np.abs(case_new_reflection(c_bo * (1 - big) + c_fo * big, C_R, big)
                  - case_reflection_exact(c_bo, C_R, big)).max() < 0.02
    assert np.abs(case_new_refraction(c_bo * (1 - small) + c_fo * small, C_T, small)
                  - case_refraction_exact(C_T, c_fo, small)).max() < 0.02


def test_partial_coverage_blends_between_the_cases():
    a_r, a_t = RNG.uniform(0, 1, 50).astype(np.float32), RNG.uniform(0, 1, 50).astype(np.float32)
    x_r = C_R * a_r[:, None] + C * (1 - a_r[:, None])      # the object over what was reflected
    x_t = C_T * a_t[:, None] + C * (1 - a_t[:, None])
    got = fresnel_mix(C, point(C_R, a_r), point(C_T, a_t), F)
    assert np.allclose(got, case_both(x_t, x_r, F), atol=1e-6)
    assert np.array_equal(case_no_new(C), C)


def test_mixing_weight_once_per_shot_in_the_proxy_stage():
    """Ch. 7.4's f per pixel, declared once (qcusd.algebra.optics.mixing_weight): f_e where the proxy
    refracts, its reflectance where it only reflects, 0 elsewhere and where the normal is not finite;
    the renderer's fresnel.F is the proxy stage's GBuffer.fresnel."""
    import numpy as np

    from qcusd.algebra.optics import fresnel_fe, mixing_weight

    normal = np.array([[[0, 0, 2.0], [0, 0.6, 0.8], [np.nan, 0, 1], [0, 0, 1]]])
    view = np.tile([0.0, 0.0, 1.0], (1, 4, 1))
    refr = np.array([[True, True, True, False]])
    refl = np.array([[False, False, False, True]])
    f = mixing_weight(normal, view, np.full((1, 4), 1.5), np.full((1, 4), 0.7), refr, refl, np.ones((1, 4), bool))
    np.testing.assert_allclose(f[0, :2], fresnel_fe(np.array([1.0, 0.8]), 1.5), rtol=1e-12)
    assert f[0, 2] == 0.0 and f[0, 3] == 0.7 and f.dtype == np.float64
    one = mixing_weight(np.array([[[0, 0, 1.0]]]), np.array([[[0, 0, 1.0]]]), np.array([[np.nan]]), np.zeros((1, 1)),
                        np.ones((1, 1), bool), np.zeros((1, 1), bool), np.ones((1, 1), bool))
    assert one[0, 0] == 0.0  # ior NaN counts as 1: no interface, no reflection


def test_the_renderer_takes_the_proxy_stages_weight():
    import numpy as np
    import pytest

    pytest.importorskip("mitsuba")
    from qcusd.proxy import build_gbuffer
    from qcusd.renderer.secondary_pass import SecondaryPass
    from qcusd.renderer.gbuffer_arrays import GBufferArrays
    from qcusd.values import Camera, ProxySpec, Receives

    cam = Camera.default(16, 12)
    glass = ProxySpec("/Glass", "sphere", to_world=np.eye(4), params={"radius": 5.0},
                      receives=Receives.REFRACTION, ior=1.5)
    gb = build_gbuffer(cam, [glass])
    assert gb.fresnel is not None and np.any(gb.fresnel > 0)
    sp = SecondaryPass(cam, gb, GBufferArrays(gb))
    np.testing.assert_array_equal(sp.fresnel, gb.fresnel.astype(np.float32))
