"""The AOV table (qcusd.aovs) is the one place the EXR layers and qc_aov's outputs are declared:
what the output stage writes, the integrator returns and the batch accepts all agree with it."""

import tempfile
import types

import numpy as np
import pytest

from qcusd import aovs
from qcusd.batch.naming import KNOWN_LAYERS
from qcusd.exr_channels import source_problem
from qcusd.values import AOVs, Receives

H, W = 3, 4


def _frame(n_lights=2, *, under=True, secondary_images=True, secondary=True, thickness=True):
    from qcusd.pipeline import FrameResult

    rng = np.random.default_rng(1)
    r = lambda *s: rng.random(s).astype(np.float32)  # noqa: E731
    a = AOVs(shadow=r(n_lights, H, W), ao=r(H, W), obj_alpha=r(H, W), obj_depth=r(H, W), obj_material=np.zeros((H, W),
             np.int32), objlight=r(n_lights, H, W), objlight_a=r(H, W),
             fresnel=r(H, W), thickness=r(H, W) if thickness else None,
             shadow_under=r(n_lights, H, W) if under else None, ao_under=r(H, W) if under else None)
    gb = types.SimpleNamespace(receives=np.full((H, W), int(Receives.REFLECTION) if secondary else 0, np.int32),
                               thickness=r(H, W), position=r(H, W, 3), normal=r(H, W, 3))
    refl, refr = (r(H, W, 4), r(H, W, 4)) if secondary_images else (None, None)
    return FrameResult(1.0, r(H, W, 3), a, r(H, W, 4), r(H, W, 4), {}, None, refl, refr,
                       r(H, W, 3) if under else None, r(H, W, 3) if under else None), gb


def _channels(layer, n):
    return set(aovs.LAYER[layer].channel_names(n))


def test_every_layer_written_is_in_the_table_in_table_order():
    from qcusd.output import frame_layers

    result, gb = _frame()
    names = list(frame_layers(result, gb))
    assert set(names) == {c for layer in aovs.LAYERS for c in layer.channel_names(2)}
    order = [aovs.layer_of(n).name for n in names]
    assert sorted(set(order), key=order.index) == list(aovs.LAYER_NAMES)


@pytest.mark.parametrize("n", [0, 1, 3])
def test_when_columns(n):
    from qcusd.output import frame_layers

    result, gb = _frame(n, under=False, secondary_images=False, secondary=False, thickness=False)
    names = set(frame_layers(result, gb))
    always = {c for layer in aovs.LAYERS if layer.when == aovs.ALWAYS for c in layer.channel_names(n)}
    assert names == always
    result, gb = _frame(n)
    assert _channels("shadowUnder", n) | _channels("aoUnder", n) | {"fresnel.F", "refl.A", "refr.R", "bounce.G",
                                                                                "bleed.B"} <= set(
        frame_layers(result, gb))
    # a shot with mirrors or glass carries fresnel.F on every frame, even one without a receiver in view
    result, gb = _frame(n, secondary=False)
    result.secondary = True
    assert "fresnel.F" in frame_layers(result, gb)


def test_precision_and_lossiness_follow_the_table():
    import OpenEXR

    from qcusd.output import FULL_FLOAT, LOSSY_LAYERS, write_frame

    assert set(FULL_FLOAT) == {"depth.Z", "P.X", "P.Y", "P.Z", "N.X", "N.Y", "N.Z"}
    assert set(LOSSY_LAYERS) == {"rgba", "obj", "refl", "refr"}
    result, gb = _frame()
    with tempfile.TemporaryDirectory() as d:
        exr = write_frame(result, gb, d, "f", compression="dwaa", preview=False)[0]
        with OpenEXR.File(exr, separate_channels=True) as f:
            parts = {p.name(): {k: v.pixels.dtype for k, v in p.channels.items()} for p in f.parts}
    assert set(parts) == {"beauty", "data"}
    for part, chans in parts.items():
        for name, dtype in chans.items():
            row, ch = aovs.layer_of(name), name.rpartition(".")[2]
            assert dtype == (np.float32 if ch in row.full_float else np.float16), name
            assert (part == "beauty") == (row.lossy and ch not in row.full_float), name


