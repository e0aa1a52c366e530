"""End to end against ground truth: the bundled sunlit_box shot (plate and truth path-traced
by Mitsuba's ``path`` integrator, shots/sunlit_box/make_shot.py) rendered by ``qcusd render``
must beat the "paste" baseline (the truth's object pixels, no shadows) by at least 6 dB in the
changed region, and keep every pixel far from the object exactly as the plate has it."""

from __future__ import annotations

import os

import numpy as np
import pytest
from shotkit import REPO

from qcusd.cli import main
from qcusd.evaluate import evaluate
from qcusd.exr_header import index_channels
from qcusd.imageio import read_exr, read_image

SHOT = os.path.join(REPO, "shots", "sunlit_box")


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    out = tmp_path_factory.mktemp("sunlit_box")
    assert main(["render", os.path.join(SHOT, "shot.usda"), "-o", str(out), "-q"]) == 0
    return out


def test_outputs_and_layers(rendered):
    names = set(os.listdir(rendered))
    assert {"sunlit_box.0001.exr", "sunlit_box.0001.png"} <= names
    assert not any(".tmp" in n for n in names)  # no temporary files left behind
    written, header = read_exr(str(rendered / "sunlit_box.0001.exr"))
    assert "shadow.Sun" in written and "objlight.Sun" in written  # the UsdLux light's name
    channels = index_channels(written, header)
    for layer in ("shadow.L0", "ao.A", "obj.R", "obj.G", "obj.B", "obj.A", "depth.Z", "objlight.L0", "objlight.a",
                  "thickness.C", "P.X", "P.Y", "P.Z", "N.X", "N.Y", "N.Z", "R", "G", "B", "A"):
        assert layer in channels, layer
    assert channels["A"].min() == 1.0
    assert np.all(np.isfinite(channels["depth.Z"]))


def test_beats_paste_by_6db_in_the_changed_region(rendered):
    comp = read_image(str(rendered / "sunlit_box.0001.png"), channels=3)
    truth = read_image(os.path.join(SHOT, "truth.png"), channels=3)
    plate = read_image(os.path.join(SHOT, "plate.png"), channels=3)
    obj = read_image(os.path.join(SHOT, "truth_object_mask.png"))[..., 0] > 0.5
    result = evaluate(comp, truth, plate, obj)
    gain = result.row("composite").psnr_changed - result.row("paste").psnr_changed
    assert gain >= 6.0, (result.rows, gain)
    assert result.row("composite").psnr_frame > result.row("paste").psnr_frame


def test_where_the_aovs_change_nothing_the_plate_is_untouched(rendered):
    """No new shadow (shadow.L0 = 1), no ambient loss (ao.A = 1), no light from the object
    (bleed = 0) and no object (obj.A = 0): the composite is the plate (in linear light it round-trips through float32 decode/encode, so
    equal after 8-bit encoding)."""
    comp = read_image(str(rendered / "sunlit_box.0001.png"), channels=3)
    plate = read_image(os.path.join(SHOT, "plate.png"), channels=3)
    ch = index_channels(*read_exr(str(rendered / "sunlit_box.0001.exr")))
    untouched = (ch["shadow.L0"] == 1) & (ch["ao.A"] == 1) & (ch["obj.A"] == 0)
    untouched &= (ch["bleed.R"] == 0) & (ch["bleed.G"] == 0) & (ch["bleed.B"] == 0)
    assert untouched.mean() > 0.5
    assert np.array_equal(np.rint(comp[untouched] * 255), np.rint(plate[untouched] * 255))


def test_anti_aliased_mask_edges_against_the_truth(rendered):
    """Where the box's anti-aliased mask edge meets the ground and the torus's new shadow changes
    the pixel, each part of the pixel takes its own shadow: measured 0.049 mean |error| against
    the path-traced truth over those 194 pixels (0.093 when the box's ratio was applied to the
    whole pixel)."""
    from qcusd.imageio import read_matte

    comp = read_image(str(rendered / "sunlit_box.0001.png"), channels=3)
    truth = read_image(os.path.join(SHOT, "truth.png"), channels=3)
    plate = read_image(os.path.join(SHOT, "plate.png"), channels=3)
    ch = index_channels(*read_exr(str(rendered / "sunlit_box.0001.exr")))
    box = read_matte(os.path.join(SHOT, "box_mask.png"))
    edge = (box > 0.02) & (box < 0.98) & (ch["obj.A"] == 0) & np.any(np.abs(comp - plate) > 0, axis=-1)
    assert "shadowUnder.L0" in ch and "aoUnder.A" in ch
    assert edge.sum() > 40
    assert np.abs(comp - truth).mean(-1)[edge].mean() < 0.065
