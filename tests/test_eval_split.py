"""``qcusd eval``'s error budget (qcusd.evaluate, issue 13 part 4): the parts are disjoint and
cover the changed region, an error placed in one part shows in that part only (inf dB in every
other), the shares add up, and the EXR layers define the geometric parts."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from qcusd.cli import main
from qcusd.evaluate import EDGE_RADIUS, PARTS, Geometry, evaluate, geometry_from_exr, split_parts
from qcusd.imageio import write_exr, write_png

H, W = 40, 60


def scene():
    """A plate, a truth with an object (a square), its new shadow to the right, contact darkening
    under it and a mirror receiver at the left, and the geometry that describes them."""
    plate = np.full((H, W, 3), 0.6)
    obj = np.zeros((H, W), bool)
    obj[10:20, 20:30] = True
    shadow = np.ones((1, H, W))
    shadow[0, 10:20, 34:46] = 0.3
    ao = np.ones((H, W))
    ao[21:26, 18:32] = 0.5
    receivers = np.zeros((H, W), bool)
    receivers[5:30, 2:12] = True
    truth = plate.copy()
    truth[obj] = [0.8, 0.2, 0.1]
    truth[shadow[0] < 1] = 0.3
    truth[ao < 1] = 0.45
    truth[12:18, 4:10] = [0.7, 0.3, 0.2]     # the object's reflection in the mirror
    truth[32:36, 50:56] = 0.75               # a change no AOV explains (bleeding, noise)
    return plate, truth, obj, Geometry(shadow=shadow, ao=ao, receivers=receivers)


def test_parts_are_disjoint_and_cover_the_changed_region():
    plate, truth, obj, g = scene()
    from qcusd.evaluate import changed_region

    region = changed_region(truth, plate, obj)
    parts, unavailable = split_parts(region, obj, g)
    assert list(parts) == list(PARTS) and unavailable == {}
    stack = np.stack(list(parts.values())).astype(int)
    assert (stack.sum(axis=0) == region.astype(int)).all()  # each changed pixel in exactly one part
    assert all(p.any() for p in parts.values())            # every part of this scene is populated


def test_edges_are_a_band_around_the_mask_boundary():
    plate, truth, obj, g = scene()
    parts, _ = split_parts(np.ones((H, W), bool), obj, g)
    e = EDGE_RADIUS
    assert parts["object"][10 + e:20 - e, 20 + e:30 - e].all() and parts["object"].sum() == (10 - 2 * e) ** 2
    assert parts["edges"][10 - e, 20 - e] and parts["edges"][10 + e - 1, 25] and not parts["edges"][25 + e, 25]
    assert parts["edges"].sum() == (10 + 2 * e) ** 2 - (10 - 2 * e) ** 2


@pytest.mark.parametrize("part", PARTS)
def test_an_error_in_one_part_shows_there_only(part):
    plate, truth, obj, g = scene()
    from qcusd.evaluate import changed_region

    parts, _ = split_parts(changed_region(truth, plate, obj), obj, g)
    comp = truth.copy()
    ys, xs = np.nonzero(parts[part])
    comp[ys[0], xs[0]] += 0.1                               # one wrong pixel, in this part
    r = evaluate(comp, truth, plate, obj, g)
    for p in r.parts:
        if p.name == part:
            # 0.1 on 3 channels of 1 of n pixels: MSE = 0.01 / n
            assert p.psnr["composite"] == pytest.approx(10 * math.log10(p.pixels / 0.01))
            assert p.share["composite"] == pytest.approx(1.0)
        else:
            assert p.psnr["composite"] == math.inf and p.share["composite"] == 0.0


def test_shares_sum_to_one_for_every_image():
    plate, truth, obj, g = scene()
    r = evaluate(plate, truth, plate, obj, g)
    for name in ("composite", "plate", "paste"):
        assert sum(p.share[name] for p in r.parts) == pytest.approx(1.0)
        assert sum(p.pixels for p in r.parts) == r.changed_pixels
    assert r.part("object").psnr["paste"] == math.inf       # paste is right on the object's pixels


def test_without_geometry_the_aov_parts_are_unavailable_and_fall_into_rest():
    plate, truth, obj, g = scene()
    r = evaluate(truth, truth, plate, obj)
    assert [p.name for p in r.parts] == ["object", "edges", "rest"]
    assert set(r.unavailable) == {"reflection", "shadow", "contact"}
    r = evaluate(truth, truth, plate, None, g)
    assert set(r.unavailable) == {"object", "edges"}
    assert sum(p.pixels for p in r.parts) == r.changed_pixels


def test_geometry_from_a_qcusd_exr_and_the_command(tmp_path, capsys):
    plate, truth, obj, g = scene()
    comp = truth.copy()
    comp[obj] += 0.05
    f32 = lambda a: np.asarray(a, np.float32)  # noqa: E731
    exr = str(tmp_path / "f.exr")
    write_exr(exr, {"shadow.L0": f32(g.shadow[0]), "ao.A": f32(g.ao), "fresnel.F": f32(g.receivers * 0.9),
                    "comp.R": f32(comp[..., 0]), "comp.G": f32(comp[..., 1]), "comp.B": f32(comp[..., 2])},
              compression="zip")
    got = geometry_from_exr(exr)
    assert (got.receivers == g.receivers).all() and np.allclose(got.ao, g.ao) and got.shadow.shape == (1, H, W)
    for name, img in (("t.png", truth), ("p.png", plate), ("m.png", obj[..., None] * np.ones(3))):
        write_png(str(tmp_path / name), img)
    args = [exr, str(tmp_path / "t.png"), str(tmp_path / "p.png"), "--object-mask", str(tmp_path / "m.png")]
    assert main(["eval", *args, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    parts = {p["name"]: p for p in out["parts"]}
    assert list(parts) == list(PARTS) and out["unavailable"] == {}
    # the error put on the mask's pixels: the object's and the inner half of the edge band's
    assert parts["object"]["share"]["composite"] + parts["edges"]["share"]["composite"] > 0.9
    assert parts["reflection"]["psnr"]["composite"] > 40   # 8-bit rounding only
    assert main(["eval", *args]) == 0                         # the text table
    text = capsys.readouterr().out
    assert "error budget" in text and "reflection" in text and "unavailable" not in text


def test_an_exr_of_another_size_is_a_clear_error(tmp_path, capsys):
    plate, truth, obj, g = scene()
    exr = str(tmp_path / "small.exr")
    write_exr(exr, {"ao.A": np.ones((8, 8), np.float32)}, compression="zip")
    for name, img in (("t.png", truth), ("p.png", plate)):
        write_png(str(tmp_path / name), img)
    code = main(["eval", str(tmp_path / "t.png"), str(tmp_path / "t.png"), str(tmp_path / "p.png"), "--exr", exr])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("qcusd: error: ") and "small.exr" in err and len(err.splitlines()) == 1