def test_integrator_aov_names_agree_with_the_table():
    pytest.importorskip("mitsuba")
    from qcusd.backend import mitsuba

    mi = mitsuba()
    from qcusd import renderer  # noqa: F401  (registers qc_aov)

    integ = mi.load_dict({"type": "qc_aov"})
    assert integ.aov_names() == aovs.sample_names(0) == ["obj.A", "depth.Z", "obj.material", "objlight.a",
                                                                  "bounce.R", "bounce.G", "bounce.B", "qc.rays"]
    assert aovs.sample_names(2)[3:5] == ["objlight.L0", "objlight.L1"]
    # the samples that end in an EXR channel are named like it
    written = {c for layer in aovs.LAYERS for c in layer.channel_names(2)}
    assert {"obj.A", "depth.Z", "objlight.L0", "objlight.L1", "objlight.a"} <= written
    assert aovs.WEIGHT == "obj.A" and aovs.RAYS in aovs.sample_names(0)
    # every per-pixel output has an AOVs field
    fields = set(AOVs.__dataclass_fields__)
    assert all(s.field in fields for s in aovs.SAMPLES if s.key is not None)


def test_reduce_samples_reads_by_name():
    pytest.importorskip("mitsuba")
    from qcusd.renderer.object_pass import reduce_samples

    w = np.float32([[1, 0], [0, 0], [0.5, 1]])
    cols = {"obj.A": w, "depth.Z": np.float32([[2, 1], [3, 3], [5, 4]]), "obj.material": np.float32([[1, 2], [0, 0],
            [3, 4]]), "objlight.L0": np.float32([[1, 1], [0, 0], [1, 0]]), "objlight.a": np.ones((3, 2), np.float32),
            "bounce.R": np.float32([[2, 9], [0, 0], [1, 3]]), "bounce.G": np.zeros((3, 2), np.float32),
            "bounce.B": np.ones((3, 2), np.float32), "qc.rays": np.ones((3, 2), np.float32)}
    centre = np.float32([[0.1, 0.2], [0, 0], [0.3, 0.2]])
    res = reduce_samples(dict(reversed(cols.items())), centre, 2, 1)  # the order does not matter
    assert list(res) == [s.key for s in aovs.SAMPLES if s.key is not None]
    np.testing.assert_array_equal(res["alpha"], [0.5, 0, 0.75])
    np.testing.assert_array_equal(res["depth"], [2, np.inf, 4])
    np.testing.assert_array_equal(res["material"], [1, -1, 4])
    np.testing.assert_allclose(res["objlight"][0], [1, 0, 1 / 3], rtol=1e-6)
    # a colour sample: one (P, 3) value, each channel weight-averaged
    np.testing.assert_allclose(res["bounce"], [[2, 0, 1], [0, 0, 0], [(0.5 + 3) / 1.5, 0, 1]], rtol=1e-6)


def test_known_layers_derive_from_the_table():
    assert KNOWN_LAYERS == aovs.LAYER_NAMES
    assert KNOWN_LAYERS == ("shadow", "ao", "shadowUnder", "aoUnder", "refl", "refr", "fresnel", "thickness", "obj",
                            "depth", "objlight", "bounce", "bleed", "P", "N", "rgba")
    lights = ("Sun", "L1", "L2", "Key")
    assert not [s for s in KNOWN_LAYERS + ("fresnel.F", "shadow.L3", "shadow.Key", "comp", "obj.Z")
                if source_problem(s, lights)]
    assert "'beauty'" in source_problem("beauty", lights)


def test_table_rows_are_complete():
    assert len(set(aovs.LAYER_NAMES)) == len(aovs.LAYERS)
    for layer in aovs.LAYERS:
        assert layer.doc and layer.stage, layer.name
        assert layer.when in (aovs.ALWAYS, aovs.WITH_UNDER, aovs.WITH_MIRRORS_OR_GLASS, aovs.WHEN_PRESENT)
        assert set(layer.full_float) <= set(layer.channels) and aovs.PER_LIGHT not in layer.full_float
        grouped = [c for chans, _ in layer.sources() for c in chans]
        assert grouped == list(layer.channels), layer.name
    assert aovs.channel("shadow", "L7") == "shadow.L7"
    with pytest.raises(KeyError):
        aovs.channel("comp", "Z")


def test_the_table_imports_nothing_heavy():
    import ast

    tree = ast.parse(open(aovs.__file__, encoding="utf-8").read())
    imported = {n.module if isinstance(n, ast.ImportFrom) else a.name
                for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))
                for a in n.names}
    assert imported <= {"__future__", "dataclasses"}
