"""The reflection/refraction example shots end to end: shots/mirror and shots/glass beat the paste
baseline by ≥ 6 dB in the changed region (qcusd eval), and shots/cleargrasp_glass shows the
teapot through the real bottle (refr.A > 0 inside its mask, and the composite differs from the
plate there)."""

from __future__ import annotations

import os

import numpy as np
import pytest
from shotkit import REPO

from qcusd.evaluate import evaluate
from qcusd.imageio import read_image
from qcusd.pipeline import ShotContext
from qcusd.shot import read_shot


def composite_of(name):
    shot = read_shot(os.path.join(REPO, "shots", name, "shot.usda"))
    ctx = ShotContext(shot)
    return ctx, ctx.render(1.0)


@pytest.mark.parametrize("name", ["mirror", "glass"])
def test_synthetic_shot_beats_paste_by_6_db(name):
    ctx, res = composite_of(name)
    folder = os.path.join(REPO, "shots", name)
    truth = read_image(os.path.join(folder, "truth.png"), channels=3)
    plate = read_image(os.path.join(folder, "plate.png"), channels=3)
    mask = read_image(os.path.join(folder, "truth_object_mask.png"))[..., 0] > 0.5
    comp = np.clip(res.comp[..., :3], 0, 1)
    comp = np.round(comp * 255) / 255  # as the 8-bit preview
    r = evaluate(comp, truth, plate, mask)
    assert r.row("composite").psnr_changed >= r.row("paste").psnr_changed + 6.0
    hits = res.aovs.refl_hits if name == "mirror" else res.aovs.refr_hits
    assert hits is not None and hits.alpha.max() > 0.99
    assert res.refl is not None and res.aovs.fresnel is not None
    assert not hasattr(res.aovs, "refl")  # the compositor returns its images; the renderer's AOVs stay as traced


def test_cleargrasp_glass_refracts_the_teapot():
    ctx, res = composite_of("cleargrasp_glass")
    bottle = read_image(os.path.join(REPO, "shots", "cleargrasp_glass", "bottle4_mask.png"))[..., 0] > 0.5
    a = res.aovs.refr_hits.alpha
    assert (a[bottle] > 0.5).sum() > 2000          # the teapot is seen through the middle bottle
    assert res.aovs.obj_alpha[bottle].max() == 0.0  # and only through it (held out)
    diff = np.abs(res.comp[..., :3] - res.plate).max(axis=-1)
    assert (diff[bottle] > 0.1).sum() > 2000
