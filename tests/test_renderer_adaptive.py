"""Adaptive shadow sampling (qc:render:adaptive, issue 16): the nested stratum order, and a soft
sun's shadow against every-sample rendering and the analytic umbra/lit regions."""

from __future__ import annotations

import numpy as np
import pytest

from qcusd.backend import mitsuba
from qcusd.values import Camera, Receives, RenderSettings

mitsuba()

import drjit as dr  # noqa: E402

from qcusd.renderer import FrameRenderer  # noqa: E402
from qcusd.renderer.stratify import COARSE, nested_order, nested_stratum  # noqa: E402
from qcusd.renderer.synthetic import look_at, plane_gbuffer, uv_sphere  # noqa: E402
from test_renderer_shadow import W, H, sun  # noqa: E402

mi = mitsuba()


@pytest.mark.parametrize("n", [64, 144, 256, 1024])
def test_nested_order_is_a_bijection_whose_batches_cover_every_coarse_cell(n):
    assert nested_order(n) == COARSE * COARSE
    s = np.asarray(nested_stratum(mi.UInt32(np.arange(n, dtype=np.uint32)), n))
    assert sorted(s.tolist()) == list(range(n))
    side = int(np.sqrt(n))
    f = side // COARSE
    cells = (s // side) // f * COARSE + (s % side) // f
    for b in range(0, n, 16):
        assert sorted(cells[b:b + 16].tolist()) == list(range(16))


@pytest.mark.parametrize("n", [1, 16, 32, 100, 200])
def test_counts_that_cannot_nest_trace_every_sample(n):
    assert nested_order(n) == 0


def _render(adaptive, samples=256, seed=0):
    cam = look_at((0.0, -4.0, 6.0), (0.0, 0.0, 0.0), (0, 0, 1), W, H, 120.0)
    gb = plane_gbuffer(cam, (0, 0, 0), (0, 0, 1), receives=Receives.SHADOW)
    light, _ = sun(30.0, 20.0, angle=6.0)
    fr = FrameRenderer(cam, gb, None, [light], RenderSettings(shadow_samples=samples, ao_samples=0, spp=1,
                                                              adaptive=adaptive, seed=seed))
    aovs = fr.render([uv_sphere((0, 0, 1.2), 0.7)], [(0.0, 1.0)])
    return aovs.shadow[0], aovs.stats


def test_adaptive_matches_every_sample_within_the_bound_and_saves_rays():
    full, s_full = _render(False)
    other, _ = _render(False, seed=1)  # the every-sample render's own noise: another seed
    adapt, s_adapt = _render(True)
    pen = (full > 0) & (full < 1)
    assert pen.sum() > 200  # a real penumbra
    lit = full == 1.0
    assert np.mean(adapt[lit] != 1.0) < 0.005  # lit stays lit (measured 0.1 %)
    assert np.all(adapt[full == 0.0] <= 0.25)
    err, noise = np.abs(adapt - full), np.abs(other - full)
    # the documented bound: adaptive sampling differs from every-sample rendering no more than
    # another seed does (measured p99 0.26 against 0.20 over the penumbra, mean 0.0006)
    assert err.mean() < 0.002 and np.quantile(err[pen], 0.99) < 1.5 * np.quantile(noise[pen], 0.99) + 0.02
    assert s_adapt["shadow_rays"] < 0.7 * s_full["shadow_rays"]


def test_adaptive_frames_are_bit_identical():
    a, _ = _render(True)
    b, _ = _render(True)
    assert np.array_equal(a, b)


@pytest.mark.parametrize("n", [64, 256])
def test_nested_partner_covers_every_coarse_cell_of_the_light_in_each_batch(n):
    from qcusd.renderer.stratify import nested_partner

    side = int(np.sqrt(n))
    f = side // COARSE
    for offset in (0, 5, n - 1):
        s = np.asarray(nested_partner(mi.UInt32(np.arange(n, dtype=np.uint32)), n, offset))
        assert sorted(s.tolist()) == list(range(n))
        cells = (s // side) // f * COARSE + (s % side) // f
        for b in range(0, n, 16):
            assert sorted(cells[b:b + 16].tolist()) == list(range(16))
